#pragma once
// `theatergen query`: simulation queries over a theater's full-resolution terrain (issue 13;
// query/terrain_query.hpp, the answers query/answers.hpp). The terrain is evaluated from the
// description, through the build cache of an output folder when given (a built theater answers
// without reading its DEM again), or read from a built output folder alone (resolveTheater:
// its node cache, else the description its files record). `theatergen serve` loads it the same
// way (loadTerrain).
#include <memory>
#include <string>
#include <vector>

#include "cli/app.hpp"
#include "cli/built_theater.hpp"
#include "query/answers.hpp"

namespace tg {

struct QueryRequest {
  std::string description;        // the theater's description file
  std::string terrain;            // elevation data id; empty = the only one
  std::string landcover;          // model data id made by addLandCover: height answers carry its class; empty = none
  // Model data id whose buildings and roads answer with the terrain (obstacles, top surface,
  // features); empty = the only one the Outputs name that has them (none: terrain only); "none" = terrain only.
  std::string model;
  std::string outDir;             // output folder whose build cache to use; empty = none
  Variables vars;
  query::QueryParams params;      // kind, points and options
  std::string out;                // viewshed: GeoTIFF to write (255 visible, 0 not); distance: the path's GeoJSON
  // Set by resolveTheater when `description` named a built theater: what its files say. When its
  // model is set, the data come from its node cache (by id); otherwise `description` is the
  // description the files record, evaluated through the folder's cache (outDir).
  std::shared_ptr<const BuiltTheater> built;
  std::string overlay;            // viewshed: the draped overlay GLB to write too (query/viewshed_overlay.hpp); empty = none
};

// When request.description names a built theater (an output folder, a .glb / .gltf, a tileset.json:
// isBuiltTheater), reads it (readBuiltTheater) and decides where its data come from: its node cache
// when that holds the model the file was made of and the terrain the model was meshed from (the
// model's TerrainInfo::source, or request.terrain), else the description the file records
// (request.description is set to it, request.outDir to the folder). Throws tg::Error saying what
// is missing and what would work when neither is there. Does nothing for a description.
void resolveTheater(QueryRequest& request);

// The theater's elevation data (request.terrain, or the only one), evaluated through the build
// cache of request.outDir when given (or read from a built theater's node cache); sets `id`.
// A terrain in degrees is resampled onto its UTM zone (query/projectedTerrain) and `pointsCrs`
// set to its geographic CRS (the queries' points default to it: query::Terrain::pointsCrs);
// without `pointsCrs` such a terrain is refused. Throws tg::Error when it is not elevation data.
std::shared_ptr<const ElevationRaster> loadTerrain(const App& app, const QueryRequest& request, Diagnostics& diags, std::string& id,
                                                   std::string* pointsCrs = nullptr);

// The buildings and roads of the theater's model (request.model, or the only model the Outputs
// name that has buildings or roads; null when there is none or request.model is "none"), evaluated
// through the build cache as loadTerrain. Throws tg::Error when the data is not a model, is in
// another CRS than the terrain, or several models could be meant.
std::unique_ptr<query::FeatureScene> loadFeatures(const App& app, const QueryRequest& request, const ElevationRaster& terrain, Diagnostics& diags);

// The model of request.landcover (made by addLandCover; null when empty), evaluated as loadTerrain.
// Throws tg::Error when it has no land cover or is in another CRS than the terrain.
std::shared_ptr<const Model> loadLandCover(const App& app, const QueryRequest& request, const ElevationRaster& terrain, const std::string& terrainId,
                                           Diagnostics& diags);

// Runs the query; the answer as JSON (printed by the CLI). Throws tg::Error for bad requests.
Json runQuery(const App& app, const QueryRequest& request, Diagnostics& diags);

}  // namespace tg
