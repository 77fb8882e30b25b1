// Elevation fusion (terrain/fuse.hpp). Paper section 5; issue 15 item 4.
#include "terrain/fuse.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"

namespace tg {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLattice = 16;  // control points every this many cells

// Height of `s` at (x, y) in its own CRS, resampled as terrain/fuse.hpp says (NaN = none).
float sampleAt(const ElevationRaster& s, double x, double y, FuseResampling mode, double scale) {
  const GridGeometry& g = s.grid;
  const double fc = (x - g.x0) / g.dx, fr = (y - g.y0) / g.dy;  // in cells from the outer corner
  if (!(fc >= 0 && fr >= 0 && fc <= g.width && fr <= g.height)) return kNaN;
  const int c = std::min(g.width - 1, static_cast<int>(fc)), r = std::min(g.height - 1, static_cast<int>(fr));
  const float own = s.at(c, r);
  if (mode == FuseResampling::Nearest || std::isnan(own)) return static_cast<float>(own * scale);
  // Bilinear between the four cell centres around the point (clamped at the outer half cells).
  const double u = fc - 0.5, v = fr - 0.5;
  const int c0 = std::clamp(static_cast<int>(std::floor(u)), 0, g.width - 1), r0 = std::clamp(static_cast<int>(std::floor(v)), 0, g.height - 1);
  const int c1 = std::min(c0 + 1, g.width - 1), r1 = std::min(r0 + 1, g.height - 1);
  const double tu = std::clamp(u - c0, 0.0, 1.0), tv = std::clamp(v - r0, 0.0, 1.0);
  const float a = s.at(c0, r0), b = s.at(c1, r0), cc = s.at(c0, r1), d = s.at(c1, r1);
  if (std::isnan(a) || std::isnan(b) || std::isnan(cc) || std::isnan(d)) return static_cast<float>(own * scale);
  const double top = a + (b - a) * tu, bottom = cc + (d - cc) * tu;
  return static_cast<float>((top + (bottom - top) * tv) * scale);
}

// The base cell centres carried into the source's CRS: (x, y) per cell, row-major.
void cellCentresIn(const ElevationRaster& base, const Transformer& tr, std::vector<double>& xs, std::vector<double>& ys) {
  const GridGeometry& g = base.grid;
  const int lw = (g.width + kLattice - 1) / kLattice + 1, lh = (g.height + kLattice - 1) / kLattice + 1;
  std::vector<double> lx(static_cast<std::size_t>(lw) * lh), ly(lx.size());
  for (int j = 0; j < lh; ++j)
    for (int i = 0; i < lw; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * lw + i;
      lx[k] = g.cellX(std::min(i * kLattice, g.width - 1));
      ly[k] = g.cellY(std::min(j * kLattice, g.height - 1));
    }
  tr.transform(lx.data(), ly.data(), nullptr, lx.size());
  xs.assign(g.cells(), 0.0);
  ys.assign(g.cells(), 0.0);
  std::vector<double> px, py;
  for (int bj = 0; bj + 1 < lh; ++bj)
    for (int bi = 0; bi + 1 < lw; ++bi) {
      const int c0 = bi * kLattice, r0 = bj * kLattice;
      const int c1 = std::min((bi + 1) * kLattice, g.width - 1), r1 = std::min((bj + 1) * kLattice, g.height - 1);
      if (c0 >= g.width || r0 >= g.height) continue;
      const std::size_t k00 = static_cast<std::size_t>(bj) * lw + bi, k10 = k00 + 1, k01 = k00 + lw, k11 = k01 + 1;
      const bool ok = std::isfinite(lx[k00] + lx[k10] + lx[k01] + lx[k11] + ly[k00] + ly[k10] + ly[k01] + ly[k11]);
      const int ce = bi + 2 == lw ? g.width : std::min(c0 + kLattice, g.width);
      const int re = bj + 2 == lh ? g.height : std::min(r0 + kLattice, g.height);
      if (!ok) {  // a control point failed: every cell of the block through PROJ
        px.clear();
        py.clear();
        for (int r = r0; r < re; ++r)
          for (int c = c0; c < ce; ++c) {
            px.push_back(g.cellX(c));
            py.push_back(g.cellY(r));
          }
        tr.transform(px.data(), py.data(), nullptr, px.size());
        std::size_t n = 0;
        for (int r = r0; r < re; ++r)
          for (int c = c0; c < ce; ++c, ++n) {
            xs[static_cast<std::size_t>(r) * g.width + c] = px[n];
            ys[static_cast<std::size_t>(r) * g.width + c] = py[n];
          }
        continue;
      }
      for (int r = r0; r < re; ++r) {
        const double tv = r1 > r0 ? static_cast<double>(r - r0) / (r1 - r0) : 0.0;
        for (int c = c0; c < ce; ++c) {
          const double tu = c1 > c0 ? static_cast<double>(c - c0) / (c1 - c0) : 0.0;
          const std::size_t o = static_cast<std::size_t>(r) * g.width + c;
          xs[o] = (1 - tv) * ((1 - tu) * lx[k00] + tu * lx[k10]) + tv * ((1 - tu) * lx[k01] + tu * lx[k11]);
          ys[o] = (1 - tv) * ((1 - tu) * ly[k00] + tu * ly[k10]) + tv * ((1 - tu) * ly[k01] + tu * ly[k11]);
        }
      }
    }
}

// One line of the distance transform: f[i] (squared metres, +inf = no site) -> d[i], arg[i].
void edt1d(const std::vector<double>& f, double h, std::vector<double>& d, std::vector<int>& arg,
           std::vector<int>& v, std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  d.assign(f.size(), kInf);
  arg.assign(f.size(), -1);
  v.assign(f.size(), 0);
  z.assign(f.size() + 1, 0.0);
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!std::isfinite(f[q])) continue;
    const double pq = q * h;
    while (k >= 0) {
      const double pv = v[k] * h;
      const double s = ((f[q] + pq * pq) - (f[v[k]] + pv * pv)) / (2 * (pq - pv));
      if (s <= z[k]) --k;
      else {
        ++k;
        v[k] = q;
        z[k] = s;
        z[k + 1] = kInf;
        break;
      }
    }
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -kInf;
      z[1] = kInf;
    }
  }
  if (k < 0) return;
  int j = 0;
  for (int q = 0; q < n; ++q) {
    const double pq = q * h;
    while (z[j + 1] < pq) ++j;
    const double dv = pq - v[j] * h;
    d[q] = dv * dv + f[v[j]];
    arg[q] = v[j];
  }
}

}  // namespace

std::array<double, 2> cellSizeMetres(const ElevationRaster& r) {
  const double ax = std::abs(r.grid.dx), ay = std::abs(r.grid.dy);
  if (r.crs.empty()) return {ax, ay};
  if (r.crs.isGeographic()) {
    const double phi = r.grid.extent().cy() * std::numbers::pi / 180.0;
    const double perLat = 111132.954 - 559.822 * std::cos(2 * phi) + 1.175 * std::cos(4 * phi);
    const double perLon = std::max(1.0, 111412.84 * std::cos(phi) - 93.5 * std::cos(3 * phi));
    return {ax * perLon, ay * perLat};
  }
  const double u = r.crs.linearUnitToMetre();
  const double unit = std::isfinite(u) && u > 0 ? u : 1.0;
  return {ax * unit, ay * unit};
}

void distanceTransform(int width, int height, double hx, double hy, const std::vector<bool>& site,
                       std::vector<double>& d2, std::vector<std::size_t>& nearest) {
  const std::size_t w = static_cast<std::size_t>(width), n = w * static_cast<std::size_t>(height);
  std::vector<double> g(n, kInf);
  std::vector<int> nearRow(n, -1);
  std::vector<double> f, d, z;
  std::vector<int> arg, v;
  for (int c = 0; c < width; ++c) {  // columns: distance to the nearest site of the column
    f.assign(static_cast<std::size_t>(height), kInf);
    for (int r = 0; r < height; ++r)
      if (site[static_cast<std::size_t>(r) * w + c]) f[r] = 0.0;
    edt1d(f, hy, d, arg, v, z);
    for (int r = 0; r < height; ++r) {
      g[static_cast<std::size_t>(r) * w + c] = d[r];
      nearRow[static_cast<std::size_t>(r) * w + c] = arg[r];
    }
  }
  d2.assign(n, kInf);
  nearest.assign(n, SIZE_MAX);
  for (int r = 0; r < height; ++r) {  // rows: through the columns' distances
    const std::size_t o = static_cast<std::size_t>(r) * w;
    f.assign(g.begin() + static_cast<std::ptrdiff_t>(o), g.begin() + static_cast<std::ptrdiff_t>(o + w));
    edt1d(f, hx, d, arg, v, z);
    for (int c = 0; c < width; ++c) {
      if (arg[c] < 0) continue;
      d2[o + c] = d[c];
      nearest[o + c] = static_cast<std::size_t>(nearRow[o + arg[c]]) * w + static_cast<std::size_t>(arg[c]);
    }
  }
}

std::vector<float> resampleOnto(const ElevationRaster& base, const ElevationRaster& source, FuseResampling resampling,
                                std::string* operation, double* accuracy, bool* ballpark) {
  const GridGeometry& g = base.grid;
  const double scale = (source.verticalUnit > 0 ? source.verticalUnit : 1.0) / (base.verticalUnit > 0 ? base.verticalUnit : 1.0);
  std::vector<float> out(g.cells(), kNaN);
  if (operation) operation->clear();
  if (accuracy) *accuracy = 0.0;
  if (ballpark) *ballpark = false;
  const bool same = base.crs.empty() || source.crs.empty() || base.crs.equivalentTo(source.crs);
  if (same) {
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c)
        out[static_cast<std::size_t>(r) * g.width + c] = sampleAt(source, g.cellX(c), g.cellY(r), resampling, scale);
    return out;
  }
  const Transformer tr = Transformer::best(base.crs, source.crs, false, g.extent());
  if (operation) *operation = tr.operation().name;
  if (accuracy) *accuracy = tr.operation().accuracy;
  if (ballpark) *ballpark = tr.operation().ballpark;
  std::vector<double> xs, ys;
  cellCentresIn(base, tr, xs, ys);
  for (std::size_t i = 0; i < out.size(); ++i)
    if (std::isfinite(xs[i]) && std::isfinite(ys[i])) out[i] = sampleAt(source, xs[i], ys[i], resampling, scale);
  return out;
}

FuseResult fuseElevation(const ElevationRaster& base, const std::vector<const ElevationRaster*>& fill, const FuseOptions& o) {
  if (!(o.blendMetres >= 0) || !std::isfinite(o.blendMetres)) throw Error("fusion: the blend distance must be >= 0 metres");
  const GridGeometry& g = base.grid;
  const std::size_t n = g.cells();
  FuseResult res;
  res.cells = n;
  res.cellsPerSource.assign(fill.size() + 1, 0);
  std::vector<std::vector<float>> values;  // per source, on the base grid
  values.push_back(base.z);
  for (const ElevationRaster* s : fill) {
    std::string op;
    double acc = 0;
    bool rough = false;
    values.push_back(resampleOnto(base, *s, o.resampling, &op, &acc, &rough));
    res.transforms.push_back(op);
    res.transformAccuracy.push_back(acc);
    res.transformBallpark.push_back(rough);
  }
  std::vector<int> chosen(n, -1);
  res.heights.grid = res.sources.grid = g;
  res.heights.crs = res.sources.crs = base.crs;
  res.heights.verticalUnit = base.verticalUnit;
  res.sources.verticalUnit = 1.0;
  res.heights.z.assign(n, kNaN);
  res.sources.z.assign(n, kNaN);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t s = 0; s < values.size(); ++s)
      if (!std::isnan(values[s][i])) {
        chosen[i] = static_cast<int>(s);
        res.heights.z[i] = values[s][i];
        res.sources.z[i] = static_cast<float>(s);
        ++res.cellsPerSource[s];
        break;
      }
  res.noDataCells = static_cast<std::size_t>(std::count(chosen.begin(), chosen.end(), -1));
  if (o.blendMetres > 0 && !fill.empty()) {
    const auto hm = cellSizeMetres(base);
    const double d2max = o.blendMetres * o.blendMetres;
    std::vector<bool> site(n);
    std::vector<double> d2;
    std::vector<std::size_t> nearest;
    for (int s = 0; s + 1 < static_cast<int>(values.size()); ++s) {
      bool any = false, lower = false;
      for (std::size_t i = 0; i < n; ++i) {
        site[i] = chosen[i] > s;
        lower = lower || site[i];
        any = any || chosen[i] == s;
      }
      if (!any || !lower) continue;
      distanceTransform(g.width, g.height, hm[0], hm[1], site, d2, nearest);
      for (std::size_t i = 0; i < n; ++i) {
        if (chosen[i] != s || !(d2[i] < d2max)) continue;
        const float vj = values[static_cast<std::size_t>(chosen[nearest[i]])][i];
        if (std::isnan(vj)) continue;
        const double w = std::sqrt(d2[i]) / o.blendMetres;
        res.heights.z[i] = static_cast<float>(w * values[static_cast<std::size_t>(s)][i] + (1 - w) * vj);
        ++res.blendedCells;
      }
    }
  }
  return res;
}

}  // namespace tg
