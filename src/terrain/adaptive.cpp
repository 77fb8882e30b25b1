// Error-bounded adaptive TIN of an elevation raster: see heightfield.hpp for the strategy.
// Greedy insertion after Garland & Heckbert, "Fast polygonal approximation of terrains and
// height fields" (CMU-CS-95-181, 1995), run independently per block after the block borders
// are simplified as 1D polylines (Douglas & Peucker 1973).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "terrain/grid_block.hpp"
#include "terrain/heightfield.hpp"
#include "terrain/tin_block.hpp"

namespace tg {

namespace {

using terrain_detail::TinBlock;

struct Leaf {
  int x0, y0, x1, y1;  // point range, inclusive
  bool full;           // every point valid: adaptive; else grid-meshed
};

struct LeafMesh {
  std::vector<std::uint64_t> keys;   // grid point ids (row * width + col) of the local vertices
  std::vector<std::uint32_t> tris;   // local indices, positive grid-space orientation
};

// Douglas-Peucker on the points 0..n of a line, heights height(k): keep(k) for every point kept
// (farther than thr from the chord of the span it splits), until `limit` are kept; how many were.
template <class Height, class Keep>
int douglasPeucker(int n, const Height& height, double thr, int limit, Keep&& keep) {
  int kept = 0;
  std::vector<std::pair<int, int>> stack{{0, n}};
  while (!stack.empty() && kept < limit) {
    const auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const double hi = height(i), hj = height(j), slope = (hj - hi) / double(j - i);
    double best = 0;
    int bk = -1;
    for (int k = i + 1; k < j; ++k) {
      const double d = std::fabs(hi + slope * double(k - i) - height(k));
      if (d > best) { best = d; bk = k; }
    }
    if (best > thr && bk > 0) {
      ++kept;
      keep(bk);
      stack.push_back({i, bk});
      stack.push_back({bk, j});
    }
  }
  return kept;
}

class Planner {
 public:
  // block: side of the top-level blocks; refineThr > 0: NoData-free blocks wider and taller
  // than kMinSplit are split in four where the terrain is busy at that bound (see busy()).
  Planner(const ElevationRaster& r, int block, double refineThr)
      : r_(r), w_(r.grid.width), h_(r.grid.height), block_(block), refineThr_(refineThr) {
    for (float v : r.z) hasNoData_ = hasNoData_ || std::isnan(v);
    if (hasNoData_) {
      // summed-area table of NoData counts over points
      sat_.assign(std::size_t(w_ + 1) * std::size_t(h_ + 1), 0);
      for (int y = 0; y < h_; ++y) {
        std::uint32_t rowSum = 0;
        for (int x = 0; x < w_; ++x) {
          rowSum += std::isnan(r.at(x, y)) ? 1u : 0u;
          sat_[idx(x + 1, y + 1)] = sat_[idx(x + 1, y)] + rowSum;
        }
      }
    }
  }
  std::vector<Leaf> leaves() {
    std::vector<Leaf> out;
    for (int y = 0; y < h_ - 1; y += block_)
      for (int x = 0; x < w_ - 1; x += block_) split(x, y, std::min(x + block_, w_ - 1), std::min(y + block_, h_ - 1), out);
    return out;
  }

 private:
  std::size_t idx(int x, int y) const { return std::size_t(y) * std::size_t(w_ + 1) + std::size_t(x); }
  std::uint32_t noData(int x0, int y0, int x1, int y1) const {  // inclusive point range
    if (!hasNoData_) return 0;
    return sat_[idx(x1 + 1, y1 + 1)] - sat_[idx(x0, y1 + 1)] - sat_[idx(x1 + 1, y0)] + sat_[idx(x0, y0)];
  }
  void split(int x0, int y0, int x1, int y1, std::vector<Leaf>& out) const {
    const std::uint32_t n = noData(x0, y0, x1, y1);
    const std::uint32_t pts = std::uint32_t(x1 - x0 + 1) * std::uint32_t(y1 - y0 + 1);
    if (n == pts) return;  // nothing valid
    // Blocks on the raster's sides are never split: their corners are the only forced points
    // of those sides, so a neighbouring raster (the next tile, meshed on its own) forces the
    // same ones and simplifies the shared side alike.
    const bool inner = x0 > 0 && y0 > 0 && x1 < w_ - 1 && y1 < h_ - 1;
    if (n == 0 && !(refineThr_ > 0 && inner && x1 - x0 > kMinSplit && y1 - y0 > kMinSplit && busy(x0, y0, x1, y1))) {
      out.push_back({x0, y0, x1, y1, true});
      return;
    }
    if (n > 0 && (x1 - x0 <= 8 || y1 - y0 <= 8)) { out.push_back({x0, y0, x1, y1, false}); return; }
    const int xm = (x0 + x1) / 2, ym = (y0 + y1) / 2;
    split(x0, y0, xm, ym, out);
    split(xm, y0, x1, ym, out);
    split(x0, ym, xm, y1, out);
    split(xm, ym, x1, y1, out);
  }
  // Greedy insertion costs about (cells of the block) x (log of its triangle count), and a
  // block's corners and border points are the only vertices it is forced to keep, so small
  // blocks are cheaper and, where the mesh is dense anyway, cost no triangles. A block is busy
  // when the Douglas-Peucker simplification of its two mid-lines at the bound keeps at least
  // kBusyPoints points: the mesh will be dense enough there that 4 sub-blocks cost (almost)
  // no triangles. 16 measured best of 8, 16, 32 on bench_terrain's synthetic and rough DEMs
  // (8: +0.3 % triangles at 0.5 m on the synthetic one; 32: slower, more triangles on rough).
  static constexpr int kMinSplit = 96;    // sub-blocks of > 48 cells: 256 -> 128 -> 64
  static constexpr int kBusyPoints = 16;
  bool busy(int x0, int y0, int x1, int y1) const {
    const int xm = (x0 + x1) / 2, ym = (y0 + y1) / 2;
    const int kept = keptPoints(x0, ym, x1, ym, kBusyPoints);
    return kept >= kBusyPoints || kept + keptPoints(xm, y0, xm, y1, kBusyPoints - kept) >= kBusyPoints;
  }
  // interior points Douglas-Peucker keeps on the line (xa, ya) -> (xb, yb) (horizontal or
  // vertical), counted up to `limit`
  int keptPoints(int xa, int ya, int xb, int yb, int limit) const {
    const int n = std::max(xb - xa, yb - ya);
    const int sx = xb > xa ? 1 : 0, sy = yb > ya ? 1 : 0;
    const auto height = [&](int k) { return double(r_.at(xa + k * sx, ya + k * sy)); };
    return douglasPeucker(n, height, refineThr_, limit, [](int) {});
  }
  const ElevationRaster& r_;
  int w_, h_, block_;
  double refineThr_;
  bool hasNoData_ = false;
  std::vector<std::uint32_t> sat_;
};

// Douglas-Peucker on the points of one line between two kept ends: marks kept points (bit 2).
void simplifyLine(const float* z, std::size_t stride, int xa, int ya, int xb, int yb, double thr,
                  std::vector<std::uint8_t>& flags, std::size_t width) {
  const int n = std::max(std::abs(xb - xa), std::abs(yb - ya));
  if (n < 2) return;
  const int sx = (xb > xa) - (xb < xa), sy = (yb > ya) - (yb < ya);
  const auto height = [&](int k) { return double(z[std::size_t(ya + k * sy) * stride + std::size_t(xa + k * sx)]); };
  douglasPeucker(n, height, thr, std::numeric_limits<int>::max(),
                 [&](int k) { flags[std::size_t(ya + k * sy) * width + std::size_t(xa + k * sx)] |= 2; });
}

struct RunResult {
  std::vector<LeafMesh> meshes;
  std::size_t triangles = 0;
};

RunResult runOnce(const ElevationRaster& r, const std::vector<Leaf>& leaves, double thr, int threads, bool dataFlips,
                  unsigned keepSides) {
  const int w = r.grid.width;
  const std::size_t W = std::size_t(w);
  const float* z = r.z.data();
  // 1. Border vertices. bit 1 = forced (leaf corners, grid-leaf borders), bit 2 = kept.
  std::vector<std::uint8_t> flags(r.z.size(), 0);
  const auto at = [&](int x, int y) -> std::uint8_t& { return flags[std::size_t(y) * W + std::size_t(x)]; };
  for (const Leaf& l : leaves) {
    at(l.x0, l.y0) |= 1; at(l.x1, l.y0) |= 1; at(l.x0, l.y1) |= 1; at(l.x1, l.y1) |= 1;
    if (!l.full) {
      for (int x = l.x0; x <= l.x1; ++x) { at(x, l.y0) |= 1; at(x, l.y1) |= 1; }
      for (int y = l.y0; y <= l.y1; ++y) { at(l.x0, y) |= 1; at(l.x1, y) |= 1; }
    }
  }
  const int h = r.grid.height;
  if (w > 0 && h > 0) {
    if (keepSides & 1u) for (int x = 0; x < w; ++x) at(x, 0) |= 1;
    if (keepSides & 2u) for (int y = 0; y < h; ++y) at(w - 1, y) |= 1;
    if (keepSides & 4u) for (int x = 0; x < w; ++x) at(x, h - 1) |= 1;
    if (keepSides & 8u) for (int y = 0; y < h; ++y) at(0, y) |= 1;
  }
  for (const Leaf& l : leaves) {
    if (!l.full) continue;
    const int cx[4] = {l.x0, l.x1, l.x1, l.x0}, cy[4] = {l.y0, l.y0, l.y1, l.y1};
    for (int s = 0; s < 4; ++s) {
      // walk the side from corner s to corner s+1 and simplify between consecutive forced points
      const int xa = cx[s], ya = cy[s], xb = cx[(s + 1) % 4], yb = cy[(s + 1) % 4];
      const int n = std::max(std::abs(xb - xa), std::abs(yb - ya));
      const int sx = (xb > xa) - (xb < xa), sy = (yb > ya) - (yb < ya);
      int last = 0;
      for (int k = 1; k <= n; ++k) {
        if (at(xa + k * sx, ya + k * sy) & 1) {
          // segments are simplified in a canonical direction so both neighbours agree
          int ax = xa + last * sx, ay = ya + last * sy, bx = xa + k * sx, by = ya + k * sy;
          if (bx < ax || by < ay) { std::swap(ax, bx); std::swap(ay, by); }
          simplifyLine(z, W, ax, ay, bx, by, thr, flags, W);
          last = k;
        }
      }
    }
  }
  // 2. Leaves, in parallel (each result lands in its own slot: deterministic).
  RunResult res;
  res.meshes.resize(leaves.size());
  parallelFor<NoState>(leaves.size(), threads <= 1 ? 1 : threads, [&](std::size_t i, NoState&) {
    const Leaf& l = leaves[i];
    LeafMesh& m = res.meshes[i];
    if (l.full) {
      std::vector<std::int32_t> border;
      const auto addSide = [&](int xa, int ya, int xb, int yb) {
        const int n = std::max(std::abs(xb - xa), std::abs(yb - ya));
        const int sx = (xb > xa) - (xb < xa), sy = (yb > ya) - (yb < ya);
        for (int k = 1; k < n; ++k)
          if (flags[std::size_t(ya + k * sy) * W + std::size_t(xa + k * sx)] & 3) {
            border.push_back(xa + k * sx);
            border.push_back(ya + k * sy);
          }
      };
      addSide(l.x0, l.y0, l.x1, l.y0);
      addSide(l.x1, l.y0, l.x1, l.y1);
      addSide(l.x1, l.y1, l.x0, l.y1);
      addSide(l.x0, l.y1, l.x0, l.y0);
      TinBlock tin(z, W, l.x0, l.y0, l.x1, l.y1, thr, dataFlips);
      tin.run(border);
      m.keys.resize(tin.points.size() / 2);
      for (std::size_t p = 0; p < m.keys.size(); ++p)
        m.keys[p] = std::uint64_t(tin.points[2 * p + 1]) * W + std::uint64_t(tin.points[2 * p]);
      m.tris.assign(tin.tris.begin(), tin.tris.end());
    } else {
      // grid-meshed leaf (holds NoData): every valid point, flattest diagonals
      const int lw = l.x1 - l.x0 + 1, lh = l.y1 - l.y0 + 1;
      std::vector<std::uint32_t> local(std::size_t(lw) * std::size_t(lh), UINT32_MAX);
      for (int y = l.y0; y <= l.y1; ++y)
        for (int x = l.x0; x <= l.x1; ++x)
          if (!std::isnan(z[std::size_t(y) * W + std::size_t(x)])) {
            local[std::size_t(y - l.y0) * std::size_t(lw) + std::size_t(x - l.x0)] = std::uint32_t(m.keys.size());
            m.keys.push_back(std::uint64_t(y) * W + std::uint64_t(x));
          }
      for (int y = l.y0; y < l.y1; ++y)
        for (int x = l.x0; x < l.x1; ++x) {
          const std::size_t o = std::size_t(y - l.y0) * std::size_t(lw) + std::size_t(x - l.x0);
          const std::uint32_t ids[4] = {local[o], local[o + 1], local[o + std::size_t(lw)], local[o + std::size_t(lw) + 1]};
          const float* z0 = z + std::size_t(y) * W + std::size_t(x);
          // triangulateBlock emits negative grid orientation: store (i, k, j)
          terrain_detail::triangulateBlock(z0[0], z0[1], z0[W], z0[W + 1], [&](int a, int b, int c) {
            m.tris.push_back(ids[a]);
            m.tris.push_back(ids[c]);
            m.tris.push_back(ids[b]);
          });
        }
    }
  });
  for (const auto& m : res.meshes) res.triangles += m.tris.size() / 3;
  return res;
}

Mesh assemble(const ElevationRaster& r, const GridPlacement& pl, const RunResult& res, std::vector<std::uint64_t>* keys) {
  const std::size_t W = std::size_t(r.grid.width);
  std::vector<std::uint64_t> all;
  std::size_t n = 0;
  for (const auto& m : res.meshes) n += m.keys.size();
  all.reserve(n);
  for (const auto& m : res.meshes) all.insert(all.end(), m.keys.begin(), m.keys.end());
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  if (all.size() > std::size_t(UINT32_MAX)) throw Error("triangulateAdaptive: more vertices than 32-bit indices allow");
  Mesh mesh;
  mesh.name = "terrain";
  mesh.positions.resize(3 * all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    const int col = int(all[i] % W), row = int(all[i] / W);
    float* p = mesh.positions.data() + 3 * i;
    if (pl.general) {
      const auto en = pl.general(col, row);
      p[0] = float(en[0]);
      p[1] = float(en[1]);
    } else {
      p[0] = float(pl.e0 + col * pl.de);
      p[1] = float(pl.n0 + row * pl.dn);
    }
    p[2] = float(double(r.z[all[i]]) * pl.zScale + pl.zOffset);
  }
  // positive grid orientation maps to CCW in (east, north) when de * dn > 0
  const bool flip = !pl.general && pl.de * pl.dn < 0;
  mesh.indices.reserve(3 * res.triangles);
  std::vector<std::uint32_t> map;
  for (const auto& m : res.meshes) {
    map.resize(m.keys.size());
    for (std::size_t i = 0; i < m.keys.size(); ++i)
      map[i] = std::uint32_t(std::lower_bound(all.begin(), all.end(), m.keys[i]) - all.begin());
    for (std::size_t t = 0; t + 2 < m.tris.size(); t += 3) {
      mesh.indices.push_back(map[m.tris[t]]);
      mesh.indices.push_back(map[m.tris[t + (flip ? 2 : 1)]]);
      mesh.indices.push_back(map[m.tris[t + (flip ? 1 : 2)]]);
    }
  }
  if (pl.general) {
    orientUp(mesh);
  }
  computeNormals(mesh);
  if (keys) *keys = std::move(all);
  return mesh;
}

}  // namespace

Mesh triangulateAdaptive(const ElevationRaster& raster, const GridPlacement& placement, const AdaptiveOptions& options,
                         AdaptiveStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const int w = raster.grid.width, h = raster.grid.height;
  if (w < 0 || h < 0 || raster.z.size() != raster.grid.cells())
    throw Error("triangulateAdaptive: raster has " + std::to_string(raster.z.size()) + " samples for a " +
                    std::to_string(w) + "x" + std::to_string(h) + " grid",
                "the raster must hold width*height heights");
  if (!(options.maxError > 0) && options.maxTriangles == 0)
    throw Error("adaptive terrain: neither maxError nor maxTriangles is set",
                "give maxError > 0 (metres) and/or maxTriangles > 0");
  if (options.maxError < 0 || !std::isfinite(options.maxError))
    throw Error("adaptive terrain: maxError " + std::to_string(options.maxError) + " is invalid", "use a value >= 0 metres");
  if (placement.zScale == 0) throw Error("adaptive terrain: zScale is 0", "use a non-zero vertical scale");
  if (w >= (1 << 30) || h >= (1 << 30)) throw Error("adaptive terrain: raster too large");

  // Error bound in height units, less the largest float rounding of an output height (exact:
  // the referee interpolates the float heights, so no cell can move by more than that), plus a
  // 1e-9 m tolerance so that exact ties (e.g. 0.5 m between integer-metre terraces) are
  // accepted instead of refined: measured errors stay <= maxError + 1e-9 m.
  double zAbsMax = 0, zMin = INFINITY, zMax = -INFINITY, maxRound = 0;
  for (float v : raster.z)
    if (!std::isnan(v)) {
      const double placed = double(v) * placement.zScale + placement.zOffset;
      zAbsMax = std::max(zAbsMax, std::fabs(placed));
      maxRound = std::max(maxRound, std::fabs(double(float(placed)) - placed));
      zMin = std::min(zMin, double(v));
      zMax = std::max(zMax, double(v));
    }
  const double scale = std::fabs(placement.zScale);
  const double margin = maxRound - 1e-9;
  const double range = zMax >= zMin ? zMax - zMin : 0.0;
  const double minThr = std::max(1e-7 * (zAbsMax / scale), 1e-9);

  int block = options.blockSize > 0 ? options.blockSize : 256;
  if (options.maxTriangles > 0) {
    // keep the number of blocks well under the budget (each block costs >= 2 triangles)
    const double cells = double(w) * double(h);
    const double minBlock = std::sqrt(cells * 16.0 / double(options.maxTriangles));
    block = std::max(block, int(std::ceil(minBlock)));
  }
  block = std::max(block, 2);
  int threads = options.threads > 0 ? options.threads : int(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, 64);

  // automatic blocks: 256 cells, those off the raster sides split down to 64 where the terrain is busy at the bound
  const double refineThr = options.blockSize > 0 || options.maxTriangles > 0 || !(options.maxError > 0) ? 0.0 : std::max((options.maxError - margin) / scale, minThr);
  const std::vector<Leaf> leaves = Planner(raster, block, refineThr).leaves();
  RunResult res;
  if (options.maxError > 0) {
    const double thr = std::max((options.maxError - margin) / scale, minThr);
    res = runOnce(raster, leaves, thr, threads, options.dataFlips, options.keepSides);
  }
  if (options.maxTriangles > 0 && (options.maxError <= 0 || res.triangles > options.maxTriangles)) {
    // Bisect the bound (log scale) for the finest mesh within the budget.
    double lo = options.maxError > 0 ? std::max((options.maxError - margin) / scale, minThr) : minThr;
    double hi = std::max(range, minThr) * 1.01;
    RunResult best = runOnce(raster, leaves, hi, threads, options.dataFlips, options.keepSides);
    if (best.triangles <= options.maxTriangles) {
      for (int it = 0; it < 14 && hi / lo > 1.02; ++it) {
        const double mid = std::sqrt(lo * hi);
        RunResult r = runOnce(raster, leaves, mid, threads, options.dataFlips, options.keepSides);
        if (r.triangles <= options.maxTriangles) {
          hi = mid;
          best = std::move(r);
        } else {
          lo = mid;
        }
      }
    }
    res = std::move(best);
  }
  std::vector<std::uint64_t> keys;
  Mesh mesh = assemble(raster, placement, res, placement.general ? &keys : nullptr);
  const auto t1 = std::chrono::steady_clock::now();
  if (stats) {
    stats->triangles = mesh.triangleCount();
    stats->vertices = mesh.vertexCount();
    stats->seconds = std::chrono::duration<double>(t1 - t0).count();
    if (!placement.general) {
      stats->measuredMaxError = measureMaxError(raster, placement, mesh);
    } else {
      // Geographic placements: measure the same triangles in grid space (col, -row).
      GridPlacement gridSpace;
      gridSpace.zScale = placement.zScale;
      gridSpace.zOffset = placement.zOffset;
      Mesh flat;
      flat.positions.resize(mesh.positions.size());
      const std::size_t W = std::size_t(raster.grid.width);
      for (std::size_t i = 0; i < keys.size(); ++i) {
        flat.positions[3 * i] = float(keys[i] % W);
        flat.positions[3 * i + 1] = -float(keys[i] / W);
        flat.positions[3 * i + 2] = mesh.positions[3 * i + 2];
      }
      flat.indices = mesh.indices;
      stats->measuredMaxError = measureMaxError(raster, gridSpace, flat);
    }
  }
  return mesh;
}

}  // namespace tg
