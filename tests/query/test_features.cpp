// Buildings and roads in the simulation queries (src/query/features.*, issue 13): sight lines
// against the terrain and the model's building and road triangles (Embree) agree with brute-force
// references (every block, every triangle) on random pairs over the synthetic region and taunton;
// the top surface is the roof of known buildings; the features at a point and in a box are the
// source's buildings with their attributes; the JSON answers carry what blocks; the viewshed with
// buildings is every cell's own line; above-ground heights are above the roof; the shortest path goes
// round buildings and water (a lake; a river crossed only on its road).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <set>

#include "cli/app.hpp"
#include "io/writers.hpp"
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

namespace tg::test {
namespace {

// The viewshed with the buildings and roads is every cell's own line of sight against terrain and
// triangles (query::lineOfSight), targets on a roof or road being that surface plus the target
// height, and the observer above the top surface (or the terrain): 0 disagreements in 4
// configurations around the synthetic town, each where the buildings hide cells the terrain alone
// shows.
TEST(QueryFeatures, ViewshedWithBuildingsIsEveryCellsOwnSightLine) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene && t.buildings);
  const RegionLayout l = regionLayout(regionOptions());
  std::optional<std::array<double, 2>> onRoof;
  for (const Feature& f : t.buildings->features)
    if (!onRoof) onRoof = inside(f.geometry.polygons.at(0));
  ASSERT_TRUE(onRoof);
  struct Case {
    const char* name;
    double x, y, eye, target, radius;
    bool onTop;
    int threads;
  };
  const Case cases[] = {
      {"by the town, eye 1.8 m, ground targets", l.townX - 40.5, l.townY + 0.5, 1.8, 0, 150, true, 2},
      {"by the town, eye 10 m, targets 2 m", l.townX + 0.5, l.townY - 45.5, 10, 2, 150, true, 1},
      {"above the terrain", l.townX - 40.5, l.townY + 0.5, 2, 1, 120, false, 2},
      {"on a roof", (*onRoof)[0], (*onRoof)[1], 2, 0, 150, true, 2},
  };
  const GridGeometry& g = t.dem->grid;
  const double scale = t.dem->verticalUnit > 0 ? t.dem->verticalUnit : 1.0;
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    query::ViewshedOptions o;
    o.observerHeight = k.eye;
    o.targetHeight = k.target;
    o.radius = k.radius;
    o.threads = k.threads;
    const query::Viewshed v = query::viewshed(*t.surface, t.scene.get(), k.x, k.y, o, k.onTop);
    const query::Viewshed bare = query::viewshed(*t.surface, k.x, k.y, o);
    const double base = k.onTop ? *query::topHeight(*t.surface, t.scene.get(), k.x, k.y) : *t.surface->height(k.x, k.y);
    const P3 eye{k.x, k.y, base + k.eye};
    std::size_t tested = 0, visible = 0, wrong = 0, roofs = 0, hiddenByFeatures = 0;
    for (int row = 0; row < g.height; ++row)
      for (int c = 0; c < g.width; ++c) {
        const std::size_t i = std::size_t(row) * std::size_t(g.width) + std::size_t(c);
        const float h = t.dem->at(c, row);
        const double cx = g.cellX(c), cy = g.cellY(row);
        if (std::isnan(h) || std::hypot(cx - k.x, cy - k.y) > k.radius) {
          wrong += v.visible[i] != 0;
          continue;
        }
        ++tested;
        const auto roof = k.onTop ? t.scene->top(cx, cy) : std::nullopt;
        const bool onRoofCell = roof && roof->point.z >= h * scale;
        roofs += onRoofCell;
        const P3 target{cx, cy, (onRoofCell ? roof->point.z : h * scale) + k.target};
        const bool own = query::lineOfSight(*t.surface, t.scene.get(), eye, target).sight.visible;
        visible += own;
        hiddenByFeatures += bare.visible[i] == 255 && !own && !onRoofCell;
        if ((v.visible[i] == 255) != own && ++wrong <= 5) ADD_FAILURE() << "cell " << c << " " << row << ": own line " << own;
      }
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(v.visibleCells, visible);
    EXPECT_EQ(v.roofCells, roofs);
    EXPECT_GT(hiddenByFeatures, 100u) << "the buildings hide cells the terrain shows";
    if (k.onTop) {
      EXPECT_GT(roofs, 100u);
    }
    std::printf("[ viewshed with buildings: %s ] %zu cells, %zu visible (%zu by the terrain alone), %zu hidden by buildings or roads, %zu on roofs or roads\n", k.name,
                tested, visible, bare.visibleCells, hiddenByFeatures, roofs);
  }
}

// --above-ground is above the top surface with a model: an observer 2 m above a roof sees over the
// building's walls that block an observer 2 m above the terrain at the same X,Y (inside the
// building); the answered Z is the roof's (the height answer's top) + 2 within 1 mm; the answer
// names the surface; the batch agrees; "above": "terrain" is the old reading; a bad value is an error.
TEST(QueryFeatures, AboveGroundIsAboveTheRoof) {
  const Theater& t = synthetic();
  ASSERT_TRUE(t.scene && t.buildings);
  query::Terrain terrain{"LoadedDEM", *t.surface};
  terrain.features = t.scene.get();
  int checked = 0;
  for (const Feature& f : t.buildings->features) {
    const auto at = inside(f.geometry.polygons.at(0));
    if (!at || checked >= 6) continue;
    const double x = (*at)[0], y = (*at)[1];
    query::QueryParams h;
    h.kind = "height";
    h.at = {x, y};
    const Json height = query::answer(terrain, h).json;
    if (height["top"]["kind"] != "building") continue;
    const double roof = height["top"]["height"].get<double>(), ground = height["height"].get<double>();
    // a target 60 m away, 2 m above the top surface there: seen from the roof, not from inside
    bool found = false;
    for (int dir = 0; dir < 16 && !found; ++dir) {
      const double a = dir * std::numbers::pi / 8, tx = x + 60 * std::cos(a), ty = y + 60 * std::sin(a);
      query::QueryParams q;
      q.kind = "los";
      q.from = {x, y, 2};
      q.to = {tx, ty, 2};
      q.aboveGround = true;
      const Json top = query::answer(terrain, q).json;
      q.above = "terrain";
      const Json low = query::answer(terrain, q).json;
      if (!(top["visible"] == true && low["visible"] == false)) continue;
      found = true;
      EXPECT_NEAR(top["from"][2].get<double>(), roof + 2, 1e-3);
      EXPECT_NEAR(low["from"][2].get<double>(), ground + 2, 1e-3);
      EXPECT_EQ(top["above_ground"]["surface"], "top");
      EXPECT_EQ(top["above_ground"]["from"]["kind"], "building");
      EXPECT_NEAR(top["above_ground"]["from"]["height"].get<double>(), roof, 1e-9);
      EXPECT_EQ(low["above_ground"]["surface"], "terrain");
      EXPECT_EQ(low["obstruction"]["blocked_by"]["kind"], "building") << "the inside observer is blocked by a wall or the roof";
      // "above" alone implies above ground; the batch reads the same
      query::QueryParams b;
      b.above = "top";
      q.aboveGround = false;
      q.above = "top";
      EXPECT_EQ(query::answer(terrain, q).json["from"], top["from"]);
      const std::vector<std::vector<double>> from = {{x, y, 2}}, to = {{tx, ty, 2}};
      const Json batch = query::losBatch(terrain, from, to, b);
      EXPECT_EQ(batch["results"][0]["from"], top["from"]);
      EXPECT_EQ(batch["results"][0]["visible"], true);
      EXPECT_EQ(batch["results"][0]["above_ground"]["from"]["kind"], "building");
    }
    checked += found;
  }
  EXPECT_GE(checked, 3);
  query::QueryParams bad;
  bad.kind = "los";
  bad.from = {t.dem->grid.cellX(10), t.dem->grid.cellY(10), 2};
  bad.to = {t.dem->grid.cellX(20), t.dem->grid.cellY(20), 2};
  bad.above = "roof";
  try {
    query::answer(terrain, bad);
    ADD_FAILURE() << "above 'roof' was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is not top or terrain"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tg::test

namespace tg::test {
namespace {

// Water in the shortest path's obstacles: a 200 x 160 m slope at 1 m (EPSG:32632) with a lake in
// its middle, and a 20 m river across its whole width, with and without a road crossing it
// (addWaterToMesh stops the water a cell before roads: the crossing is dry).
constexpr double kWx = 500000, kWy = 5200000;
constexpr int kWw = 200, kWh = 160;

struct WaterTheater {
  fs::path desc;
  std::shared_ptr<const ElevationRaster> dem;
  std::unique_ptr<query::TerrainSurface> surface;
  std::vector<std::array<double, 2>> lake;  // the lake's ring, local metres
};

bool inRing(const std::vector<std::array<double, 2>>& ring, double x, double y) {
  bool r = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
    if ((ring[i][1] > y) != (ring[j][1] > y) && x < (ring[j][0] - ring[i][0]) * (y - ring[i][1]) / (ring[j][1] - ring[i][1]) + ring[i][0]) r = !r;
  return r;
}

const WaterTheater& waterTheater() {
  static const WaterTheater w = [] {
    WaterTheater r;
    const fs::path dir = scratchDir("query_water_paths");
    ElevationRaster dem;
    dem.grid = {kWw, kWh, kWx, kWy + kWh, 1.0, -1.0};
    dem.crs = Crs::fromUser("EPSG:32632");
    dem.z.resize(dem.grid.cells());
    for (int row = 0; row < kWh; ++row)
      for (int c = 0; c < kWw; ++c) {
        const double x = c + 0.5, y = kWh - row - 0.5;
        dem.z[std::size_t(row) * kWw + std::size_t(c)] = float(100 + 0.03 * x + 0.01 * y + 0.3 * std::sin(x / 9) * std::cos(y / 11));
      }
    writeElevationGeoTiff(dem, dir / "dem.tif");
    const auto layer = [&](const std::string& name, const std::string& field, const std::string& value, Geometry geometry) {
      FeatureSet s;
      s.layer = name;
      s.crs = dem.crs;
      s.fields = {{Field::Type::String, field}};
      Feature f;
      f.fid = 1;
      f.geometry = std::move(geometry);
      f.attributes = {value};
      s.features.push_back(std::move(f));
      writeFeatures(s, dir / (name + ".geojson"));
    };
    const auto line = [](std::vector<std::array<double, 2>> pts) {
      Geometry g;
      g.type = Geometry::Type::Line;
      g.lines.emplace_back();
      for (const auto& p : pts) g.lines.back().push_back({kWx + p[0], kWy + p[1]});
      return g;
    };
    Geometry lake;
    lake.type = Geometry::Type::Polygon;
    lake.polygons.emplace_back();
    lake.polygons[0].rings.emplace_back();
    for (int k = 0; k < 16; ++k) {
      const double a = 2 * std::numbers::pi * k / 16;
      r.lake.push_back({100 + 22 * std::cos(a), 80 + 18 * std::sin(a)});
      lake.polygons[0].rings[0].push_back({kWx + r.lake.back()[0], kWy + r.lake.back()[1]});
    }
    layer("lake", "natural", "water", lake);
    layer("river", "waterway", "river", line({{215, 80}, {100, 80}, {-15, 80}}));  // downstream: west, downhill
    layer("road", "highway", "residential", line({{100, -10}, {100, 170}}));
    const auto src = [&](const std::string& id, const std::string& file) {
      return Json{{"id", id}, {"type", "localAccess"}, {"path", (dir / file).string()}, {"crs", "EPSG:32632"}};
    };
    const auto water = [](const std::string& id, const std::string& features) {
      return Json{{"operation", "addWaterToMesh"}, {"id", id}, {"args", {{"features", features}}}};
    };
    Json roads = {{"operation", "addRoadsToMesh"}, {"id", "WithRoad"}, {"args", {{"features", "RoadF"}}}};
    roads["then"] = Json::array({water("RiverAndRoad", "RiverF")});
    Json mesh = {{"operation", "HeightMapToMesh"}, {"input", "Height"}, {"id", "Terrain"}, {"args", {{"mode", "grid"}}}};
    mesh["then"] = Json::array({water("Lake", "LakeF"), water("River", "RiverF"), roads});
    Json d;
    d["Sources"] = Json::array({src("D", "dem.tif"), src("L", "lake.geojson"), src("R", "river.geojson"), src("W", "road.geojson")});
    d["Sources"][0]["format"] = "GTiff";
    d["Populate"] = Json::array({{{"source", "D"}, {"id", "Height"}}, {{"source", "L"}, {"id", "LakeF"}}, {{"source", "R"}, {"id", "RiverF"}},
                                 {{"source", "W"}, {"id", "RoadF"}}});
    d["Build"] = Json::array({mesh});
    d["Outputs"] = Json::array({{{"format", "GLTF"}, {"data", {"Lake"}}, {"file", "lake.glb"}}});
    r.desc = dir / "water.json";
    std::ofstream(r.desc) << d.dump(1);
    App app;
    r.dem = evaluated<ElevationRaster>(app, r.desc, "Height");
    if (r.dem) r.surface = std::make_unique<query::TerrainSurface>(*r.dem);
    return r;
  }();
  return w;
}

std::unique_ptr<FeatureScene> waterScene(const std::string& id) {
  App app;
  const auto model = evaluated<Model>(app, waterTheater().desc, id);
  return model ? std::make_unique<FeatureScene>(model, id) : nullptr;
}

// Whether a piece of the path (its middle: each piece lies in one cell) is over a cell the mask flags.
bool overMask(const GridGeometry& g, const std::vector<std::uint8_t>& mask, const query::Point3& a, const query::Point3& b, std::uint8_t flag) {
  const double mx = (a.x + b.x) / 2, my = (a.y + b.y) / 2;
  const int c = int(std::floor((mx - g.x0) / g.dx)), r = int(std::floor((my - g.y0) / g.dy));
  return (mask[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] & flag) != 0;
}

// Round a lake: the path between points either side of it has no vertex (and no piece) inside its
// polygon and is longer than the straight path; without the water the path crosses it. The CLI
// takes the addWaterToMesh model of the Outputs and names the obstacles in its answer.
TEST(QueryFeatures, ShortestPathGoesRoundALake) {
  const WaterTheater& w = waterTheater();
  ASSERT_TRUE(w.surface);
  const auto scene = waterScene("Lake");
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->waterMeshCount(), 1u);
  const GridGeometry& g = w.dem->grid;
  const std::vector<std::uint8_t> mask = scene->obstacleMask(g);
  std::size_t water = 0;
  for (auto v : mask) water += (v & FeatureScene::kWaterCell) != 0;
  EXPECT_GT(water, 1000u) << "the lake covers about 1,240 m2";
  const double ax = kWx + 60, ay = kWy + 80.2, bx = kWx + 140, by = kWy + 80.2;
  query::PathOptions po;
  const query::GroundPath direct = query::shortestPath(*w.surface, ax, ay, bx, by, po);
  po.blocked = mask;
  const query::GroundPath round = query::shortestPath(*w.surface, ax, ay, bx, by, po);
  ASSERT_TRUE(direct.reachable && round.reachable) << round.why;
  bool through = false;
  for (const auto& v : direct.vertices) through = through || inRing(w.lake, v.x - kWx, v.y - kWy);
  EXPECT_TRUE(through) << "without the water the path crosses the lake";
  std::size_t insideLake = 0, overWater = 0;
  for (std::size_t i = 0; i < round.vertices.size(); ++i) {
    insideLake += inRing(w.lake, round.vertices[i].x - kWx, round.vertices[i].y - kWy);
    if (i > 0) overWater += overMask(g, mask, round.vertices[i - 1], round.vertices[i], FeatureScene::kWaterCell);
  }
  EXPECT_EQ(insideLake, 0u);
  EXPECT_EQ(overWater, 0u);
  const query::Drape straight = query::drape(*w.surface, ax, ay, bx, by);
  EXPECT_GT(round.length, straight.length + 5) << "round the lake is longer";
  EXPECT_GT(round.waterCells, 1000u);
  std::printf("[ round the lake ] straight %.2f m, round it %.2f m (%zu vertices), %zu water cells in the box\n", straight.length, round.length,
              round.vertices.size(), round.waterCells);
  std::string out;
  char from[64], to[64];
  std::snprintf(from, sizeof from, "%.3f,%.3f", ax, ay);
  std::snprintf(to, sizeof to, "%.3f,%.3f", bx, by);
  ASSERT_EQ(run({theatergenExe().string(), "-q", "query", w.desc.string(), "distance", "--from", from, "--to", to}, &out), 0) << out;
  const Json j = Json::parse(out);
  EXPECT_EQ(j["obstacles"]["model"], "Lake");
  EXPECT_EQ(j["obstacles"]["water_cells"].get<std::size_t>(), round.waterCells);
  EXPECT_EQ(j["obstacles"]["building_cells"], 0);
  EXPECT_NEAR(j["shortest"]["length"].get<double>(), round.length, 1e-6);
}

// A river across the whole area: no path from one bank to the other, and the answer says why; with
// a road over it (addWaterToMesh keeps the road's cells dry) the path crosses on the road.
TEST(QueryFeatures, ShortestPathCrossesARiverOnlyOnItsRoad) {
  const WaterTheater& w = waterTheater();
  ASSERT_TRUE(w.surface);
  const GridGeometry& g = w.dem->grid;
  const double ax = kWx + 50.3, ay = kWy + 40.2, bx = kWx + 75.3, by = kWy + 130.2;  // the straight path crosses at x = 61
  const auto river = waterScene("River");
  ASSERT_TRUE(river);
  const std::vector<std::uint8_t> mask = river->obstacleMask(g);
  int dryColumns = 0;
  for (int c = 0; c < g.width; ++c) {
    bool wet = false;
    for (int r = 0; r < g.height; ++r) wet = wet || mask[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] != 0;
    dryColumns += !wet;
  }
  EXPECT_EQ(dryColumns, 0) << "the river spans the whole width";
  query::Terrain terrain{"Height", *w.surface, mask};
  terrain.features = river.get();
  query::QueryParams q;
  q.kind = "distance";
  q.from = {ax, ay};
  q.to = {bx, by};
  const Json none = query::answer(terrain, q).json;
  EXPECT_EQ(none["shortest"]["reachable"], false);
  const std::string why = none["shortest"].value("why", "");
  EXPECT_NE(why.find("avoiding NoData and the obstacles"), std::string::npos) << why;
  EXPECT_NE(why.find("of water"), std::string::npos) << why;
  EXPECT_FALSE(none.contains("path"));
  EXPECT_GT(none["obstacles"]["water_cells"].get<std::size_t>(), 1000u);
  std::printf("[ a river across ] %s\n", why.c_str());

  const auto bridged = waterScene("RiverAndRoad");
  ASSERT_TRUE(bridged);
  const std::vector<std::uint8_t> crossing = bridged->obstacleMask(g);
  query::PathOptions po;
  po.blocked = crossing;
  const query::GroundPath p = query::shortestPath(*w.surface, ax, ay, bx, by, po);
  ASSERT_TRUE(p.reachable) << p.why;
  double farthest = 0;  // from the road, of the path's pieces in the river's band
  std::size_t inBand = 0, overWater = 0;
  for (std::size_t i = 1; i < p.vertices.size(); ++i) {
    const double mx = (p.vertices[i - 1].x + p.vertices[i].x) / 2 - kWx, my = (p.vertices[i - 1].y + p.vertices[i].y) / 2 - kWy;
    overWater += overMask(g, crossing, p.vertices[i - 1], p.vertices[i], FeatureScene::kWaterCell);
    if (std::fabs(my - 80) < 9) ++inBand, farthest = std::max(farthest, std::fabs(mx - 100));
  }
  EXPECT_EQ(overWater, 0u);
  EXPECT_GT(inBand, 0u);
  EXPECT_LT(farthest, 8.0) << "the path crosses the river on the road at x = 100";
  EXPECT_GT(p.length, query::drape(*w.surface, ax, ay, bx, by).length + 10);
  std::printf("[ a river with a road ] the path crosses within %.2f m of the road's axis, %.2f m long\n", farthest, p.length);
}

}  // namespace
}  // namespace tg::test
