// HTTP fetching with retries and a download cache for geoserver sources (libcurl + OpenSSL SHA-256).
#include "io/http.hpp"

#include <curl/curl.h>
#include <openssl/evp.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"

namespace tg::io {

namespace {

void ensureCurl() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct Attempt {
  HttpResponse response;
  std::string url;       // the URL this attempt ended at (after same-host redirects)
  std::string redirect;  // where a 3xx answer points (absolute), empty otherwise
  bool ok = false;
  bool transient = false;
  std::string problem;  // what went wrong
  std::string hint;
};

struct Sink {
  std::string* body;
  std::uint64_t max;
  bool overflow = false;
};

std::size_t onData(char* data, std::size_t size, std::size_t n, void* user) {
  auto* s = static_cast<Sink*>(user);
  const std::size_t bytes = size * n;
  if (s->body->size() + bytes > s->max) {
    s->overflow = true;
    return 0;  // aborts the transfer
  }
  s->body->append(data, bytes);
  return bytes;
}

// The readable start of a server's body: tags stripped, whitespace collapsed, at most 400 chars.
std::string snippet(const std::string& body) {
  std::string out;
  bool inTag = false, space = false;
  for (char c : body.substr(0, 20000)) {
    if (c == '<') { inTag = true; continue; }
    if (c == '>') { inTag = false; space = true; continue; }
    if (inTag) continue;
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') { space = true; continue; }
    if (static_cast<unsigned char>(c) < 32) continue;
    if (space && !out.empty()) out += ' ';
    space = false;
    out += c;
    if (out.size() >= 400) { out += "..."; break; }
  }
  return out;
}

// One transfer, redirects not followed (attempt() follows those that stay on the same host).
Attempt attemptOnce(const HttpRequest& req, const FetchPolicy& policy) {
  ensureCurl();
  Attempt a;
  a.url = req.url;
  CURL* curl = curl_easy_init();
  if (!curl) {
    a.problem = "libcurl could not start a transfer";
    return a;
  }
  Sink sink{&a.response.body, policy.maxBytes};
  char errbuf[CURL_ERROR_SIZE] = {0};
  curl_slist* headers = nullptr;
  const long timeoutMs = static_cast<long>(std::lround(std::max(0.001, policy.timeoutSeconds) * 1000.0));
  curl_easy_setopt(curl, CURLOPT_URL, req.url.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 0L);
  curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_USERAGENT, "theatergen");
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeoutMs);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, std::min(timeoutMs, 15000L));
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, onData);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, errbuf);
  if (!req.body.empty()) {
    curl_easy_setopt(curl, CURLOPT_POST, 1L);
    curl_easy_setopt(curl, CURLOPT_POSTFIELDS, req.body.data());
    curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(req.body.size()));
    const std::string ct = "Content-Type: " + (req.contentType.empty() ? std::string("text/xml") : req.contentType);
    headers = curl_slist_append(headers, ct.c_str());
    headers = curl_slist_append(headers, "Expect:");
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  }
  const CURLcode rc = curl_easy_perform(curl);
  long status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
  char* ct = nullptr;
  curl_easy_getinfo(curl, CURLINFO_CONTENT_TYPE, &ct);
  curl_off_t length = -1;
  curl_easy_getinfo(curl, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &length);
  a.response.status = status;
  if (ct) {
    a.response.contentType = ct;
    for (char& c : a.response.contentType) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  char* location = nullptr;
  if (status >= 300 && status < 400 && curl_easy_getinfo(curl, CURLINFO_REDIRECT_URL, &location) == CURLE_OK && location)
    a.redirect = location;
  curl_slist_free_all(headers);
  curl_easy_cleanup(curl);

  const std::string curlText = errbuf[0] ? std::string(errbuf) : std::string(curl_easy_strerror(rc));
  if (sink.overflow) {
    a.problem = "the response is larger than " + std::to_string(policy.maxBytes) + " bytes";
    a.hint = "ask for a smaller bbox or a coarser resolution, or raise \"max_response\" (MiB) in the acquisition's args";
    return a;
  }
  if (rc != CURLE_OK) {
    switch (rc) {
      case CURLE_OPERATION_TIMEDOUT:
        a.transient = true;
        a.problem = "no complete answer within the timeout of " + std::to_string(policy.timeoutSeconds) + " s (" + curlText + ")";
        a.hint = "raise \"timeout\" (seconds) in the acquisition's args, or ask for less data";
        break;
      case CURLE_COULDNT_CONNECT:
      case CURLE_COULDNT_RESOLVE_HOST:
      case CURLE_COULDNT_RESOLVE_PROXY:
        a.transient = true;
        a.problem = "cannot connect to the server (" + curlText + ")";
        a.hint = "check that the server is running and the url is right";
        break;
      case CURLE_PARTIAL_FILE:
      case CURLE_RECV_ERROR:
      case CURLE_SEND_ERROR:
      case CURLE_GOT_NOTHING:
        a.transient = true;
        a.problem = "the response was cut short (" + curlText + ")";
        a.hint = "the server or the network dropped the connection; try again later";
        break;
      default:
        a.problem = "the request failed (" + curlText + ")";
        a.hint = "check the url";
        break;
    }
    return a;
  }
  if (length >= 0 && static_cast<curl_off_t>(a.response.body.size()) != length) {
    a.transient = true;
    a.problem = "the response is truncated: " + std::to_string(a.response.body.size()) + " of " + std::to_string(length) +
                " bytes (Content-Length) received";
    a.hint = "the server dropped the connection; try again later";
    return a;
  }
  if (status >= 500) {
    a.transient = true;
    a.problem = "HTTP " + std::to_string(status) + " from the server: " + snippet(a.response.body);
    a.hint = "the server failed; try again later or ask its administrator";
    return a;
  }
  if (!a.redirect.empty()) return a;  // attempt() decides
  if (status >= 400 || status < 200 || status >= 300) {
    a.problem = "HTTP " + std::to_string(status) + " from the server: " + snippet(a.response.body);
    a.hint = status == 404 ? "check the url (path of the service)" : "check the url and the acquisition's args";
    return a;
  }
  a.ok = true;
  return a;
}

// scheme://host:port of an absolute URL (lower-case), empty when it cannot be parsed.
std::string originOf(const std::string& url) {
  CURLU* u = curl_url();
  if (!u) return {};
  std::string out;
  if (curl_url_set(u, CURLUPART_URL, url.c_str(), 0) == CURLUE_OK) {
    char *scheme = nullptr, *host = nullptr, *port = nullptr;
    if (curl_url_get(u, CURLUPART_SCHEME, &scheme, 0) == CURLUE_OK && curl_url_get(u, CURLUPART_HOST, &host, 0) == CURLUE_OK &&
        curl_url_get(u, CURLUPART_PORT, &port, CURLU_DEFAULT_PORT) == CURLUE_OK)
      out = std::string(scheme) + "://" + host + ":" + port;
    curl_free(scheme);
    curl_free(host);
    curl_free(port);
  }
  curl_url_cleanup(u);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A transfer following at most 5 redirects on the server's own host (scheme, host and port);
// a redirect to another host is refused unless the policy allows it.
Attempt attempt(const HttpRequest& request, const FetchPolicy& policy) {
  HttpRequest req = request;
  for (int hop = 0;; ++hop) {
    Attempt a = attemptOnce(req, policy);
    if (a.redirect.empty()) return a;
    if (hop == 5) {
      a.problem = "more than 5 redirects (the last to " + a.redirect + ")";
      a.hint = "point the source at the final address";
      return a;
    }
    if (!policy.crossHostRedirects && originOf(a.redirect) != originOf(req.url)) {
      a.problem = "the server redirects to another host (" + a.redirect + "), which is refused";
      a.hint = "point the source's url at that host directly, or set \"cross_host_redirects\": true in the acquisition's args, if it is trusted";
      return a;
    }
    if (a.response.status != 307 && a.response.status != 308) req.body.clear();  // 301/302/303: GET, as browsers do
    req.url = a.redirect;
  }
}

// Why `url` cannot be sent as given ("" = fine): a fragment ('#', which is never sent and
// silently drops what follows), a control character or a space.
std::string urlProblem(const std::string& url) {
  if (url.find('#') != std::string::npos)
    return "the URL has a '#': a fragment is never sent to the server, so everything after it would be dropped";
  for (char c : url)
    if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f) return "the URL has a space or a control character";
  return "";
}

[[noreturn]] void failFetch(const FetchContext& ctx, const HttpRequest& req, const std::string& message, const std::string& hint) {
  Diagnostic d;
  d.pointer = ctx.pointer;
  d.id = ctx.id;
  d.message = ctx.label + ": request " + req.url + (req.body.empty() ? "" : " (POST)") + ": " + message;
  d.hint = hint;
  throw Error(d);
}

bool readWhole(const std::filesystem::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in.good() && !in.eof()) return false;
  out = ss.str();
  return true;
}

// A cache entry: <key>.meta (JSON: url, content type, size) and <key>.body. The body is renamed
// into place last, so an entry whose .body exists is complete; its size is checked against .meta.
bool readCache(const std::filesystem::path& dir, const std::string& key, HttpResponse& out) {
  std::string meta, body;
  if (!readWhole(dir / (key + ".body"), body) || !readWhole(dir / (key + ".meta"), meta)) return false;
  const auto j = nlohmann::json::parse(meta, nullptr, false);
  if (!j.is_object() || !j.contains("bytes") || !j["bytes"].is_number_unsigned() || j["bytes"].get<std::uint64_t>() != body.size())
    return false;
  // the body's hash, checked on every reuse: a corrupt entry of the right size is fetched again
  if (!j.contains("sha256") || !j["sha256"].is_string() || j["sha256"].get<std::string>() != sha256Hex(body)) return false;
  out.status = 200;
  out.contentType = j.value("content_type", std::string());
  out.body = std::move(body);
  out.fromCache = true;
  return true;
}

void writeCache(const std::filesystem::path& dir, const std::string& key, const HttpRequest& req, const HttpResponse& r) {
  nlohmann::json meta = {{"url", req.url},
                         {"method", req.body.empty() ? "GET" : "POST"},
                         {"content_type", r.contentType},
                         {"bytes", static_cast<std::uint64_t>(r.body.size())},
                         {"sha256", sha256Hex(r.body)},
                         {"fetched", std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count()}};
  if (!req.body.empty()) meta["body"] = req.body.size() > 4000 ? req.body.substr(0, 4000) + "..." : req.body;
  {
    AtomicFile f(dir / (key + ".meta"));
    f.stream() << meta.dump(1) << '\n';
    f.commit();
  }
  AtomicFile f(dir / (key + ".body"));
  f.stream().write(r.body.data(), static_cast<std::streamsize>(r.body.size()));
  f.commit();
}

}  // namespace

std::string urlEncode(const std::string& value) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : value) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

std::string withParam(std::string url, const std::string& key, const std::string& value) {
  const auto q = url.find('?');
  if (q == std::string::npos) url += '?';
  else if (q + 1 != url.size() && url.back() != '&') url += '&';
  url += key;
  url += '=';
  url += urlEncode(value);
  return url;
}

std::string cacheKey(const HttpRequest& request) {
  return sha256Hex(std::string(request.body.empty() ? "GET\n" : "POST\n") + request.url + "\n" + request.body);
}

std::string sha256Hex(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(text.data(), text.size(), digest, &n, EVP_sha256(), nullptr);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

HttpResponse fetch(const HttpRequest& request, const FetchPolicy& policy, const FetchContext& context, const Validator& validate) {
  if (const std::string why = urlProblem(request.url); !why.empty())
    failFetch(context, request, why, "percent-encode it ('#' is %23, a space %20) in the source's url or args");
  const std::string key = cacheKey(request);
  if (!policy.cacheDir.empty()) {
    HttpResponse cached;
    if (readCache(policy.cacheDir, key, cached)) {
      if (validate) validate(cached);
      return cached;
    }
  }
  if (policy.offline)
    failFetch(context, request,
              "offline, and this request is not in the cache" +
                  (policy.cacheDir.empty() ? std::string(" (no cache folder)") : " " + policy.cacheDir.string() + " (entry " + key + ")"),
              "build once online (without --offline) with the same description and --cache folder to fill the cache");

  Attempt last;
  int attempts = 0;
  double delay = std::max(0.0, policy.retryDelaySeconds);
  for (int i = 0; i <= std::max(0, policy.retries); ++i) {
    if (i > 0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(delay));
      delay *= 2;
    }
    ++attempts;
    last = attempt(request, policy);
    if (last.ok || !last.transient) break;
  }
  if (!last.ok) {
    HttpRequest final = request;  // errors name the URL the transfer ended at
    if (!last.url.empty()) final.url = last.url;
    failFetch(context, final, last.problem + (attempts > 1 ? " (" + std::to_string(attempts) + " attempts)" : ""), last.hint);
  }
  if (validate) validate(last.response);
  if (!policy.cacheDir.empty()) {
    try {
      writeCache(policy.cacheDir, key, request, last.response);
    } catch (const Error& e) {
      failFetch(context, request, std::string("cannot write the download cache: ") + e.what(),
                "give a writable folder with --cache");
    }
  }
  return last.response;
}

}  // namespace tg::io
