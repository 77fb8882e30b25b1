// Greedy insertion TIN of one block: see tin_block.hpp (Garland & Heckbert 1995, alg. III).
#include "terrain/tin_block.hpp"

#include <algorithm>
#include <cmath>
#include <emmintrin.h>

namespace tg::terrain_detail {

namespace {
inline int nextE(int e) { return e % 3 == 2 ? e - 2 : e + 1; }
inline int prevE(int e) { return e % 3 == 0 ? e + 2 : e - 1; }
inline std::int64_t orient(std::int64_t ax, std::int64_t ay, std::int64_t bx, std::int64_t by, std::int64_t cx,
                           std::int64_t cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}
inline std::int64_t floorDiv(std::int64_t a, std::int64_t b) {  // b > 0
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}
inline std::int64_t ceilDiv(std::int64_t a, std::int64_t b) { return -floorDiv(-a, b); }

// Running max of |plane - height| with its first cell in raster order, two cells a step
// (SSE2 doubles): each lane keeps its own first maximum (strict >), the lanes are merged at the
// end, larger value first, then smaller cell index. Same values, same cell as a scalar scan
// that evaluates z0 + k * dz per cell and keeps the first strict maximum.
struct LaneMax {
  __m128d best = _mm_setzero_pd();
  __m128d idx = _mm_set1_pd(-1.0);  // linear cell index y * stride + x, as a double (exact)
  // cells row[0, n) at linear index i0, plane z0 + k * dz. Reads row[n] when n is odd: the
  // caller guarantees it is inside the raster row (the block's last column is never scanned).
  void row(const float* row, std::int64_t n, double z0, double dz, double i0) {
    const __m128d sign = _mm_set1_pd(-0.0), dzv = _mm_set1_pd(dz), z0v = _mm_set1_pd(z0), two = _mm_set1_pd(2.0);
    __m128d k = _mm_set_pd(1.0, 0.0);
    __m128d id = _mm_add_pd(_mm_set1_pd(i0), k);
    const __m128d nv = _mm_set1_pd(double(n));
    for (std::int64_t j = 0; j < n; j += 2) {
      const __m128d h = _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i_u*>(row + j))));
      const __m128d d = _mm_andnot_pd(sign, _mm_sub_pd(_mm_add_pd(z0v, _mm_mul_pd(k, dzv)), h));
      const __m128d gt = _mm_and_pd(_mm_cmpgt_pd(d, best), _mm_cmplt_pd(k, nv));
      best = _mm_or_pd(_mm_and_pd(gt, d), _mm_andnot_pd(gt, best));
      idx = _mm_or_pd(_mm_and_pd(gt, id), _mm_andnot_pd(gt, idx));
      k = _mm_add_pd(k, two);
      id = _mm_add_pd(id, two);
    }
  }
  [[nodiscard]] double value() const { return std::max(_mm_cvtsd_f64(best), _mm_cvtsd_f64(_mm_unpackhi_pd(best, best))); }
  // the merged maximum and its linear index (-1 when every residual is 0)
  void result(double& v, std::int64_t& i) const {
    const double b0 = _mm_cvtsd_f64(best), b1 = _mm_cvtsd_f64(_mm_unpackhi_pd(best, best));
    const double i0 = _mm_cvtsd_f64(idx), i1 = _mm_cvtsd_f64(_mm_unpackhi_pd(idx, idx));
    const bool second = b1 > b0 || (b1 == b0 && i1 >= 0 && (i0 < 0 || i1 < i0));
    v = second ? b1 : b0;
    i = std::int64_t(second ? i1 : i0);
  }
};

// Exact x-intercepts of one triangle edge, row by row, without a division per row: x(y) =
// xa + (y - ya) * dx / dy kept as quotient and remainder (dy > 0).
struct EdgeWalk {
  std::int64_t q = 0, r = 0, qs = 0, rs = 0, dy = 1;
  void init(std::int64_t xa, std::int64_t ya, std::int64_t xb, std::int64_t yb, std::int64_t y) {
    dy = yb - ya;
    const std::int64_t dx = xb - xa;
    const std::int64_t n = xa * dy + (y - ya) * dx;
    q = floorDiv(n, dy);
    r = n - q * dy;
    qs = floorDiv(dx, dy);
    rs = dx - qs * dy;
  }
  void step() {
    q += qs;
    r += rs;
    if (r >= dy) { ++q; r -= dy; }
  }
  [[nodiscard]] std::int64_t lo() const { return q + (r != 0 ? 1 : 0); }  // ceil
  [[nodiscard]] std::int64_t hi() const { return q; }                     // floor
};

// Calls fn(y, lo, hi) for every row y in [ylo, yhi] of the triangle, with [lo, hi] the cells
// inside it or on its edges, clipped to [xlo, xhi] (rows with no cell are skipped). fn returns
// false to stop.
template <class Fn>
inline void forEachSpan(const std::int64_t* X, const std::int64_t* Y, std::int64_t ylo, std::int64_t yhi,
                        std::int64_t xlo, std::int64_t xhi, Fn&& fn) {
  int i0 = 0, i1 = 1, i2 = 2;  // sort by y
  if (Y[i1] < Y[i0]) std::swap(i0, i1);
  if (Y[i2] < Y[i1]) std::swap(i1, i2);
  if (Y[i1] < Y[i0]) std::swap(i0, i1);
  const std::int64_t xa = X[i0], ya = Y[i0], xb = X[i1], yb = Y[i1], xc = X[i2], yc = Y[i2];
  if (yc == ya) return;  // degenerate
  const std::int64_t y0 = std::max(ylo, ya), y1 = std::min(yhi, yc);
  if (y0 > y1) return;
  EdgeWalk L, S;
  L.init(xa, ya, xc, yc, y0);
  std::int64_t y = y0;
  if (y < yb) {
    S.init(xa, ya, xb, yb, y);
    for (; y < yb && y <= y1; ++y, L.step(), S.step()) {
      const std::int64_t lo = std::max(std::min(L.lo(), S.lo()), xlo), hi = std::min(std::max(L.hi(), S.hi()), xhi);
      if (lo <= hi && !fn(y, lo, hi)) return;
    }
  }
  if (y > y1) return;
  if (yb == yc) {  // flat bottom: the last row runs between the two bottom vertices
    const std::int64_t lo = std::max(std::min(xb, xc), xlo), hi = std::min(std::max(xb, xc), xhi);
    if (lo <= hi) fn(y, lo, hi);
    return;
  }
  S.init(xb, yb, xc, yc, y);
  for (; y <= y1; ++y, L.step(), S.step()) {
    const std::int64_t lo = std::max(std::min(L.lo(), S.lo()), xlo), hi = std::min(std::max(L.hi(), S.hi()), xhi);
    if (lo <= hi && !fn(y, lo, hi)) return;
  }
}
}  // namespace

TinBlock::TinBlock(const float* z, std::size_t stride, int x0, int y0, int x1, int y1, double thr, bool dataFlips)
    : z_(z), stride_(stride), x0_(x0), y0_(y0), x1_(x1), y1_(y1), thr_(thr), dataFlips_(dataFlips) {}

int TinBlock::addPoint(int x, int y) {
  points.push_back(x);
  points.push_back(y);
  return int(points.size() / 2) - 1;
}

int TinBlock::newTri() {
  const int t = int(tris.size() / 3);
  tris.resize(tris.size() + 3, 0);
  opp_.resize(opp_.size() + 3, -1);
  noFlip_.resize(noFlip_.size() + 3, 0);
  cand_.resize(cand_.size() + 2, 0);
  err_.push_back(0.0);
  stamp_.push_back(0);
  queued_.push_back(0);
  pending_.push_back(0);
  return t;
}

void TinBlock::touch(int t) {
  if (stampClock_ == UINT32_MAX) restamp();
  stamp_[std::size_t(t)] = ++stampClock_;  // unique: its queue entry and flip "no"s are stale now
  if (!pending_[std::size_t(t)]) {
    pending_[std::size_t(t)] = 1;
    pendingList_.push_back(t);
  }
}

void TinBlock::setTri(int t, int a, int b, int c, int ab, int bc, int ca) {
  const std::size_t e = 3 * std::size_t(t);
  tris[e] = a; tris[e + 1] = b; tris[e + 2] = c;
  opp_[e] = ab; opp_[e + 1] = bc; opp_[e + 2] = ca;
  if (ab >= 0) opp_[std::size_t(ab)] = int(e);
  if (bc >= 0) opp_[std::size_t(bc)] = int(e + 1);
  if (ca >= 0) opp_[std::size_t(ca)] = int(e + 2);
  if (tracing_) traced_.push_back(t);
  touch(t);
}

// Max |plane - height| over the interior cells of triangle (a, b, c) (point indices) and its
// first cell in raster order (cand = (x, y), or (-1, -1) when no cell has a residual). Stops
// as soon as the max reaches `bound` (then the result is only known to be >= bound). A
// triangle vertex is exact: when the worst cell is one, its residual is rounding noise and the
// error is 0.
double TinBlock::triError(int a, int b, int c, double bound, std::int32_t* cand) {
  const std::int32_t* P = points.data();
  const std::int64_t X[3] = {P[2 * a], P[2 * b], P[2 * c]}, Y[3] = {P[2 * a + 1], P[2 * b + 1], P[2 * c + 1]};
  const double Z[3] = {z_[std::size_t(Y[0]) * stride_ + std::size_t(X[0])], z_[std::size_t(Y[1]) * stride_ + std::size_t(X[1])],
                       z_[std::size_t(Y[2]) * stride_ + std::size_t(X[2])]};
  const double ux = double(X[1] - X[0]), uy = double(Y[1] - Y[0]), uz = Z[1] - Z[0];
  const double vx = double(X[2] - X[0]), vy = double(Y[2] - Y[0]), vz = Z[2] - Z[0];
  const double nz = ux * vy - uy * vx;
  cand[0] = cand[1] = -1;
  if (nz == 0) return 0.0;
  const double dzdx = -(uy * vz - uz * vy) / nz, dzdy = -(uz * vx - ux * vz) / nz;
  LaneMax m;
  std::size_t cells = 0;
  const double S = double(stride_);
  forEachSpan(X, Y, y0_ + 1, y1_ - 1, x0_ + 1, x1_ - 1, [&](std::int64_t y, std::int64_t lo, std::int64_t hi) {
    cells += std::size_t(hi - lo + 1);
    const double zp = Z[0] + dzdx * double(lo - X[0]) + dzdy * double(y - Y[0]);
    m.row(z_ + std::size_t(y) * stride_ + std::size_t(lo), hi - lo + 1, zp, dzdx, double(y) * S + double(lo));
    return !(m.value() >= bound);  // cannot win any more: stop early
  });
  rasterised += cells;
  double best = 0;
  std::int64_t i = -1;
  m.result(best, i);
  if (best >= bound) return best;
  if (i < 0) return 0.0;
  const std::int64_t bx = i % std::int64_t(stride_), by = i / std::int64_t(stride_);
  cand[0] = std::int32_t(bx);
  cand[1] = std::int32_t(by);
  for (int k = 0; k < 3; ++k)
    if (bx == X[k] && by == Y[k]) best = 0.0;
  return best;
}

void TinBlock::scan(int t) {
  const std::size_t e = 3 * std::size_t(t);
  err_[std::size_t(t)] = triError(tris[e], tris[e + 1], tris[e + 2], INFINITY, &cand_[2 * std::size_t(t)]);
}

void TinBlock::flush() {
  for (std::size_t i = 0; i < pendingList_.size(); ++i) {
    const int t = pendingList_[i];
    if (!pending_[std::size_t(t)]) continue;  // already scanned by a flip test
    pending_[std::size_t(t)] = 0;
    scan(t);
    queueLater(t);
  }
  pendingList_.clear();
}

// Flips the diagonal of the quad around halfedge e when that lowers max(error of both
// triangles); returns whether it flipped.
// A "no" is remembered on both halfedges with the stamps of the two triangles (the test
// depends on nothing else), so the edge is not tested again from its other side or in a
// later round until one of them changes.
bool TinBlock::flipImproves(int e) {
  const int f = opp_[std::size_t(e)];
  const std::uint32_t st = stamp_[std::size_t(e / 3)], su = stamp_[std::size_t(f / 3)];
  const std::uint64_t key = e / 3 < f / 3 ? (std::uint64_t(st) << 32 | su) : (std::uint64_t(su) << 32 | st);
  if (noFlip_[std::size_t(e)] == key) return false;
  const auto no = [&] {
    noFlip_[std::size_t(e)] = noFlip_[std::size_t(f)] = key;
    return false;
  };
  const int a = tris[std::size_t(e)], b = tris[std::size_t(nextE(e))], c = tris[std::size_t(prevE(e))];
  const int d = tris[std::size_t(prevE(f))];
  const std::int32_t* P = points.data();
  // the quad must be strictly convex for the flip to be valid
  if (orient(P[2 * c], P[2 * c + 1], P[2 * a], P[2 * a + 1], P[2 * d], P[2 * d + 1]) <= 0) return no();
  if (orient(P[2 * d], P[2 * d + 1], P[2 * b], P[2 * b + 1], P[2 * c], P[2 * c + 1]) <= 0) return no();
  const double now = std::max(err_[std::size_t(e / 3)], err_[std::size_t(f / 3)]);
  if (now <= thr_) return no();  // both fine already: keep Delaunay
  const double bound = now * 0.999;
  // Cheap necessary condition: the current worst cells of both triangles must get better.
  const auto hz = [&](int i) { return double(z_[std::size_t(P[2 * i + 1]) * stride_ + std::size_t(P[2 * i])]); };
  for (const int tt : {e / 3, f / 3}) {
    const std::int64_t qx = cand_[2 * std::size_t(tt)], qy = cand_[2 * std::size_t(tt) + 1];
    if (qx < 0) continue;
    // which new triangle holds q: (c, a, d) is left of c->d... use orientation against c->d
    const bool inFirst = orient(P[2 * c], P[2 * c + 1], P[2 * d], P[2 * d + 1], qx, qy) <= 0;
    const int i0 = inFirst ? c : d, i1 = inFirst ? a : b, i2 = inFirst ? d : c;
    const double x0 = P[2 * i0], y0 = P[2 * i0 + 1];
    const double ux = P[2 * i1] - x0, uy = P[2 * i1 + 1] - y0, vx = P[2 * i2] - x0, vy = P[2 * i2 + 1] - y0;
    const double den = ux * vy - uy * vx;
    if (den == 0) return no();
    const double px = double(qx) - x0, py = double(qy) - y0;
    const double s1 = (px * vy - py * vx) / den, s2 = (ux * py - uy * px) / den;
    const double zq = hz(i0) + s1 * (hz(i1) - hz(i0)) + s2 * (hz(i2) - hz(i0));
    if (std::fabs(zq - double(z_[std::size_t(qy) * stride_ + std::size_t(qx)])) >= bound) return no();
  }
  std::int32_t c0[2], c1[2];
  const double e0 = triError(c, a, d, bound, c0);
  if (e0 >= bound) return no();
  const double e1 = triError(d, b, c, bound, c1);
  if (e1 >= bound) return no();
  // flip, keeping the scan results (no rescan)
  const int t = e / 3, u = f / 3;
  flip(e);
  const double errs[2] = {e0, e1};
  const std::int32_t* cs[2] = {c0, c1};
  const int ts[2] = {t, u};
  for (int k = 0; k < 2; ++k) {
    const auto i = std::size_t(ts[k]);
    pending_[i] = 0;
    err_[i] = errs[k];
    cand_[2 * i] = cs[k][0];
    cand_[2 * i + 1] = cs[k][1];
    queueLater(ts[k]);
  }
  return true;
}

void TinBlock::legalize(int e) {
  const int f = opp_[std::size_t(e)];
  if (f < 0) return;
  const int t = e / 3, u = f / 3;
  const int a = tris[std::size_t(e)], b = tris[std::size_t(nextE(e))], c = tris[std::size_t(prevE(e))];
  const int d = tris[std::size_t(prevE(f))];
  const std::int32_t* P = points.data();
  const std::int64_t ox = P[2 * d], oy = P[2 * d + 1];
  const std::int64_t dx = P[2 * a] - ox, dy = P[2 * a + 1] - oy;
  const std::int64_t ex = P[2 * b] - ox, ey = P[2 * b + 1] - oy;
  const std::int64_t fx = P[2 * c] - ox, fy = P[2 * c + 1] - oy;
  const std::int64_t ap = dx * dx + dy * dy, bp = ex * ex + ey * ey, cp = fx * fx + fy * fy;
  const std::int64_t det = dx * (ey * cp - bp * fy) - dy * (ex * cp - bp * fx) + ap * (ex * fy - ey * fx);
  if (det <= 0) return;  // d not strictly inside the circumcircle of (a, b, c)
  flip(e);
  legalize(3 * t + 1);
  legalize(3 * u);
}

// Replaces triangles (a, b, c) | (b, a, d) around halfedge e = a->b by (c, a, d) | (d, b, c).
void TinBlock::flip(int e) {
  const int f = opp_[std::size_t(e)];
  const int t = e / 3, u = f / 3;
  const int a = tris[std::size_t(e)], b = tris[std::size_t(nextE(e))], c = tris[std::size_t(prevE(e))];
  const int d = tris[std::size_t(prevE(f))];
  const int hca = opp_[std::size_t(prevE(e))], hbc = opp_[std::size_t(nextE(e))];
  const int had = opp_[std::size_t(nextE(f))], hdb = opp_[std::size_t(prevE(f))];
  setTri(t, c, a, d, hca, had, -1);
  setTri(u, d, b, c, hdb, hbc, 3 * t + 2);
}

void TinBlock::splitEdge(int e, int p) {
  const int t = e / 3;
  const int a = tris[std::size_t(e)], b = tris[std::size_t(nextE(e))], c = tris[std::size_t(prevE(e))];
  const int hca = opp_[std::size_t(prevE(e))], hbc = opp_[std::size_t(nextE(e))];
  const int f = opp_[std::size_t(e)];
  if (f < 0) {
    const int t1 = newTri();
    setTri(t, c, a, p, hca, -1, -1);
    setTri(t1, b, c, p, hbc, 3 * t + 2, -1);
    legalize(3 * t);
    legalize(3 * t1);
    return;
  }
  const int u = f / 3;
  const int d = tris[std::size_t(prevE(f))];
  const int had = opp_[std::size_t(nextE(f))], hdb = opp_[std::size_t(prevE(f))];
  const int t1 = newTri(), t3 = newTri();
  setTri(t, c, a, p, hca, -1, -1);           // T0
  setTri(t1, b, c, p, hbc, 3 * t + 2, -1);   // T1
  setTri(u, d, b, p, hdb, 3 * t1 + 2, -1);   // T2
  setTri(t3, a, d, p, had, 3 * u + 2, 3 * t + 1);  // T3
  legalize(3 * t);
  legalize(3 * t1);
  legalize(3 * u);
  legalize(3 * t3);
}

void TinBlock::insert(int t, int x, int y) {
  const std::size_t e = 3 * std::size_t(t);
  const int a = tris[e], b = tris[e + 1], c = tris[e + 2];
  const std::int32_t* P = points.data();
  const int p = addPoint(x, y);
  P = points.data();
  const int vs[3] = {a, b, c};
  for (int k = 0; k < 3; ++k) {
    const int i = vs[k], j = vs[(k + 1) % 3];
    if (orient(P[2 * i], P[2 * i + 1], P[2 * j], P[2 * j + 1], x, y) == 0) {
      splitEdge(int(e) + k, p);
      return;
    }
  }
  const int h0 = opp_[e], h1 = opp_[e + 1], h2 = opp_[e + 2];
  const int t1 = newTri(), t2 = newTri();
  setTri(t, a, b, p, h0, -1, -1);
  setTri(t1, b, c, p, h1, -1, 3 * t + 1);
  setTri(t2, c, a, p, h2, 3 * t + 2, 3 * t1 + 1);
  legalize(3 * t);
  legalize(3 * t1);
  legalize(3 * t2);
}

void TinBlock::run(const std::vector<std::int32_t>& boundary) {
  const int pa = addPoint(x0_, y0_), pb = addPoint(x1_, y0_), pc = addPoint(x1_, y1_), pd = addPoint(x0_, y1_);
  const int t0 = newTri(), t1 = newTri();
  setTri(t0, pa, pb, pc, -1, -1, -1);
  setTri(t1, pa, pc, pd, 3 * t0 + 2, -1, -1);
  // Border points arrive in order along the boundary, so the halfedge holding the next one
  // usually starts at the point just inserted; otherwise (a new side) search all of them.
  int hint = -1;
  for (std::size_t i = 0; i + 1 < boundary.size(); i += 2) {
    const std::int64_t x = boundary[i], y = boundary[i + 1];
    const std::int32_t* P = points.data();
    const auto holds = [&](int h) {
      if (h < 0 || opp_[std::size_t(h)] >= 0) return false;
      const int s = tris[std::size_t(h)], q = tris[std::size_t(nextE(h))];
      const std::int64_t sx = P[2 * s], sy = P[2 * s + 1], qx = P[2 * q], qy = P[2 * q + 1];
      return orient(sx, sy, qx, qy, x, y) == 0 && (x - sx) * (x - qx) + (y - sy) * (y - qy) < 0;
    };
    int found = holds(hint) ? hint : -1;
    for (std::size_t h = 0; h < opp_.size() && found < 0; ++h)
      if (holds(int(h))) found = int(h);
    if (found < 0) continue;  // duplicate or corner: nothing to do
    const int p = addPoint(int(x), int(y));
    traced_.clear();
    tracing_ = true;
    splitEdge(found, p);
    tracing_ = false;
    // every triangle around p was just (re)written, so its outgoing border halfedge is in there
    hint = -1;
    for (std::size_t k = 0; k < traced_.size() && hint < 0; ++k)
      for (int j = 0; j < 3; ++j) {
        const int h = 3 * traced_[k] + j;
        if (tris[std::size_t(h)] == p && opp_[std::size_t(h)] < 0) { hint = h; break; }
      }
  }
  flush();
  queueChanged();
  while (!heap_.empty()) {
    const HeapEntry top = heap_.front();
    std::pop_heap(heap_.begin(), heap_.end(), heapBelow);
    heap_.pop_back();
    const int t = top.t;
    if (top.stamp != stamp_[std::size_t(t)]) continue;  // rewritten since it was queued
    insert(t, cand_[2 * std::size_t(t)], cand_[2 * std::size_t(t) + 1]);
    if (dataFlips_) {
      // Data-dependent pass (Dyn-Levin-Rippa style) over the triangles this insertion changed:
      // flip an edge when that lowers the larger error of its two triangles.
      std::vector<std::int32_t>& changed = changed_;
      std::vector<std::int32_t>& next = next_;
      changed.assign(pendingList_.begin(), pendingList_.end());
      flush();
      for (int round = 0; round < 2 && !changed.empty(); ++round) {
        next.clear();
        for (const int ct : changed) {
          for (int k = 0; k < 3; ++k) {
            const int e = 3 * ct + k, f = opp_[std::size_t(e)];
            if (f < 0) continue;
            if (!flipImproves(e)) continue;  // (flips when it improves)
            next.push_back(e / 3);
            next.push_back(f / 3);
            break;
          }
        }
        changed.swap(next);
      }
      flush();  // drops the list entries of flipped triangles (already scanned)
    } else {
      flush();
    }
    queueChanged();
  }
  opp_.clear();
  cand_.clear();
  err_.clear();
  heap_.clear();
  stamp_.clear();
  queued_.clear();
  noFlip_.clear();
  pending_.clear();
}

// ---- max-heap of (error, triangle) with lazy invalidation: an entry is live while its stamp
// is the triangle's (touch() bumps it), stale entries are dropped when they surface ----
// The stamp clock ran out (2^32 rewrites in one block): fresh stamps for every triangle, the
// live queue entries carried over, the remembered flip "no"s forgotten.
void TinBlock::restamp() {
  std::vector<HeapEntry> live;
  for (const HeapEntry& h : heap_)
    if (h.stamp == stamp_[std::size_t(h.t)]) live.push_back(h);
  stampClock_ = 0;
  for (auto& st : stamp_) st = ++stampClock_;
  for (HeapEntry& h : live) h.stamp = stamp_[std::size_t(h.t)];
  std::fill(queued_.begin(), queued_.end(), 0);
  for (const HeapEntry& h : live) queued_[std::size_t(h.t)] = h.stamp;
  heap_ = std::move(live);
  std::make_heap(heap_.begin(), heap_.end(), heapBelow);
  std::fill(noFlip_.begin(), noFlip_.end(), 0);
}

// Triangles (re)scanned during one insertion and its flips are queued once at its end, in their
// final state: the queue order is a total order on live entries, so when they are pushed does
// not matter, and a triangle rewritten twice in one insertion leaves no stale entry.
void TinBlock::queueChanged() {
  for (const int t : toQueue_) {
    const auto i = std::size_t(t);
    if (queued_[i] == stamp_[i] || !(err_[i] > thr_)) continue;
    queued_[i] = stamp_[i];
    heapPush(t);
  }
  toQueue_.clear();
}

void TinBlock::heapPush(int t) {
  heap_.push_back({err_[std::size_t(t)], t, stamp_[std::size_t(t)]});
  std::push_heap(heap_.begin(), heap_.end(), heapBelow);
}

}  // namespace tg::terrain_detail
