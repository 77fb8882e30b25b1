// Draping a land cover class raster on a terrain mesh (paper 1.2, 1.3; see landcover.hpp).
#include "terrain/landcover.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace tg {

std::uint8_t landCoverClassAt(const LandCoverRaster& r, std::size_t layer, double east, double north) {
  const double c = std::floor((east - r.grid.x0) / r.grid.dx), rr = std::floor((north - r.grid.y0) / r.grid.dy);
  if (layer >= r.layers.size() || !(c >= 0 && rr >= 0 && c < r.grid.width && rr < r.grid.height)) return 0;
  return r.layers[layer].classes[static_cast<std::size_t>(rr) * static_cast<std::size_t>(r.grid.width) + static_cast<std::size_t>(c)];
}

std::shared_ptr<const LandCoverRaster> resampleLandCover(const LandCoverRaster& source, const GridGeometry& grid) {
  auto out = std::make_shared<LandCoverRaster>();
  out->grid = grid;
  for (const LandCoverLayer& l : source.layers) out->layers.push_back({std::vector<std::uint8_t>(grid.cells(), 0), l.table});
  for (int r = 0; r < grid.height; ++r)
    for (int c = 0; c < grid.width; ++c) {
      const double e = grid.x0 + (c + 0.5) * grid.dx, n = grid.y0 + (r + 0.5) * grid.dy;
      for (std::size_t k = 0; k < source.layers.size(); ++k)
        out->layers[k].classes[static_cast<std::size_t>(r) * static_cast<std::size_t>(grid.width) + static_cast<std::size_t>(c)] =
            landCoverClassAt(source, k, e, n);
    }
  return out;
}

void drapeLandCover(Mesh& mesh, const std::shared_ptr<const LandCoverRaster>& source) {
  mesh.landCover.reset();
  mesh.landCoverUvs.clear();
  const std::size_t nv = mesh.vertexCount();
  if (!source || nv == 0) return;
  const GridGeometry& g = source->grid;
  double cmin = 1e300, cmax = -1e300, rmin = 1e300, rmax = -1e300;
  for (std::size_t v = 0; v < nv; ++v) {
    const double c = (mesh.positions[3 * v] - g.x0) / g.dx, r = (mesh.positions[3 * v + 1] - g.y0) / g.dy;
    cmin = std::min(cmin, c); cmax = std::max(cmax, c);
    rmin = std::min(rmin, r); rmax = std::max(rmax, r);
  }
  if (!(cmax >= 0 && rmax >= 0 && cmin <= g.width && rmin <= g.height)) return;
  const int c0 = std::clamp(static_cast<int>(std::floor(cmin)) - 1, 0, g.width - 1);
  const int c1 = std::clamp(static_cast<int>(std::ceil(cmax)) + 1, c0 + 1, g.width);
  const int r0 = std::clamp(static_cast<int>(std::floor(rmin)) - 1, 0, g.height - 1);
  const int r1 = std::clamp(static_cast<int>(std::ceil(rmax)) + 1, r0 + 1, g.height);
  std::shared_ptr<const LandCoverRaster> crop = source;
  if (c0 != 0 || r0 != 0 || c1 != g.width || r1 != g.height) {
    auto out = std::make_shared<LandCoverRaster>();
    out->grid = g;
    out->grid.width = c1 - c0;
    out->grid.height = r1 - r0;
    out->grid.x0 = g.x0 + c0 * g.dx;
    out->grid.y0 = g.y0 + r0 * g.dy;
    for (const LandCoverLayer& layer : source->layers) {
      LandCoverLayer l{std::vector<std::uint8_t>(out->grid.cells()), layer.table};
      for (int r = r0; r < r1; ++r)
        std::copy_n(layer.classes.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(r) * static_cast<std::size_t>(g.width) + static_cast<std::size_t>(c0)),
                    c1 - c0, l.classes.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(r - r0) * static_cast<std::size_t>(c1 - c0)));
      out->layers.push_back(std::move(l));
    }
    crop = std::move(out);
  }
  const GridGeometry& cg = crop->grid;
  mesh.landCoverUvs.resize(2 * nv);
  for (std::size_t v = 0; v < nv; ++v) {
    mesh.landCoverUvs[2 * v] = static_cast<float>((mesh.positions[3 * v] - cg.x0) / (cg.dx * cg.width));
    mesh.landCoverUvs[2 * v + 1] = static_cast<float>((mesh.positions[3 * v + 1] - cg.y0) / (cg.dy * cg.height));
  }
  mesh.landCover = std::move(crop);
}

std::shared_ptr<const LandCoverRaster> downsampleLandCover(const std::shared_ptr<const LandCoverRaster>& source, int factor) {
  if (!source || factor <= 1) return source;
  const GridGeometry& g = source->grid;
  auto out = std::make_shared<LandCoverRaster>();
  out->grid = g;
  out->grid.width = (g.width + factor - 1) / factor;
  out->grid.height = (g.height + factor - 1) / factor;
  out->grid.dx = g.dx * factor;
  out->grid.dy = g.dy * factor;
  std::array<int, 256> count{};
  for (const LandCoverLayer& layer : source->layers) {  // each layer by itself: its own classes' mode
    out->layers.push_back({std::vector<std::uint8_t>(out->grid.cells(), 0), layer.table});
    std::vector<std::uint8_t>& classes = out->layers.back().classes;
    for (int r = 0; r < out->grid.height; ++r)
      for (int c = 0; c < out->grid.width; ++c) {
        count.fill(0);
        for (int y = r * factor; y < std::min(g.height, (r + 1) * factor); ++y)
          for (int x = c * factor; x < std::min(g.width, (c + 1) * factor); ++x)
            ++count[layer.classes[static_cast<std::size_t>(y) * static_cast<std::size_t>(g.width) + static_cast<std::size_t>(x)]];
        int best = 0;
        for (int k = 1; k < 256; ++k)
          if (count[static_cast<std::size_t>(k)] > count[static_cast<std::size_t>(best)] || (best == 0 && count[static_cast<std::size_t>(k)] == count[0] && count[0] > 0))
            best = k;
        classes[static_cast<std::size_t>(r) * static_cast<std::size_t>(out->grid.width) + static_cast<std::size_t>(c)] = static_cast<std::uint8_t>(best);
      }
  }
  return out;
}

}  // namespace tg
