#pragma once
// Where water meets the roads and buildings of a model (addWaterToMesh, docs/landscape.md "Roads,
// bridges, culverts and fords"): which cells water may enter (terrain/water.hpp CellCover), the
// crossings of river centrelines with roads (counted, the untagged ones a warning), and the road
// surfaces moved for them (a bridge or culvert road lifted clear of the water, a ford road lowered
// under it). Internal to src/ops.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/mesh.hpp"
#include "data/raster.hpp"
#include "ops/feature_util.hpp"
#include "terrain/water.hpp"

namespace tg::watercross {

// One road of the model's Roads meshes (a feature id of a mesh with a property table).
struct Road {
  std::size_t mesh = 0;
  std::uint32_t feature = 0;
  CellCover cover = kRoad;  // kBridge (bridge=* but no, or layer > 0), kFord (ford=* but no), kRoad
  std::string label;        // "road fid 12 'Name' (residential)" for messages
};

// The roads and buildings of a model as one mesh of separate triangles whose height encodes what
// lies there: rank x 2^20 + road index (rank: 1 bridge, 2 ford, 3 plain road, 4 building), so a
// TerrainSampler's height (and its ranges) over it tells the highest-ranked cover and its road.
struct Covers {
  std::vector<Road> roads;
  Mesh mesh;
};
Covers coversOf(const Model& model);

// Per cell, its CellCover: the highest-ranked cover touching the cell's 2 x 2-cell neighbourhood
// (the box of its neighbours' centres: its edges against the triangles, their vertices in it, its
// centre), limited to the box `area` (local metres).
std::vector<std::uint8_t> coverCells(const Covers& covers, const ElevationRaster& raster, const std::vector<double>& E,
                                     const std::vector<double>& N, const std::array<double, 4>& area);

// A river centreline crossing a road (its line over the road's surface).
struct Crossing {
  std::size_t body = 0, road = 0;
  enum class Kind : std::uint8_t { Bridge, Culvert, Ford, Untagged } kind = Kind::Untagged;
};
// The crossings of the river bodies' centrelines (sampled every `step` metres) with the roads; each
// untagged one (the river stops there) a warning naming the river and the road.
std::vector<Crossing> findCrossings(const Covers& covers, const std::vector<WaterBody>& bodies, const std::vector<std::string>& labels,
                                    double step, opsupport::WarningSink& warn);

// Moves the road surfaces of `meshes` (the model's, with the roads of `covers`) for the water
// `water` (the water surface mesh): every vertex of a bridge road, and of a road a culvert river
// crosses, whose position or a point `reach` metres around it lies over water below level +
// `clearance`, is lifted to it; every vertex of a ford road over water is set to level - fordDepth.
// All vertices of one plan position move by the same amount (the curb skirt keeps its depth).
struct RoadMoves {
  std::size_t moved = 0;       // vertices moved
  std::size_t clear = 0;       // plan positions of lifted roads over water already `clearance` above it
  double lowestClear = 0;      // metres: the least height above the water of those (when clear > 0)
};
RoadMoves moveRoads(std::vector<Mesh>& meshes, const Covers& covers, const std::vector<Crossing>& crossings, const Mesh& water,
                      double reach, double clearance, double fordDepth);

}  // namespace tg::watercross
