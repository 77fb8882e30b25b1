#pragma once
// Tiled terrain outputs (issue 5; the paper's Table 1 "Full zone split into 16 tiles" and its
// perspective of "georeferenced tiling" with 3D Tiles, section 5):
//
//  - writeTileset: OGC 3D Tiles 1.1 — tileset.json plus one GLB per tile, a quadtree over the
//    area with coarser adaptive meshes higher up (LoD by geometric error) and full detail at
//    the leaves; buildings in the same GLB as the terrain of every tile from their own level
//    (tile side <= 64 x their size) to the leaves, each copy grounded on its tile's terrain;
//    roads likewise from the level of their width (tile side <= 64 x width) down, triangle by
//    triangle, laid on each coarse tile's terrain (the leaves' ground is lowered under them);
//    other non-terrain meshes in the leaves (a feature smaller than a leaf whole in the leaf
//    holding its centroid, larger ones triangle by triangle), water also at every coarser level,
//    simplified within its bound (tile_water.hpp); the orthophoto cropped per tile.
//    One content per tile.
//  - writeGlbSplit: the area cut into cols x rows GLB files with an index JSON.
//
// Both never hold the area: every tile reads its own window of the elevation raster through a
// HeightSampler (every cell at the leaves, every 2^k-th cell k levels up) and tiles are meshed
// on `threads` threads. Same-level tiles sample the same lattice and share their border
// samples, and the adaptive mesher simplifies borders as 1D polylines from those samples only,
// so neighbouring tiles have bitwise-identical border vertices (no gap, no T-junction). Between
// levels every tile carries a skirt (a vertical wall hanging from its border, a separate mesh
// named "skirt") deeper than the level's error, so no hole shows when levels are mixed.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/height_sampler.hpp"
#include "data/mesh.hpp"
#include "export/gltf.hpp"
#include "terrain/drape.hpp"

namespace tg {

struct TileProgress {
  std::size_t done = 0, total = 0, reused = 0;
  int level = 0;  // level being built (leaves first)
};

struct TilingCommon {
  // Leaf meshes: the adaptive mesher's bound, metres; 0 = the full grid (two triangles per cell).
  double maxError = 0.5;
  int threads = 0;                       // 0 = std::thread::hardware_concurrency()
  const Model* overlay = nullptr;        // non-terrain meshes (buildings...) to distribute over tiles
  std::shared_ptr<const Image> image;    // draped on every tile's terrain when set
  // Land cover (addLandCover) draped on every tile's terrain when set: each tile carries its crop
  // of the class raster (terrain/landcover.hpp). The raster's grid is in the local metres of
  // `landCoverFrame` (the model's frame); a frame in another CRS than the tiles' drops it.
  std::shared_ptr<const LandCoverRaster> landCover;
  LocalFrame landCoverFrame;
  DrapeOptions drape;
  std::function<void(const TileProgress&)> progress;  // called after each tile (from worker threads, serialised)
  GltfOptions gltf;                      // every GLB (texture encoding; extras merged into asset.extras)
  // What the tiles are made of (e.g. the output's cache key, which hashes the elevation data, the
  // overlay's inputs and every setting). Tile records of an interrupted build are reused only when
  // it is the same; empty = unknown: nothing is reused.
  std::string identity;
};

// How the tiles are listed in tileset.json.
enum class TilingMode {
  Explicit,  // every tile in tileset.json (about 0.5 KB per tile)
  Implicit,  // 3D Tiles 1.1 implicit tiling: a quadtree root, availability and each tile's exact
             // box and error in subtree files (docs/tiles.md)
  Auto,      // implicit from kImplicitFromTiles tiles with content, explicit below
};
constexpr std::size_t kImplicitFromTiles = 200;
// Default leaf side in cells. A compressed tile's JSON (accessors, compressed views, the
// georeference in asset.extras: about 2.8 KB) does not shrink with its geometry, so compressed
// tiles are four times as large: at 256 cells, 1 m and 0.5 m a rolling tile held 220 triangles in
// 650 bytes of geometry beside that JSON (docs/tiles.md, "Compression").
constexpr int kTileCells = 256;
constexpr int kCompressedTileCells = 512;  // about 100 KB of explicit tileset.json

struct TilesetOptions : TilingCommon {
  TilesetOptions() { gltf.compress = true; }  // tiles are compressed unless told (the 3DTILES "compress" constraint)
  TilingMode tiling = TilingMode::Auto;
  // A share of the build (docs/cluster.md): with shards > 1, only the tiles of share `shard`
  // (0 <= shard < shards) are built, from the leaves up to the split level (the shallowest with
  // at least 4 tiles per share; each share: a run of that level's tiles in Morton order and all
  // their descendants), and neither tileset.json nor the levels above are written. A build
  // without shards then reuses every complete tile (resume, which needs an identity) and builds
  // the rest: the result is byte-identical to a build in one process.
  int shard = 0, shards = 1;
  // Leaf tile side in cells (= samples at every level); 0 = from tileSize/levels, else
  // kCompressedTileCells when gltf.compress, kTileCells when not.
  int tileCells = 0;
  double tileSize = 0;    // leaf tile side in metres (rounded to whole cells); 0 = not given
  int levels = 0;         // number of levels (root = level 0); 0 = as many as needed for tileCells
  double skirtDepth = 0;  // metres; 0 = automatic (4 x the level's error bound, at least one cell)
  bool resume = true;     // reuse complete tiles of an interrupted build with the same settings and identity
  // Merged into tileset.json's "extras" (the 3DTILES output: "theatergen", the lineage and
  // quality measures of its data, as in a GLTF output's asset.extras).
  Json tilesetExtras;
};

struct TilesetReport {
  std::size_t tiles = 0;       // tiles with content
  std::size_t reused = 0;      // taken from an earlier, interrupted build
  std::size_t noDataRecorded = 0;  // leaves whose NoData check came from their records, not the DEM
  std::size_t rebuiltLeaves = 0;   // leaves built twice: beside NoData, found as the leaves were built
  std::size_t triangles = 0;   // all tiles, all levels, skirts included
  std::size_t vertices = 0;    // the same
  std::size_t leafTriangles = 0;
  std::size_t buildingTriangles = 0;  // overlay (buildings, roads) triangles
  std::uintmax_t bytes = 0;
  int levels = 0;
  int tileCells = 0;
  double leafSizeMetres = 0;
  double rootError = 0;        // geometricError of the root tile, metres
  double leafMaxError = 0;     // largest measured error of a leaf mesh, metres
  std::vector<double> levelSeconds;  // wall time of each level, root (0) first
  std::filesystem::path tileset;
  std::string warning;         // non-empty: the placement is approximate (e.g. no geoid grid)
  OperationInfo georef;        // the one PROJ operation placing the tileset (origin, transform, vertices)
  int splitLevel = 0;          // a share (shards > 1): the shallowest level it built; nothing written above
  bool implicit = false;       // tileset.json uses implicit tiling (subtree files beside it)
  std::size_t subtrees = 0;    // subtree files written (implicit)
};

// Writes `folder`/tileset.json and `folder`/t/<level>/<x>/<y>.glb (terrain, skirt, buildings,
// at the leaves roads) and <y>.json (the tile's record, written last: a tile is
// complete when its record is). tileset.json is written last, atomically. The tileset's root
// transform is the ENU -> ECEF matrix at the centre of the area (geo/ecef.hpp); every vertex is
// stored in that ENU frame (converted per vertex with PROJ), glTF y-up as 3D Tiles expects.
// Geometric error: leaves = the mesh's measured error against every cell; a coarser tile =
// its mesh's measured error against the lattice of its children (twice as fine) plus the
// largest error among its children. Bounding volumes are boxes (ENU, axis-aligned) containing
// the tile's content and its children. Throws tg::Error for a sampler without a projected CRS,
// invalid options or failed writes.
TilesetReport writeTileset(const HeightSampler& dem, const TilesetOptions& options, const std::filesystem::path& folder);

struct GlbSplitOptions : TilingCommon {
  int cols = 1, rows = 1;  // tiles east-west, north-south
};

struct GlbSplitReport {
  std::vector<std::filesystem::path> files;
  std::filesystem::path index;
  std::size_t triangles = 0, vertices = 0;
  std::uintmax_t bytes = 0;
  double maxError = 0;
  // The one PROJ operation that places the split's shared origin on the globe (chosen for the
  // whole area, written into every file's asset.extras.georeference and the index); empty name
  // when the CRS cannot be placed.
  OperationInfo georef;
  bool placed = false;
};

// Writes `path` with "_<col>_<row>" before its extension for each tile (col 0 = west, row 0 =
// north) and "<stem>_index.json" listing every file with its column, row, extent (CRS units),
// triangle count and the common CRS, origin and georeference (one PROJ operation for the whole
// area, also in every file's asset.extras.georeference with the origin's lon/lat). All tiles
// share one local frame (asset.extras origin, as writeGltf) and their border samples, so they
// join exactly.
GlbSplitReport writeGlbSplit(const HeightSampler& dem, const GlbSplitOptions& options, const std::filesystem::path& path);

// The georeference of an output for its extras (tileset.json, GLB asset.extras): the PROJ
// operation's name, its accuracy in metres (null when unknown), "accuracy" as text ("1 m",
// "unknown", "ballpark") and whether it is ballpark.
Json georeferenceJson(const OperationInfo& op);
// The warning for an operation worse than 1 m, ballpark or of unknown accuracy ("" when none),
// starting with its code "Georeference.InaccurateOperation"; `crs` names the map CRS.
std::string georeferenceWarning(const OperationInfo& op, const Crs& crs);
// Its hint.
inline constexpr const char* kGeoreferenceHint =
    "install PROJ's transformation grids (projsync, or a package with them) for a better operation, or give the data in a CRS "
    "closer to WGS 84";

}  // namespace tg
