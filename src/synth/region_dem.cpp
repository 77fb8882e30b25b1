// The synthetic region's DEM in memory (synth/region.hpp).
#include <cmath>

#include "synth/region.hpp"

namespace tg {

ElevationRaster regionDem(const RegionOptions& o, int cols, int rows) {
  ElevationRaster r;
  r.crs = Crs::fromUser(o.crs);
  r.grid.width = cols > 0 ? cols : static_cast<int>(std::ceil(o.width / o.resolution));
  r.grid.height = rows > 0 ? rows : static_cast<int>(std::ceil(o.height / o.resolution));
  r.grid.x0 = o.x0;
  r.grid.y0 = o.y0 + r.grid.height * o.resolution;
  r.grid.dx = o.resolution;
  r.grid.dy = -o.resolution;
  r.z.resize(r.grid.cells());
  for (int row = 0; row < r.grid.height; ++row)
    for (int c = 0; c < r.grid.width; ++c)
      r.z[std::size_t(row) * std::size_t(r.grid.width) + std::size_t(c)] = float(regionHeight(o, r.grid.cellX(c), r.grid.cellY(row)));
  return r;
}

}  // namespace tg
