// The referee: measures a terrain mesh against its raster, independently of the meshers' own
// error tracking (no shared code). Every triangle is mapped back to grid space through the
// affine placement, every cell centre inside it (edges included) gets the barycentric
// interpolation of the triangle's float vertex heights, compared with the raster height.
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/diagnostics.hpp"
#include "terrain/heightfield.hpp"

namespace tg {

namespace {

// Grid coordinate of a placed vertex; snapped to the exact cell centre when the float position
// is within 1e-3 cells of it (vertices are meant to sit on cell centres, float storage moves
// them by far less than that).
double toGrid(double v, double origin, double step) {
  const double g = (v - origin) / step;
  const double r = std::round(g);
  return std::fabs(g - r) < 1e-3 ? r : g;
}

}  // namespace

double measureMaxError(const ElevationRaster& raster, const GridPlacement& placement, const Mesh& mesh,
                       std::size_t* uncovered, std::size_t* noDataCovered) {
  if (placement.general) throw Error("measureMaxError: only affine placements can be measured", "measure in grid space");
  if (placement.de == 0 || placement.dn == 0 || placement.zScale == 0)
    throw Error("measureMaxError: degenerate placement (zero step or z scale)");
  const int w = raster.grid.width, h = raster.grid.height;
  std::vector<std::uint8_t> covered(raster.z.size(), 0);
  double maxErr = 0.0;
  std::size_t badCover = 0;
  const auto& P = mesh.positions;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    double gx[3], gy[3], gz[3];
    for (int k = 0; k < 3; ++k) {
      const std::size_t v = mesh.indices[t + std::size_t(k)];
      gx[k] = toGrid(P[3 * v], placement.e0, placement.de);
      gy[k] = toGrid(P[3 * v + 1], placement.n0, placement.dn);
      gz[k] = P[3 * v + 2];
    }
    const double area = (gx[1] - gx[0]) * (gy[2] - gy[0]) - (gy[1] - gy[0]) * (gx[2] - gx[0]);
    if (area == 0) continue;  // degenerate: covers nothing
    const double inv = 1.0 / area, tol = 1e-9;
    const int c0 = std::max(0, int(std::ceil(std::min({gx[0], gx[1], gx[2]}) - 1e-9)));
    const int c1 = std::min(w - 1, int(std::floor(std::max({gx[0], gx[1], gx[2]}) + 1e-9)));
    const int r0 = std::max(0, int(std::ceil(std::min({gy[0], gy[1], gy[2]}) - 1e-9)));
    const int r1 = std::min(h - 1, int(std::floor(std::max({gy[0], gy[1], gy[2]}) + 1e-9)));
    for (int row = r0; row <= r1; ++row) {
      // the row's columns the triangle may cover: its edges' crossings of the row, widened by a
      // cell each side (the barycentric test below decides; this only skips cells of the
      // triangle's box that are far outside it, half of the box on average)
      double xl = INFINITY, xr = -INFINITY;
      for (int k = 0; k < 3; ++k) {
        const int k2 = (k + 1) % 3;
        const double ya = gy[k], yb = gy[k2];
        if (ya == yb) {
          if (std::fabs(ya - row) <= 1.0) {
            xl = std::min({xl, gx[k], gx[k2]});
            xr = std::max({xr, gx[k], gx[k2]});
          }
          continue;
        }
        if (row < std::min(ya, yb) - 1e-6 || row > std::max(ya, yb) + 1e-6) continue;  // does not cross the row
        const double f = std::clamp((row - ya) / (yb - ya), 0.0, 1.0);
        const double x = gx[k] + f * (gx[k2] - gx[k]);
        xl = std::min(xl, x);
        xr = std::max(xr, x);
      }
      const int ca = std::max(c0, int(std::floor(xl)) - 1), cb = std::min(c1, int(std::ceil(xr)) + 1);
      for (int col = ca; col <= cb; ++col) {
        // barycentric weights (signed areas of the sub-triangles opposite each vertex)
        const double px = col, py = row;
        const double l0 = ((gx[1] - px) * (gy[2] - py) - (gy[1] - py) * (gx[2] - px)) * inv;
        if (l0 < -tol) continue;
        const double l1 = ((gx[2] - px) * (gy[0] - py) - (gy[2] - py) * (gx[0] - px)) * inv;
        const double l2 = 1.0 - l0 - l1;
        if (l1 < -tol || l2 < -tol) continue;
        const std::size_t i = std::size_t(row) * std::size_t(w) + std::size_t(col);
        const float zr = raster.z[i];
        if (std::isnan(zr)) {
          ++badCover;
          continue;
        }
        covered[i] = 1;
        const double zm = l0 * gz[0] + l1 * gz[1] + l2 * gz[2];
        const double zt = double(zr) * placement.zScale + placement.zOffset;
        maxErr = std::max(maxErr, std::fabs(zm - zt));
      }
    }
  }
  std::size_t miss = 0;
  for (std::size_t i = 0; i < raster.z.size(); ++i)
    if (!covered[i] && !std::isnan(raster.z[i])) ++miss;
  if (uncovered) *uncovered = miss;
  if (noDataCovered) *noDataCovered = badCover;
  return maxErr;
}

}  // namespace tg
