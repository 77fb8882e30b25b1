#pragma once
// `theatergen query`: simulation queries over a theater's full-resolution terrain (issue 13;
// query/terrain_query.hpp). The terrain is evaluated from the description, through the build
// cache of an output folder when given (a built theater answers without reading its DEM again).
#include <string>
#include <vector>

#include "cli/app.hpp"

namespace tg {

struct QueryRequest {
  std::string description;        // the theater's description file
  std::string kind;               // height | los | viewshed
  std::string terrain;            // elevation data id; empty = the only one
  std::string outDir;             // output folder whose build cache to use; empty = none
  Variables vars;
  std::vector<double> at, from, to;  // X,Y (height, viewshed) and X,Y,Z (los), in the terrain's CRS
  bool aboveGround = false;       // los: Z are heights above the surface
  bool curvature = false;
  double refraction = 0.13;
  double radius = 0, observerHeight = 1.8, targetHeight = 0;  // viewshed, metres
  std::string out;                // viewshed: GeoTIFF to write (255 visible, 0 not)
};

// Runs the query; the answer as JSON (printed by the CLI). Throws tg::Error for bad requests.
Json runQuery(const App& app, const QueryRequest& request, Diagnostics& diags);

}  // namespace tg
