// The draped overlay of a viewshed (query/viewshed_overlay.hpp; the paper's §1.3 inter-visibility
// information, shown on the theater; the mesh is the grid mesher's surface, thesis §5.1).
#include "query/viewshed_overlay.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/diagnostics.hpp"

namespace tg::query {

Overlay viewshedOverlay(const TerrainSurface& surface, const Image& visible, double x, double y, double radius, const OverlayFrame& frame) {
  const ElevationRaster& ras = surface.raster();
  const GridGeometry& g = ras.grid;
  const double unit = frame.crs.linearUnitToMetre();
  if (!frame.crs.isProjected() || !(unit > 0))
    throw Error("the overlay's CRS (" + frame.crs.name() + ") is not projected", "ask in the projected CRS the theater is drawn in (its GLB's or tileset's crs)");
  if (visible.grid.width != g.width || visible.grid.height != g.height || visible.channels != 1)
    throw Error("the viewshed image does not cover the terrain's grid");
  Overlay o;
  // the box of the cell centres within the radius
  const auto span = [](double p, double d, double origin, int n, double r, int& lo, int& hi) {
    const double a = (p - r - origin) / d - 0.5, b = (p + r - origin) / d - 0.5;
    lo = std::max(0, int(std::ceil(std::min(a, b))));
    hi = std::min(n - 1, int(std::floor(std::max(a, b))));
  };
  int c0 = 0, c1 = -1, r0 = 0, r1 = -1;
  span(x, g.dx, g.x0, g.width, radius, c0, c1);
  span(y, g.dy, g.y0, g.height, radius, r0, r1);
  if (c1 - c0 < 1 || r1 - r0 < 1) throw Error("the viewshed's radius holds fewer than 2 x 2 cell centres", "give a radius of a few cells at least");
  const int w = c1 - c0 + 1, h = r1 - r0 + 1;
  o.cellsX = w, o.cellsY = h, o.firstColumn = c0, o.firstRow = r0;

  // the texture: one texel per cell of the box
  auto tex = std::make_shared<Image>();
  tex->grid.width = w;
  tex->grid.height = h;
  tex->channels = 4;
  tex->encoding = "png";
  tex->pixels.assign(std::size_t(w) * std::size_t(h) * 4, 0);
  const double scale = ras.verticalUnit > 0 ? ras.verticalUnit : 1.0;
  const auto inside = [&](int c, int r) { return std::hypot(g.cellX(c) - x, g.cellY(r) - y) <= radius && !std::isnan(ras.at(c, r)); };
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      if (!inside(c, r)) continue;
      const bool v = visible.pixels[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] != 0;
      (v ? o.visibleCells : o.hiddenCells)++;
      std::copy_n((v ? kOverlayVisible : kOverlayHidden).begin(), 4, &tex->pixels[(std::size_t(r - r0) * std::size_t(w) + std::size_t(c - c0)) * 4]);
    }

  // the mesh: every stride-th centre (and the box's last), at the highest height around it
  const int stride = std::max({1, (w - 2) / (kOverlayMaxVertices - 1) + 1, (h - 2) / (kOverlayMaxVertices - 1) + 1});
  o.stride = stride;
  std::vector<int> cols, rows;
  for (int c = c0; c < c1; c += stride) cols.push_back(c);
  cols.push_back(c1);
  for (int r = r0; r < r1; r += stride) rows.push_back(r);
  rows.push_back(r1);
  const std::size_t nx = cols.size(), ny = rows.size();
  std::vector<double> X(nx * ny), Y(nx * ny), Z(nx * ny);
  std::vector<std::uint8_t> valid(nx * ny, 0);
  for (std::size_t j = 0; j < ny; ++j)
    for (std::size_t i = 0; i < nx; ++i) {
      const int c = cols[i], r = rows[j];
      float top = ras.at(c, r);
      if (stride > 1)
        for (int rr = std::max(r0, r - stride / 2); rr <= std::min(r1, r + stride / 2); ++rr)
          for (int cc = std::max(c0, c - stride / 2); cc <= std::min(c1, c + stride / 2); ++cc)
            if (!std::isnan(ras.at(cc, rr)) && !(ras.at(cc, rr) <= top)) top = ras.at(cc, rr);  // NaN top: taken
      const std::size_t k = j * nx + i;
      X[k] = g.cellX(c), Y[k] = g.cellY(r), Z[k] = std::isnan(top) ? 0.0 : double(top) * scale;
      valid[k] = !std::isnan(top);
    }
  if (frame.z) {  // X, Y, Z to the frame's CRS: only its Z kept (X, Y through frame.xy below)
    std::vector<double> zx = X, zy = Y;
    frame.z->transform(zx.data(), zy.data(), Z.data(), X.size());
  }
  if (frame.xy && !frame.xy->transform(X.data(), Y.data(), nullptr, X.size()))
    throw Error("a cell centre of the viewshed does not transform to " + frame.crs.name(), "ask in the CRS the theater is drawn in");

  Model& m = o.model;
  m.frame.crs = frame.crs;
  m.frame.origin = frame.origin;
  m.frame.unit = unit;
  Mesh& mesh = m.meshes.emplace_back();
  mesh.name = "viewshed";
  mesh.role = MeshRole::Terrain;
  mesh.texture = tex;
  for (std::size_t k = 0; k < X.size(); ++k) {
    const auto l = m.frame.toLocal(X[k], Y[k], 0.0);
    mesh.positions.insert(mesh.positions.end(), {float(l[0]), float(l[1]), float(Z[k] - frame.origin[2] * m.frame.vunit + frame.lift)});
    const int c = cols[k % nx], r = rows[k / nx];
    mesh.uvs.insert(mesh.uvs.end(), {float((c - c0 + 0.5) / w), float((r - r0 + 0.5) / h)});
    if (!std::isfinite(Z[k])) valid[k] = 0, mesh.positions.back() = 0.f;
  }
  // triangles counter-clockwise seen from above: rows go south when dy < 0
  const bool flip = g.dx * g.dy > 0;
  const auto tri = [&](std::size_t a, std::size_t b, std::size_t c) {
    if (flip) std::swap(b, c);
    mesh.indices.insert(mesh.indices.end(), {std::uint32_t(a), std::uint32_t(b), std::uint32_t(c)});
  };
  for (std::size_t j = 0; j + 1 < ny; ++j)
    for (std::size_t i = 0; i + 1 < nx; ++i) {
      const std::size_t a = j * nx + i, b = a + 1, d = a + nx, e = d + 1;  // a b on this row, d e on the next
      const int n = valid[a] + valid[b] + valid[d] + valid[e];
      if (n < 3) continue;
      if (n == 3) {
        if (!valid[a]) tri(b, d, e);
        else if (!valid[b]) tri(a, d, e);
        else if (!valid[d]) tri(a, e, b);
        else tri(a, d, b);
        continue;
      }
      if (std::fabs(Z[a] - Z[e]) <= std::fabs(Z[b] - Z[d])) tri(a, d, e), tri(a, e, b);  // the a-e diagonal, as the mesher
      else tri(a, d, b), tri(b, d, e);
    }
  if (mesh.indices.empty()) throw Error("the viewshed's radius holds no block of valid cells to drape", "give an observer over valid data");
  return o;
}

}  // namespace tg::query
