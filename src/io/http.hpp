#pragma once
// HTTP for geoserver sources (paper 3.1.1, t2): libcurl requests with a timeout, retries with
// exponential backoff for transient failures, a Content-Length check, and a download cache
// keyed by the request (SHA-256 of method + URL + body).
//
// Redirects are followed (at most 5) only on the same scheme, host and port; a URL with a '#'
// fragment, a space or a control character is refused before anything is sent.
// Transient (retried): connection refused/reset, DNS failure, timeout, HTTP 5xx, a body shorter
// than its Content-Length. Not retried: HTTP 4xx, and anything the caller's `validate` rejects
// (an OGC exception report, a malformed payload). Nothing is cached unless `validate` accepted
// it; a cache entry is written to a temporary file and renamed into place (core/atomic_file),
// so an interrupted download never looks complete, and it records its body's SHA-256, checked on
// every reuse (a corrupt entry is fetched again, or is an error offline).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace tg::io {

struct HttpRequest {
  std::string url;          // full URL with its query string
  std::string body;         // POST body; empty = GET
  std::string contentType;  // of the POST body (e.g. "text/xml")
};

struct HttpResponse {
  long status = 0;          // HTTP status (200 for cached responses)
  std::string contentType;  // as sent by the server (lower-case), e.g. "image/png"
  std::string body;
  bool fromCache = false;
};

struct FetchPolicy {
  double timeoutSeconds = 60;   // whole transfer, per attempt
  int retries = 3;              // extra attempts after a transient failure
  double retryDelaySeconds = 0.5;  // first backoff; doubles each retry
  std::filesystem::path cacheDir;  // empty = no cache
  bool offline = false;         // never contact a server: cache or error
  std::uint64_t maxBytes = 2ull << 30;  // larger responses are refused (bytes)
  bool crossHostRedirects = false;  // follow a redirect to another scheme, host or port (else refused)
};

// Who is asking, for messages: "acquisition 'Ortho' of source 'Wms' (http://...)".
struct FetchContext {
  std::string label;    // "acquisition 'Ortho' of source 'Wms'"
  std::string pointer;  // JSON pointer of the acquisition
  std::string id;       // acquisition id
};

// `validate` throws tg::Error when the payload is unusable (it is then neither cached nor retried).
using Validator = std::function<void(const HttpResponse&)>;

// Fetches (or reads from the cache) one request. Throws tg::Error naming the context, the URL and
// what the server said (status and the start of its body).
HttpResponse fetch(const HttpRequest& request, const FetchPolicy& policy, const FetchContext& context,
                   const Validator& validate);

// Hex SHA-256 of "GET\n" or "POST\n" + url + "\n" + body: the cache file name.
std::string cacheKey(const HttpRequest& request);
// Hex SHA-256 of `text` (a cache entry's .meta records its body's, checked on every reuse).
std::string sha256Hex(const std::string& text);
// Percent-encoding of a query value (RFC 3986 unreserved characters kept).
std::string urlEncode(const std::string& value);
// `url` with "key=value" appended (with '?' or '&'); the value is percent-encoded.
std::string withParam(std::string url, const std::string& key, const std::string& value);

}  // namespace tg::io
