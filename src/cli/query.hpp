#pragma once
// `theatergen query`: simulation queries over a theater's full-resolution terrain (issue 13;
// query/terrain_query.hpp, the answers query/answers.hpp). The terrain is evaluated from the
// description, through the build cache of an output folder when given (a built theater answers
// without reading its DEM again). `theatergen serve` loads it the same way (loadTerrain).
#include <memory>
#include <string>
#include <vector>

#include "cli/app.hpp"
#include "query/answers.hpp"

namespace tg {

struct QueryRequest {
  std::string description;        // the theater's description file
  std::string terrain;            // elevation data id; empty = the only one
  std::string landcover;          // model data id made by addLandCover: height answers carry its class; empty = none
  std::string outDir;             // output folder whose build cache to use; empty = none
  Variables vars;
  query::QueryParams params;      // kind, points and options
  std::string out;                // viewshed: GeoTIFF to write (255 visible, 0 not); distance: the path's GeoJSON
};

// The theater's elevation data (request.terrain, or the only one), evaluated through the build
// cache of request.outDir when given; sets `id`. Throws tg::Error when it is not elevation data
// or is in degrees.
std::shared_ptr<const ElevationRaster> loadTerrain(const App& app, const QueryRequest& request, Diagnostics& diags, std::string& id);

// Runs the query; the answer as JSON (printed by the CLI). Throws tg::Error for bad requests.
Json runQuery(const App& app, const QueryRequest& request, Diagnostics& diags);

}  // namespace tg
