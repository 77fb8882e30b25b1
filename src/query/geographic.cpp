// Degree terrains resampled onto the mesher's UTM frame (query/geographic.hpp).
#include "query/geographic.hpp"

#include <cmath>
#include <limits>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

ElevationRaster projectedTerrain(const ElevationRaster& raster) {
  const GridGeometry& g = raster.grid;
  const Extent ext = g.extent();
  ElevationRaster out;
  out.crs = utmCrsFor(ext.cx(), ext.cy());  // as terrain/terrain_mesh.cpp and tiles/tile_parts.cpp
  out.verticalUnit = raster.verticalUnit;
  const Transformer to(raster.crs, out.crs), back(out.crs, raster.crs);
  const auto c0 = to.transform(ext.cx(), ext.cy()), ce = to.transform(ext.cx() + std::fabs(g.dx), ext.cy()),
             cn = to.transform(ext.cx(), ext.cy() + std::fabs(g.dy));
  double cell = std::min(std::hypot(ce[0] - c0[0], ce[1] - c0[1]), std::hypot(cn[0] - c0[0], cn[1] - c0[1]));
  const Extent e = to.transformExtent(ext);
  if (!std::isfinite(cell) || !(cell > 0) || !std::isfinite(e.xmin + e.xmax + e.ymin + e.ymax))
    throw Error("the terrain in " + raster.crs.name() + " cannot be projected to " + out.crs.name(), "give a terrain within UTM's latitudes (80 S .. 84 N)");
  cell = std::round(cell * 1000.0) / 1000.0;  // a millimetre cell size (the grid's own round numbers)
  out.grid.dx = cell;
  out.grid.dy = -cell;
  out.grid.x0 = std::floor(e.xmin / cell) * cell;
  out.grid.y0 = std::ceil(e.ymax / cell) * cell;
  out.grid.width = static_cast<int>(std::ceil((e.xmax - out.grid.x0) / cell));
  out.grid.height = static_cast<int>(std::ceil((out.grid.y0 - e.ymin) / cell));
  if (double(out.grid.width) * double(out.grid.height) > 4.0 * double(g.cells()) + 1e6)
    throw Error("the terrain in " + raster.crs.name() + " would take " + std::to_string(out.grid.width) + " x " + std::to_string(out.grid.height) +
                    " cells of " + std::to_string(cell) + " m in " + out.crs.name(),
                "reproject it in the description (a Populate with a projected \"crs\")");
  const TerrainSurface drawn(raster);  // the mesher's triangles, in the raster's own grid
  const double scale = raster.verticalUnit > 0 ? raster.verticalUnit : 1.0;
  out.z.assign(out.grid.cells(), std::numeric_limits<float>::quiet_NaN());
  std::vector<double> x(std::size_t(out.grid.width)), y(x.size());
  for (int r = 0; r < out.grid.height; ++r) {  // one row of centres at a time, back to degrees
    for (int c = 0; c < out.grid.width; ++c) {
      x[std::size_t(c)] = out.grid.cellX(c);
      y[std::size_t(c)] = out.grid.cellY(r);
    }
    back.transform(x.data(), y.data(), nullptr, x.size());
    for (int c = 0; c < out.grid.width; ++c)
      if (const auto h = drawn.height(x[std::size_t(c)], y[std::size_t(c)]))
        out.z[std::size_t(r) * std::size_t(out.grid.width) + std::size_t(c)] = static_cast<float>(*h / scale);
  }
  return out;
}

}  // namespace tg::query
