#pragma once
// The geographic tiling scheme of quantized-mesh terrain (tiles/quantized_mesh.hpp) and an image
// cut into a TMS pyramid on it (OSGeo Tile Map Service, global-geodetic profile): level L has
// 2^(L+1) x 2^L tiles of 180 / 2^L degrees, x from -180 eastwards, y from -90 northwards; image
// tiles are 256 x 256 pixels. Internal to src/tiles.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>

#include "data/raster.hpp"
#include "geo/crs.hpp"

namespace tg::geographic {

constexpr int kDeepest = 24;                // levels 0..24 at most
constexpr int kImageTile = 256;             // image tile side, pixels
constexpr double kMetresPerDegree = 111320.0;  // along a meridian, about: sizes only, never positions

// The side of a level-L tile, degrees.
inline double tileDegrees(int level) { return 180.0 / std::ldexp(1.0, level); }

// The tiles of a level over an extent in degrees (west, south, east, north), inclusive; level 0:
// both tiles (the globe).
inline void tileRange(int level, const std::array<double, 4>& e, int& x0, int& y0, int& x1, int& y1) {
  const int nx = 2 << level, ny = 1 << level;
  if (level == 0) {
    x0 = 0, y0 = 0, x1 = 1, y1 = 0;
    return;
  }
  const double d = tileDegrees(level);
  x0 = std::clamp(int(std::floor((e[0] + 180.0) / d)), 0, nx - 1);
  x1 = std::clamp(int(std::floor((e[2] + 180.0) / d)), 0, nx - 1);
  y0 = std::clamp(int(std::floor((e[1] + 90.0) / d)), 0, ny - 1);
  y1 = std::clamp(int(std::floor((e[3] + 90.0) / d)), 0, ny - 1);
}

// The side of a cell of grid `g` in CRS `crs`, metres (a geographic grid: its north-south side).
inline double cellMetres(const GridGeometry& g, const Crs& crs) {
  if (crs.isGeographic()) return std::fabs(g.dy) * kMetresPerDegree;
  const double u = crs.linearUnitToMetre();
  return std::min(std::fabs(g.dx), std::fabs(g.dy)) * (std::isfinite(u) && u > 0 ? u : 1.0);
}

struct ImagePyramidOptions {
  int maxLevel = 0;             // deepest level; 0 = the first whose pixels are at most the image's
  std::string format = "png";   // "png" (transparent off the image) or "jpeg" (black there)
  int quality = 90;             // JPEG quality 1..100
  int threads = 0;              // 0 = every core
  std::string title = "theatergen";
};

struct ImagePyramidReport {
  std::size_t tiles = 0;
  int levels = 0;                       // levels 0..levels-1
  std::uintmax_t bytes = 0;
  std::array<double, 4> rectangle{};    // the image's extent, degrees (west, south, east, north)
  std::string extension;                // "png" or "jpg"
};

// Writes `folder`/<z>/<x>/<y>.<png|jpg> for every tile over the image at levels 0..maxLevel, each
// from the image's mip level nearest its pixel size (alpha-weighted box filter: no aliasing at
// coarse levels), pixels placed through PROJ (17 x 17 control points a tile, bilinear between),
// and `folder`/tilemapresource.xml (last, with the build). `image` must be georeferenced; its CRS,
// when empty, is `crsIfNone`. Throws tg::Error.
ImagePyramidReport writeImagePyramid(const Image& image, const Crs& crsIfNone, const ImagePyramidOptions& options,
                                     const std::filesystem::path& folder);

}  // namespace tg::geographic
