// Ground distance (src/query/distance.hpp, issue 13): the draped straight path is exact on a
// plane and consistent on the synthetic region (climb - descent = the height difference), gaps
// over NoData are measured; the shortest path under a maximum slope is no longer than the
// straight path when that is allowed, no shorter than the 3D distance, on the surface, within the
// limit move by move, goes through the gap of a wall and round an obstacle mask; the unreachable
// and the cap are answered; points given in EPSG:4326 answer the cell they name.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "query/answers.hpp"
#include "query/distance.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

using query::GroundPath;
using query::Point3;
using query::TerrainSurface;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// n x n cells of 1 m (the synthetic region's grid and CRS) holding z(col, row).
template <class F>
ElevationRaster grid(int n, F&& z) {
  ElevationRaster r = regionDem({}, n, n);
  for (int row = 0; row < n; ++row)
    for (int c = 0; c < n; ++c) r.z[std::size_t(row) * std::size_t(n) + std::size_t(c)] = z(c, row);
  return r;
}

double slopeDegrees(const Point3& a, const Point3& b) {
  return std::atan2(std::fabs(b.z - a.z), std::hypot(b.x - a.x, b.y - a.y)) * 180 / std::numbers::pi;
}

// The properties every path has: vertices on the surface, every piece within the limit, the
// lengths those of its vertices, no shorter than the straight 3D distance.
void expectSoundPath(const TerrainSurface& s, const GroundPath& p, double maxSlope, const std::string& what) {
  ASSERT_TRUE(p.reachable) << what << ": " << p.why;
  ASSERT_GE(p.vertices.size(), 2u);
  double length = 0, horizontal = 0;
  for (std::size_t i = 0; i < p.vertices.size(); ++i) {
    const Point3& v = p.vertices[i];
    const auto h = s.height(v.x, v.y);
    ASSERT_TRUE(h) << what << ": vertex " << i << " off the surface";
    ASSERT_NEAR(v.z, *h, 1e-6) << what << ": vertex " << i;
    if (i == 0) continue;
    const Point3& u = p.vertices[i - 1];
    ASSERT_LE(slopeDegrees(u, v), maxSlope + 1e-6) << what << ": piece " << i;
    length += std::sqrt((v.x - u.x) * (v.x - u.x) + (v.y - u.y) * (v.y - u.y) + (v.z - u.z) * (v.z - u.z));
    horizontal += std::hypot(v.x - u.x, v.y - u.y);
  }
  EXPECT_NEAR(p.length, length, 1e-6 * length) << what;
  EXPECT_NEAR(p.horizontal, horizontal, 1e-6 * horizontal) << what;
  const Point3 &a = p.vertices.front(), &b = p.vertices.back();
  const double straight3d = std::sqrt((b.x - a.x) * (b.x - a.x) + (b.y - a.y) * (b.y - a.y) + (b.z - a.z) * (b.z - a.z));
  EXPECT_GE(p.length, straight3d - 1e-9) << what;
  EXPECT_NEAR(p.climb - p.descent, b.z - a.z, 1e-6) << what;
}

TEST(QueryDistance, DrapeOnAPlaneIsAnalytic) {
  // z = 0.5 col + 0.25 row: exact in floats, a plane of gradient (0.5, -0.25) per metre (rows go south)
  const TerrainSurface s(grid(64, [](int c, int r) { return float(0.5 * c + 0.25 * r); }));
  const GridGeometry& g = s.raster().grid;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.5, 63.5);
  for (int k = 0; k < 200; ++k) {
    const double ax = g.x0 + u(rng), ay = g.y0 - u(rng), bx = g.x0 + u(rng), by = g.y0 - u(rng);
    const query::Drape d = query::drape(s, ax, ay, bx, by);
    const double h = std::hypot(bx - ax, by - ay), dz = 0.5 * (bx - ax) - 0.25 * (by - ay);
    ASSERT_NEAR(d.horizontal, h, 1e-9 * h);
    ASSERT_NEAR(d.length, std::hypot(h, dz), 1e-9 * std::hypot(h, dz));
    ASSERT_NEAR(d.climb, std::max(dz, 0.0), 1e-9 * std::max(1.0, std::fabs(dz)));
    ASSERT_NEAR(d.descent, std::max(-dz, 0.0), 1e-9 * std::max(1.0, std::fabs(dz)));
    ASSERT_EQ(d.gaps, 0);
  }
}

TEST(QueryDistance, DrapeOnTheRegionClimbsWhatItRises) {
  ElevationRaster r = regionDem({}, 600, 600);
  const TerrainSurface s(r);
  const GridGeometry& g = r.grid;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.5, 599.5);
  for (int k = 0; k < 300; ++k) {
    const double ax = g.x0 + u(rng), ay = g.y0 - u(rng), bx = g.x0 + u(rng), by = g.y0 - u(rng);
    const query::Drape d = query::drape(s, ax, ay, bx, by);
    ASSERT_EQ(d.gaps, 0);
    ASSERT_NEAR(d.horizontal, std::hypot(bx - ax, by - ay), 1e-9 * d.horizontal);
    ASSERT_GE(d.length, d.horizontal);
    ASSERT_NEAR(d.climb - d.descent, *s.height(bx, by) - *s.height(ax, ay), 1e-6);
  }
  // a band of NoData columns 50..54 across a line along row 100: no surface from centre 49 to 55
  for (int row = 0; row < 600; ++row)
    for (int c = 50; c <= 54; ++c) r.z[std::size_t(row) * 600 + std::size_t(c)] = float(kNan);
  const TerrainSurface holed(r);
  const query::Drape d = query::drape(holed, g.cellX(10), g.cellY(100), g.cellX(90.25), g.cellY(100));
  EXPECT_EQ(d.gaps, 1);
  EXPECT_NEAR(d.gapLength, 6.0, 1e-9);
  EXPECT_NEAR(d.horizontal, 80.25 - 6.0, 1e-9);
}

TEST(QueryDistance, ShortestPathOnTheRegionIsSound) {
  const TerrainSurface s(regionDem({}, 400, 400));
  const GridGeometry& g = s.raster().grid;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(20.5, 379.5), len(20, 150), ang(0, 2 * std::numbers::pi);
  int compared = 0, straightAllowed = 0;
  for (int k = 0; k < 24; ++k) {
    const double ax = g.x0 + u(rng), ay = g.y0 - u(rng), l = len(rng), t = ang(rng);
    const double bx = std::clamp(ax + l * std::cos(t), g.cellX(0), g.cellX(399)), by = std::clamp(ay + l * std::sin(t), g.cellY(399), g.cellY(0));
    for (double limit : {30.0, 12.0}) {
      query::PathOptions o;
      o.maxSlopeDegrees = limit;
      const GroundPath p = query::shortestPath(s, ax, ay, bx, by, o);
      if (!p.reachable) continue;
      expectSoundPath(s, p, limit, "pair " + std::to_string(k));
      ++compared;
      const query::Drape d = query::drape(s, ax, ay, bx, by);
      if (d.steepest <= limit) {
        ++straightAllowed;
        EXPECT_LE(p.length, d.length + 1e-9) << "pair " << k;
      }
    }
  }
  EXPECT_GE(compared, 30);
  EXPECT_GE(straightAllowed, 5);
}

// Flat ground with a wall 50 m high over columns 30..32, open over rows `gap0..gap1` (none when
// gap0 > gap1).
ElevationRaster wall(int gap0, int gap1) {
  return grid(64, [=](int c, int r) { return c >= 30 && c <= 32 && !(r >= gap0 && r <= gap1) ? 50.0f : 0.0f; });
}

TEST(QueryDistance, ShortestPathGoesThroughTheGapOfAWall) {
  const TerrainSurface s(wall(30, 34));
  const GridGeometry& g = s.raster().grid;
  const double ax = g.cellX(10), ay = g.cellY(10), bx = g.cellX(55), by = g.cellY(12);
  const GroundPath p = query::shortestPath(s, ax, ay, bx, by);
  expectSoundPath(s, p, 30, "wall");
  bool crossedInTheGap = false;
  for (const Point3& v : p.vertices) {
    const double col = (v.x - g.x0) / g.dx - 0.5, row = (v.y - g.y0) / g.dy - 0.5;
    if (col >= 30 && col <= 32) {
      EXPECT_GE(row, 29.0) << "over the wall at (" << col << ", " << row << ")";
      EXPECT_LE(row, 35.0);
      crossedInTheGap = true;
    }
  }
  EXPECT_TRUE(crossedInTheGap);
  EXPECT_GT(p.horizontal, 55.0) << "a detour of about 29 and 30 m, not 45 m straight";
  EXPECT_NEAR(p.climb, 0.0, 1e-9) << "on flat ground";
  // a closed wall under a limit steeper than its faces (50 m in 1 m): over it, 50 m up and down
  query::PathOptions steep;
  steep.maxSlopeDegrees = 89;
  const TerrainSurface closed(wall(1, 0));
  const GroundPath over = query::shortestPath(closed, ax, ay, bx, by, steep);
  expectSoundPath(closed, over, 89, "over the wall");
  EXPECT_NEAR(over.climb, 50.0, 1e-6);
  EXPECT_NEAR(over.descent, 50.0, 1e-6);
  // no gap: unreachable, said so; a gap outside the search box (rows 0..39 here) is no way either
  for (const auto& [gap0, gap1] : {std::pair{1, 0}, std::pair{48, 52}}) {
    const TerrainSurface shut(wall(gap0, gap1));
    const GroundPath none = query::shortestPath(shut, ax, ay, bx, by);
    EXPECT_FALSE(none.reachable) << gap0;
    EXPECT_NE(none.why.find("maximum slope"), std::string::npos) << none.why;
    EXPECT_TRUE(none.vertices.empty());
  }
}

TEST(QueryDistance, AnObstacleMaskForcesADetour) {
  const TerrainSurface s(grid(64, [](int, int) { return 10.0f; }));
  const GridGeometry& g = s.raster().grid;
  const double ax = g.cellX(10), ay = g.cellY(20), bx = g.cellX(50), by = g.cellY(20);
  const GroundPath free = query::shortestPath(s, ax, ay, bx, by);
  ASSERT_TRUE(free.reachable);
  EXPECT_NEAR(free.length, 40.0, 1e-9) << "straight on flat open ground";
  std::vector<std::uint8_t> mask(g.cells(), 0);
  for (int r = 0; r < 40; ++r) mask[std::size_t(r) * 64 + 30] = 1;  // a fence across, open from row 40 south
  query::PathOptions o;
  o.blocked = mask;
  const GroundPath round = query::shortestPath(s, ax, ay, bx, by, o);
  expectSoundPath(s, round, 30, "fence");
  EXPECT_GT(round.length, 2 * std::hypot(20.0, 20.0) - 1.0);
  for (const Point3& v : round.vertices) {
    const double col = (v.x - g.x0) / g.dx - 0.5, row = (v.y - g.y0) / g.dy - 0.5;
    if (std::fabs(col - 30) < 0.5) {
      EXPECT_GE(row, 39.5) << "through the fence's footprint";
    }
  }
  // one blocked cell on the straight line of a (20, 10) displacement: round it on knight moves,
  // shorter than any 8-connected path could be (10 sqrt 2 + 10 = 24.14 m)
  std::vector<std::uint8_t> one(g.cells(), 0);
  one[std::size_t(25) * 64 + 30] = 1;
  query::PathOptions o1;
  o1.blocked = one;
  const GroundPath knight = query::shortestPath(s, g.cellX(20), g.cellY(20), g.cellX(40), g.cellY(30), o1);
  expectSoundPath(s, knight, 30, "knight");
  EXPECT_GT(knight.length, std::hypot(20.0, 10.0) + 1e-6) << "not straight through the blocked cell";
  EXPECT_LT(knight.length, 23.0) << "16-connected moves";
  for (int r = 40; r < 64; ++r) mask[std::size_t(r) * 64 + 30] = 1;
  const GroundPath none = query::shortestPath(s, ax, ay, bx, by, o);
  EXPECT_FALSE(none.reachable);
  EXPECT_NE(none.why.find("obstacles"), std::string::npos) << none.why;
}

TEST(QueryDistance, TheCapAndBadOptionsAreErrors) {
  const TerrainSurface s(regionDem({}, 200, 200));
  const GridGeometry& g = s.raster().grid;
  query::PathOptions o;
  o.maxCells = 1000;
  try {
    (void)query::shortestPath(s, g.cellX(10), g.cellY(10), g.cellX(150), g.cellY(150), o);
    FAIL() << "no cap error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cap of 1000"), std::string::npos) << e.what();
  }
  const query::Terrain t{"Dem", s};
  query::QueryParams q;
  q.kind = "distance";
  q.from = {g.cellX(10), g.cellY(10)};
  q.to = {g.cellX(40), g.cellY(30)};
  const auto error = [&](const query::QueryParams& p, query::QueryLimits limits = {}) {
    try {
      (void)query::answer(t, p, limits);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  for (double bad : {0.0, 90.0, -5.0, kNan, 120.0}) {
    query::QueryParams p = q;
    p.maxSlope = bad;
    EXPECT_NE(error(p).find("--max-slope"), std::string::npos) << bad << ": " << error(p);
  }
  query::QueryParams p = q;
  p.from[0] = kNan;
  EXPECT_NE(error(p).find("not finite"), std::string::npos) << error(p);
  p = q;
  p.to = {g.cellX(10), g.cellY(10) + 1000};
  EXPECT_NE(error(p).find("outside the terrain"), std::string::npos) << error(p);
  p = q;
  p.to = {1, 2, 3};
  EXPECT_NE(error(p).find("needs 2 numbers"), std::string::npos) << error(p);
  query::QueryLimits small;
  small.maxPathCells = 100;
  EXPECT_NE(error(q, small).find("cap of 100"), std::string::npos) << error(q, small);
  // a whole answer: the path's GeoJSON is the library's path
  const Json a = query::answer(t, q).json;
  const GroundPath lib = query::shortestPath(s, q.from[0], q.from[1], q.to[0], q.to[1]);
  ASSERT_TRUE(lib.reachable);
  EXPECT_DOUBLE_EQ(a.at("shortest").at("length").get<double>(), lib.length);
  EXPECT_EQ(a.at("path").at("geometry").at("coordinates").size(), lib.vertices.size());
  EXPECT_EQ(a.at("path").at("properties").at("crs"), s.raster().crs.name());
  EXPECT_DOUBLE_EQ(a.at("straight").at("length").get<double>(), query::drape(s, q.from[0], q.from[1], q.to[0], q.to[1]).length);
}

TEST(QueryDistance, PointsInLonLatAnswerTheirCell) {
  const TerrainSurface s(regionDem({}, 200, 200));
  const ElevationRaster& r = s.raster();
  const Transformer toLonLat(r.crs, Crs::fromUser("EPSG:4326"));
  const query::Terrain t{"Dem", s};
  for (const auto& [c, row] : {std::pair{17, 23}, std::pair{150, 99}, std::pair{3, 190}}) {
    const auto ll = toLonLat.transform(r.grid.cellX(c), r.grid.cellY(row));
    ASSERT_GT(ll[0], 4.0) << "longitude first (GIS order): Lyon is about 4.8 E, 45.7 N";
    ASSERT_LT(ll[0], 6.0);
    query::QueryParams q;
    q.kind = "height";
    q.crs = "EPSG:4326";
    q.at = {ll[0], ll[1]};
    const Json a = query::answer(t, q).json;
    EXPECT_NEAR(a.at("height").get<double>(), double(r.at(c, row)), 1e-6) << c << ", " << row;
    EXPECT_NEAR(a.at("at")[0].get<double>(), r.grid.cellX(c), 1e-6);
    EXPECT_EQ(a.at("input").at("crs"), "EPSG:4326");
    EXPECT_DOUBLE_EQ(a.at("input").at("at")[0].get<double>(), ll[0]);
  }
  query::QueryParams q;
  q.kind = "height";
  q.crs = "EPSG:999999";
  q.at = {4.8, 45.7};
  EXPECT_THROW((void)query::answer(t, q), Error);
}

// Answers to points given in lon/lat give their points back in lon/lat too ("in_asked_crs"): the
// end points round-trip to the input, the obstruction and the path are the terrain-CRS points
// transformed, Z kept.
TEST(QueryDistance, AnswersGiveTheirPointsBackInTheAskedCrs) {
  const TerrainSurface s(regionDem({}, 200, 200));
  const ElevationRaster& r = s.raster();
  const Transformer toLonLat(r.crs, Crs::fromUser("EPSG:4326"));
  const query::Terrain t{"Dem", s};
  const auto expectLonLatOf = [&](const Json& asked, const Json& local, const std::string& what) {
    ASSERT_TRUE(asked.is_array()) << what;
    const auto ll = toLonLat.transform(local[0].get<double>(), local[1].get<double>());
    EXPECT_NEAR(asked[0].get<double>(), ll[0], 1e-9) << what;
    EXPECT_NEAR(asked[1].get<double>(), ll[1], 1e-9) << what;
    if (local.size() > 2) {
      EXPECT_EQ(asked[2], local[2]) << what;
    }
  };
  // a sight line 0.5 m above the ground, blocked somewhere on the rough region
  int blocked = 0;
  for (int k = 0; k < 40 && blocked == 0; ++k) {
    const auto a = toLonLat.transform(r.grid.cellX(5 + k), r.grid.cellY(10));
    const auto b = toLonLat.transform(r.grid.cellX(190 - k), r.grid.cellY(185));
    query::QueryParams q;
    q.kind = "los";
    q.crs = "EPSG:4326";
    q.aboveGround = true;
    q.from = {a[0], a[1], 0.5};
    q.to = {b[0], b[1], 0.5};
    const Json j = query::answer(t, q).json;
    const Json& asked = j.at("in_asked_crs");
    EXPECT_EQ(asked.at("crs"), "EPSG:4326");
    EXPECT_NEAR(asked.at("from")[0].get<double>(), a[0], 1e-9);
    EXPECT_NEAR(asked.at("from")[1].get<double>(), a[1], 1e-9);
    expectLonLatOf(asked.at("to"), j.at("to"), "to");
    if (!j.at("visible").get<bool>()) {
      ++blocked;
      expectLonLatOf(asked.at("obstruction"), j.at("obstruction").at("point"), "obstruction");
    } else {
      EXPECT_FALSE(asked.contains("obstruction"));
    }
  }
  EXPECT_EQ(blocked, 1) << "no blocked line found to check the obstruction";
  // the batch: each result has its own
  const auto a = toLonLat.transform(r.grid.cellX(20), r.grid.cellY(20)), b = toLonLat.transform(r.grid.cellX(60), r.grid.cellY(70));
  query::QueryParams bq;
  bq.crs = "EPSG:4326";
  const std::vector<std::vector<double>> from{{a[0], a[1], 2000}}, to{{b[0], b[1], 2000}};
  const Json batch = query::losBatch(t, from, to, bq);
  expectLonLatOf(batch.at("results")[0].at("in_asked_crs").at("to"), batch.at("results")[0].at("to"), "batch to");
  // the distance path, vertex by vertex
  query::QueryParams d;
  d.kind = "distance";
  d.crs = "EPSG:4326";
  d.from = {a[0], a[1]};
  d.to = {b[0], b[1]};
  const Json dj = query::answer(t, d).json;
  const Json& coords = dj.at("path").at("geometry").at("coordinates");
  ASSERT_EQ(dj.at("in_asked_crs").at("path").size(), coords.size());
  for (std::size_t i = 0; i < coords.size(); i += 7) expectLonLatOf(dj.at("in_asked_crs").at("path")[i], coords[i], "path vertex");
  // no --crs: no in_asked_crs
  d.crs.clear();
  d.from = {r.grid.cellX(20), r.grid.cellY(20)};
  d.to = {r.grid.cellX(60), r.grid.cellY(70)};
  EXPECT_FALSE(query::answer(t, d).json.contains("in_asked_crs"));
}

}  // namespace
}  // namespace tg::test
