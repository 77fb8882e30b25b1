#include "cli/view.hpp"

#include "cli/built_theater.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "geo/globe_placement.hpp"
#include "serve/http_files.hpp"
#include "serve/server.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

Json matrixJson(const std::array<double, 16>& m) {
  Json a = Json::array();
  for (double v : m) a.push_back(v);
  return a;
}

Json modelEntry(const fs::path& file, const std::string& url) {
  Json gltf;
  try {
    gltf = gltfJson(file);
  } catch (const nlohmann::json::exception& e) {
    throw Error("'" + file.string() + "' has invalid glTF JSON: " + e.what());
  }
  const Json extras = gltf.value("asset", Json::object()).value("extras", Json::object());
  const std::string def = extras.contains("crs_wkt") ? extras["crs_wkt"].get<std::string>() : extras.value("crs", std::string());
  if (def.empty() || !extras.contains("origin"))
    throw Error("'" + file.string() + "' has no georeference (asset.extras crs and origin)",
                "view GLB files written by theatergen build from data with a CRS");
  const Crs crs = Crs::fromUser(def);
  const auto o = extras["origin"];
  const std::array<double, 3> origin{o.at(0).get<double>(), o.at(1).get<double>(), o.size() > 2 ? o.at(2).get<double>() : 0.0};
  Extent area;  // the model's extent chooses the PROJ operation, as for a tileset of the same area
  if (extras.contains("bbox") && extras["bbox"].is_array() && extras["bbox"].size() == 4)
    area = {extras["bbox"][0].get<double>(), extras["bbox"][1].get<double>(), extras["bbox"][2].get<double>(), extras["bbox"][3].get<double>()};
  const GlobePlacement p = placeOnGlobe(crs, origin, extras.value("unit_metres", 1.0), area);
  return {{"url", url},
          {"name", file.filename().string()},
          {"crs", extras.value("crs", crs.name())},
          {"origin", {{"lon", p.longitude}, {"lat", p.latitude}, {"height", p.height}}},
          {"operation", {{"name", p.operation.name}, {"accuracy", p.operation.accuracyText()}}},
          {"matrix", matrixJson(p.frameToEcef)},
          {"enu", matrixJson(p.enuToEcef)},
          {"frame",
           {{"crs", extras.value("crs", crs.definition())},
            {"origin", {origin[0], origin[1], origin[2]}},
            {"unit", extras.value("unit_metres", 1.0)},
            {"vunit", extras.value("vertical_unit_metres", 1.0)}}}};
}

std::string urlOf(const fs::path& root, const fs::path& file) {
  std::string rel = file.lexically_relative(root).generic_string();
  std::string out = "/data/";
  for (unsigned char c : rel) {  // percent-encode what is not safe in a URL path
    if (std::isalnum(c) || std::strchr("/-_.~", c)) out += static_cast<char>(c);
    else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

bool isModel(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ".glb" || e == ".gltf";
}

// A quantized-mesh layer.json (format "quantized-mesh-1.0"), or null.
Json quantizedLayer(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return {};
  const Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("format", std::string()) != "quantized-mesh-1.0") return {};
  return j;
}

// The page's terrain entry of a quantized-mesh layer (tiles/quantized_mesh.hpp): the folder URL
// CesiumTerrainProvider takes, the image pyramid's TMS folder, the extent and heights to frame.
Json terrainEntry(const fs::path& root, const Json& j) {
  const Json extras = j.value("theatergen", Json::object());
  // the layer is layer.json of the served folder (the writer writes that name whatever "file" says)
  Json t = {{"url", "/data/"},
            {"extent", extras.value("extent_degrees", Json::array({-180, -90, 180, 90}))},
            {"minHeight", extras.value("min_height", 0.0)},
            {"maxHeight", extras.value("max_height", 0.0)}};
  if (extras.contains("imagery")) t["imagery"] = urlOf(root, root / extras["imagery"].value("tms", std::string("imagery"))) + "/";
  return t;
}

}  // namespace

Json viewScene(const fs::path& path, fs::path* rootOut) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("'" + path.string() + "' does not exist", "give an output folder, a tileset.json or a .glb");
  const fs::path abs = fs::absolute(path).lexically_normal();
  const bool dir = fs::is_directory(abs, ec);
  const fs::path root = dir ? abs : abs.parent_path();
  if (rootOut) *rootOut = root;
  Json scene = {{"root", root.string()}, {"tilesets", Json::array()}, {"models", Json::array()}};
  if (dir) {
    if (fs::is_regular_file(root / "tileset.json", ec)) {
      scene["tilesets"].push_back({{"url", urlOf(root, root / "tileset.json")}});
      return scene;
    }
    if (const Json layer = quantizedLayer(root / "layer.json"); !layer.is_null()) {
      scene["terrain"] = terrainEntry(root, layer);
      return scene;
    }
    std::vector<fs::path> models;
    for (const auto& e : fs::directory_iterator(root, ec))
      if (e.is_regular_file() && isModel(e.path())) models.push_back(e.path());
    std::sort(models.begin(), models.end());
    if (models.empty())
      throw Error("'" + path.string() + "' has no tileset.json and no .glb/.gltf file to show", "build the description into this folder first");
    for (const auto& m : models) scene["models"].push_back(modelEntry(m, urlOf(root, m)));
    return scene;
  }
  if (isModel(abs)) scene["models"].push_back(modelEntry(abs, urlOf(root, abs)));
  else if (abs.extension() == ".json") {
    if (const Json layer = quantizedLayer(abs); !layer.is_null()) scene["terrain"] = terrainEntry(root, layer);
    else scene["tilesets"].push_back({{"url", urlOf(root, abs)}});
  }
  else throw Error("'" + path.string() + "' is neither a folder, a tileset .json nor a .glb/.gltf", "give an output folder");
  return scene;
}

fs::path findCesium() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("THEATERGEN_CESIUM"); env && *env) candidates.emplace_back(env);
#ifdef TG_CESIUM_DIR
  candidates.emplace_back(TG_CESIUM_DIR);
#endif
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(self.parent_path() / ".." / "share" / "theatergen" / "cesium");
  for (const auto& c : candidates)
    if (fs::is_regular_file(c / "Cesium.js", ec)) return fs::absolute(c).lexically_normal();
  return {};
}

void serveView(const ViewOptions& options) {
  fs::path root;
  viewScene(options.path, &root);  // fails early (with the reason) when there is nothing to show
  const fs::path cesium = options.cesiumDir.empty() ? findCesium() : options.cesiumDir;
  std::error_code ec;
  if (cesium.empty() || !fs::is_regular_file(cesium / "Cesium.js", ec))
    throw Error("CesiumJS not found" + (options.cesiumDir.empty() ? std::string() : " in '" + options.cesiumDir.string() + "'"),
                "run scripts/setup.sh (npm ci in tools/), or pass --cesium DIR (the package's Build/Cesium) or set THEATERGEN_CESIUM");

  httplib::Server server;
  serve::setTheaterMimeTypes(server);
  server.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(viewPageHtml(), "text/html; charset=utf-8"); });
  const fs::path path = options.path;
  const Json query = options.surface ? Json{{"terrain", options.terrainId}, {"crs", options.surface->raster().crs.name()}, {"los", "/los"}, {"viewshed", "/viewshed"}} : Json();
  server.Get("/scene.json", [path, query](const httplib::Request&, httplib::Response& res) {
    try {
      Json scene = viewScene(path);
      if (!query.is_null()) scene["query"] = query;
      res.set_content(scene.dump(1), "application/json; charset=utf-8");
    } catch (const std::exception& e) {
      res.status = 500;
      res.set_content(Json{{"error", e.what()}}.dump(), "application/json");
    }
  });
  server.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
  // Only regular files inside the served folder: no symbolic link out of it (a link to
  // /etc/passwd in the folder is answered 403, not served).
  serve::mountFolder(server, "/data", root);
  if (options.surface) {  // the line-of-sight tool: serve's query endpoints, with its body and batch bounds
    server.set_payload_max_length(2u << 20);
    serve::mountQueries(server, options.terrainId, *options.surface, query::QueryLimits{4e6, 10000, ""});
  }
  server.set_pre_routing_handler([served = fs::weakly_canonical(fs::absolute(root))](const httplib::Request& req, httplib::Response& res) {
    return serve::refuseOutside(served, "/data", req, res) ? httplib::Server::HandlerResponse::Handled : httplib::Server::HandlerResponse::Unhandled;
  });
  if (!server.set_mount_point("/cesium", cesium.string())) throw Error("cannot serve '" + cesium.string() + "'");
  // No caching by the browser: a rebuilt theater shows on reload.
  // quantized-mesh tiles are stored gzip-compressed (tiles/quantized_mesh.hpp): sent with
  // Content-Encoding: gzip, as a terrain server does, so the browser inflates them.
  server.set_post_routing_handler([served = fs::absolute(root)](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    serve::fileEncoding(served, "/data", req, res);
  });

  const int port = serve::bindTo(server, options.host, options.port);
  if (options.onListening) options.onListening("http://" + options.host + ":" + std::to_string(port) + "/");
  if (!server.listen_after_bind()) throw Error("the view server stopped unexpectedly");
}

}  // namespace tg
