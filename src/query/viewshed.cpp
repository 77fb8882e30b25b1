// Viewshed from an observer over the full-resolution terrain (query/terrain_query.hpp), exact:
// every cell's answer is its own sight line's (TerrainSurface::lineOfSight). Issue 13; the
// paper's §1.3 (inter-visibility as a simulation constraint).
//
// Shared horizons with a proven error bound. Rays are traced from the observer along 4 (2K + 1)
// directions (to the points of a square around it, as in the "R2" viewshed algorithms); along a
// ray, each piece of the line between the crossings of the blocks' edges and diagonals lies in
// one triangle, so the running horizon slope
//   H(s) = max over s' <= s of (h(s') - z_eye) / s' - c s'    (c the curvature's drop per m^2)
// is exact at the pieces' ends (bounded within a piece). A cell at distance D from the eye is
// hidden exactly when its sight line has a point more than 1e-6 m under the surface, that is when
// (h(s) - z_eye) / s - c s > T = (z_target - z_eye) / D - c D  (+ 1e-6 / s) somewhere on s < D.
// The cell's own line differs from its nearest ray's by at most |u_cell - u_ray| s sideways at
// distance s (the unit directions u); over valid triangles the surface changes by at most G times
// that, G the steepest gradient of the blocks within one cell of the ray (a max over the 3 x 3
// neighbourhood of each block it crosses, running along it). So the cell's horizon is within
// G |u_cell - u_ray| of the ray's: the cell is certainly visible when the ray's horizon plus that
// bound is below T, certainly hidden when the ray's horizon from 2 cells on minus that bound
// exceeds T by 1.1e-6 / (2 cells), and otherwise (near its horizon, near NoData, past the raster's
// edge) its own line is traced exactly. The answer is therefore every cell's own line's; only the
// undecided cells pay for a traversal.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "query/features.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

namespace {

constexpr double kEarthRadius = 6371000.0;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The ray of a cell at (dx, dy) metres from the eye: side s (the quarter-plane (-45, 45] degrees
// turned by s x 90), k in -K..K the nearest of the directions (1, k / K) in that side's frame.
struct RayIndex {
  int side = 0, k = 0;
};

RayIndex rayOf(double dx, double dy, int K) {
  const double a[4] = {dx, dy, -dx, -dy}, b[4] = {dy, -dx, -dy, dx};
  int side = 0;
  for (; side < 3; ++side)
    if (a[side] > 0 && -a[side] < b[side] && b[side] <= a[side]) break;
  const double m = b[side] / a[side];
  const int k = std::clamp(int(std::ceil(m * K - 0.5)), -K, K);
  return {side, k};
}

// The unit direction of ray (side, k) in map metres.
void rayDirection(int side, int k, int K, double& ex, double& ey) {
  const double m = double(k) / K, n = std::sqrt(1 + m * m);
  const double a = 1 / n, b = m / n;  // in the side's frame; turn back by side x 90 degrees
  switch (side) {
    case 0: ex = a, ey = b; break;
    case 1: ex = -b, ey = a; break;
    case 2: ex = -a, ey = -b; break;
    default: ex = b, ey = -a; break;
  }
}

// One end of a piece along a ray: its distance and the running bounds up to there.
struct Sample {
  double s;         // metres from the eye
  double upper;     // >= the ray's horizon slope over (0, s]
  double lower;     // <= the ray's horizon slope over [s0, s] (s0: 2 cells), -inf before s0
  double gradient;  // >= the surface's gradient near the ray over (0, s]
  // the same with each point's own gradient bound G times the largest offset w: >= the horizon
  // of any line at most w sideways (per metre of distance) over (0, s], and <= it over [s0, s]
  double upperFar, lowerFar;
};

struct Counts {
  std::size_t visible = 0, tested = 0, exact = 0, ends = 0;
};

// The surface's gradient bound (metres per metre) per tile of kTile x kTile blocks, over the box
// of centres [c0, c1] x [r0, r1] grown by kTile + 2 blocks, then the largest of each tile's 3 x 3
// neighbourhood: a point less than kTile cells from a block is under that block's tile's bound.
// +inf where a block has a NoData corner. Every triangle's x slope is one of its block's two row
// differences, its y slope one of its two column differences.
struct Tiles {
  static constexpr int kTile = 4;
  int gc0 = 0, gc1 = -1, gr0 = 0, gr1 = -1, tw = 0, th = 0;  // the blocks covered, the tiles
  std::vector<float> grad;
};

Tiles gradientTiles(const ElevationRaster& ras, double scale, int c0, int c1, int r0, int r1) {
  const int W = ras.grid.width, H = ras.grid.height;
  const double adx = std::fabs(ras.grid.dx), ady = std::fabs(ras.grid.dy);
  constexpr int kTile = Tiles::kTile;
  Tiles out;
  const int gc0 = std::max(0, c0 - kTile - 2), gc1 = std::min(W - 2, c1 + kTile + 2), gr0 = std::max(0, r0 - kTile - 2), gr1 = std::min(H - 2, r1 + kTile + 2);
  out.gc0 = gc0;
  out.gc1 = gc1;
  out.gr0 = gr0;
  out.gr1 = gr1;
  const int tw = (gc1 - gc0) / kTile + 1, th = (gr1 - gr0) / kTile + 1;
  out.tw = tw;
  out.th = th;
  std::vector<float> tileU(std::size_t(tw) * std::size_t(th), 0.f), tileV(tileU.size(), 0.f);
  std::vector<float>& grad = out.grad;
  grad.assign(tileU.size(), 0.f);
  for (int r = gr0; r <= gr1; ++r) {
    const float* row = &ras.z[std::size_t(r) * std::size_t(W)];
    const float* next = row + W;
    float* tu = &tileU[std::size_t((r - gr0) / kTile) * std::size_t(tw)];
    float* tv = &tileV[std::size_t((r - gr0) / kTile) * std::size_t(tw)];
    for (int c = gc0; c <= gc1; ++c) {
      const float za = row[c], zb = row[c + 1], zd = next[c], ze = next[c + 1];
      float gu = std::max(std::fabs(zb - za), std::fabs(ze - zd)), gv = std::max(std::fabs(zd - za), std::fabs(ze - zb));
      if (std::isnan(gu) || std::isnan(gv)) gu = gv = std::numeric_limits<float>::infinity();
      const std::size_t t = std::size_t((c - gc0) / kTile);
      tu[t] = std::max(tu[t], gu);
      tv[t] = std::max(tv[t], gv);
    }
  }
  for (std::size_t t = 0; t < tileU.size(); ++t) {
    const double gu = double(tileU[t]) * scale / adx, gv = double(tileV[t]) * scale / ady;
    tileU[t] = float(std::sqrt(gu * gu + gv * gv) * (1 + 1e-5) + 1e-9);  // float's rounding, upwards
  }
  for (int r = 0; r < th; ++r)
    for (int c = 0; c < tw; ++c) {
      float m = 0;
      for (int j = std::max(0, r - 1); j <= std::min(th - 1, r + 1); ++j)
        for (int i = std::max(0, c - 1); i <= std::min(tw - 1, c + 1); ++i) m = std::max(m, tileU[std::size_t(j) * std::size_t(tw) + std::size_t(i)]);
      grad[std::size_t(r) * std::size_t(tw) + std::size_t(c)] = m;
    }
  return out;
}

// One ray from the eye (centre index u0, v0; height eyeZ), direction (ex, ey), up to `far` metres:
// the samples at the ends of its pieces, cut at the blocks' edges and diagonals.
struct RayTrace {
  const ElevationRaster& ras;
  const Tiles& tiles;
  double scale, u0, v0, eyeZ, curve, s0, maxOff;
  bool eyeAbove;  // the eye is on or above the surface
};

void traceRay(const RayTrace& rt, double ex, double ey, double far, std::vector<Sample>& smp) {
  const GridGeometry& g = rt.ras.grid;
  const ElevationRaster& ras = rt.ras;
  const int W = g.width, H = g.height, gc0 = rt.tiles.gc0, gc1 = rt.tiles.gc1, gr0 = rt.tiles.gr0, gr1 = rt.tiles.gr1, tw = rt.tiles.tw;
  const std::vector<float>& grad = rt.tiles.grad;
  constexpr int kTile = Tiles::kTile;
  const double u0 = rt.u0, v0 = rt.v0, scale = rt.scale, curve = rt.curve, s0 = rt.s0, maxOff = rt.maxOff;
  const struct {
    double z;
  } eye{rt.eyeZ};
  // trace the ray block by block, cutting at the blocks' edges and diagonals
  smp.clear();
  const double du = ex / g.dx, dv = ey / g.dy;  // centre index per metre
  int bc = std::min(int(std::floor(u0)), W - 2), br = std::min(int(std::floor(v0)), H - 2);
  double upper = rt.eyeAbove ? -kInf : kInf, lower = -kInf, upperFar = upper, lowerFar = -kInf, G = 0, sIn = 0;
  const int stepC = du > 0 ? 1 : -1, stepR = dv > 0 ? 1 : -1;
  while (true) {
    if (bc < gc0 || bc > gc1 || br < gr0 || br > gr1) break;
    const double sU = du > 0 ? (bc + 1 - u0) / du : du < 0 ? (bc - u0) / du : kInf;
    const double sV = dv > 0 ? (br + 1 - v0) / dv : dv < 0 ? (br - v0) / dv : kInf;
    const double sOut = std::min({sU, sV, far});
    const double localG = grad[std::size_t((br - gr0) / kTile) * std::size_t(tw) + std::size_t((bc - gc0) / kTile)];
    G = std::max(G, localG);
    if (std::isinf(G)) break;  // NoData near: nothing after it is decided here
    const float za = ras.at(bc, br), zb = ras.at(bc + 1, br), zd = ras.at(bc, br + 1), ze = ras.at(bc + 1, br + 1);
    const bool ae = std::fabs(za - ze) <= std::fabs(zb - zd);  // the diagonal: a-e, else b-d (as the mesher)
    const double A = za * scale, B = zb * scale, D = zd * scale, E = ze * scale;
    const auto add = [&](double s) {
      if (!(s > sIn)) return;
      const double fu = std::clamp(u0 + s * du - bc, 0.0, 1.0), fv = std::clamp(v0 + s * dv - br, 0.0, 1.0);
      const double h = ae ? (fu >= fv ? A + (B - A) * fu + (E - B) * fv : A + (E - D) * fu + (D - A) * fv)
                          : (fu + fv <= 1 ? A + (B - A) * fu + (D - A) * fv : E + (E - D) * (fu - 1) + (E - B) * (fv - 1));
      const double up = (h - eye.z + 1e-9) / s - curve * sIn, low = (h - eye.z - 1e-9) / s - curve * s;
      upper = std::max(upper, up);
      upperFar = std::max(upperFar, up + localG * maxOff);
      if (s >= s0) {
        lower = std::max(lower, low);
        lowerFar = std::max(lowerFar, low - localG * maxOff);
      }
      sIn = s;
      smp.push_back({s, upper, lower, G, upperFar, lowerFar});
    };
    // where the line crosses the block's diagonal: fu - fv = 0 (a-e) or fu + fv - 1 = 0 (b-d)
    const double p0 = ae ? (u0 - bc) - (v0 - br) : (u0 - bc) + (v0 - br) - 1, p1 = ae ? du - dv : du + dv;
    if (p1 != 0) {
      const double sd = -p0 / p1;
      if (sd > sIn && sd < sOut) add(sd);
    }
    add(sOut);
    if (sOut >= far) break;
    if (sU <= sV) bc += stepC;
    if (sV <= sU) br += stepR;
    if (bc < 0 || bc > W - 2 || br < 0 || br > H - 2) break;
  }
}

// The reach (the radius, or the farthest corner of the centres' span from (x, y)) and the box of
// cell centres within it (empty: c0 > c1 or r0 > r1).
void reachBox(const GridGeometry& g, double x, double y, double radius, double& reach, int& c0, int& c1, int& r0, int& r1) {
  reach = radius;
  if (!(reach > 0)) {
    reach = 0;
    for (int c : {0, g.width - 1})
      for (int r : {0, g.height - 1}) reach = std::max(reach, std::hypot(g.cellX(c) - x, g.cellY(r) - y));
  }
  const auto span = [](double p, double d, double o, double rr, int n, int& lo, int& hi) {
    const double a = (p - rr - o) / d - 0.5, b = (p + rr - o) / d - 0.5;
    lo = std::max(0, int(std::floor(std::min(a, b))));
    hi = std::min(n - 1, int(std::ceil(std::max(a, b))));
  };
  span(x, g.dx, g.x0, reach, g.width, c0, c1);
  span(y, g.dy, g.y0, reach, g.height, r0, r1);
}

}  // namespace

Viewshed viewshed(const TerrainSurface& surface, double x, double y, const ViewshedOptions& options) {
  const ElevationRaster& ras = surface.raster();
  const GridGeometry& g = ras.grid;
  const auto ground = surface.height(x, y);
  if (!ground) throw Error("the observer (" + std::to_string(x) + ", " + std::to_string(y) + ") is not over the terrain",
                           "give a point inside the raster's cell centres, over valid data");
  const Point3 eye{x, y, options.eyeBase.value_or(*ground) + options.observerHeight};
  const double scale = ras.verticalUnit > 0 ? ras.verticalUnit : 1.0;
  const double curve = options.sight.curvature ? (1.0 - options.sight.refraction) / (2 * kEarthRadius) : 0.0;
  Viewshed v;
  v.grid = g;
  v.visible.assign(g.cells(), 0);
  const int W = g.width, H = g.height;
  const double adx = std::fabs(g.dx), ady = std::fabs(g.dy), minCell = std::min(adx, ady);

  double reach = 0;
  int c0 = 0, c1 = 0, r0 = 0, r1 = 0;
  reachBox(g, x, y, options.radius, reach, c0, c1, r0, r1);
  if (c0 > c1 || r0 > r1) return v;
  const double reach2 = reach * reach;

  const Tiles tiles = gradientTiles(ras, scale, c0, c1, r0, r1);
  constexpr int kTile = Tiles::kTile;
  const double lateral = kTile * minCell;  // the sideways offset the bound covers
  constexpr double kNear = 8;              // cells of a line's end traced exactly when the bound cannot clear them

  // The rays: a cell is at most D / 2K sideways of its ray's direction times its distance D.
  const int K = std::max(1, int(std::ceil(reach / (2 * minCell))));
  const std::size_t perSide = std::size_t(2 * K + 1), rays = 4 * perSide;
  const double maxOff = 0.5 / K * (1 + 1e-6) + 1e-12;  // |u_cell - u_ray| <= the half angle between rays, <= 1 / 2K
  Counts own;
  const auto exactCell = [&](int c, int r, Counts& n) {
    const float h = ras.at(c, r);
    ++n.tested;
    ++n.exact;
    if (surface.lineOfSight(eye, {g.cellX(c), g.cellY(r), h * scale + options.targetHeight}, options.sight).visible) {
      v.visible[std::size_t(r) * std::size_t(W) + std::size_t(c)] = 255;
      ++n.visible;
    }
  };
  {  // a cell centre right under the eye belongs to no ray
    const int c = int(std::lround((x - g.x0) / g.dx - 0.5)), r = int(std::lround((y - g.y0) / g.dy - 0.5));
    if (c >= 0 && r >= 0 && c < W && r < H && g.cellX(c) == x && g.cellY(r) == y && !std::isnan(ras.at(c, r))) exactCell(c, r, own);
  }

  const double s0 = 2 * minCell;                        // the lower bound counts from 2 cells on
  const double hiddenMargin = 1.1e-6 / s0;              // slope that puts a point 1.1e-6 m under at s0
  const double u0 = (x - g.x0) / g.dx - 0.5, v0 = (y - g.y0) / g.dy - 0.5;  // the eye in centre index space
  std::vector<Counts> counts(rays);
  struct Work {
    std::vector<Sample> samples;
  };
  parallelFor<Work>(rays, options.threads, [&](std::size_t ray, Work& work) {
    Counts& n = counts[ray];
    const int side = int(ray / perSide), k = int(ray % perSide) - K;
    double ex = 0, ey = 0;
    rayDirection(side, k, K, ex, ey);
    const double far = reach + 2 * std::max(adx, ady);  // past the farthest cell of the ray
    std::vector<Sample>& smp = work.samples;
    traceRay({ras, tiles, scale, u0, v0, eye.z, curve, s0, maxOff, eye.z >= *ground}, ex, ey, far, smp);
    // the ray's cells: along its side's major axis outwards, the minor indices around the ray
    // (a superset, each kept only if rayOf gives this ray: every cell is one ray's)
    const bool majorX = side % 2 == 0;
    const double sa = side < 2 ? 1 : -1, sb = side == 0 || side == 3 ? 1 : -1;
    const int m0 = majorX ? c0 : r0, m1 = majorX ? c1 : r1, n0 = majorX ? r0 : c0, n1 = majorX ? r1 : c1;
    const double obsMinor = majorX ? y : x, minorOrigin = majorX ? g.y0 : g.x0, minorStep = majorX ? g.dy : g.dx;
    std::size_t p = 0;
    for (int mi = 0; mi <= m1 - m0; ++mi) {
      const int m = (sa * (majorX ? g.dx : g.dy) > 0) ? m0 + mi : m1 - mi;  // outwards
      const double a = sa * ((majorX ? g.cellX(m) : g.cellY(m)) - (majorX ? x : y));
      if (!(a > 0)) continue;
      if (a > reach) break;
      const double i0 = (obsMinor + sb * a * (k - 0.5) / K - minorOrigin) / minorStep - 0.5;
      const double i1 = (obsMinor + sb * a * (k + 0.5) / K - minorOrigin) / minorStep - 0.5;
      const int lo = std::max(n0, int(std::floor(std::min(i0, i1))) - 1), hi = std::min(n1, int(std::ceil(std::max(i0, i1))) + 1);
      for (int ni = lo; ni <= hi; ++ni) {
        const int c = majorX ? m : ni, r = majorX ? ni : m;
        const double dx = g.cellX(c) - x, dy = g.cellY(r) - y, d2 = dx * dx + dy * dy;
        if (d2 > reach2) continue;
        const RayIndex ri = rayOf(dx, dy, K);
        if (ri.side != side || ri.k != k) continue;
        const float h = ras.at(c, r);
        if (std::isnan(h)) continue;
        const double dist = std::sqrt(d2);
        while (p < smp.size() && smp[p].s < dist) ++p;
        while (p > 0 && smp[p - 1].s >= dist) --p;
        const double lx = dx / dist - ex, ly = dy / dist - ey, off = std::sqrt(lx * lx + ly * ly);  // |u_cell - u_ray|
        if (p == smp.size() || dist * off > lateral || off > maxOff) {
          exactCell(c, r, n);
          continue;
        }
        const double target = (h * scale + options.targetHeight - eye.z) / dist - curve * dist;
        // the cell's horizon is within G off of the ray's, G the largest gradient on the way (or
        // each point's own: under the chord of that convex bound between offsets 0 and maxOff)
        const Sample& sp = smp[p];
        const double bound = sp.gradient * off;
        const double horizon = std::min(sp.upper + bound, sp.upper + (sp.upperFar - sp.upper) * (off / maxOff));
        if (horizon <= target - 1e-12) {
          ++n.tested;
          v.visible[std::size_t(r) * std::size_t(W) + std::size_t(c)] = 255;
          ++n.visible;
          continue;
        }
        std::size_t q = p;  // the last sample short of the cell
        while (q > 0 && smp[q - 1].s >= dist * (1 - 1e-12)) --q;
        if (q > 0 && std::max(smp[q - 1].lower - smp[q - 1].gradient * off, smp[q - 1].lowerFar) - target > hiddenMargin) {
          ++n.tested;
          continue;
        }
        // near its end a line to a low target grazes the surface: clear by the bound up to the
        // farthest sample it can clear (a prefix: the bound only grows along the ray), at most
        // kNear cells short of the cell, then its last part traced exactly
        const auto clears = [&](const Sample& sq) {
          return std::min(sq.upper + sq.gradient * off, sq.upper + (sq.upperFar - sq.upper) * (off / maxOff)) <= target - 1e-12;
        };
        while (q > 0 && !clears(smp[q - 1]) && smp[q - 1].s > dist - kNear * minCell) --q;
        if (q > 0 && clears(smp[q - 1])) {
          ++n.tested;
          ++n.ends;
          if (!surface.blockedAfter(eye, {g.cellX(c), g.cellY(r), h * scale + options.targetHeight}, smp[q - 1].s / dist, options.sight)) {
            v.visible[std::size_t(r) * std::size_t(W) + std::size_t(c)] = 255;
            ++n.visible;
          }
          continue;
        }
        exactCell(c, r, n);
      }
    }
  });
  for (const Counts& n : counts) {
    own.visible += n.visible;
    own.tested += n.tested;
    own.exact += n.exact;
    own.ends += n.ends;
  }
  v.visibleCells = own.visible;
  v.testedCells = own.tested;
  v.exactCells = own.exact;
  v.endCells = own.ends;
  return v;
}

// With the features: the terrain's viewshed (exact, above), then each cell's line against the
// features. A cell whose target is on a roof or road (onTop) has another target than the terrain's
// pass gave it: its own line is traced against both. Any other cell the terrain lets see is cast
// against the features (Embree), hidden when a triangle blocks it. So every cell's answer is
// lineOfSight(terrain, features, eye, target)'s.
Viewshed viewshed(const TerrainSurface& surface, const FeatureScene* features, double x, double y, const ViewshedOptions& options, bool onTop) {
  if (!features) return viewshed(surface, x, y, options);
  ViewshedOptions o = options;
  if (onTop && !o.eyeBase) o.eyeBase = topHeight(surface, features, x, y);
  Viewshed v = viewshed(surface, x, y, o);  // throws when the observer is off the terrain
  const ElevationRaster& ras = surface.raster();
  const GridGeometry& g = ras.grid;
  const double scale = ras.verticalUnit > 0 ? ras.verticalUnit : 1.0;
  const Point3 eye{x, y, o.eyeBase.value_or(*surface.height(x, y)) + o.observerHeight};
  double reach = 0;
  int c0 = 0, c1 = 0, r0 = 0, r1 = 0;
  reachBox(g, x, y, o.radius, reach, c0, c1, r0, r1);
  if (c0 > c1 || r0 > r1) return v;
  const double reach2 = reach * reach;
  struct Row {
    std::size_t roofs = 0, rays = 0, gained = 0, lost = 0;
  };
  std::vector<Row> rows(std::size_t(r1 - r0 + 1));
  parallelFor<NoState>(rows.size(), o.threads, [&](std::size_t k, NoState&) {
    Row& n = rows[k];
    const int r = r0 + int(k);
    for (int c = c0; c <= c1; ++c) {
      const float h = ras.at(c, r);
      const double cx = g.cellX(c), cy = g.cellY(r), dx = cx - x, dy = cy - y;
      if (std::isnan(h) || dx * dx + dy * dy > reach2) continue;
      std::uint8_t& cell = v.visible[std::size_t(r) * std::size_t(g.width) + std::size_t(c)];
      const bool was = cell != 0;
      const auto roof = onTop ? features->top(cx, cy) : std::nullopt;
      bool now = was;
      if (roof && roof->point.z >= h * scale) {
        ++n.roofs;
        now = lineOfSight(surface, features, eye, {cx, cy, roof->point.z + o.targetHeight}, o.sight).sight.visible;
      } else if (was) {
        ++n.rays;
        now = !features->firstHit(eye, {cx, cy, h * scale + o.targetHeight}, o.sight);
      }
      cell = now ? 255 : 0;
      n.gained += !was && now;
      n.lost += was && !now;
    }
  });
  for (const Row& n : rows) {
    v.roofCells += n.roofs;
    v.featureRays += n.rays;
    v.visibleCells = v.visibleCells + n.gained - n.lost;
  }
  return v;
}

}  // namespace tg::query
