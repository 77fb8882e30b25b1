// Line of sight, height and viewshed over the full-resolution terrain (query/terrain_query.hpp).
// Issue 13; the paper's §1.3 (inter-visibility checks as a simulation constraint). The line is
// traversed down a max pyramid of the surface's 2x2 blocks of cell centres ("maximum mipmap"
// height-field ray casting, as in Tevs, Ihrke & Seidel 2008): a group of blocks is skipped when
// the line's lowest point over it lies above the group's highest height; the blocks reached
// are tested exactly, triangle by triangle, in the order the line enters them.
#include "query/terrain_query.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "terrain/grid_block.hpp"

namespace tg::query {

namespace {
constexpr double kEarthRadius = 6371000.0;
constexpr double kBelow = 1e-6;  // metres below the surface that block a line
constexpr float kNone = -std::numeric_limits<float>::infinity();
}  // namespace

// The line from a to b: map position a + t (dx, dy), height (metres, in the frame where the
// surface is not lowered) z(t) = za + dz t + curve t^2 (curve >= 0 is the Earth's drop, moved
// from the surface to the line).
struct TerrainSurface::Line {
  Point3 a, b;
  double dx = 0, dy = 0, dz = 0, curve = 0, length2d = 0;
  // the same line in cell-centre index space: column u(t) = u0 + t du, row v(t) = v0 + t dv
  double u0 = 0, du = 0, v0 = 0, dv = 0;
  double invDu = 0, invDv = 0;  // 1 / du, 1 / dv (0 when du, dv are)
};

TerrainSurface::TerrainSurface(ElevationRaster raster) : raster_(std::move(raster)) {
  const GridGeometry& g = raster_.grid;
  if (g.width < 2 || g.height < 2) throw Error("a terrain query needs at least 2 x 2 cells, not " + std::to_string(g.width) + " x " + std::to_string(g.height));
  scale_ = raster_.verticalUnit > 0 ? raster_.verticalUnit : 1.0;
  int w = g.width - 1, h = g.height - 1;
  std::vector<float> level(std::size_t(w) * std::size_t(h), kNone);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const float z[4] = {raster_.at(c, r), raster_.at(c + 1, r), raster_.at(c, r + 1), raster_.at(c + 1, r + 1)};
      int valid = 0;
      float m = kNone;
      for (float v : z)
        if (!std::isnan(v)) {
          ++valid;
          m = std::max(m, v);
        }
      if (valid >= 3) level[std::size_t(r) * std::size_t(w) + std::size_t(c)] = m;
    }
  max_.push_back(std::move(level));
  levelW_.push_back(w);
  levelH_.push_back(h);
  while (w > 1 || h > 1) {
    const int nw = (w + 1) / 2, nh = (h + 1) / 2;
    const std::vector<float>& below = max_.back();
    std::vector<float> up(std::size_t(nw) * std::size_t(nh), kNone);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        float& m = up[std::size_t(r / 2) * std::size_t(nw) + std::size_t(c / 2)];
        m = std::max(m, below[std::size_t(r) * std::size_t(w) + std::size_t(c)]);
      }
    max_.push_back(std::move(up));
    levelW_.push_back(nw);
    levelH_.push_back(nh);
    w = nw;
    h = nh;
  }
}

std::optional<double> TerrainSurface::height(double x, double y) const {
  const GridGeometry& g = raster_.grid;
  const double u = (x - g.x0) / g.dx - 0.5, v = (y - g.y0) / g.dy - 0.5;  // in cell centres
  if (!(u >= 0 && v >= 0 && u <= g.width - 1 && v <= g.height - 1)) return std::nullopt;
  const int c = std::min(int(u), g.width - 2), r = std::min(int(v), g.height - 2);
  const auto p = plane(c, r, u - c, v - r);
  if (!p) return std::nullopt;
  return p->at(u - c, v - r);
}

std::optional<Plane> TerrainSurface::plane(int c, int r, double fu, double fv) const {
  const float z[4] = {raster_.at(c, r), raster_.at(c + 1, r), raster_.at(c, r + 1), raster_.at(c + 1, r + 1)};
  // corners in block space: a (0,0), b (1,0), d (0,1), e (1,1); barycentric within each triangle
  static constexpr double kU[4] = {0, 1, 0, 1}, kV[4] = {0, 0, 1, 1};
  std::optional<Plane> out;
  terrain_detail::triangulateBlock(z[0], z[1], z[2], z[3], [&](int i, int j, int k) {
    if (out) return;
    const double x1 = kU[j] - kU[i], y1 = kV[j] - kV[i], x2 = kU[k] - kU[i], y2 = kV[k] - kV[i];
    const double det = x1 * y2 - x2 * y1, px = fu - kU[i], py = fv - kV[i];
    const double s = (px * y2 - x2 * py) / det, t = (x1 * py - px * y1) / det;
    if (s < -1e-12 || t < -1e-12 || s + t > 1 + 1e-12) return;
    // z = zi + s (zj - zi) + t (zk - zi), s and t linear in (fu, fv)
    const double dj = (double(z[j]) - z[i]) * scale_, dk = (double(z[k]) - z[i]) * scale_;
    const double su = y2 / det, sv = -x2 / det, tu = -y1 / det, tv = x1 / det;  // ds/dfu, ds/dfv, dt/dfu, dt/dfv
    Plane p;
    p.gu = su * dj + tu * dk;
    p.gv = sv * dj + tv * dk;
    p.z0 = double(z[i]) * scale_;
    p.u0 = kU[i];
    p.v0 = kV[i];
    out = p;
  });
  return out;
}

// Block (c, r): the first t >= t0 where the line goes kBelow under one of its triangles.
bool TerrainSurface::blockHit(const Line& line, int c, int r, double t0, double& tHit, double& zHit) const {
  const GridGeometry& g = raster_.grid;
  const float zc[4] = {raster_.at(c, r), raster_.at(c + 1, r), raster_.at(c, r + 1), raster_.at(c + 1, r + 1)};
  const double px[4] = {g.cellX(c), g.cellX(c + 1), g.cellX(c), g.cellX(c + 1)};
  const double py[4] = {g.cellY(r), g.cellY(r), g.cellY(r + 1), g.cellY(r + 1)};
  bool hit = false;
  double best = std::numeric_limits<double>::infinity(), bestZ = 0;
  terrain_detail::triangulateBlock(zc[0], zc[1], zc[2], zc[3], [&](int i, int j, int k) {
    const int v[3] = {i, j, k};
    const double area = (px[j] - px[i]) * (py[k] - py[i]) - (px[k] - px[i]) * (py[j] - py[i]);
    if (area == 0) return;
    double lo = std::max(t0, 0.0), hi = 1.0;
    for (int e = 0; e < 3; ++e) {  // inside every edge: s(t) = s0 + s1 t has the sign of the area
      const int p = v[e], q = v[(e + 1) % 3];
      const double ex = px[q] - px[p], ey = py[q] - py[p];
      const double s0 = (ex * (line.a.y - py[p]) - ey * (line.a.x - px[p])) * (area > 0 ? 1 : -1);
      const double s1 = (ex * line.dy - ey * line.dx) * (area > 0 ? 1 : -1);
      if (s1 == 0) {
        if (s0 < 0) return;
      } else if (s1 > 0) {
        lo = std::max(lo, -s0 / s1);
      } else {
        hi = std::min(hi, -s0 / s1);
      }
    }
    if (lo > hi || lo >= best) return;
    // the plane's height along the line: pa + pb t (metres)
    const double z0 = zc[i] * scale_, z1 = zc[j] * scale_, z2 = zc[k] * scale_;
    const double ax = px[j] - px[i], ay = py[j] - py[i], bx = px[k] - px[i], by = py[k] - py[i];
    const double gx = ((z1 - z0) * by - (z2 - z0) * ay) / area, gy = ((z2 - z0) * ax - (z1 - z0) * bx) / area;
    const double pa = z0 + gx * (line.a.x - px[i]) + gy * (line.a.y - py[i]), pb = gx * line.dx + gy * line.dy;
    // f(t) = line - plane = c0 + c1 t + c2 t^2; the first t in [lo, hi] with f(t) < -kBelow
    const double c0 = line.a.z - pa + kBelow, c1 = line.dz - pb, c2 = line.curve;
    const auto f = [&](double t) { return c0 + t * (c1 + c2 * t); };
    double t = std::numeric_limits<double>::quiet_NaN();
    if (f(lo) < 0) {
      t = lo;
    } else {
      double tm = hi;  // where f is smallest on [lo, hi] (convex: c2 >= 0)
      if (c2 > 0) tm = std::clamp(-c1 / (2 * c2), lo, hi);
      else if (c1 >= 0) return;
      if (!(f(tm) < 0)) return;
      if (c2 > 0) {
        const double disc = c1 * c1 - 4 * c2 * c0;
        const double root = (-c1 - std::sqrt(std::max(disc, 0.0))) / (2 * c2);
        t = std::clamp(root, lo, tm);
      } else {
        t = std::clamp(-c0 / c1, lo, hi);
      }
    }
    if (t >= 1.0) return;  // the end point itself never blocks
    if (t < best) {
      best = t;
      bestZ = pa + pb * t - line.curve * t * t;  // the surface there, in its own heights
      hit = true;
    }
  });
  if (hit && best < tHit) {
    tHit = best;
    zHit = bestZ;
  }
  return hit;
}

// The node's box of block centres [c0, c1] x [r0, r1] (index space), clipped: false when the line misses it.
bool TerrainSurface::clipNode(const Line& line, int level, int bx, int by, double& lo, double& hi) const {
  const GridGeometry& g = raster_.grid;
  const int span = 1 << level;
  const int c0 = bx * span, r0 = by * span, c1 = std::min(c0 + span, g.width - 1), r1 = std::min(r0 + span, g.height - 1);
  lo = 0;
  hi = 1;
  const auto slab = [&](double p, double d, double s0, double s1) {
    if (d == 0) return p >= s0 && p <= s1;
    double t0 = (s0 - p) / d, t1 = (s1 - p) / d;
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
    return lo <= hi;
  };
  return slab(line.u0, line.du, c0, c1) && slab(line.v0, line.dv, r0, r1);
}

// Node (level, bx, by), which the line crosses over [lo, hi]: the first hit in it, if before
// tHit. Its children are visited in the order the line enters them: the interval is cut where
// the line crosses the node's middle column and middle row (at most three children).
void TerrainSurface::descend(const Line& line, int level, int bx, int by, double lo, double hi, double& tHit, double& zHit) const {
  const float top = max_[std::size_t(level)][std::size_t(by) * std::size_t(levelW_[std::size_t(level)]) + std::size_t(bx)];
  if (top == kNone) return;
  const double lowest = std::min(line.a.z + line.dz * lo, line.a.z + line.dz * hi) + line.curve * lo * lo;
  if (lowest - kBelow > double(top) * scale_ + 1e-9) return;
  if (level == 0) {
    blockHit(line, bx, by, 0.0, tHit, zHit);
    return;
  }
  const int half = 1 << (level - 1);
  const double cm = double(bx * 2 * half + half), rm = double(by * 2 * half + half);  // middle column and row (centre index)
  double cuts[4] = {lo, 0, 0, hi};
  int n = 1;
  if (line.du != 0) {
    const double t = (cm - line.u0) * line.invDu;
    if (t > lo && t < hi) cuts[n++] = t;
  }
  if (line.dv != 0) {
    const double t = (rm - line.v0) * line.invDv;
    if (t > lo && t < hi) cuts[n++] = t;
  }
  if (n == 3 && cuts[2] < cuts[1]) std::swap(cuts[1], cuts[2]);
  cuts[n] = hi;
  const int cw = levelW_[std::size_t(level - 1)], ch = levelH_[std::size_t(level - 1)];
  for (int i = 0; i < n; ++i) {
    const double s0 = cuts[i], s1 = cuts[i + 1];
    if (s0 > tHit) break;  // a later child cannot hold an earlier hit
    const double tm = 0.5 * (s0 + s1);
    const int cx = 2 * bx + (line.u0 + tm * line.du >= cm ? 1 : 0), cy = 2 * by + (line.v0 + tm * line.dv >= rm ? 1 : 0);
    if (cx >= cw || cy >= ch) continue;
    descend(line, level - 1, cx, cy, s0, s1, tHit, zHit);
  }
}

Sight TerrainSurface::answer(const Line& line, bool hit, double t, double z) const {
  Sight s;
  s.length = std::sqrt(line.length2d * line.length2d + (line.b.z - line.a.z) * (line.b.z - line.a.z));
  if (!hit) return s;
  s.visible = false;
  s.fraction = t;
  s.distance = t * line.length2d;
  s.obstruction = {line.a.x + t * line.dx, line.a.y + t * line.dy, z};
  return s;
}

namespace {
template <class LineT>
LineT makeLine(const Point3& from, const Point3& to, const SightOptions& o, const GridGeometry& g) {
  LineT l;
  l.u0 = (from.x - g.x0) / g.dx - 0.5;
  l.v0 = (from.y - g.y0) / g.dy - 0.5;
  l.du = (to.x - from.x) / g.dx;
  l.dv = (to.y - from.y) / g.dy;
  l.invDu = l.du != 0 ? 1.0 / l.du : 0.0;
  l.invDv = l.dv != 0 ? 1.0 / l.dv : 0.0;
  l.a = from;
  l.b = to;
  l.dx = to.x - from.x;
  l.dy = to.y - from.y;
  l.length2d = std::hypot(l.dx, l.dy);
  l.curve = o.curvature ? (1.0 - o.refraction) * l.length2d * l.length2d / (2 * kEarthRadius) : 0.0;
  l.dz = (to.z - from.z) - l.curve;  // the far end keeps its height above the (curved) surface
  return l;
}
}  // namespace

Sight TerrainSurface::lineOfSight(const Point3& from, const Point3& to, const SightOptions& options) const {
  const Line line = makeLine<Line>(from, to, options, raster_.grid);
  double t = std::numeric_limits<double>::infinity(), z = 0;
  const int top = int(max_.size()) - 1;
  double lo = 0, hi = 1;
  if (clipNode(line, top, 0, 0, lo, hi)) descend(line, top, 0, 0, lo, hi, t, z);
  return answer(line, t <= 1.0, t, z);
}

bool TerrainSurface::blockedAfter(const Point3& from, const Point3& to, double t0, const SightOptions& options) const {
  // the blocks that part crosses, in order (and both side blocks where it passes a corner)
  const Line line = makeLine<Line>(from, to, options, raster_.grid);
  const int W = raster_.grid.width - 1, H = raster_.grid.height - 1;  // blocks
  double t = std::numeric_limits<double>::infinity(), z = 0;
  t0 = std::clamp(t0, 0.0, 1.0);
  int c = int(std::floor(line.u0 + t0 * line.du)), r = int(std::floor(line.v0 + t0 * line.dv));
  const int stepC = line.du > 0 ? 1 : -1, stepR = line.dv > 0 ? 1 : -1;
  const auto visit = [&](int bc, int br) {
    if (bc >= 0 && br >= 0 && bc < W && br < H) blockHit(line, bc, br, t0, t, z);
  };
  for (int guard = 0; guard < 4 * (W + H) + 8; ++guard) {
    visit(c, r);
    const double tU = line.du > 0 ? (c + 1 - line.u0) * line.invDu : line.du < 0 ? (c - line.u0) * line.invDu : 2.0;
    const double tV = line.dv > 0 ? (r + 1 - line.v0) * line.invDv : line.dv < 0 ? (r - line.v0) * line.invDv : 2.0;
    const double next = std::min(tU, tV);
    if (next >= 1.0 || t <= 1.0) break;
    if (std::fabs(tU - tV) <= 1e-12) {
      visit(c + stepC, r);
      visit(c, r + stepR);
      c += stepC;
      r += stepR;
    } else if (tU < tV) {
      c += stepC;
    } else {
      r += stepR;
    }
  }
  return t <= 1.0;
}

void TerrainSurface::lineOfSight(std::span<const Point3> from, std::span<const Point3> to, std::span<Sight> out, const SightOptions& options,
                                 int threads) const {
  if (from.size() != to.size() || out.size() != from.size()) throw Error("lineOfSight: from, to and out differ in size");
  constexpr std::size_t kChunk = 1024;
  parallelFor<NoState>((from.size() + kChunk - 1) / kChunk, threads, [&](std::size_t chunk, NoState&) {
    const std::size_t end = std::min(from.size(), (chunk + 1) * kChunk);
    for (std::size_t i = chunk * kChunk; i < end; ++i) out[i] = lineOfSight(from[i], to[i], options);
  });
}

Sight TerrainSurface::lineOfSightBruteForce(const Point3& from, const Point3& to, const SightOptions& options) const {
  const Line line = makeLine<Line>(from, to, options, raster_.grid);
  const GridGeometry& g = raster_.grid;
  double t = std::numeric_limits<double>::infinity(), z = 0;
  // every row of blocks the line crosses, and in it every block over the x range the line has
  // within the row (one block more on each side)
  for (int r = 0; r + 1 < g.height; ++r) {
    const double y0 = std::min(g.cellY(r), g.cellY(r + 1)), y1 = std::max(g.cellY(r), g.cellY(r + 1));
    double lo = 0, hi = 1;
    if (line.dy == 0) {
      if (from.y < y0 || from.y > y1) continue;
    } else {
      double u0 = (y0 - from.y) / line.dy, u1 = (y1 - from.y) / line.dy;
      if (u0 > u1) std::swap(u0, u1);
      lo = std::max(lo, u0);
      hi = std::min(hi, u1);
      if (lo > hi) continue;
    }
    const double xa = from.x + lo * line.dx, xb = from.x + hi * line.dx;
    const double ua = (std::min(xa, xb) - g.x0) / g.dx - 0.5, ub = (std::max(xa, xb) - g.x0) / g.dx - 0.5;
    const int c0 = std::max(0, int(std::floor(std::min(ua, ub))) - 1), c1 = std::min(g.width - 2, int(std::floor(std::max(ua, ub))) + 1);
    for (int c = c0; c <= c1; ++c) blockHit(line, c, r, 0.0, t, z);
  }
  return answer(line, t <= 1.0, t, z);
}

}  // namespace tg::query
