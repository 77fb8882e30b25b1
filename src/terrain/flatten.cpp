// Flattening the ground under footprints: paper section 4.1 step "d" (see flatten.hpp).
//
// Everything happens in a metric grid space: U = col * cx, V = row * cy (cx, cy = cell size in
// metres), cell centres at ((col + 0.5) cx, (row + 0.5) cy). Per footprint, in a window of its
// bounding box grown by pad radius + transition:
//  1. distances to the outline: each edge updates only the cells of its capsule (the cells
//     within reach of the segment, found row by row analytically), exact point-segment distance;
//  2. inside: scanline fill per ring (cell centres inside the ring get distance 0);
//  3. the pad height from the original cells inside;
//  4. accumulation into per-cell owner/best distance (pads) and band sums (transitions).
// A final pass writes pads and blends. Single-threaded: the windows overlap, and the whole
// thing is a few window passes per building.
#include "terrain/flatten.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "core/diagnostics.hpp"

namespace tg {

namespace {

struct P2 { double u, v; };

struct Window {
  int c0 = 0, r0 = 0, c1 = -1, r1 = -1;  // inclusive cell ranges
  [[nodiscard]] bool empty() const { return c1 < c0 || r1 < r0; }
  [[nodiscard]] int w() const { return c1 - c0 + 1; }
  [[nodiscard]] int h() const { return r1 - r0 + 1; }
};

double segDistance(double pu, double pv, const P2& a, const P2& b) {
  const double eu = b.u - a.u, ev = b.v - a.v;
  const double l2 = eu * eu + ev * ev;
  double t = l2 > 0 ? ((pu - a.u) * eu + (pv - a.v) * ev) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double du = pu - (a.u + t * eu), dv = pv - (a.v + t * ev);
  return std::sqrt(du * du + dv * dv);
}

// U interval of the line V = v within distance R of segment ab (false when empty).
bool capsuleSpan(const P2& a, const P2& b, double R, double v, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  auto disk = [&](const P2& c) {
    const double dv = v - c.v;
    if (std::fabs(dv) > R) return;
    const double h = std::sqrt(R * R - dv * dv);
    lo = std::min(lo, c.u - h);
    hi = std::max(hi, c.u + h);
  };
  disk(a);
  disk(b);
  const double eu = b.u - a.u, ev = b.v - a.v;
  const double L = std::sqrt(eu * eu + ev * ev);
  if (L > 0) {
    // |n.(p - a)| <= R and 0 <= e.(p - a) <= L^2, each linear in U on the line.
    double ilo = -std::numeric_limits<double>::infinity(), ihi = -ilo;
    auto clip = [&](double alpha, double beta, double mn, double mx) {  // mn <= alpha U + beta <= mx
      if (alpha == 0) {
        if (beta < mn || beta > mx) { ilo = 1; ihi = 0; }
        return;
      }
      double x0 = (mn - beta) / alpha, x1 = (mx - beta) / alpha;
      if (x0 > x1) std::swap(x0, x1);
      ilo = std::max(ilo, x0);
      ihi = std::min(ihi, x1);
    };
    const double nu = -ev / L, nv = eu / L;
    clip(nu, nv * (v - a.v) - nu * a.u, -R, R);
    clip(eu, ev * (v - a.v) - eu * a.u, 0.0, L * L);
    if (ilo <= ihi) {
      lo = std::min(lo, ilo);
      hi = std::max(hi, ihi);
    }
  }
  return lo <= hi;
}

double smoothstep01(double t) { return t * t * (3.0 - 2.0 * t); }

// Cell index from a real coordinate, clamped so far-away vertices never overflow an int.
int ceilInt(double x) { return static_cast<int>(std::clamp(std::ceil(x), -2.0e9, 2.0e9)); }
int floorInt(double x) { return static_cast<int>(std::clamp(std::floor(x), -2.0e9, 2.0e9)); }

// The metric grid space of one call: W x H cells of cx x cy metres, the pad radius, the
// transition T and the reach R = radius + T of a footprint.
struct Space {
  int W = 0, H = 0;
  double cx = 0, cy = 0, radius = 0, T = 0, R = 0;
  [[nodiscard]] std::size_t cell(int c, int r) const { return std::size_t(r) * std::size_t(W) + std::size_t(c); }
};

// The footprints in metric grid space: per footprint its rings of 2 points or more and the window
// of cells within R of them, and the union of the windows.
struct Placed {
  std::vector<std::vector<std::vector<P2>>> rings;
  std::vector<Window> wins;
  Window all;
};

// Accumulators over the union window `all`: distance to the owning footprint (pads), and the
// transition band sums sum(v_i), sum(v_i p_i) and prod(1 - w_i) = prod(s_i).
struct Accumulators {
  Window all;
  std::size_t AW = 0;
  std::vector<float> best;
  std::vector<double> sumV, sumVP;
  std::vector<float> prodS;
  explicit Accumulators(const Window& w)
      : all(w), AW(std::size_t(w.w())), best(AW * std::size_t(w.h()), std::numeric_limits<float>::infinity()),
        sumV(AW * std::size_t(w.h()), 0.0), sumVP(AW * std::size_t(w.h()), 0.0), prodS(AW * std::size_t(w.h()), 1.0f) {}
  [[nodiscard]] std::size_t at(int c, int r) const { return std::size_t(r - all.r0) * AW + std::size_t(c - all.c0); }
};

// The raster and option checks (throws tg::Error).
void checkInputs(const ElevationRaster& raster, const FlattenOptions& o) {
  const GridGeometry& g = raster.grid;
  if (g.width < 0 || g.height < 0 || raster.z.size() != g.cells())
    throw Error("flatten: raster has " + std::to_string(raster.z.size()) + " samples for a " + std::to_string(g.width) +
                    "x" + std::to_string(g.height) + " grid",
                "the raster must hold width*height heights");
  if (!(o.margin >= 0) || !std::isfinite(o.margin))
    throw Error("flatten: margin " + std::to_string(o.margin) + " is invalid", "use a distance >= 0 metres");
  if (!(o.transition >= 0) || !std::isfinite(o.transition))
    throw Error("flatten: transition " + std::to_string(o.transition) + " is invalid", "use a distance >= 0 metres");
  if (!(o.metresPerUnitX > 0) || !(o.metresPerUnitY > 0) || !std::isfinite(o.metresPerUnitX) || !std::isfinite(o.metresPerUnitY))
    throw Error("flatten: metres per CRS unit must be positive", "pass the CRS's linear unit (1 for metres)");
}

// The footprints in metric grid space with their windows (see Placed).
Placed place(const GridGeometry& g, const std::vector<Footprint>& footprints, const Space& s) {
  Placed p;
  p.rings.resize(footprints.size());
  p.wins.resize(footprints.size());
  p.all = Window{s.W, s.H, -1, -1};
  for (std::size_t f = 0; f < footprints.size(); ++f) {
    double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
    for (const Ring& ring : footprints[f].outlines) {
      std::vector<P2> pts;
      for (const Point3& pt : ring) {
        const P2 q{(pt.x - g.x0) / g.dx * s.cx, (pt.y - g.y0) / g.dy * s.cy};
        if (!std::isfinite(q.u) || !std::isfinite(q.v)) continue;
        pts.push_back(q);
        umin = std::min(umin, q.u); umax = std::max(umax, q.u);
        vmin = std::min(vmin, q.v); vmax = std::max(vmax, q.v);
      }
      if (pts.size() >= 2) p.rings[f].push_back(std::move(pts));
    }
    if (p.rings[f].empty()) continue;
    Window& w = p.wins[f];
    w.c0 = std::max(0, ceilInt((umin - s.R) / s.cx - 0.5));
    w.c1 = std::min(s.W - 1, floorInt((umax + s.R) / s.cx - 0.5));
    w.r0 = std::max(0, ceilInt((vmin - s.R) / s.cy - 0.5));
    w.r1 = std::min(s.H - 1, floorInt((vmax + s.R) / s.cy - 0.5));
    if (w.empty()) continue;
    p.all.c0 = std::min(p.all.c0, w.c0); p.all.c1 = std::max(p.all.c1, w.c1);
    p.all.r0 = std::min(p.all.r0, w.r0); p.all.r1 = std::max(p.all.r1, w.r1);
  }
  return p;
}

// Steps 1 and 2 for one footprint: `dist` (window w, row-major) = the distance (m) from each cell
// centre to the outline within R (the capsules of every edge), 0 inside (per ring, even-odd
// crossings; the outlines are unioned), infinity elsewhere. `xs` is scratch.
void distanceField(const std::vector<std::vector<P2>>& rings, const Window& w, const Space& s, std::vector<float>& dist,
                   std::vector<double>& xs) {
  const double cx = s.cx, cy = s.cy, R = s.R;
  const std::size_t ww = std::size_t(w.w());
  dist.assign(ww * std::size_t(w.h()), std::numeric_limits<float>::infinity());
  auto widx = [&](int c, int r) { return std::size_t(r - w.r0) * ww + std::size_t(c - w.c0); };
  // 1. capsules of every edge
  for (const auto& ring : rings)
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const P2& a = ring[i];
      const P2& b = ring[(i + 1) % ring.size()];
      const int ra = std::max(w.r0, ceilInt(((std::min(a.v, b.v) - R) / cy - 0.5)));
      const int rb = std::min(w.r1, floorInt(((std::max(a.v, b.v) + R) / cy - 0.5)));
      for (int r = ra; r <= rb; ++r) {
        const double v = (r + 0.5) * cy;
        double ulo, uhi;
        if (!capsuleSpan(a, b, R, v, ulo, uhi)) continue;
        const int ca = std::max(w.c0, ceilInt((ulo / cx - 0.5)));
        const int cb = std::min(w.c1, floorInt((uhi / cx - 0.5)));
        for (int c = ca; c <= cb; ++c) {
          float& d = dist[widx(c, r)];
          d = std::min(d, static_cast<float>(segDistance((c + 0.5) * cx, v, a, b)));
        }
      }
    }
  // 2. inside (per ring, even-odd crossings; the outlines are unioned)
  for (const auto& ring : rings) {
    if (ring.size() < 3) continue;
    for (int r = w.r0; r <= w.r1; ++r) {
      const double v = (r + 0.5) * cy;
      xs.clear();
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const P2& a = ring[i];
        const P2& b = ring[(i + 1) % ring.size()];
        if ((a.v <= v) != (b.v <= v)) xs.push_back(a.u + (v - a.v) / (b.v - a.v) * (b.u - a.u));
      }
      std::sort(xs.begin(), xs.end());
      for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
        const int ca = std::max(w.c0, ceilInt((xs[k] / cx - 0.5)));
        const int cb = std::min(w.c1, ceilInt((xs[k + 1] / cx - 0.5)) - 1);
        for (int c = ca; c <= cb; ++c) dist[widx(c, r)] = 0.0f;
      }
    }
  }
}

// Step 3: the pad height (as the raster will hold it) from the valid original cells inside the
// footprint, else on its pad, by `how`; none when the pad has no valid cell. `vals` is scratch.
std::optional<double> padHeight(const ElevationRaster& raster, const std::vector<float>& dist, const Window& w, const Space& s,
                                PadHeight how, std::vector<double>& vals) {
  const std::size_t ww = std::size_t(w.w());
  for (const double limit : {0.0, s.radius}) {
    vals.clear();
    for (int r = w.r0; r <= w.r1; ++r)
      for (int c = w.c0; c <= w.c1; ++c)
        if (dist[std::size_t(r - w.r0) * ww + std::size_t(c - w.c0)] <= limit) {
          const float z = raster.z[s.cell(c, r)];
          if (!std::isnan(z)) vals.push_back(z);
        }
    if (!vals.empty()) break;
  }
  if (vals.empty()) return std::nullopt;
  double pad = 0;
  switch (how) {
    case PadHeight::Min: pad = *std::min_element(vals.begin(), vals.end()); break;
    case PadHeight::Mean: {
      double sum = 0;
      for (double x : vals) sum += x;
      pad = sum / double(vals.size());
      break;
    }
    case PadHeight::Median: {
      const std::size_t m = vals.size() / 2;
      std::nth_element(vals.begin(), vals.begin() + std::ptrdiff_t(m), vals.end());
      pad = vals[m];
      if (vals.size() % 2 == 0) pad = 0.5 * (pad + *std::max_element(vals.begin(), vals.begin() + std::ptrdiff_t(m)));
      break;
    }
  }
  return static_cast<double>(static_cast<float>(pad));  // what the raster will hold
}

// Step 4: footprint fi (distances `dist` over window w, height `pad`) into the accumulators: the
// cells on its pad it is nearest to become its own (`owner`), the cells in its band add its weight.
void accumulate(const std::vector<float>& dist, const Window& w, int fi, double pad, const Space& s, Accumulators& acc,
                std::vector<int>& owner) {
  const std::size_t ww = std::size_t(w.w());
  for (int r = w.r0; r <= w.r1; ++r)
    for (int c = w.c0; c <= w.c1; ++c) {
      const double d = dist[std::size_t(r - w.r0) * ww + std::size_t(c - w.c0)];
      if (!(d < s.R)) continue;
      const std::size_t ai = acc.at(c, r);
      if (d <= s.radius) {
        if (d < acc.best[ai]) {
          acc.best[ai] = static_cast<float>(d);
          owner[s.cell(c, r)] = fi;
        }
      } else if (s.T > 0) {
        const double sm = smoothstep01((d - s.radius) / s.T);
        if (sm <= 0) continue;
        const double v = (1.0 - sm) / sm;
        acc.sumV[ai] += v;
        acc.sumVP[ai] += v * pad;
        acc.prodS[ai] = static_cast<float>(acc.prodS[ai] * sm);
      }
    }
}

// Final pass over the union window: pad cells set to their owner's height, band cells blended.
void writeCells(const Accumulators& acc, const Space& s, FlattenResult& res) {
  for (int r = acc.all.r0; r <= acc.all.r1; ++r)
    for (int c = acc.all.c0; c <= acc.all.c1; ++c) {
      const std::size_t ci = s.cell(c, r), ai = acc.at(c, r);
      float& z = res.raster.z[ci];
      if (std::isnan(z)) continue;
      if (const int ow = res.owner[ci]; ow >= 0) {
        z = static_cast<float>(res.padHeights[std::size_t(ow)]);
        ++res.padCells;
      } else if (acc.sumV[ai] > 0) {
        const double alpha = 1.0 - double(acc.prodS[ai]);
        const double target = acc.sumVP[ai] / acc.sumV[ai];
        z = static_cast<float>(alpha * target + (1.0 - alpha) * double(z));
        ++res.blendedCells;
      }
    }
}

}  // namespace

double effectivePadRadius(const ElevationRaster& raster, const FlattenOptions& o) {
  const double cx = std::fabs(raster.grid.dx) * o.metresPerUnitX, cy = std::fabs(raster.grid.dy) * o.metresPerUnitY;
  return std::max(o.margin, std::sqrt(cx * cx + cy * cy));
}

FlattenResult flattenUnderFootprints(const ElevationRaster& raster, const std::vector<Footprint>& footprints,
                                     const FlattenOptions& o) {
  checkInputs(raster, o);
  const GridGeometry& g = raster.grid;
  FlattenResult res;
  res.raster = raster;
  res.padHeights.assign(footprints.size(), std::numeric_limits<double>::quiet_NaN());
  res.owner.assign(g.cells(), -1);
  Space s;
  s.W = g.width;
  s.H = g.height;
  if (s.W == 0 || s.H == 0 || g.dx == 0 || g.dy == 0) {
    res.skipped = footprints.size();
    return res;
  }
  s.cx = std::fabs(g.dx) * o.metresPerUnitX;
  s.cy = std::fabs(g.dy) * o.metresPerUnitY;
  s.radius = effectivePadRadius(raster, o);
  s.T = o.transition;
  s.R = s.radius + s.T;

  // Footprints in metric grid space and their windows.
  const Placed placed = place(g, footprints, s);
  for (std::size_t f = 0; f < footprints.size(); ++f)
    if (placed.rings[f].empty() || placed.wins[f].empty()) ++res.skipped;
  if (placed.all.empty()) return res;

  // Per footprint: distances, pad height, accumulation over the union of the windows.
  Accumulators acc(placed.all);
  std::vector<float> dist;
  std::vector<double> xs, vals;
  for (std::size_t f = 0; f < footprints.size(); ++f) {
    const Window& w = placed.wins[f];
    if (placed.rings[f].empty() || w.empty()) continue;
    distanceField(placed.rings[f], w, s, dist, xs);
    const std::optional<double> pad = padHeight(raster, dist, w, s, o.padHeight, vals);
    if (!pad) {
      ++res.skipped;
      continue;
    }
    res.padHeights[f] = *pad;
    accumulate(dist, w, static_cast<int>(f), *pad, s, acc, res.owner);
  }
  writeCells(acc, s, res);
  return res;
}

}  // namespace tg
