#pragma once
// What the tiled outputs (tiles/tiles.hpp: the tileset tiler and the GLB split) are made of: the
// area's local frame, windows of samples, the terrain of one window with its skirt, overlay
// meshes (buildings, roads) cut into tiles, and placement in the tileset's ENU frame. Internal to
// src/tiles.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/options.hpp"
#include "data/height_sampler.hpp"
#include "data/mesh.hpp"
#include "geo/ecef.hpp"

namespace tg::tiling {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The local frame of the whole area (origin at its centre, rounded to whole CRS units). A
// geographic DEM (degrees) is placed as the GLTF output places it: in the UTM zone of its centre
// (utmCrsFor), every sample projected there (meshWindow). Throws tg::Error for a sampler with no
// CRS or one neither projected nor geographic.
LocalFrame areaFrame(const HeightSampler& dem);

// Finds the tile of a map point of the frame's CRS: `key` called with the point in the DEM's
// grid CRS (the same point unless the DEM is geographic, whose frame is its UTM zone).
std::function<long long(double x, double y)> keyInGrid(const HeightSampler& dem, const LocalFrame& frame,
                                                       std::function<long long(double x, double y)> key);

// `overlay` with its vertices in `frame` (the tiles' frame): itself when its CRS is the frame's,
// else a copy reprojected vertex by vertex (a degree DEM's buildings and roads meshed in another
// UTM zone, or any CRS PROJ relates). Null when `overlay` is null. Throws tg::Error when its CRS
// is empty or PROJ cannot take its vertices to the frame.
std::shared_ptr<const Model> overlayInFrame(const Model* overlay, const LocalFrame& frame);

// Metres per degree along a meridian, about: sizes of geographic cells only, never positions.
constexpr double kMetresPerDegree = 111320.0;
// The side of a cell in metres (a geographic DEM: its north-south side).
double cellMetres(const HeightSampler& dem, const LocalFrame& frame);
// An extent of the DEM's grid (CRS `gridCrs`) in the frame's CRS (the UTM zone of a geographic DEM).
Extent inFrame(const Crs& gridCrs, const Extent& e, const LocalFrame& frame);

// A window of samples: cells (col0 + i * stride, row0 + j * stride), i < nx, j < ny.
struct Window {
  int col0 = 0, row0 = 0, stride = 1, nx = 0, ny = 0;
};

// The grid geometry of the samples of `w` in grid `g`.
GridGeometry sampleGrid(const GridGeometry& g, const Window& w);

// True when some height is not NoData.
bool anyValid(const std::vector<float>& z);

// The terrain of one window: meshed, vertices snapped to the exact position of their global
// sample (the same double expression for every tile, so shared samples give identical floats),
// and its skirt (boundary edges on the window's sides, hung `depth` metres down).
struct TerrainPiece {
  Mesh terrain, skirt;
  double measured = 0;  // metres
};

// Meshes the samples `r` of window `w` of grid `full` in `frame` (adaptive within maxError, or
// the full grid when 0), with a skirt `skirtDepth` metres deep. `keepSides` (AdaptiveOptions):
// the window sides whose every valid sample stays a vertex.
TerrainPiece meshWindow(const ElevationRaster& r, const Window& w, const GridGeometry& full, const LocalFrame& frame, double maxError,
                        double skirtDepth, unsigned keepSides = 0);

// Overlay meshes (buildings, roads...) cut into parts, one per tile key: each feature no wider
// than `maxWhole` metres (east or north) goes whole to the tile holding its centroid; larger ones
// (a road network crossing many tiles) and meshes without feature ids go triangle by triangle,
// each to the tile holding its centroid (the tile's bounding volume then holds the triangle).
struct OverlayPart {
  std::size_t mesh = 0;
  std::vector<std::uint32_t> tris;  // triangle numbers
};
using OverlayParts = std::map<long long, std::vector<OverlayPart>>;
constexpr long long kByTriangle = -2;  // a feature too large for one tile (keys are >= 0, -1 = off the area)

// The overlay meshes of `overlay` cut into parts by the tile key of their map position (keyOf:
// < 0 = off the area), features no wider than maxWhole metres whole. Only the meshes `take`
// accepts (all when empty).
OverlayParts distribute(const Model& overlay, const std::function<long long(double x, double y)>& keyOf, double maxWhole,
                        const std::function<bool(const Mesh&)>& take = {});

// True for the meshes that go to every level of detail (buildings with feature ids: whole
// features, each copied into its tile at every level from its own level down to the leaves).
bool isLevelledFeatureMesh(const Mesh& m);

// True for road meshes with feature ids (one id per road): levelled too, but triangle by triangle
// (a road crosses many tiles), each road from the level its width calls for (kFeatureTileRatio x
// width: its "width_m" property, else 2 x area / perimeter of its surface) down to the leaves.
bool isLevelledRoadMesh(const Mesh& m);

// A feature of a levelled mesh may be omitted from a tile only while it covers at most 2 pixels at
// the default maximum screen-space error (16 px): a tile that omits a feature of size s (the
// largest side of its box, metres) has a geometric error of at least kOmittedFeatureError * s.
constexpr double kOmittedFeatureError = 8.0;
// A feature's level is the shallowest whose tile side is at most kFeatureTileRatio times its size
// (bounds the features of one tile: a 20 m building first appears in tiles up to 1,280 m wide).
constexpr double kFeatureTileRatio = 64.0;

// The levelled features (buildings) over the levels 0..D of a quadtree: per level, the parts of
// each tile (whole features, by the tile key of their centroid: keyOf(level, x, y), < 0 = off
// the area), and per level the largest size of the features its tiles' descendants hold and the
// tile omits. sideOf(level) = the side of a tile of that level in metres.
struct LevelledFeatures {
  std::vector<OverlayParts> parts;                   // per level
  std::vector<std::map<long long, double>> omitted;  // per level: tile key -> metres
};
LevelledFeatures distributeByLevel(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf,
                                   const std::function<double(int level)>& sideOf);

// The height of the terrain a tile draws at (x, y) of its frame (its own terrain, or a same-level
// neighbour's where a feature reaches over the border), for a vertex at height z there (which
// helps find the neighbour); NaN where no tile draws terrain.
using GroundAt = std::function<double(double x, double y, double z)>;

// Raises the vertices of the levelled road meshes (isLevelledRoadMesh) of `meshes` that lie below
// `ground` + `clearance` to that height: at coarse levels the terrain, meshed within a larger
// bound, may rise above a road drawn over it. Returns the number of vertices raised.
// `own`, when given (the tile's own terrain), also lifts each road triangle as a whole so that the
// terrain nowhere rises through it between its vertices (TerrainHeights::maxAbove): a long road
// triangle over a coarse terrain that bulges under it.
std::size_t liftRoads(std::vector<Mesh>& meshes, const GroundAt& ground, double clearance, const class TerrainHeights* own = nullptr);

// Heights of a terrain mesh (x, y in its own frame) at any point inside it, by its triangles.
class TerrainHeights {
 public:
  explicit TerrainHeights(const Mesh& terrain);
  // The height of the terrain's surface at (x, y), NaN outside every triangle.
  [[nodiscard]] double at(double x, double y) const;
  // How far the terrain rises above the plane of triangle (a, b, c) (x, y, z each) within the
  // triangle's horizontal footprint, metres: the largest of terrain - plane over the terrain's
  // vertices inside it and the points where its edges cross the terrain's edges (the terrain is
  // planar between them, so this is exact). -infinity where no terrain lies under it.
  [[nodiscard]] double maxAbove(const float* a, const float* b, const float* c) const;

 private:
  const Mesh& m_;
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::vector<std::uint32_t>> buckets_;  // triangle numbers per bucket
};

// Lowers the base of every feature of the levelled meshes `meshes` (vertices at the feature's
// lowest height, in the frame of `ground`: the tiles' ENU frame, where a base flat in the map is
// curved by the Earth's radius, so "at the lowest height" allows for that curvature) to at least
// `foundation` metres below the terrain `ground` under each of them, so no base floats above the
// terrain drawn there. Returns the number of features lowered.
std::size_t groundFeatures(std::vector<Mesh>& meshes, const GroundAt& ground, double foundation);

// The overlay triangles of `parts` as meshes, vertices as map coordinates -> `place` (in place
// on a double triplet), feature ids renumbered 0.. with the matching rows of the table.
std::vector<Mesh> extractOverlay(const Model& overlay, const std::vector<OverlayPart>& parts,
                                 const std::function<void(double*)>& place);

// Converts a model's meshes from its local frame to the ENU frame (per vertex, with PROJ).
void toEnu(std::vector<Mesh>& meshes, const LocalFrame& frame, const EnuFrame& enu);

// The size of a file, 0 when it cannot be read.
std::uintmax_t fileSize(const std::filesystem::path& p);

// Writes `j` to `path` atomically (core/atomic_file.hpp), indented by `indent` (-1 = compact).
void writeJsonAtomic(const std::filesystem::path& path, const Json& j, int indent, Publish publish = Publish::Now);

}  // namespace tg::tiling
