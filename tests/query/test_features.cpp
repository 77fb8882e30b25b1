// Buildings and roads in the simulation queries (src/query/features.*, issue 13): sight lines
// against the terrain and the model's building and road triangles (Embree) agree with brute-force
// references (every block, every triangle) on random pairs over the synthetic region and taunton;
// the top surface is the roof of known buildings; the features at a point and in a box are the
// source's buildings with their attributes; the JSON answers carry what blocks.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <set>

#include "cli/app.hpp"
#include "query/answers.hpp"
#include "query/distance.hpp"
#include "query/features.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;
using query::FeatureScene;
using query::Obstructed;
using P3 = query::Point3;

struct Theater {
  std::shared_ptr<const ElevationRaster> dem;
  std::shared_ptr<const Model> model;
  std::shared_ptr<const FeatureSet> buildings;
  std::unique_ptr<query::TerrainSurface> surface;
  std::unique_ptr<FeatureScene> scene;
  fs::path desc;
};

template <class T>
std::shared_ptr<const T> evaluated(const App& app, const fs::path& desc, const std::string& id) {
  Diagnostics d;
  const DataValue v = app.evaluate(desc, id, {}, d, App::BuildOptions{});
  const auto* p = std::get_if<std::shared_ptr<const T>>(&v);
  return p ? *p : nullptr;
}

// A description: the DEM cut to `bbox`, meshed (grid), buildings, then roads on it ("Theater").
fs::path description(const fs::path& dir, const std::string& dem, const std::string& buildings, const std::string& roads, const std::string& crs,
                     const std::array<double, 4>& bbox, const Json& buildingArgs, const Json& roadArgs) {
  const Json b = Json::array({bbox[0], bbox[1], bbox[2], bbox[3]});
  Json bArgs = buildingArgs, rArgs = roadArgs;
  bArgs["features"] = "LoadedBuildings";
  rArgs["features"] = "LoadedRoads";
  const Json d = {
      {"Sources",
       {{{"id", "SD"}, {"type", "localAccess"}, {"path", dem}, {"format", "GTiff"}, {"crs", crs}},
        {{"id", "SB"}, {"type", "localAccess"}, {"path", buildings}, {"crs", crs}},
        {{"id", "SR"}, {"type", "localAccess"}, {"path", roads}, {"crs", crs}}}},
      {"Populate",
       {{{"source", "SD"}, {"id", "LoadedDEM"}, {"bbox", b}, {"crs", crs}},
        {{"source", "SB"}, {"id", "LoadedBuildings"}, {"bbox", b}, {"crs", crs}},
        {{"source", "SR"}, {"id", "LoadedRoads"}, {"bbox", b}, {"crs", crs}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedDEM"}, {"id", "TerrainMesh"}, {"args", {{"mode", "grid"}}},
         {"then",
          {{{"operation", "addBuildingsToMesh"}, {"id", "WithBuildings"}, {"args", bArgs},
            {"then", {{{"operation", "addRoadsToMesh"}, {"id", "Theater"}, {"args", rArgs}}}}}}}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Theater"}}, {"file", "theater.glb"}}}}};
  const fs::path file = dir / "theater.json";
  std::ofstream(file) << d.dump(1);
  return file;
}

Theater load(const fs::path& desc) {
  App app;
  Theater t;
  t.desc = desc;
  t.dem = evaluated<ElevationRaster>(app, desc, "LoadedDEM");
  t.model = evaluated<Model>(app, desc, "Theater");
  t.buildings = evaluated<FeatureSet>(app, desc, "LoadedBuildings");
  if (!t.dem || !t.model) return t;
  t.surface = std::make_unique<query::TerrainSurface>(*t.dem);
  t.scene = std::make_unique<FeatureScene>(t.model, "Theater");
  return t;
}

RegionOptions regionOptions() {
  RegionOptions o;
  o.width = o.height = 800;
  o.ortho = false;
  o.lasDensity = 0;
  return o;
}

// The synthetic region (800 x 800 m at 1 m) with its buildings and roads, made once.
const Theater& synthetic() {
  static const Theater t = [] {
    const fs::path dir = scratchDir("query_features_region");
    const RegionOptions o = regionOptions();
    const RegionFiles f = generateRegion(o, dir);
    return load(description(dir, f.dem.string(), f.buildings.string(), f.roads.string(), o.crs, {o.x0, o.y0, o.x0 + o.width, o.y0 + o.height},
                            {{"height_attribute", "height"}}, Json::object()));
  }();
  return t;
}

double segmentDistance(const P3& p, const P3& a, const P3& b) {
  const double ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z;
  const double l2 = ux * ux + uy * uy + uz * uz;
  const double s = l2 > 0 ? std::clamp(((p.x - a.x) * ux + (p.y - a.y) * uy + (p.z - a.z) * uz) / l2, 0.0, 1.0) : 0.0;
  return std::sqrt(std::pow(p.x - a.x - s * ux, 2) + std::pow(p.y - a.y - s * uy, 2) + std::pow(p.z - a.z - s * uz, 2));
}

// A feature hit within 1 mm of its triangle's edges: a grazing case, where single and double
// precision may disagree about whether the line touches the triangle.
bool grazing(const FeatureScene& s, const query::FeatureHit& h) {
  const auto t = s.triangle(h.feature.mesh, h.triangle);
  return std::min({segmentDistance(h.point, t[0], t[1]), segmentDistance(h.point, t[1], t[2]), segmentDistance(h.point, t[2], t[0])}) < 1e-3;
}

struct Tally {
  int visible = 0, terrain = 0, building = 0, road = 0, grazing = 0, disagree = 0;
  double fastSeconds = 0, refSeconds = 0;
  std::string firstDisagreement;
};

// `pairs` random lines between points 0..h m above the surface in `box` (map), `minLen`..`maxLen`
// long, every second one with curvature: Embree + max pyramid against both brute-force references.
Tally compare(const Theater& t, std::array<double, 4> box, int pairs, double minLen, double maxLen, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(box[0], box[2]), uy(box[1], box[3]), ul(minLen, maxLen), ua(0, 2 * std::numbers::pi), u01(0, 1);
  Tally a;
  int made = 0;
  while (made < pairs) {
    const double x = ux(rng), y = uy(rng), len = ul(rng), ang = ua(rng);
    const double x2 = x + len * std::cos(ang), y2 = y + len * std::sin(ang);
    const auto h1 = t.surface->height(x, y), h2 = t.surface->height(x2, y2);
    if (!h1 || !h2) continue;
    query::SightOptions o;
    o.curvature = made % 2 == 1;
    // low eyes meet roads, higher ones see over roofs or hit walls
    const double up = made % 4 == 0 ? 3.0 : 30.0;
    const P3 p{x, y, *h1 + 0.05 + up * u01(rng)}, q{x2, y2, *h2 + 0.05 + up * u01(rng)};
    const auto c0 = std::chrono::steady_clock::now();
    const Obstructed fast = query::lineOfSight(*t.surface, t.scene.get(), p, q, o);
    const auto c1 = std::chrono::steady_clock::now();
    const Obstructed ref = query::lineOfSightBruteForce(*t.surface, t.scene.get(), p, q, o);
    const auto c2 = std::chrono::steady_clock::now();
    a.fastSeconds += std::chrono::duration<double>(c1 - c0).count();
    a.refSeconds += std::chrono::duration<double>(c2 - c1).count();
    ++made;
    if (ref.sight.visible) ++a.visible;
    else if (!ref.feature) ++a.terrain;
    else if (t.scene->kind(ref.feature->feature) == query::FeatureKind::Building) ++a.building;
    else ++a.road;
    bool agree = fast.sight.visible == ref.sight.visible &&
                 (fast.sight.visible || (std::fabs(fast.sight.distance - ref.sight.distance) <= 1e-3 &&
                                         (fast.feature.has_value() == ref.feature.has_value() ||
                                          std::fabs(fast.sight.distance - ref.sight.distance) <= 1e-3)));
    if (agree) continue;
    // the earlier hit of the two is a feature's, within 1 mm of its triangle's edges: grazing
    const Obstructed& earlier = fast.sight.visible ? ref : ref.sight.visible ? fast : (fast.sight.distance < ref.sight.distance ? fast : ref);
    if (earlier.feature && grazing(*t.scene, *earlier.feature)) {
      ++a.grazing;
      continue;
    }
    if (a.disagree++ == 0) {
      char buf[400];
      std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f) -> (%.3f, %.3f, %.3f) curvature %d: fast %s %.6f, reference %s %.6f", p.x, p.y, p.z, q.x, q.y,
                    q.z, int(o.curvature), fast.sight.visible ? "visible" : "blocked", fast.sight.distance, ref.sight.visible ? "visible" : "blocked",
                    ref.sight.distance);
      a.firstDisagreement = buf;
    }
  }
  return a;
}

TEST(QueryFeatures, LineOfSightWithBuildingsAndRoadsAgreesWithBruteForceOnTheSyntheticRegion) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene);
  ASSERT_GT(t.scene->featureCount(), 20u);
  const RegionLayout l = regionLayout(regionOptions());
  const double r = l.padHalfSize + 60;
  const Tally a = compare(t, {l.townX - r, l.townY - r, l.townX + r, l.townY + r}, 10000, 5, 250, 21);
  std::printf("synthetic: %zu triangles, %zu features; 10000 lines: %d visible, %d terrain, %d building, %d road; %d grazing; Embree + pyramid %.3f s, "
              "brute force %.3f s\n",
              t.scene->triangleCount(), t.scene->featureCount(), a.visible, a.terrain, a.building, a.road, a.grazing, a.fastSeconds, a.refSeconds);
  EXPECT_EQ(a.disagree, 0) << a.firstDisagreement;
  EXPECT_GT(a.visible, 1000) << "every outcome is common among the pairs";
  EXPECT_GT(a.building, 1000);
  EXPECT_GT(a.terrain, 100);
  EXPECT_GT(a.road, 20);
  EXPECT_LT(a.grazing, 20);
}

TEST(QueryFeatures, LineOfSightWithBuildingsAndRoadsAgreesWithBruteForceOnTaunton) {
  TG_REQUIRE_SHARED(dir, "taunton");
  const fs::path scratch = scratchDir("query_features_taunton");
  const Theater t = load(description(scratch, (dir / "dtm.tif").string(), (dir / "buildings.shp").string(), (dir / "roads.shp").string(),
                                     "EPSG:27700", {321300, 129300, 322300, 130300}, Json::object(), Json::object()));
  ASSERT_TRUE(t.scene);
  ASSERT_GT(t.scene->featureCount(), 50u);
  const Tally a = compare(t, {321350, 129350, 322250, 130250}, 10000, 5, 300, 22);
  std::printf("taunton: %zu triangles, %zu features; 10000 lines: %d visible, %d terrain, %d building, %d road; %d grazing; Embree + pyramid %.3f s, "
              "brute force %.3f s\n",
              t.scene->triangleCount(), t.scene->featureCount(), a.visible, a.terrain, a.building, a.road, a.grazing, a.fastSeconds, a.refSeconds);
  EXPECT_EQ(a.disagree, 0) << a.firstDisagreement;
  EXPECT_GT(a.visible, 1000);
  EXPECT_GT(a.building, 300);
  EXPECT_GT(a.terrain, 100);
  EXPECT_GT(a.road, 10);
  EXPECT_LT(a.grazing, 20);
}

// A point inside polygon `rings` (even-odd) near its vertices' mean, or nullopt.
std::optional<std::array<double, 2>> inside(const Polygon& pg) {
  const auto in = [&](double x, double y) {
    bool r = false;
    for (const auto& ring : pg.rings)
      for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
        if ((ring[i].y > y) != (ring[j].y > y) && x < (ring[j].x - ring[i].x) * (y - ring[i].y) / (ring[j].y - ring[i].y) + ring[i].x) r = !r;
    return r;
  };
  double mx = 0, my = 0;
  for (const auto& p : pg.rings[0]) mx += p.x, my += p.y;
  mx /= double(pg.rings[0].size());
  my /= double(pg.rings[0].size());
  if (in(mx, my)) return std::array<double, 2>{mx, my};
  return std::nullopt;
}

TEST(QueryFeatures, TopSurfaceIsTheRoofOfKnownBuildingsAndFeaturesAreTheSources) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene && t.buildings);
  const int idField = t.buildings->fieldIndex("id"), heightField = t.buildings->fieldIndex("height"), nameField = t.buildings->fieldIndex("name");
  ASSERT_GE(idField, 0);
  const RegionLayout l = regionLayout(regionOptions());
  query::Terrain terrain{"LoadedDEM", *t.surface};
  terrain.features = t.scene.get();
  int checked = 0;
  for (const Feature& f : t.buildings->features) {
    const auto at = inside(f.geometry.polygons.at(0));
    if (!at) continue;
    const auto top = t.scene->top((*at)[0], (*at)[1]);
    ASSERT_TRUE(top) << "no roof over building " << f.fid;
    ASSERT_EQ(t.scene->kind(top->feature), query::FeatureKind::Building);
    const Json j = t.scene->featureJson(top->feature);
    EXPECT_EQ(j["attributes"]["id"], std::get<std::int64_t>(f.attributes[std::size_t(idField)])) << "the roof is the building's own";
    EXPECT_EQ(j["attributes"]["name"], std::get<std::string>(f.attributes[std::size_t(nameField)]));
    // roof = the highest ground under the footprint + the height attribute (addBuildingsToMesh): on the flat pad, pad level + height
    EXPECT_NEAR(top->point.z, j["attributes"]["roof_m"].get<double>(), 1e-3);
    const double height = std::get<double>(f.attributes[std::size_t(heightField)]);
    EXPECT_GE(top->point.z, l.padLevel + height - 1e-3);
    // the height answer carries it beside the terrain's
    query::QueryParams q;
    q.kind = "height";
    q.at = {(*at)[0], (*at)[1]};
    const Json a = query::answer(terrain, q).json;
    EXPECT_EQ(a["top"]["kind"], "building");
    EXPECT_NEAR(a["top"]["height"].get<double>(), top->point.z, 1e-9);
    EXPECT_NEAR(a["height"].get<double>(), *t.surface->height((*at)[0], (*at)[1]), 1e-9);
    EXPECT_GT(a["top"]["height"].get<double>(), a["height"].get<double>() + height - 0.5);
    // features at the point: this building (roads never run under a building)
    q.kind = "features";
    const Json fs = query::answer(terrain, q).json;
    ASSERT_EQ(fs["count"], 1) << fs.dump();
    EXPECT_EQ(fs["features"][0]["attributes"]["id"], j["attributes"]["id"]);
    ++checked;
  }
  EXPECT_GE(checked, 10);
  // the whole pad's box: every building whose footprint lies in it, each once, and roads
  query::QueryParams q;
  q.kind = "features";
  q.box = {l.townX - l.padHalfSize, l.townY - l.padHalfSize, l.townX + l.padHalfSize, l.townY + l.padHalfSize};
  const Json all = query::answer(terrain, q).json;
  std::set<std::int64_t> ids;
  int roads = 0;
  for (const Json& f : all["features"]) {
    if (f["kind"] == "building") {
      EXPECT_TRUE(ids.insert(f["attributes"]["id"].get<std::int64_t>()).second) << "listed once";
    } else {
      ++roads;
    }
  }
  std::size_t inBox = 0;
  for (const Feature& f : t.buildings->features) {
    bool allIn = true;
    for (const auto& p : f.geometry.polygons.at(0).rings[0]) allIn = allIn && std::fabs(p.x - l.townX) < l.padHalfSize && std::fabs(p.y - l.townY) < l.padHalfSize;
    if (!allIn) continue;
    ++inBox;
    EXPECT_TRUE(ids.count(std::get<std::int64_t>(f.attributes[std::size_t(idField)]))) << "building " << f.fid << " lies in the box";
  }
  EXPECT_GT(inBox, 10u);
  EXPECT_GT(roads, 0) << "roads cross the town";
  EXPECT_EQ(all["count"].get<std::size_t>(), all["features"].size());
  EXPECT_FALSE(all["truncated"].get<bool>());
  // the cap: the first 3, the count of all
  query::QueryLimits limits;
  limits.maxFeatures = 3;
  const Json capped = query::answer(terrain, q, limits).json;
  EXPECT_EQ(capped["features"].size(), 3u);
  EXPECT_EQ(capped["count"], all["count"]);
  EXPECT_TRUE(capped["truncated"].get<bool>());
  // bad requests
  for (const auto& bad : std::vector<std::vector<double>>{{1, 2, 3}, {q.box[2], q.box[1], q.box[0], q.box[3]}, {NAN, 0, 1, 1}}) {
    query::QueryParams b;
    b.kind = "features";
    b.box = bad;
    EXPECT_THROW(query::answer(terrain, b), Error);
  }
  query::QueryParams none;
  none.kind = "features";
  EXPECT_THROW(query::answer(terrain, none), Error) << "neither at nor box";
  EXPECT_THROW(query::answer(query::Terrain{"LoadedDEM", *t.surface}, q), Error) << "no model";
}

TEST(QueryFeatures, SightAnswerNamesTheBuildingThatBlocks) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene && t.buildings);
  query::Terrain terrain{"LoadedDEM", *t.surface};
  terrain.features = t.scene.get();
  const int idField = t.buildings->fieldIndex("id");
  int checked = 0;
  for (const Feature& f : t.buildings->features) {
    const auto at = inside(f.geometry.polygons.at(0));
    if (!at) continue;
    const auto top = t.scene->top((*at)[0], (*at)[1]);
    ASSERT_TRUE(top);
    // a line 1 m under the roof, from 50 m west to 50 m east of the point: blocked by a building wall
    query::QueryParams q;
    q.kind = "los";
    q.from = {(*at)[0] - 50, (*at)[1], top->point.z - 1};
    q.to = {(*at)[0], (*at)[1], top->point.z - 1};
    const Json j = query::answer(terrain, q).json;
    ASSERT_FALSE(j["visible"].get<bool>());
    const Json& by = j["obstruction"]["blocked_by"];
    if (by["kind"] != "building") continue;  // the terrain or another building first
    EXPECT_TRUE(by["attributes"].contains("name"));
    const double d = j["obstruction"]["distance"].get<double>();
    EXPECT_GT(d, 0);
    EXPECT_LT(d, 50);
    if (by["attributes"]["id"] == std::get<std::int64_t>(f.attributes[std::size_t(idField)])) ++checked;
    // the same line with terrain only: the ground alone does not block it there
    const Json terrainOnly = query::answer(query::Terrain{"LoadedDEM", *t.surface}, q).json;
    if (!terrainOnly["visible"].get<bool>()) {
      EXPECT_GE(terrainOnly["obstruction"]["distance"].get<double>(), d - 1e-9);
    }
  }
  EXPECT_GE(checked, 5) << "lines into a building are blocked by it";
}

}  // namespace
}  // namespace tg::test

namespace tg::test {
namespace {

// `theatergen query` on the synthetic theater's description: the model the Outputs name is taken
// by default; --model none is the terrain alone; --model naming data that is no model is an error.
TEST(QueryFeatures, CliTakesTheOutputModelAndRefusesWhatIsNoModel) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene);
  const fs::path desc = t.desc;
  ASSERT_TRUE(fs::exists(desc)) << desc;
  const std::string exe = theatergenExe().string();
  const RegionLayout l = regionLayout(regionOptions());
  const std::string box = std::to_string(l.townX - 20) + "," + std::to_string(l.townY - 20) + "," + std::to_string(l.townX + 20) + "," + std::to_string(l.townY + 20);
  std::string out;
  ASSERT_EQ(run({exe, "-q", "query", desc.string(), "features", "--box", box}, &out), 0) << out;
  const Json j = Json::parse(out);
  EXPECT_EQ(j["model"], "Theater");
  std::size_t total = 0;
  const auto lib = t.scene->featuresIn(l.townX - 20, l.townY - 20, l.townX + 20, l.townY + 20, 1000, total);
  EXPECT_EQ(j["count"].get<std::size_t>(), total);
  EXPECT_GT(total, 0u);
  EXPECT_EQ(run({exe, "-q", "query", desc.string(), "features", "--box", box, "--model", "none"}, &out), 1);
  EXPECT_NE(out.find("no model"), std::string::npos) << out;
  EXPECT_EQ(run({exe, "-q", "query", desc.string(), "height", "--at", std::to_string(l.townX) + "," + std::to_string(l.townY), "--model", "LoadedDEM"}, &out), 1);
  EXPECT_NE(out.find("'LoadedDEM' is not a model"), std::string::npos) << out;
}

}  // namespace
}  // namespace tg::test

namespace tg::test {
namespace {

// The buildings' footprints fill the shortest path's obstacle mask: a path across a building goes
// round it (no vertex over the footprint), the one without the mask goes through it.
TEST(QueryFeatures, ShortestPathGoesRoundTheBuildings) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene && t.buildings);
  const std::vector<std::uint8_t> mask = t.scene->buildingMask(t.dem->grid);
  std::size_t blockedCells = 0;
  for (auto v : mask) blockedCells += v;
  EXPECT_GT(blockedCells, 500u);
  const GridGeometry& g = t.dem->grid;
  const auto blockedAt = [&](double x, double y) {
    const int c = int(std::floor((x - g.x0) / g.dx)), r = int(std::floor((y - g.y0) / g.dy));
    return mask[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] != 0;
  };
  int checked = 0;
  for (const Feature& f : t.buildings->features) {
    const auto at = inside(f.geometry.polygons.at(0));
    if (!at || checked >= 5) continue;
    double x0 = 1e300, x1 = -1e300;
    for (const auto& p : f.geometry.polygons[0].rings[0]) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    const double ya = (*at)[1], xa = x0 - 6, xb = x1 + 6;
    if (blockedAt(xa, ya) || blockedAt(xb, ya)) continue;  // an end in another building
    query::PathOptions po;
    po.maxSlopeDegrees = 60;
    const query::GroundPath direct = query::shortestPath(*t.surface, xa, ya, xb, ya, po);
    po.blocked = mask;
    const query::GroundPath around = query::shortestPath(*t.surface, xa, ya, xb, ya, po);
    ASSERT_TRUE(direct.reachable && around.reachable) << around.why;
    bool through = false;
    for (std::size_t i = 1; i < direct.vertices.size(); ++i)
      through = through || blockedAt((direct.vertices[i - 1].x + direct.vertices[i].x) / 2, (direct.vertices[i - 1].y + direct.vertices[i].y) / 2);
    EXPECT_TRUE(through) << "without the mask the path crosses building " << f.fid;
    // every piece lies in one cell (its ends on the cells' edges): its middle names the cell
    for (std::size_t i = 1; i < around.vertices.size(); ++i) {
      const double mx = (around.vertices[i - 1].x + around.vertices[i].x) / 2, my = (around.vertices[i - 1].y + around.vertices[i].y) / 2;
      EXPECT_FALSE(blockedAt(mx, my)) << "building " << f.fid << " at " << mx << ", " << my;
    }
    EXPECT_GT(around.horizontal, direct.horizontal + 1) << "the way round is longer";
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

}  // namespace
}  // namespace tg::test
