#pragma once
// Greedy-insertion TIN of one rectangular block of a height grid (Garland & Heckbert 1995,
// "Fast polygonal approximation of terrains and height fields", algorithm III: greedy insertion
// with a priority queue keyed by each triangle's worst cell, Delaunay legalisation), with a
// fixed boundary: the block's border vertices are given (simplified beforehand as 1D polylines
// so that neighbouring blocks share them exactly) and only interior cells are ever inserted.
// Optional data-dependent flips (Dyn, Levin & Rippa 1990): after Delaunay legalisation an edge
// is flipped when that lowers the larger max-error of its two triangles.
// Cost (bench_terrain, README): only the triangles an insertion rewrites are rescanned (G&H's
// incremental update), each by one exact integer scanline pass whose max and first worst cell
// are kept per SIMD lane; the queue invalidates lazily (stamped entries, pushed once per
// insertion); a flip test's "no" is remembered per edge until one of its triangles changes.
// Results depend only on the block and the bound (ties go to the first cell in raster order and
// to the lower triangle index).
#include <cstdint>
#include <vector>

namespace tg::terrain_detail {

class TinBlock {
 public:
  // z: the raster (row-major, `stride` floats a row), block = points [x0, x1] x [y0, y1]
  // (all valid). thr: error bound in height units for interior cells.
  TinBlock(const float* z, std::size_t stride, int x0, int y0, int x1, int y1, double thr, bool dataFlips);
  // boundary: border points other than the 4 corners, as (x, y) pairs.
  void run(const std::vector<std::int32_t>& boundary);

  // Results: points (x, y pairs, grid coordinates) and triangles (point indices), each with a
  // positive orientation (bx-ax)(cy-ay) - (by-ay)(cx-ax) > 0 in grid space (row down).
  std::vector<std::int32_t> points;
  std::vector<std::int32_t> tris;
  std::size_t rasterised = 0;  // cells visited by the error scans (for benchmarking)

 private:
  int addPoint(int x, int y);
  void setTri(int t, int a, int b, int c, int ab, int bc, int ca);
  int newTri();
  void touch(int t);
  void flush();
  void scan(int t);
  void legalize(int e);
  void flip(int e);
  void insert(int t, int x, int y);
  void splitEdge(int e, int p);
  bool flipImproves(int e);
  double triError(int a, int b, int c, double bound, std::int32_t* cand);

  struct HeapEntry {
    double err;
    std::int32_t t;
    std::uint32_t stamp;
  };
  // priority order: larger error first, then the lower triangle index (deterministic ties)
  static bool heapBelow(const HeapEntry& a, const HeapEntry& b) { return a.err < b.err || (a.err == b.err && a.t > b.t); }
  void heapPush(int t);
  void queueLater(int t) { toQueue_.push_back(t); }
  void queueChanged();
  void restamp();

  const float* z_;
  std::size_t stride_;
  int x0_, y0_, x1_, y1_;
  double thr_;
  bool dataFlips_;
  std::vector<std::int32_t> opp_;
  std::vector<std::int32_t> cand_;   // per triangle: candidate point (x, y)
  std::vector<double> err_;          // per triangle: error at the candidate (0 = done)
  std::vector<std::uint32_t> stamp_;   // per triangle: a new value of stampClock_ whenever it is rewritten
  std::uint32_t stampClock_ = 0;
  std::vector<std::uint32_t> queued_;  // per triangle: the stamp it was last queued with
  std::vector<std::int32_t> toQueue_;  // scanned during the current insertion
  std::vector<std::uint64_t> noFlip_;  // per halfedge: the two triangles' stamps when a flip test said no
  std::vector<std::uint8_t> pending_;
  std::vector<HeapEntry> heap_;
  std::vector<std::int32_t> pendingList_;
  bool tracing_ = false;               // record the triangles setTri writes (border phase)
  std::vector<std::int32_t> traced_;
  std::vector<std::int32_t> changed_, next_;  // flip pass work lists
};

}  // namespace tg::terrain_detail
