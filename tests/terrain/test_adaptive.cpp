// triangulateAdaptive: error-bounded TIN, checked by the independent referee measureMaxError.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/diagnostics.hpp"
#include "terrain/heightfield.hpp"
#include "terrain_fixtures.hpp"

namespace tg {
namespace {

struct Check {
  double err;
  std::size_t uncovered, noData;
};

Check referee(const ElevationRaster& r, const GridPlacement& pl, const Mesh& m) {
  Check c{};
  c.err = measureMaxError(r, pl, m, &c.uncovered, &c.noData);
  return c;
}

void expectCcw(const Mesh& m) {
  const float* p = m.positions.data();
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const std::uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    const double cross = (double(p[3 * b]) - p[3 * a]) * (double(p[3 * c + 1]) - p[3 * a + 1]) -
                         (double(p[3 * b + 1]) - p[3 * a + 1]) * (double(p[3 * c]) - p[3 * a]);
    ASSERT_GT(cross, 0.0) << "triangle " << t / 3;
  }
}

struct Surface {
  const char* name;
  int w, h;
  std::function<double(int, int)> f;
};

std::vector<Surface> surfaces() {
  return {
      {"hills", 201, 157, test::hills},
      {"waves", 150, 131, [](int x, int y) { return 20 * std::sin(x * 0.13) * std::cos(y * 0.07) + 0.3 * x; }},
      {"noise", 64, 61, [](int x, int y) { return 10 * test::hash01(x, y, 5); }},
      // integer-metre terraces (like taunton's dtm.tif): many exact 0.5 m ties
      {"terraces", 120, 100, [](int x, int y) { return std::floor(test::hills(x, y) / 3.0); }},
      {"cliff", 97, 90, [](int x, int y) { return (x + y / 3 > 50 ? 40.0 : 0.0) + 0.05 * x; }},
      // features sitting exactly on the border rows/columns: only border cells are off the plane
      {"border spikes", 80, 70,
       [](int x, int y) { return (x == 0 || y == 0 || x == 79 || y == 69) ? 5 * test::hash01(x, y, 6) : 1.0; }},
  };
}

TEST(Adaptive, MeasuredErrorWithinBoundOnSurfaces) {
  for (const auto& s : surfaces()) {
    const auto r = test::makeRaster(s.w, s.h, s.f);
    GridPlacement pl;
    pl.e0 = 500; pl.de = 2; pl.n0 = 900; pl.dn = -2; pl.zScale = 1.5; pl.zOffset = -20;
    for (const double e : {2.0, 0.5, 0.1, 0.01}) {
      for (const int block : {0, 16}) {
        AdaptiveOptions o;
        o.maxError = e;
        o.blockSize = block;
        AdaptiveStats st;
        const Mesh m = triangulateAdaptive(r, pl, o, &st);
        const Check c = referee(r, pl, m);
        EXPECT_LE(c.err, e + 1e-9) << s.name << " e=" << e << " block=" << block;
        EXPECT_EQ(c.uncovered, 0u) << s.name;
        EXPECT_EQ(c.noData, 0u) << s.name;
        EXPECT_NEAR(st.measuredMaxError, c.err, 1e-9);
        EXPECT_EQ(st.triangles, m.triangleCount());
        EXPECT_LT(m.triangleCount(), 2u * std::size_t(s.w - 1) * std::size_t(s.h - 1) + 1);
        expectCcw(m);
        ASSERT_EQ(m.normals.size(), m.positions.size());
      }
    }
  }
}

TEST(Adaptive, RefinesMoreForTighterBounds) {
  const auto r = test::makeRaster(201, 157, test::hills);
  GridPlacement pl;
  std::size_t prev = 0;
  for (const double e : {4.0, 1.0, 0.25, 0.05}) {
    AdaptiveOptions o;
    o.maxError = e;
    const Mesh m = triangulateAdaptive(r, pl, o);
    EXPECT_GT(m.triangleCount(), prev) << e;
    prev = m.triangleCount();
  }
  // far fewer triangles than the grid at a loose bound
  AdaptiveOptions o;
  o.maxError = 1.0;
  EXPECT_LT(triangulateAdaptive(r, pl, o).triangleCount(), 200u * 156u * 2u / 5u);
}

TEST(Adaptive, VertexHeightsAreRasterHeights) {
  const auto r = test::makeRaster(120, 90, test::hills);
  GridPlacement pl;
  pl.de = 3; pl.dn = -3; pl.zScale = 2;
  AdaptiveOptions o;
  o.maxError = 0.3;
  const Mesh m = triangulateAdaptive(r, pl, o);
  for (std::size_t v = 0; v < m.vertexCount(); ++v) {
    const double col = m.positions[3 * v] / 3.0, row = -m.positions[3 * v + 1] / 3.0;
    ASSERT_NEAR(col, std::round(col), 1e-4);
    ASSERT_NEAR(row, std::round(row), 1e-4);
    EXPECT_NEAR(m.positions[3 * v + 2], 2.0 * r.at(int(std::lround(col)), int(std::lround(row))), 1e-3);
  }
}

TEST(Adaptive, FlatRasterIsTwoTriangles) {
  const auto r = test::makeRaster(100, 80, [](int, int) { return 42.0; });
  GridPlacement pl;
  AdaptiveOptions o;
  o.maxError = 0.01;
  const Mesh m = triangulateAdaptive(r, pl, o);
  EXPECT_EQ(m.triangleCount(), 2u);
  EXPECT_EQ(m.vertexCount(), 4u);
  const Check c = referee(r, pl, m);
  EXPECT_EQ(c.uncovered, 0u);
  EXPECT_LT(c.err, 1e-4);
  // a tilted plane too
  const auto t = test::makeRaster(100, 80, [](int x, int y) { return 0.25 * x - 0.5 * y + 7; });
  EXPECT_EQ(triangulateAdaptive(t, pl, o).triangleCount(), 2u);
}

TEST(Adaptive, NoDataNeverCoveredNorAVertex) {
  auto r = test::makeRaster(150, 140, test::hills);
  // ragged NoData border (like devils_tower), an interior lake, scattered single holes
  for (int y = 0; y < 140; ++y)
    for (int x = 0; x < 150; ++x) {
      const bool edge = (y == 0 && test::hash01(x, 0, 1) < 0.3) || (x == 149 && test::hash01(0, y, 2) < 0.5) ||
                        (y >= 138 && x < 60);
      const bool lake = (x - 70) * (x - 70) + (y - 60) * (y - 60) < 150;
      const bool hole = test::hash01(x, y, 3) < 0.003;
      if (edge || lake || hole) r.z[std::size_t(y) * 150 + std::size_t(x)] = NAN;
    }
  GridPlacement pl;
  const Mesh grid = triangulateGrid(r, pl);
  const Check g = referee(r, pl, grid);
  EXPECT_EQ(g.noData, 0u);
  for (const double e : {1.0, 0.2}) {
    AdaptiveOptions o;
    o.maxError = e;
    const Mesh m = triangulateAdaptive(r, pl, o);
    const Check c = referee(r, pl, m);
    EXPECT_EQ(c.noData, 0u) << e;
    EXPECT_LE(c.err, e + 1e-9);
    // covers exactly the cells the grid mesh covers (cells in no valid 2x2 block stay out)
    EXPECT_EQ(c.uncovered, g.uncovered) << e;
    EXPECT_LT(m.triangleCount(), grid.triangleCount());
    for (std::size_t v = 0; v < m.vertexCount(); ++v) ASSERT_TRUE(std::isfinite(m.positions[3 * v + 2]));
    expectCcw(m);
  }
}

TEST(Adaptive, TriangleBudgetRespected) {
  const auto r = test::makeRaster(201, 157, test::hills);
  GridPlacement pl;
  double prevErr = 1e30;
  for (const std::size_t budget : {50u, 400u, 3000u}) {
    AdaptiveOptions o;
    o.maxTriangles = budget;
    AdaptiveStats st;
    const Mesh m = triangulateAdaptive(r, pl, o, &st);
    EXPECT_LE(m.triangleCount(), budget);
    EXPECT_GT(m.triangleCount(), budget / 2) << "budget poorly used";
    EXPECT_LT(st.measuredMaxError, prevErr);
    prevErr = st.measuredMaxError;
    EXPECT_EQ(referee(r, pl, m).uncovered, 0u);
  }
  // both limits: the error bound wins when it needs fewer triangles
  AdaptiveOptions both;
  both.maxError = 5.0;
  both.maxTriangles = 100000;
  AdaptiveStats st;
  const Mesh m = triangulateAdaptive(r, pl, both, &st);
  EXPECT_LE(st.measuredMaxError, 5.0 + 1e-9);
  EXPECT_LT(m.triangleCount(), 5000u);
}

TEST(Adaptive, Deterministic) {
  const auto r = test::makeRaster(300, 260, test::hills);
  GridPlacement pl;
  AdaptiveOptions o;
  o.maxError = 0.2;
  o.blockSize = 64;
  o.threads = 1;
  const Mesh a = triangulateAdaptive(r, pl, o);
  o.threads = 2;
  const Mesh b = triangulateAdaptive(r, pl, o);
  const Mesh c = triangulateAdaptive(r, pl, o);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(b.indices, c.indices);
  EXPECT_LE(referee(r, pl, a).err, 0.2 + 1e-9);
}

// Blocks are meshed independently: their shared borders must match exactly (no T-junctions,
// no cracks). Every edge used by one triangle only must lie on the raster border.
TEST(Adaptive, CrackFreeAcrossBlocks) {
  const auto r = test::makeRaster(203, 190, test::hills);
  GridPlacement pl;
  for (const int block : {8, 32, 100}) {
    AdaptiveOptions o;
    o.maxError = 0.3;
    o.blockSize = block;
    const Mesh m = triangulateAdaptive(r, pl, o);
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    for (std::size_t t = 0; t < m.indices.size(); t += 3)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = m.indices[t + std::size_t(k)], b = m.indices[t + std::size_t((k + 1) % 3)];
        ++uses[{std::min(a, b), std::max(a, b)}];
      }
    std::size_t open = 0;
    for (const auto& [e, n] : uses) {
      ASSERT_LE(n, 2) << "non-manifold edge";
      if (n == 2) continue;
      ++open;
      const float ax = m.positions[3 * e.first], ay = m.positions[3 * e.first + 1];
      const float bx = m.positions[3 * e.second], by = m.positions[3 * e.second + 1];
      const bool sameBorderLine = (ax == bx && (ax == 0.0f || ax == 202.0f)) || (ay == by && (ay == 0.0f || ay == -189.0f));
      EXPECT_TRUE(sameBorderLine) << "open edge inside the raster (crack) at (" << ax << "," << ay << ")-(" << bx << ","
                                  << by << ") block " << block;
    }
    EXPECT_GT(open, 4u);
    EXPECT_LE(referee(r, pl, m).err, 0.3 + 1e-9);
  }
}

// Rough enough that the automatic 256-cell blocks off the raster sides split down to 64 cells.
double rough(int x, int y) { return test::hills(x, y) + 3 * test::valueNoise(x, y, 6, 9) + 0.4 * test::hash01(x, y, 4); }

// Open edges (used by one triangle) that are not on the raster border.
std::size_t cracks(const Mesh& m, float right, float bottom) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (std::size_t t = 0; t < m.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = m.indices[t + std::size_t(k)], b = m.indices[t + std::size_t((k + 1) % 3)];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  std::size_t bad = 0;
  for (const auto& [e, n] : uses) {
    if (n == 2) continue;
    const float ax = m.positions[3 * e.first], ay = m.positions[3 * e.first + 1];
    const float bx = m.positions[3 * e.second], by = m.positions[3 * e.second + 1];
    const bool onBorder = (ax == bx && (ax == 0.0f || ax == right)) || (ay == by && (ay == 0.0f || ay == bottom));
    if (n > 2 || !onBorder) ++bad;
  }
  return bad;
}

TEST(Adaptive, AutomaticBlocksSplitWhereBusyAndStayCrackFree) {
  const auto r = test::makeRaster(801, 777, rough);
  GridPlacement pl;
  for (const double bound : {0.5, 0.1}) {
    AdaptiveOptions automatic, fixed;
    automatic.maxError = fixed.maxError = bound;
    fixed.blockSize = 256;  // explicit: never split
    const Mesh a = triangulateAdaptive(r, pl, automatic), f = triangulateAdaptive(r, pl, fixed);
    EXPECT_NE(a.indices, f.indices) << "no block was split at " << bound;
    EXPECT_EQ(cracks(a, 800.0f, -776.0f), 0u) << bound;
    const Check c = referee(r, pl, a);
    EXPECT_LE(c.err, bound + 1e-9);
    EXPECT_EQ(c.uncovered, 0u);
    // splitting costs (almost) no triangles
    EXPECT_LE(double(a.triangleCount()), 1.01 * double(f.triangleCount())) << bound;
  }
}

// Two rasters sharing a column (adjacent tiles) meshed apart keep the same vertices on it,
// whatever their interiors (the automatic blocks on a raster's sides are never split).
TEST(Adaptive, AdjacentRastersShareTheirCommonSide) {
  const int w = 1025, h = 700, mid = 512;  // the right raster starts at column 512 of the whole
  // left: a plane (no block busy) but for the shared column; right: busy everywhere
  const auto left = test::makeRaster(mid + 1, h, [](int x, int y) { return x == 512 ? rough(512, y) : 0.01 * x + 0.02 * y; });
  const auto right = test::makeRaster(w - mid, h, [](int x, int y) { return rough(x + 512, y); });
  auto busier = right;  // busier still, the shared column untouched
  for (int y = 1; y < h - 1; ++y)
    for (int x = 1; x < busier.grid.width; ++x) busier.z[std::size_t(y) * std::size_t(busier.grid.width) + std::size_t(x)] += float(2 * test::hash01(x, y, 8));
  GridPlacement pl;
  AdaptiveOptions o;
  o.maxError = 0.1;
  const auto sideRows = [&](const Mesh& m, float col) {
    std::vector<float> rows;
    for (std::size_t v = 0; v < m.vertexCount(); ++v)
      if (m.positions[3 * v] == col) rows.push_back(m.positions[3 * v + 1]);
    std::sort(rows.begin(), rows.end());
    return rows;
  };
  const auto l = sideRows(triangulateAdaptive(left, pl, o), float(mid));
  EXPECT_GT(l.size(), 4u);
  EXPECT_EQ(l, sideRows(triangulateAdaptive(right, pl, o), 0.0f));
  EXPECT_EQ(l, sideRows(triangulateAdaptive(busier, pl, o), 0.0f));
}

TEST(Adaptive, GeneralPlacementStaysCounterClockwise) {
  const auto r = test::makeRaster(60, 50, test::hills);
  GridPlacement pl;
  pl.general = [](int c, int rr) { return std::array<double, 2>{-2.0 * c, 3.0 * rr + 0.01 * c}; };  // mirrored
  AdaptiveOptions o;
  o.maxError = 0.5;
  AdaptiveStats st;
  const Mesh m = triangulateAdaptive(r, pl, o, &st);
  EXPECT_GT(m.triangleCount(), 2u);
  expectCcw(m);
  EXPECT_GT(st.measuredMaxError, 0.0);
  EXPECT_LE(st.measuredMaxError, 0.5 + 1e-9);
}

TEST(Adaptive, RejectsMissingLimits) {
  const auto r = test::makeRaster(10, 10, test::hills);
  GridPlacement pl;
  EXPECT_THROW(triangulateAdaptive(r, pl, AdaptiveOptions{}), Error);
  AdaptiveOptions neg;
  neg.maxError = -1;
  EXPECT_THROW(triangulateAdaptive(r, pl, neg), Error);
}

TEST(Adaptive, TinyRasters) {
  GridPlacement pl;
  AdaptiveOptions o;
  o.maxError = 0.1;
  EXPECT_EQ(triangulateAdaptive(test::makeRaster(1, 1, test::hills), pl, o).triangleCount(), 0u);
  EXPECT_EQ(triangulateAdaptive(test::makeRaster(7, 1, test::hills), pl, o).triangleCount(), 0u);
  const auto r = test::makeRaster(2, 3, test::hills);
  const Mesh m = triangulateAdaptive(r, pl, o);
  EXPECT_LE(referee(r, pl, m).err, 0.1 + 1e-9);
  EXPECT_EQ(referee(r, pl, m).uncovered, 0u);
}

}  // namespace
}  // namespace tg
