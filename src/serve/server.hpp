#pragma once
// `theatergen serve`: the local simulation service (issue 13, the paper's §5 "Simulation as a
// Service"). The queries of `theatergen query` over HTTP with the same JSON answers
// (query/answers.hpp), an OpenAPI 3 document at /openapi.json, and the built output folder's
// files under /files/ with CORS, so a client can draw what it asks about (docs/queries.md).
//
// Bounded: a request body limit, capped work per request (lines per batch, viewshed cells, one
// thread each), a fixed pool of workers, keep-alive limits and socket timeouts (ServeOptions).
// The HTTP server is cpp-httplib (Debian libcpp-httplib-dev); it stays in this layer.
#include <filesystem>
#include <memory>
#include <string>

#include "query/answers.hpp"

namespace httplib {
class Server;
}

namespace tg::serve {

struct ServeOptions {
  std::string host = "127.0.0.1";   // loopback only by default
  int port = 8080;                  // 0: any free port (bind() says which)
  std::filesystem::path files;      // output folder served under /files/; empty: none
  int threads = 8;                  // workers: requests (connections) served at once
  std::size_t maxBody = 2u << 20;   // bytes of a request body
  int keepAliveRequests = 100;      // requests on one connection before it is closed
  int keepAliveSeconds = 2;         // idle time before a kept-alive connection is closed
  int timeoutSeconds = 5;           // socket read and write timeouts
  query::QueryLimits limits{4e6, 10000, ""};  // viewshed cells, lines per batch; parameters named as in JSON
  // The buildings and roads of the theater's model (obstacles, top surface, /features); null:
  // terrain only (/features answers a 400). Must outlive the server.
  const query::FeatureScene* features = nullptr;
  // Empty, or one flag per terrain cell no shortest path may cross (the buildings' footprints and
  // the water: FeatureScene::obstacleMask). Must outlive the server.
  std::span<const std::uint8_t> blocked = {};
  // Land cover (addLandCover's Model::landCover, in the local metres of landCoverFrame): /height
  // answers carry "landcover" as `query height --landcover`. Null: none. Must outlive the server.
  const LandCoverRaster* landCover = nullptr;
  LocalFrame landCoverFrame = {};
  std::string pointsCrs = {};  // the points' CRS when a request names none (query::Terrain::pointsCrs); empty: the terrain's
};

class Server {
 public:
  // The terrain must outlive the server.
  Server(std::string terrainId, const query::TerrainSurface& surface, ServeOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds host:port; returns the port. Throws tg::Error when it cannot.
  int bind();
  // Serves until stop(); returns once the requests in flight are answered.
  void run();
  // Serves until SIGINT or SIGTERM (or stop()), then stops as stop() does.
  void runUntilSignal();
  // Stops accepting connections; thread-safe, and safe before run().
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The query endpoints alone (/height, /los, /los/batch, /viewshed, /distance: GET and POST, the
// same answers and 400s as `serve`) on another command's HTTP server: `theatergen view` mounts them
// for its line-of-sight tool. Without serve's bounds on bodies and workers: the caller sets its own.
// The surface must outlive the server.
void mountQueries(httplib::Server& http, const std::string& terrainId, const query::TerrainSurface& surface, const query::QueryLimits& limits);
// The same over a terrain with its model's features, obstacle mask and land cover (query::Terrain;
// what it points to must outlive the server).
void mountQueries(httplib::Server& http, const query::Terrain& terrain, const query::QueryLimits& limits);

// Writes a viewshed's draped overlay (query::Answer::overlay) as a GLB: unlit
// (KHR_materials_unlit), its texture at most kOverlayMaxTexture a side. Throws tg::Error.
void writeOverlayGlb(const Model& overlay, const std::filesystem::path& file);

// The OpenAPI 3.0 document of every endpoint, parameter and answer.
Json openApi(const ServeOptions& options);

}  // namespace tg::serve
