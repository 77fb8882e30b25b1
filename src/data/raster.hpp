#pragma once
// Raster data: elevation grids and images, north-up, in some CRS.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "geo/crs.hpp"
#include "geo/extent.hpp"

namespace tg {

// GDAL-style affine geotransform for north-up grids:
//   x = x0 + (col) * dx,   y = y0 + (row) * dy     (dy < 0 for north-up)
// (col, row) = (0, 0) is the outer corner of the top-left cell; cell centres are at +0.5.
struct GridGeometry {
  int width = 0;        // columns
  int height = 0;       // rows
  double x0 = 0, y0 = 0;
  double dx = 1, dy = -1;
  [[nodiscard]] double cellX(double col) const { return x0 + (col + 0.5) * dx; }  // cell centre
  [[nodiscard]] double cellY(double row) const { return y0 + (row + 0.5) * dy; }
  [[nodiscard]] Extent extent() const {  // outer extent of all cells
    Extent e;
    e.expand(x0, y0);
    e.expand(x0 + width * dx, y0 + height * dy);
    return e;
  }
  [[nodiscard]] std::size_t cells() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
};

// Elevation raster. Heights are in the CRS's vertical unit (usually metres); NoData cells hold NaN.
struct ElevationRaster {
  GridGeometry grid;
  Crs crs;                  // may be empty (unknown)
  double verticalUnit = 1.0;  // metres per height unit (0.3048006 when heights are US feet)
  std::vector<float> z;     // row-major, row 0 = north; NaN = NoData

  [[nodiscard]] float at(int col, int row) const { return z[static_cast<std::size_t>(row) * static_cast<std::size_t>(grid.width) + static_cast<std::size_t>(col)]; }
  [[nodiscard]] bool valid(int col, int row) const { return !std::isnan(at(col, row)); }
};

// 8-bit image with 1..4 channels (grey, grey+alpha, RGB, RGBA), optionally georeferenced.
struct Image {
  GridGeometry grid;        // pixel grid; meaningful only when `georeferenced`
  bool georeferenced = false;
  Crs crs;
  int channels = 3;
  std::vector<std::uint8_t> pixels;  // row-major, interleaved, row 0 = top
  // How a writer should embed it (set by texturing, see terrain/drape.hpp): "png", "jpeg", "webp"
  // or "" (the writer's choice), and the JPEG / WebP quality 1..100 (0 = the writer's).
  std::string encoding;
  int encodingQuality = 0;
};

}  // namespace tg
