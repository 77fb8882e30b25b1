// Geoserver sources: the OGC protocols as a table (WMS, WFS, WCS, WPS, one file each), their
// args, and the front door acquireRemote (paper 3.1.1 t2; 4.1 step "c"). See io/ows.hpp and
// docs/sources.md; what the protocol clients share is in io/ows_common.hpp.
#include "io/ows.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "core/strings.hpp"
#include "io/gdal_util.hpp"
#include "io/ows_common.hpp"

namespace tg {

std::filesystem::path defaultCacheDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::filesystem::path(x) / "theatergen";
  if (const char* h = std::getenv("HOME"); h && *h) return std::filesystem::path(h) / ".cache" / "theatergen";
  return std::filesystem::path(".theatergen-cache");
}

namespace io {

namespace {

std::string upperCase(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// One OGC protocol: its name (upper case), its args after the common ones, and its reader.
struct Protocol {
  const char* name;
  std::vector<OptionSpec> (*options)();
  DataValue (*acquire)(const ows::Remote&);
};

// The protocol named `name` (any case); nullptr when unknown.
const Protocol* protocolFor(const std::string& name) {
  static const std::array<Protocol, 4> table = {{
      {"WMS", ows::wmsOptions, ows::acquireWms},
      {"WFS", ows::wfsOptions, ows::acquireWfs},
      {"WCS", ows::wcsOptions, ows::acquireWcs},
      {"WPS", ows::wpsOptions, ows::acquireWps},
  }};
  const auto p = std::find_if(table.begin(), table.end(), [&name](const Protocol& x) { return iequals(name, x.name); });
  return p != table.end() ? &*p : nullptr;
}

// The fetch policy of one acquisition: its "timeout", "retries", "retry_delay", "max_response" and
// "cross_host_redirects" args, and the
// cache and offline mode of the build.
FetchPolicy fetchPolicy(const ows::Remote& r, const RemoteOptions& remote) {
  FetchPolicy policy;
  policy.timeoutSeconds = r.args.number("timeout");
  policy.retries = static_cast<int>(r.args.integer("retries"));
  policy.retryDelaySeconds = r.args.number("retry_delay");
  policy.maxBytes = static_cast<std::uint64_t>(std::llround(r.args.number("max_response") * 1048576.0));
  policy.crossHostRedirects = r.args.boolean("cross_host_redirects");
  policy.offline = remote.offline;
  if (remote.useCache) policy.cacheDir = remote.cacheDir.empty() ? defaultCacheDir() : remote.cacheDir;
  if (remote.offline && !remote.useCache) ows::failR(r, "offline without a cache: nothing can be read", "drop --offline or give --cache");
  return policy;
}

}  // namespace

std::string describeRemote(const SourceDecl& source) {
  return "source '" + source.id + "' (" + upperCase(source.protocol) + " " + source.url + ")";
}

std::vector<OptionSpec> remoteOptions(const std::string& protocol) {
  std::vector<OptionSpec> o = {
      option("timeout", OptionType::Number, "seconds one request may take (connection and whole answer) before it is abandoned and retried")
          .def(60).range(0.001, 86400).unit("s"),
      option("retries", OptionType::Integer, "extra attempts after a transient failure (connection refused, timeout, HTTP 5xx, truncated answer), with exponential backoff")
          .def(3).range(0, 20),
      option("retry_delay", OptionType::Number, "wait before the first retry; doubles at each retry").def(0.5).range(0, 600).unit("s"),
      option("max_response", OptionType::Number, "largest answer accepted for one request; a larger one is refused while it arrives (nothing of it is kept)")
          .def(2048).range(0.001, 1048576).unit("MiB"),
      option("cross_host_redirects", OptionType::Bool, "follow a redirect to another scheme, host or port (by default such a redirect is refused, naming where it pointed)")
          .def(false),
      option("params", OptionType::Object, "extra query parameters sent with every request (vendor parameters), e.g. {\"map\": \"/srv/region.map\"}"),
  };
  const Protocol* p = protocolFor(protocol);
  if (!p) {
    o.push_back(option("version", OptionType::String, "service version"));
    return o;
  }
  for (OptionSpec& s : p->options()) o.push_back(std::move(s));
  return o;
}

namespace {
// The acquisition as the protocol readers take it, before any request.
ows::Remote remoteOf(const Acquisition& acquisition) {
  const AcquisitionDecl& decl = acquisition.decl;
  const SourceDecl& source = acquisition.source;
  ows::Remote r;
  r.acq = &decl;
  r.src = &source;
  r.protocol = upperCase(source.protocol);
  r.ctx.label = acquisition.label;
  r.ctx.pointer = decl.pointer;
  r.ctx.id = decl.id;
  const Protocol* protocol = protocolFor(r.protocol);
  if (!protocol) ows::failR(r, "unknown protocol '" + source.protocol + "'", "use one of WMS, WFS, WCS, WPS");
  if (source.url.rfind("http://", 0) != 0 && source.url.rfind("https://", 0) != 0)
    ows::failR(r, "url '" + source.url + "' is not an http(s) address", "e.g. \"url\": \"http://127.0.0.1:8080/cgi-bin/mapserv?map=/srv/x.map\"");

  r.args = acquisitionArgs(acquisition, remoteOptions(r.protocol));
  r.version = r.args.has("version") ? r.args.string("version") : std::string();

  const std::string crsText = !decl.crs.empty() ? decl.crs : source.crs;
  if (!crsText.empty()) {
    std::string why;
    auto c = Crs::tryFromUser(crsText, &why);
    if (!c) ows::failR(r, "unknown crs '" + crsText.substr(0, 200) + "': " + why, "use an authority code such as \"EPSG:3946\"");
    r.target = *c;
  }
  r.bbox = acquisition.bbox;
  r.diags = acquisition.diags;
  return r;
}
}  // namespace

DataValue acquireRemote(const Acquisition& acquisition, const RemoteOptions& remote) {
  ensureGdal();
  ows::Remote r = remoteOf(acquisition);
  r.policy = fetchPolicy(r, remote);
  return protocolFor(r.protocol)->acquire(r);
}

SizeEstimate estimateRemote(const Acquisition& acquisition) {
  const ows::Remote r = remoteOf(acquisition);
  SizeEstimate e;
  if ((r.protocol != "WMS" && r.protocol != "WCS") || !r.bbox) return e;
  const auto [w, h] = ows::pixelSize(r, *r.bbox);
  e.kind = r.protocol == "WMS" ? DataKind::Image : DataKind::Elevation;
  e.bytes = static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h) * 4;
  e.known = true;
  e.basis = std::to_string(w) + " x " + std::to_string(h) + " pixels of 4 bytes";
  return e;
}

}  // namespace io
}  // namespace tg
