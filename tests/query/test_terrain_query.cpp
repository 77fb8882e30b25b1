// Terrain queries (src/query, issue 13): the surface is the grid mesher's, line of sight agrees
// with a brute-force reference on random pairs (synthetic region and taunton), viewsheds agree
// with gdal_viewshed where its approximation allows and with per-cell sight lines everywhere.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "../io/io_test_helpers.hpp"
#include "io/writers.hpp"
#include "query/terrain_query.hpp"
#include "synth/region.hpp"
#include "terrain/heightfield.hpp"

namespace tg::test {
namespace {

using query::Point3;
using query::Sight;
using query::TerrainSurface;

// The synthetic region's DEM, n x n cells of 1 m from its south-west corner (computed, not read).
ElevationRaster synthetic(int n) { return regionDem({}, n, n); }

struct Agreement {
  int visible = 0, blocked = 0, disagree = 0, farObstruction = 0;
};

// `pairs` random sight lines between points 0..30 m above the surface, up to `maxLength` m
// long, against the brute-force reference; with curvature on every second line.
Agreement compareWithBruteForce(const TerrainSurface& s, int pairs, double maxLength, unsigned seed) {
  const GridGeometry& g = s.raster().grid;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(g.cellX(0), g.cellX(g.width - 1)), uy(g.cellY(g.height - 1), g.cellY(0)), uh(0.0, 30.0),
      ul(1.0, maxLength), ua(0, 2 * std::numbers::pi);
  Agreement a;
  int made = 0;
  std::vector<Point3> from, to;
  std::vector<query::SightOptions> opts;
  while (made < pairs) {
    const double x = ux(rng), y = uy(rng), len = ul(rng), ang = ua(rng);
    const double x2 = x + len * std::cos(ang), y2 = y + len * std::sin(ang);
    const auto h1 = s.height(x, y), h2 = s.height(x2, y2);
    if (!h1 || !h2) continue;
    query::SightOptions o;
    o.curvature = made % 2 == 1;
    const Point3 p{x, y, *h1 + uh(rng)}, q{x2, y2, *h2 + uh(rng) * (made % 3 == 0 ? 0.0 : 1.0)};
    const Sight fast = s.lineOfSight(p, q, o), ref = s.lineOfSightBruteForce(p, q, o);
    if (fast.visible != ref.visible) ++a.disagree;
    else if (!fast.visible && std::fabs(fast.distance - ref.distance) > 1e-3) ++a.farObstruction;
    (ref.visible ? a.visible : a.blocked)++;
    ++made;
  }
  return a;
}

TEST(Query, HeightIsTheGridMeshersSurface) {
  ElevationRaster r = synthetic(120);
  r.z[std::size_t(50) * 120 + 60] = std::numeric_limits<float>::quiet_NaN();  // a NoData cell
  const TerrainSurface s(r);
  // at the cell centres: the raster's values
  for (int row = 0; row < 120; row += 7)
    for (int c = 0; c < 120; c += 5)
      if (r.valid(c, row)) {
        ASSERT_EQ(*s.height(r.grid.cellX(c), r.grid.cellY(row)), double(r.at(c, row)));
      }
  EXPECT_FALSE(s.height(r.grid.cellX(60), r.grid.cellY(50))) << "no surface at a NoData centre";
  EXPECT_FALSE(s.height(r.grid.x0 + 0.2, r.grid.cellY(10))) << "outside the centres' span";
  // between them: the height of the grid mesher's triangle under the point
  GridPlacement place;
  place.e0 = 0;
  place.n0 = 0;
  place.de = 1;
  place.dn = -1;
  const Mesh m = triangulateGrid(r, place);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 119.0);
  int compared = 0;
  for (int k = 0; k < 400; ++k) {
    const double col = u(rng), row = u(rng);
    const auto h = s.height(r.grid.cellX(col), r.grid.cellY(row));
    bool found = false;
    for (std::size_t t = 0; t < m.indices.size() && !found; t += 3) {
      const float* a = &m.positions[3 * m.indices[t]];
      const float* b = &m.positions[3 * m.indices[t + 1]];
      const float* c = &m.positions[3 * m.indices[t + 2]];
      const double px = col, py = -row;
      const double det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
      const double l1 = ((px - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (py - a[1])) / det;
      const double l2 = ((b[0] - a[0]) * (py - a[1]) - (px - a[0]) * (b[1] - a[1])) / det;
      if (l1 < -1e-9 || l2 < -1e-9 || l1 + l2 > 1 + 1e-9) continue;
      found = true;
      ASSERT_TRUE(h) << col << " " << row;
      EXPECT_NEAR(*h, a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2]), 1e-4) << col << " " << row;
      ++compared;
    }
    if (!found) {
      EXPECT_FALSE(h) << "a height where the mesh has no triangle: " << col << " " << row;
    }
  }
  EXPECT_GT(compared, 390);
}

TEST(Query, LineOfSightAgreesWithBruteForceOnTheSyntheticRegion) {
  const TerrainSurface s(synthetic(1024));
  const Agreement a = compareWithBruteForce(s, 10000, 1000.0, 11);
  EXPECT_EQ(a.disagree, 0);
  EXPECT_EQ(a.farObstruction, 0) << "the first obstruction is the reference's (within 1 mm)";
  EXPECT_GT(a.visible, 1000) << "both answers are common among the pairs";
  EXPECT_GT(a.blocked, 1000);
}

TEST(Query, LineOfSightAgreesWithBruteForceOnTaunton) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  auto r = as<ElevationRaster>(acquire(acquisition("t", "dem"), localSource("t", dtm)));
  ASSERT_TRUE(r);
  const TerrainSurface s(*r);
  const Agreement a = compareWithBruteForce(s, 10000, 1500.0, 12);
  EXPECT_EQ(a.disagree, 0);
  EXPECT_EQ(a.farObstruction, 0);
  EXPECT_GT(a.visible, 1000);
  EXPECT_GT(a.blocked, 1000);
}

TEST(Query, LineOfSightFindsAWallAndCurvatureHidesFarLowTargets) {
  // flat ground at 0 with a 10 m wall across x = 50 m
  ElevationRaster r;
  r.grid.width = 200;
  r.grid.height = 20;
  r.grid.x0 = 0;
  r.grid.y0 = 20;
  r.z.assign(r.grid.cells(), 0.0f);
  for (int row = 0; row < 20; ++row) r.z[std::size_t(row) * 200 + 50] = 10.0f;
  const TerrainSurface s(r);
  const Sight low = s.lineOfSight({10.5, 10.5, 2}, {150.5, 10.5, 2});
  ASSERT_FALSE(low.visible);
  // the line at 2 m meets the wall's slope that rises from x = 49.5 to 50.5 at x = 49.7
  EXPECT_NEAR(low.obstruction.x, 49.7, 1e-6);  // (where the line is 1e-6 m under the surface)
  EXPECT_NEAR(low.obstruction.z, 2.0, 1e-5);
  EXPECT_NEAR(low.distance, 39.2, 1e-6);
  EXPECT_TRUE(s.lineOfSight({10.5, 10.5, 12}, {150.5, 10.5, 12}).visible) << "over the wall";
  EXPECT_TRUE(s.lineOfSight({10.5, 10.5, 0}, {40.5, 10.5, 0}).visible) << "along the flat ground, touching it";
  EXPECT_FALSE(s.lineOfSight({10.5, 10.5, -0.01}, {40.5, 10.5, 0}).visible) << "from under the ground";

  // 42 km of flat ground at 0 m with 2 km cells: eyes 20 m up 38 km apart see each other on a
  // flat Earth, not with curvature: the line's middle sinks by (1-k) L^2 / 8R = 24.6 m (the
  // horizon of a 20 m eye is sqrt(2 R h / (1-k)) = 17.1 km away)
  ElevationRaster flat;
  flat.grid.width = 21;
  flat.grid.height = 2;
  flat.grid.x0 = 0;
  flat.grid.y0 = 4000;
  flat.grid.dx = 2000;
  flat.grid.dy = -2000;
  flat.z.assign(flat.grid.cells(), 0.0f);
  const TerrainSurface f(flat);
  query::SightOptions curved;
  curved.curvature = true;
  EXPECT_TRUE(f.lineOfSight({1000, 2000, 20}, {41000 - 2000, 2000, 20}).visible);
  EXPECT_FALSE(f.lineOfSight({1000, 2000, 20}, {39000, 2000, 20}, curved).visible);
  EXPECT_TRUE(f.lineOfSight({1000, 2000, 40}, {39000, 2000, 40}, curved).visible) << "24.6 m < 40 m";
}

TEST(Query, ViewshedAgreesWithPerCellSightLinesAndMostlyWithGdalViewshed) {
  const ElevationRaster r = synthetic(600);
  const TerrainSurface s(r);
  const std::filesystem::path dir = scratchDir("query_viewshed");
  const std::filesystem::path dem = dir / "dem.tif", gdal = dir / "gdal.tif";
  writeElevationGeoTiff(r, dem);
  const double ox = r.grid.cellX(300), oy = r.grid.cellY(300);
  query::ViewshedOptions o;
  o.observerHeight = 10;
  o.targetHeight = 2;
  o.radius = 280;
  const query::Viewshed v = query::viewshed(s, ox, oy, o);
  ASSERT_GT(v.testedCells, 240000u);
  // our cells are their own sight lines, checked against the brute-force reference
  const Point3 eye{ox, oy, *s.height(ox, oy) + 10};
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> u(0, 599);
  int checked = 0;
  for (int k = 0; k < 3000; ++k) {
    const int c = u(rng), row = u(rng);
    if (std::hypot(r.grid.cellX(c) - ox, r.grid.cellY(row) - oy) > 280) continue;
    const bool ref = s.lineOfSightBruteForce(eye, {r.grid.cellX(c), r.grid.cellY(row), r.at(c, row) + 2.0}).visible;
    EXPECT_EQ(v.visible[std::size_t(row) * 600 + std::size_t(c)] == 255, ref) << c << " " << row;
    ++checked;
  }
  EXPECT_GT(checked, 1500);
  // gdal_viewshed (flat Earth: -cc 0) approximates each cell's horizon from its neighbours'
  runOk({"gdal_viewshed", "-q", "-ox", std::to_string(ox), "-oy", std::to_string(oy), "-oz", "10", "-tz", "2", "-md", "280", "-cc", "0",
         "-vv", "255", "-iv", "0", "-ov", "0", dem.string(), gdal.string()});
  auto g = as<ElevationRaster>(acquire(acquisition("g", "v", {{"margin", 0}}), localSource("g", gdal)));
  ASSERT_TRUE(g);
  // gdal_viewshed writes the radius' box only: its cell (c, row) is ours (c + dc, row + dr)
  const int dc = int(std::lround((g->grid.x0 - r.grid.x0) / r.grid.dx)), dr = int(std::lround((g->grid.y0 - r.grid.y0) / r.grid.dy));
  std::size_t agree = 0, both = 0;
  for (int row = 0; row < g->grid.height; ++row)
    for (int c = 0; c < g->grid.width; ++c) {
      const int oc = c + dc, orow = row + dr;
      ASSERT_TRUE(oc >= 0 && oc < 600 && orow >= 0 && orow < 600);
      if (std::hypot(r.grid.cellX(oc) - ox, r.grid.cellY(orow) - oy) > 279) continue;
      ++both;
      agree += (g->at(c, row) > 127) == (v.visible[std::size_t(orow) * 600 + std::size_t(oc)] == 255);
    }
  EXPECT_GT(both, 240000u);
  const double share = double(agree) / double(both);
  std::printf("viewshed: %zu of %zu cells visible; agreement with gdal_viewshed %.4f\n", v.visibleCells, v.testedCells, share);
  EXPECT_GT(share, 0.9);
  EXPECT_GT(v.visibleCells, v.testedCells / 20) << "a viewshed with something in sight";
  EXPECT_LT(v.visibleCells, v.testedCells) << "and something hidden";
}

// Every cell of the viewshed against its own sight line (lineOfSight), in configurations that
// stress the shared-horizon bound: low and high eyes, a target on the ground, curvature over a
// coarse grid (where it matters), an observer off the cell centres near the raster's edge with a
// radius past it, a NoData hole, a vertical unit, and no radius at all; 1 and 2 threads.
TEST(Query, ViewshedIsEveryCellsOwnSightLine) {
  struct Case {
    const char* name;
    double ox, oy, eye, target, radius;
    bool curvature, hole;
    double cell, unit;
    int threads;
  };
  const Case cases[] = {
      {"eye 10 m, target 2 m", 200.5, 200.5, 10, 2, 190, false, false, 1, 1, 1},
      {"eye 1.8 m, target on the ground", 141.3, 251.9, 1.8, 0, 170, false, false, 1, 1, 2},
      {"curvature at 25 m cells", 150.5, 150.5, 3, 1, 7000, true, false, 25, 1, 2},
      {"near the edge, radius past it", 12.25, 390.75, 5, 1, 300, false, false, 1, 1, 1},
      {"a NoData hole", 200.5, 200.5, 10, 2, 190, false, true, 1, 1, 2},
      {"feet, no radius", 100.5, 300.5, 2, 1, 0, false, false, 1, 0.3048, 2},
      {"eye on the ground", 300.5, 130.5, 0, 0.5, 120, false, false, 1, 1, 1},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    ElevationRaster r = synthetic(300);
    if (k.cell != 1) {  // the same heights on a coarser grid: steeper, longer lines
      r.grid.dx = k.cell;
      r.grid.dy = -k.cell;
      r.grid.y0 = 300 * k.cell;
    } else {
      r = synthetic(400);
    }
    if (k.unit != 1) {
      r.verticalUnit = k.unit;
      for (float& z : r.z) z = float(z / k.unit);
    }
    if (k.hole)
      for (int row = 160; row < 172; ++row)
        for (int c = 220; c < 235; ++c) r.z[std::size_t(row) * std::size_t(r.grid.width) + std::size_t(c)] = std::numeric_limits<float>::quiet_NaN();
    const TerrainSurface s(r);
    const GridGeometry& g = r.grid;
    const double ox = g.x0 + k.ox * k.cell, oy = g.y0 + g.height * g.dy + k.oy * k.cell;  // from the south-west corner
    query::ViewshedOptions o;
    o.observerHeight = k.eye;
    o.targetHeight = k.target;
    o.radius = k.radius;
    o.sight.curvature = k.curvature;
    o.threads = k.threads;
    const query::Viewshed v = query::viewshed(s, ox, oy, o);
    const Point3 eye{ox, oy, *s.height(ox, oy) + k.eye};
    const double scale = k.unit;
    std::size_t tested = 0, visible = 0, wrong = 0;
    for (int row = 0; row < g.height; ++row)
      for (int c = 0; c < g.width; ++c) {
        const float h = r.at(c, row);
        const std::size_t i = std::size_t(row) * std::size_t(g.width) + std::size_t(c);
        if (std::isnan(h) || (k.radius > 0 && std::hypot(g.cellX(c) - ox, g.cellY(row) - oy) > k.radius)) {
          wrong += v.visible[i] != 0;
          continue;
        }
        ++tested;
        const bool own = s.lineOfSight(eye, {g.cellX(c), g.cellY(row), h * scale + k.target}, o.sight).visible;
        visible += own;
        if ((v.visible[i] == 255) != own && ++wrong <= 5) ADD_FAILURE() << "cell " << c << " " << row << ": own line " << own;
      }
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(v.testedCells, tested);
    EXPECT_EQ(v.visibleCells, visible);
    EXPECT_GT(visible, tested / 50) << "something in sight";
    EXPECT_LT(visible, tested) << "something hidden";
    std::printf("viewshed %s: %zu cells, %zu visible, %zu (%.1f %%) traced on their own line, %zu (%.1f %%) on its last metres\n", k.name, tested,
                visible, v.exactCells, 100.0 * double(v.exactCells) / double(std::max<std::size_t>(tested, 1)), v.endCells,
                100.0 * double(v.endCells) / double(std::max<std::size_t>(tested, 1)));
    if (k.target >= 1 && !k.hole) {
      EXPECT_LT(v.exactCells, tested / 5) << "the shared horizons decide most cells";
    }
  }
}

}  // namespace
}  // namespace tg::test
