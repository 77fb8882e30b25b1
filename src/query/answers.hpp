#pragma once
// The JSON answers of the simulation queries (height, line of sight, viewshed, distance), shared by
// `theatergen query` (cli/query.cpp) and `theatergen serve` (serve/server.cpp): the same
// checks, the same errors (tg::Error with a hint) and the same answer shapes (docs/queries.md).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/mesh.hpp"
#include "data/raster.hpp"
#include "query/features.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

// One query's parameters, as the command line and the HTTP service read them.
struct QueryParams {
  std::string kind;                  // height | los | viewshed | distance | features
  std::vector<double> at, from, to;  // X,Y (height, viewshed, distance, features) and X,Y,Z (los), in the terrain's CRS or `crs`
  std::vector<double> box;           // features: XMIN,YMIN,XMAX,YMAX (instead of `at`)
  // The CRS of the points (EPSG code, PROJ string, WKT; empty: the terrain's): their X,Y are
  // transformed to the terrain's CRS (GIS order: x = longitude or easting). Z too when both CRSs
  // say what their heights are (a compound CRS such as EPSG:32632+5773, a 3D geographic one
  // such as EPSG:4979, ellipsoidal): through PROJ (a geoid grid; an error names a missing one);
  // otherwise Z is kept, a height in the terrain's vertical datum ("input"."heights" says which).
  std::string crs;
  bool aboveGround = false;          // los: Z are metres above the surface
  // The surface heights above it are measured from (los Z with aboveGround, the viewshed's observer
  // and target heights): "top" (the roof or road at the point, the height answer's top; the
  // terrain where no feature is), "terrain", or empty: top when the theater has features, else
  // terrain. Given for a los, it implies aboveGround.
  std::string above;
  bool curvature = false;
  double refraction = 0.13;
  double radius = 0, observerHeight = 1.8, targetHeight = 0;  // viewshed, metres
  double maxSlope = 30;              // distance: degrees, 0 < s < 90
  // viewshed: the draped overlay too (query/viewshed_overlay.hpp), in the frame of `crs` (the
  // terrain's when empty) at overlayOrigin (X,Y,Z in it; empty: the observer's ground point),
  // lifted overlayLift metres (0..100) over the surface
  bool overlay = false;
  std::vector<double> overlayOrigin;
  double overlayLift = 0.5;
};

// What a request may cost, and how its parameters are named in errors.
struct QueryLimits {
  double maxViewshedCells = 1e8;      // cells of the viewshed's disc (pi r^2 / cell^2)
  std::size_t maxBatch = 10000;       // sight lines of one batch
  std::string optionPrefix = "--";    // "--at needs 2 numbers" on the command line, "at ..." over HTTP
  std::size_t maxPathCells = 4'000'000;  // cells of a shortest path's search box (query/distance.hpp)
  std::size_t maxFeatures = 1000;     // features listed by one features answer (the count says how many there are)
};

// The terrain a theater answers with: its data id, surface and the cells no path may cross
// (empty, or one flag per raster cell: query/distance.hpp; FeatureScene::obstacleMask fills it
// with the buildings and water).
struct Terrain {
  std::string id;
  const TerrainSurface& surface;
  std::span<const std::uint8_t> blocked = {};
  // Land cover (addLandCover's Model::landCover, in the local metres of `landCoverFrame`, which
  // must be in the terrain's CRS): height answers carry "landcover" (the class and its
  // properties at the point). Null: none.
  const LandCoverRaster* landCover = nullptr;
  LocalFrame landCoverFrame = {};
  // The buildings and roads of the theater's model (query/features.hpp, in the terrain's CRS):
  // obstacles of sight lines, the top surface of heights, the features answers. Null: terrain only
  // (and a features query is an error).
  const FeatureScene* features = nullptr;
  // The CRS of a query's points when it names none (its `crs`); empty: the terrain's. A degree
  // terrain is answered on its UTM resampling (query/geographic.hpp) with its own geographic CRS
  // here, so points stay longitude, latitude by default and come back so in "in_asked_crs".
  std::string pointsCrs = {};
};

struct Answer {
  Json json;
  std::optional<Image> viewshed;  // the viewshed's one-band image (255 visible, 0 not), georeferenced
  std::shared_ptr<const Model> overlay = nullptr;  // with QueryParams::overlay: the viewshed's draped overlay
};

// Answers one query. Throws tg::Error (message and hint) for a bad request: a point without its
// 2 or 3 finite numbers, outside the terrain's cell centres, a viewshed radius over the cell cap,
// a slope not in 0..90, a shortest path's box over the cap, a CRS PROJ does not know. With
// params.crs the answer's points are the terrain's CRS, "input" echoes them as given and
// "in_asked_crs" gives the answer's points (at, from, to, obstruction, path) back in that CRS
// (X,Y transformed; Z in the asked CRS's heights when both CRSs have heights, with the height
// answer's "height" too; otherwise kept, a height in the terrain's vertical datum).
// A distance answer's "path" is a GeoJSON Feature (LineString of [x, y, z], terrain's CRS).
// The viewshed runs on one thread (the service bounds its concurrency with its own workers).
Answer answer(const Terrain& terrain, const QueryParams& params, const QueryLimits& limits = {}, int threads = 1);

// Many sight lines with the options of `options` (from/to/aboveGround of it are ignored):
// { "query": "los_batch", "count", "curvature", "results": [ each the single answer's
// from, to, visible, length, obstruction ] }. Throws tg::Error as `answer`, naming the pair.
Json losBatch(const Terrain& terrain, std::span<const std::vector<double>> from, std::span<const std::vector<double>> to,
              const QueryParams& options, const QueryLimits& limits = {});

// The land cover at map point (x, y) of `frame`'s CRS: {"value": class index (0 = none),
// "class": its name, then the class table's properties (null where the class gives none)}.
Json landCoverJson(const LandCoverRaster& raster, const LocalFrame& frame, double x, double y);

}  // namespace tg::query
