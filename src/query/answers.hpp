#pragma once
// The JSON answers of the simulation queries (height, line of sight, viewshed), shared by
// `theatergen query` (cli/query.cpp) and `theatergen serve` (serve/server.cpp): the same
// checks, the same errors (tg::Error with a hint) and the same answer shapes (docs/queries.md).
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/raster.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

// One query's parameters, as the command line and the HTTP service read them.
struct QueryParams {
  std::string kind;                  // height | los | viewshed
  std::vector<double> at, from, to;  // X,Y (height, viewshed) and X,Y,Z (los), in the terrain's CRS
  bool aboveGround = false;          // los: Z are metres above the surface
  bool curvature = false;
  double refraction = 0.13;
  double radius = 0, observerHeight = 1.8, targetHeight = 0;  // viewshed, metres
};

// What a request may cost, and how its parameters are named in errors.
struct QueryLimits {
  double maxViewshedCells = 1e8;      // cells of the viewshed's disc (pi r^2 / cell^2)
  std::size_t maxBatch = 10000;       // sight lines of one batch
  std::string optionPrefix = "--";    // "--at needs 2 numbers" on the command line, "at ..." over HTTP
};

// The terrain a theater answers with: its data id and surface.
struct Terrain {
  std::string id;
  const TerrainSurface& surface;
};

struct Answer {
  Json json;
  std::optional<Image> viewshed;  // the viewshed's one-band image (255 visible, 0 not), georeferenced
};

// Answers one query. Throws tg::Error (message and hint) for a bad request: a point without its
// 2 or 3 finite numbers, outside the terrain's cell centres, a viewshed radius over the cell cap.
// The viewshed runs on one thread (the service bounds its concurrency with its own workers).
Answer answer(const Terrain& terrain, const QueryParams& params, const QueryLimits& limits = {}, int threads = 1);

// Many sight lines with the options of `options` (from/to/aboveGround of it are ignored):
// { "query": "los_batch", "count", "curvature", "results": [ each the single answer's
// from, to, visible, length, obstruction ] }. Throws tg::Error as `answer`, naming the pair.
Json losBatch(const Terrain& terrain, std::span<const std::vector<double>> from, std::span<const std::vector<double>> to,
              const QueryParams& options, const QueryLimits& limits = {});

}  // namespace tg::query
