#pragma once
// `theatergen view`: serves an output folder on the loopback interface with a CesiumJS page
// that shows its 3D Tiles tileset (tileset.json), its quantized-mesh terrain (layer.json) or its GLB files on the globe; a click on a
// building shows its attributes (EXT_structural_metadata). No Cesium ion, no network: the base
// layer is CesiumJS's own Natural Earth II (Assets/Textures, served under /cesium), the sky its
// own sky box and atmosphere (left out with "?backdrop=off"), the terrain the ellipsoid. The HTTP
// server is cpp-httplib (Debian libcpp-httplib-dev).
//
// URLs:  /              the page (view_page.cpp)
//        /scene.json    what to show, generated on each request (viewScene below)
//        /data/...      the served folder
//        /cesium/...    CesiumJS (npm `cesium`, Build/Cesium)
//        /los, /height, ... with a terrain (`view --description FILE`): the query endpoints of
//                       `theatergen serve` (serve/server.hpp mountQueries), for the page's
//                       line-of-sight tool (docs/view.md)
// The page exposes its state as window.theatergenView (read by tools/cesium-check.mjs).
#include <filesystem>
#include <functional>
#include <string>

#include "core/options.hpp"
#include "query/terrain_query.hpp"

namespace tg {

struct ViewOptions {
  std::filesystem::path path;        // an output folder, a tileset.json, a quantized-mesh layer.json or a .glb/.gltf
  std::string host = "127.0.0.1";    // loopback only by default
  int port = 8000;                   // 0: any free port (the URL printed says which)
  std::filesystem::path cesiumDir;   // Build/Cesium of the npm package; empty: findCesium()
  // The terrain the page's line-of-sight tool asks (the full-resolution DEM of the description,
  // as `theatergen query` loads it); null: no tool. Must outlive serveView.
  const query::TerrainSurface* surface = nullptr;
  std::string terrainId;
  // Called once listening, with the page URL (the CLI prints it).
  std::function<void(const std::string& url)> onListening;
};

// What the page shows, for `path` (see ViewOptions::path), with URLs under /data/:
//   { "root": folder, "tilesets": [{ "url": "/data/tileset.json" }],
//     "models": [{ "url": "/data/x.glb", "name", "crs", "origin": {lon, lat, height},
//                  "matrix": 16 numbers (column-major, local frame -> ECEF, geo/globe_placement.hpp
//                  frameToEcef), "enu": 16 numbers (ENU at the origin -> ECEF),
//                  "frame": { "crs", "origin": [x, y, z] (CRS units), "unit", "vunit" (metres per
//                  unit): local (e, n, u) = ((x - ox) unit, (y - oy) unit, (z - oz) vunit) } }] }
//   "terrain": { "url": folder of a quantized-mesh layer.json, "imagery": its image pyramid's TMS
//                folder (when it has one), "extent": [w, s, e, n] degrees, "minHeight", "maxHeight" }
// A folder: its tileset.json if there is one, else its quantized-mesh layer.json, else every
// .glb/.gltf in it. A model's placement
// comes from its asset.extras (crs / crs_wkt, origin, unit_metres, as export/gltf.hpp writes).
// Throws tg::Error (naming the file) for a missing path, nothing to show, or a GLB without a
// usable georeference.
Json viewScene(const std::filesystem::path& path, std::filesystem::path* root = nullptr);

// The CesiumJS build folder: $THEATERGEN_CESIUM, else tools/node_modules/cesium/Build/Cesium of
// the source tree theatergen was built from, else <exe dir>/../share/theatergen/cesium. Empty when
// none has Cesium.js.
std::filesystem::path findCesium();

// Serves until the process is stopped (SIGINT / SIGTERM). Throws tg::Error when the path has
// nothing to show, CesiumJS is missing or the port cannot be bound.
void serveView(const ViewOptions& options);

const char* viewPageHtml();

}  // namespace tg
