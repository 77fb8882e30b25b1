#pragma once
// Windowed, strided access to an elevation raster too large to hold (tiled outputs, issue 5).
//
// A HeightSampler stands for the elevation raster an acquisition would load (same cells, same
// geotransform, same NoData and scale handling) without loading it: callers ask for a window of
// cells, possibly every `stride`-th cell, and get only that. The GDAL implementation (io/sources.hpp
// openElevationSampler) reads the source file row by row; MemoryHeightSampler wraps a raster
// already in memory (tests, reprojected or remote acquisitions).
#include <cstddef>
#include <limits>
#include <memory>
#include <vector>

#include "core/diagnostics.hpp"
#include "data/raster.hpp"

namespace tg {

class HeightSampler {
 public:
  virtual ~HeightSampler() = default;
  // The full grid (every cell the acquisition covers), its CRS and vertical unit (metres per
  // height unit, see ElevationRaster).
  [[nodiscard]] const GridGeometry& grid() const { return grid_; }
  [[nodiscard]] const Crs& crs() const { return crs_; }
  [[nodiscard]] double verticalUnit() const { return verticalUnit_; }
  // Heights of cells (col0 + i * stride, row0 + j * stride) for 0 <= i < nx, 0 <= j < ny,
  // row-major (j major). Cells outside the grid and NoData cells are NaN. stride >= 1.
  // Thread-safe: may be called from several threads at once. Throws tg::Error on read failures.
  [[nodiscard]] virtual std::vector<float> sample(int col0, int row0, int stride, int nx, int ny) const = 0;
  // Adds to `diags` the warnings about the cells read so far, as the acquisition read whole would
  // give them (the GDAL sampler: its sentinel cells, each cell counted once however often it was
  // read). Call once the reads are done. Thread-safe.
  virtual void warnAboutReads(Diagnostics& /*diags*/) const {}
  // The same, as an ElevationRaster whose cell (i, j) is that sample (its grid has cells
  // `stride` times as large, centred on the sampled cells' centres).
  [[nodiscard]] ElevationRaster sampleRaster(int col0, int row0, int stride, int nx, int ny) const {
    ElevationRaster r;
    r.crs = crs_;
    r.verticalUnit = verticalUnit_;
    r.grid.width = nx;
    r.grid.height = ny;
    r.grid.dx = grid_.dx * stride;
    r.grid.dy = grid_.dy * stride;
    // centre of sample i = grid.x0 + (col0 + i * stride + 0.5) * dx
    r.grid.x0 = grid_.x0 + (col0 + 0.5 - 0.5 * stride) * grid_.dx;
    r.grid.y0 = grid_.y0 + (row0 + 0.5 - 0.5 * stride) * grid_.dy;
    r.z = sample(col0, row0, stride, nx, ny);
    return r;
  }

 protected:
  GridGeometry grid_;
  Crs crs_;
  double verticalUnit_ = 1.0;
};

// A HeightSampler over a raster in memory (shared, never copied).
class MemoryHeightSampler final : public HeightSampler {
 public:
  explicit MemoryHeightSampler(std::shared_ptr<const ElevationRaster> raster) : raster_(std::move(raster)) {
    grid_ = raster_->grid;
    crs_ = raster_->crs;
    verticalUnit_ = raster_->verticalUnit;
  }
  [[nodiscard]] std::vector<float> sample(int col0, int row0, int stride, int nx, int ny) const override {
    std::vector<float> out(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), std::numeric_limits<float>::quiet_NaN());
    for (int j = 0; j < ny; ++j) {
      const long long r = row0 + static_cast<long long>(j) * stride;
      if (r < 0 || r >= grid_.height) continue;
      for (int i = 0; i < nx; ++i) {
        const long long c = col0 + static_cast<long long>(i) * stride;
        if (c < 0 || c >= grid_.width) continue;
        out[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)] =
            raster_->at(static_cast<int>(c), static_cast<int>(r));
      }
    }
    return out;
  }

 private:
  std::shared_ptr<const ElevationRaster> raster_;
};

}  // namespace tg
