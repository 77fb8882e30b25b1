#pragma once
// quantized-mesh-1.0 terrain (issue 16 item 3; the format of CesiumGS/quantized-mesh, read by
// CesiumJS's CesiumTerrainProvider and osgEarth): layer.json (TileJSON 2.1.0, "tms" scheme,
// EPSG:4326) and one `.terrain` tile per tile of the geographic tiling scheme (level 0: 2 x 1
// tiles of 180 degrees, x from -180, y from -90 northwards), each a mesh quantized on its tile
// (u, v, height in 0..32767), with the `octvertexnormals` (id 1) and `watermask` (id 2)
// extensions, gzip-compressed as servers send it; and the draped image as a matching image
// pyramid (imagery/{z}/{x}/{y}.png|jpg, TMS y, 256 x 256 pixels, tilemapresource.xml).
//
// Meshing: every tile of level L samples the global lattice of level L (n intervals per tile
// side, sample (i, j) at longitude -180 + i * 180 / (n 2^L), latitude -90 + j * 180 / (n 2^L):
// neighbours share their border samples, and level L's samples are every second one of level
// L + 1's). A sample's height is the DEM's, bilinear on the DEM's cells (every s-th cell at coarse
// levels, s a power of two no larger than the lattice step; the same s for a whole level, aligned
// on the raster, so a sample two tiles share has one value), converted to WGS 84 ellipsoidal
// height through the one PROJ operation of the output (as the 3D Tiles writer places vertices: a
// compound CRS's vertical part is applied, a 2D CRS's heights go through as ellipsoidal). Samples
// without data (off the DEM, NoData) lie on the ellipsoid (height 0). The lattice of a tile is
// meshed by the error-bounded mesher (terrain/heightfield.hpp triangulateAdaptive), which
// simplifies a raster's sides as 1D polylines of their own samples: neighbouring tiles keep the
// same border vertices (no crack, no T-junction), and quantize them to the same u / v.
//
// Heights: one quantum q per level, a power of two in metres, the smallest with every tile's
// lattice range [lo, hi] within minHeight + 32767 q, minHeight = floor(lo / q) q (and both header
// floats exact in float32); maxHeight = minHeight + 32767 q. A sample two tiles share quantizes to
// the same multiple of q and decodes to the same height (to CesiumJS's lerp rounding, ~1e-12 m).
// The mesher's bound is the level's less q / 2, so the decoded mesh stays within the level's bound.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "data/height_sampler.hpp"
#include "data/raster.hpp"
#include "geo/crs.hpp"
#include "tiles/tiles.hpp"

namespace tg {

struct QuantizedMeshOptions {
  // Bound of the deepest level's meshes against their lattice, metres (0 = every sample a
  // vertex). A coarser level L is meshed within the larger of this and the geometric error
  // CesiumJS assumes for it (77,067 m / 2^L, kCesiumLevelZeroError), so its screen-space error
  // estimate holds.
  double maxError = 0.5;
  int tileSamples = 64;  // lattice intervals per tile side (8..250: a tile has at most 251^2 vertices, 16-bit indices)
  int maxLevel = 0;      // deepest level (1..24); 0 = the first whose lattice step is at most the DEM's cell
  bool gzip = true;      // .terrain files gzip-compressed (servers send them with Content-Encoding: gzip)
  int threads = 0;       // 0 = every core
  // Heights at or below this (the DEM's heights, metres) are water in the water mask; NaN: all land.
  double waterLevel = std::numeric_limits<double>::quiet_NaN();
  std::shared_ptr<const Image> image;  // cut into the image pyramid when set (georeferenced)
  int imageMaxLevel = 0;               // deepest image level; 0 = the first whose pixels are at most the image's
  std::string imageFormat = "png";     // "png" (transparent off the image) or "jpeg" (black there)
  int imageQuality = 90;               // JPEG quality 1..100
  std::string name = "theatergen";     // layer.json "name"
  std::function<void(const TileProgress&)> progress;
};

// CesiumJS's geometric error of a level-0 tile of this scheme (TerrainProvider.
// getEstimatedLevelZeroGeometricErrorForAHeightmap: WGS 84 radius * 2 pi * 0.25 / (65 * 2)), metres;
// level L: this / 2^L.
constexpr double kCesiumLevelZeroError = 6378137.0 * 2.0 * 3.14159265358979323846 * 0.25 / (65.0 * 2.0);

struct QuantizedMeshLevel {
  int level = 0;
  std::size_t tiles = 0, triangles = 0, vertices = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // the tiles written: x0..x1 x y0..y1 (TMS)
  int stride = 1;                      // every stride-th DEM cell sampled
  double bound = 0;                    // the meshes' bound (the mesher's and the quantization's), metres
  double meshBound = 0;                // the mesher's bound against the lattice: bound - quantum / 2 (at least 0)
  double quantum = 0;                  // the height quantum of the level's tiles, metres (a power of two)
  double measured = 0;                 // the largest measured error of its meshes against their lattices, metres
};

struct QuantizedMeshReport {
  std::vector<QuantizedMeshLevel> levels;  // 0..maxLevel
  std::size_t tiles = 0, triangles = 0, vertices = 0, imageTiles = 0;
  int imageLevels = 0;                     // image levels 0..imageLevels-1 (0: no image)
  std::uintmax_t bytes = 0, imageBytes = 0;
  std::array<double, 4> extent{};          // west, south, east, north of the DEM, degrees
  double minHeight = 0, maxHeight = 0;     // ellipsoidal, metres, over the deepest level's samples with data
  std::filesystem::path layer;             // layer.json
  OperationInfo georef;                    // the one PROJ operation (DEM CRS -> EPSG:4979)
  std::string warning;                     // non-empty: the heights are placed approximately (no geoid grid)
};

// Writes `folder`/layer.json (last, Publish::WithBuild), `folder`/<z>/<x>/<y>.terrain for every
// tile over the DEM at levels 1..maxLevel and both level-0 tiles (the globe), and with an image
// `folder`/imagery/<z>/<x>/<y>.<png|jpg> and imagery/tilemapresource.xml. Throws tg::Error for a
// DEM without CRS, one crossing the antimeridian or a pole, an image without georeference, and
// failed writes.
QuantizedMeshReport writeQuantizedMesh(const HeightSampler& dem, const QuantizedMeshOptions& options, const std::filesystem::path& folder);

// The gzip member (RFC 1952) of `bytes`, through zlib. Throws tg::Error.
std::vector<std::uint8_t> gzipBytes(const std::vector<std::uint8_t>& bytes);

}  // namespace tg
