// `theatergen serve` (serve/server.hpp).
#include "serve/server.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/diagnostics.hpp"
#include "core/strings.hpp"
#include "export/gltf.hpp"
#include "io/writers.hpp"
#include "query/viewshed_overlay.hpp"
#include "serve/endpoints.hpp"
#include "serve/http_files.hpp"

namespace tg::serve {
namespace fs = std::filesystem;

namespace {

// JSON without on-the-fly compression (Debian's httplib brotli-compresses "application/json").
constexpr const char* kJson = "application/json; charset=utf-8";

void sendError(httplib::Response& res, int status, const std::string& error, const std::string& hint) {
  res.status = status;
  Json j = {{"error", error}};
  if (!hint.empty()) j["hint"] = hint;
  res.set_content(j.dump(), kJson);
}

std::string base64(const std::string& in) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, in.size() - i);
    std::uint32_t v = std::uint32_t(std::uint8_t(in[i])) << 16;
    if (n > 1) v |= std::uint32_t(std::uint8_t(in[i + 1])) << 8;
    if (n > 2) v |= std::uint32_t(std::uint8_t(in[i + 2]));
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? digits[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// A temporary file of this process (a writer writes it, readBack reads and removes it).
fs::path temporaryFile(const char* extension) {
  static std::atomic<unsigned> counter{0};
  return fs::temp_directory_path() / ("theatergen-serve-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + extension);
}

std::string readBack(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  in.close();
  std::error_code ec;
  fs::remove(file, ec);
  fs::remove(fs::path(file.string() + ".aux.xml"), ec);
  return std::move(bytes).str();
}

// The viewshed's GeoTIFF bytes (io's writer).
std::string geotiff(const Image& image) {
  const fs::path file = temporaryFile(".tif");
  writeImage(image, file);
  return readBack(file);
}

// The viewshed overlay's GLB bytes.
std::string glb(const Model& overlay) {
  const fs::path file = temporaryFile(".glb");
  writeOverlayGlb(overlay, file);
  return readBack(file);
}

std::vector<std::string> paths() {
  std::vector<std::string> p = {"/openapi.json", "/files/"};
  for (const auto& e : endpoints()) p.push_back(e.path);
  return p;
}

}  // namespace

struct Server::Impl {
  std::string id;
  const query::TerrainSurface& surface;
  ServeOptions options;
  httplib::Server http;
  std::atomic<bool> stopRequested{false}, running{false};

  Impl(std::string terrainId, const query::TerrainSurface& s, ServeOptions o) : id(std::move(terrainId)), surface(s), options(std::move(o)) {}

  void routes();
};

namespace {

// One request to endpoint `e`: its parameters read (GET query string or POST JSON body), the query
// answered; a bad request is a 400 with the message and hint of tg::Error.
void answerRequest(const Endpoint& e, const query::Terrain& terrain, const query::QueryLimits& limits, const httplib::Request& req,
                   httplib::Response& res, bool post) {
  try {
    Json o;
    if (post) {
      if (!req.params.empty()) throw Error("a POST takes its parameters in the JSON body, not the query string", "POST {\"at\": [X, Y]} or GET ?at=X,Y");
      try {
        o = Json::parse(req.body);
      } catch (const Json::parse_error& x) {
        throw Error(std::string("the body is not valid JSON: ") + x.what(), "send a JSON object of the parameters (NaN and Infinity are not JSON)");
      } catch (const Json::out_of_range& x) {
        throw Error(std::string("the body holds a number that is not finite: ") + x.what(), "give finite coordinates in metres");
      }
    } else {
      o = fromQueryString(e, {req.params.begin(), req.params.end()});
    }
    std::vector<std::vector<double>> from, to;
    const query::QueryParams q = readParams(e, o, &from, &to);
    if (e.kind == "los_batch") {
      res.set_content(query::losBatch(terrain, from, to, q, limits).dump(), kJson);
      return;
    }
    query::Answer a = query::answer(terrain, q, limits, 1);
    if (a.viewshed) {
      const std::string format = o.value("format", std::string("json"));
      if (format == "tiff" || format == "glb") {
        res.set_header("X-Visible-Cells", std::to_string(a.json["visible_cells"].get<std::size_t>()));
        res.set_header("X-Tested-Cells", std::to_string(a.json["tested_cells"].get<std::size_t>()));
        if (format == "tiff") res.set_content(geotiff(*a.viewshed), "image/tiff");
        else res.set_content(glb(*a.overlay), "model/gltf-binary");
        return;
      }
      a.json["geotiff_base64"] = base64(geotiff(*a.viewshed));
      if (a.overlay) a.json["overlay_glb_base64"] = base64(glb(*a.overlay));
    }
    res.set_content(a.json.dump(), kJson);
  } catch (const Error& x) {
    const auto& items = x.diagnostics().items();
    sendError(res, 400, items.empty() ? x.what() : items.front().message, items.empty() ? "" : items.front().hint);
  } catch (const std::exception& x) {
    sendError(res, 500, std::string("internal error: ") + x.what(), "");
  }
}

}  // namespace

void writeOverlayGlb(const Model& overlay, const fs::path& file) {
  GltfOptions go;
  go.unlitTerrain = true;
  go.maxTextureSize = query::kOverlayMaxTexture;
  go.extras = {{"content", "viewshed overlay"}};
  writeGltf(overlay, file, go);
}

void mountQueries(httplib::Server& http, const query::Terrain& terrain, const query::QueryLimits& limits) {
  for (const auto& e : endpoints()) {
    const auto handler = [&e, terrain, limits](bool post) {
      return [&e, terrain, limits, post](const httplib::Request& req, httplib::Response& res) { answerRequest(e, terrain, limits, req, res, post); };
    };
    if (e.get) http.Get(e.path, handler(false));
    http.Post(e.path, handler(true));
  }
}

void mountQueries(httplib::Server& http, const std::string& terrainId, const query::TerrainSurface& surface, const query::QueryLimits& limits) {
  mountQueries(http, query::Terrain{terrainId, surface}, limits);
}

void Server::Impl::routes() {
  query::Terrain t{id, surface, options.blocked, options.landCover, options.landCoverFrame};
  t.pointsCrs = options.pointsCrs;
  t.features = options.features;
  mountQueries(http, t, options.limits);
  http.Get("/openapi.json", [doc = openApi(options).dump(1)](const httplib::Request&, httplib::Response& res) { res.set_content(doc, kJson); });
  http.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(Json{{"service", "theatergen serve"}, {"openapi", "/openapi.json"}, {"endpoints", paths()}}.dump(1), kJson);
  });
  // CORS preflight: a browser asks before POSTing JSON from another origin.
  http.Options(".*", [](const httplib::Request&, httplib::Response& res) {
    res.status = 204;
    res.set_header("Access-Control-Allow-Methods", "GET, POST, OPTIONS");
    res.set_header("Access-Control-Allow-Headers", "Content-Type");
    res.set_header("Access-Control-Max-Age", "600");
  });
  if (!options.files.empty()) mountFolder(http, "/files", options.files);
  // Before a body is read: one announced over the limit is refused at once (httplib would read
  // and discard it first), and files outside the folder are refused.
  http.set_pre_routing_handler([maxBody = options.maxBody, maxBatch = options.limits.maxBatch,
                                served = options.files.empty() ? fs::path() : fs::weakly_canonical(fs::absolute(options.files))](const httplib::Request& req,
                                                                                                                            httplib::Response& res) {
    if (std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10) > maxBody) {
      sendError(res, 400, "the request body (" + req.get_header_value("Content-Length") + " bytes) is over the limit of " + std::to_string(maxBody) + " bytes",
                "split a batch: at most " + std::to_string(maxBatch) + " lines, in bodies under the limit");
      if (req.get_header_value("Connection") != "close") res.set_header("Connection", "close");  // the body is not read
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!served.empty() && refuseOutside(served, "/files", req, res, Json{{"error", "outside the served folder, or not a regular file"}}.dump(), kJson))
      return httplib::Server::HandlerResponse::Handled;
    return httplib::Server::HandlerResponse::Unhandled;
  });
  http.set_error_handler(httplib::Server::HandlerWithResponse([limits = options.limits, maxBody = options.maxBody](const httplib::Request& req, httplib::Response& res) {
    if (res.status == 413)  // a chunked body over the limit
      sendError(res, 400, "the request body is over the limit of " + std::to_string(maxBody) + " bytes",
                "split a batch: at most " + std::to_string(limits.maxBatch) + " lines, in bodies under the limit");
    else if (res.body.empty() && res.status == 404 && std::any_of(endpoints().begin(), endpoints().end(), [&](const Endpoint& e) { return e.path == req.path; }))
      sendError(res, 405, req.path + " does not answer " + req.method, "POST a JSON object of its parameters (the API is described at /openapi.json)");
    else if (res.body.empty() && res.status == 404)
      sendError(res, 404, "no " + req.method + " " + req.path + " here", didYouMean(req.path, paths()) + " (the API is described at /openapi.json)");
    else if (res.body.empty()) sendError(res, res.status, "HTTP " + std::to_string(res.status), "the API is described at /openapi.json");
    return httplib::Server::HandlerResponse::Handled;
  }));
  http.set_post_routing_handler([files = options.files](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Access-Control-Allow-Origin", "*");
    if (!files.empty()) fileEncoding(files, "/files", req, res);
  });
}

Server::Server(std::string terrainId, const query::TerrainSurface& surface, ServeOptions options)
    : impl_(std::make_unique<Impl>(std::move(terrainId), surface, std::move(options))) {
  const ServeOptions& o = impl_->options;
  httplib::Server& h = impl_->http;
  setTheaterMimeTypes(h);
  h.new_task_queue = [n = std::size_t(std::max(1, o.threads))] { return new httplib::ThreadPool(n); };
  h.set_payload_max_length(o.maxBody);
  h.set_tcp_nodelay(true);  // no Nagle delay behind a response's header and body writes
  h.set_keep_alive_max_count(std::size_t(std::max(1, o.keepAliveRequests)));
  h.set_keep_alive_timeout(o.keepAliveSeconds);
  h.set_read_timeout(o.timeoutSeconds, 0);
  h.set_write_timeout(o.timeoutSeconds, 0);
  impl_->routes();
}

Server::~Server() = default;

int Server::bind() { return bindTo(impl_->http, impl_->options.host, impl_->options.port); }

void Server::run() {
  impl_->running = true;
  if (!impl_->stopRequested) impl_->http.listen_after_bind();
  impl_->running = false;
}

void Server::stop() {
  impl_->stopRequested = true;
  impl_->http.stop();
}

namespace {
int gSignalPipe[2] = {-1, -1};
extern "C" void onStopSignal(int) {
  const char c = 1;
  if (::write(gSignalPipe[1], &c, 1) < 0) {
  }
}
}  // namespace

void Server::runUntilSignal() {
  if (::pipe2(gSignalPipe, O_CLOEXEC) != 0) throw Error("cannot create the signal pipe");
  struct sigaction sa {}, oldInt{}, oldTerm{};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, &oldInt);
  ::sigaction(SIGTERM, &sa, &oldTerm);
  std::thread watcher([this] {
    char c = 0;
    while (::read(gSignalPipe[0], &c, 1) < 0 && errno == EINTR) {
    }
    if (c != 1) return;  // run() ended by itself
    // stop() until run() has returned: a signal between bind() and listening is not lost
    do {
      stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    } while (impl_->running);
  });
  run();
  const char wake = 0;
  if (::write(gSignalPipe[1], &wake, 1) < 0) {
  }
  watcher.join();
  ::sigaction(SIGINT, &oldInt, nullptr);
  ::sigaction(SIGTERM, &oldTerm, nullptr);
  ::close(gSignalPipe[0]);
  ::close(gSignalPipe[1]);
}

}  // namespace tg::serve
