// `theatergen serve` with a model's buildings and roads (src/serve, src/query/features.*, issue 13):
// over the synthetic terrain with one hand-made building (a 10 m cube of known roof) and one road
// quad, /features lists them at a point and in a box with their attributes, /height carries the
// roof as the top surface, /los and /los/batch name the building that blocks (the library's
// answer), the OpenAPI document has /features, and bad requests get their 400s.
#include <gtest/gtest.h>

#include "query/answers.hpp"
#include "serve_helpers.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

using query::Point3;

const query::TerrainSurface& surface() {
  static const query::TerrainSurface s(regionDem({}, 300, 300));
  return s;
}

Json parsed(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no answer";
  if (!r) return {};
  return Json::parse(r->body, nullptr, false);
}

struct Fixture {
  double bx = 0, by = 0;  // the building's south-west corner (map)
  double roof = 0;        // its roof height
  double ry = 0;          // the road's south edge (map), east-west from bx - 60 to bx - 10, 4 m wide
  std::shared_ptr<Model> model = std::make_shared<Model>();
  std::unique_ptr<query::FeatureScene> scene;
};

// A building of 10 x 10 m, 20 m above the highest ground under it; a road quad 0.3 m above the ground.
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    const GridGeometry& g = surface().raster().grid;
    const double x0 = g.cellX(0), y0 = g.cellY(g.height - 1);
    x.model->frame.crs = surface().raster().crs;
    x.model->frame.origin = {x0, y0, 0};
    x.bx = x0 + 150;
    x.by = y0 + 150;
    double ground = -1e9;
    for (double dx : {0.0, 5.0, 10.0})
      for (double dy : {0.0, 5.0, 10.0}) ground = std::max(ground, *surface().height(x.bx + dx, x.by + dy));
    x.roof = std::round(ground + 20);
    Mesh b;
    b.name = "buildings";
    b.role = MeshRole::Buildings;
    const double e = x.bx - x0, n = x.by - y0, lo = ground - 30;
    const double c[8][3] = {{e, n, lo}, {e + 10, n, lo}, {e + 10, n + 10, lo}, {e, n + 10, lo},
                            {e, n, x.roof}, {e + 10, n, x.roof}, {e + 10, n + 10, x.roof}, {e, n + 10, x.roof}};
    for (const auto& p : c)
      for (double v : p) b.positions.push_back(float(v));
    b.indices = {4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
    b.featureIds.assign(8, 0);
    auto bt = std::make_shared<PropertyTable>();
    bt->name = "building";
    bt->fields = {{Field::Type::String, "name"}, {Field::Type::Real, "roof_m"}};
    bt->rows = {{std::string("Town Hall"), x.roof}};
    b.table = bt;
    Mesh r;
    r.name = "roads";
    r.role = MeshRole::Roads;
    x.ry = x.by + 2;
    for (double rx : {x.bx - 60, x.bx - 10})
      for (double ry : {x.ry, x.ry + 4}) {
        r.positions.push_back(float(rx - x0));
        r.positions.push_back(float(ry - y0));
        r.positions.push_back(float(*surface().height(rx, ry) + 0.3));
      }
    r.indices = {0, 2, 3, 0, 3, 1};
    r.featureIds.assign(4, 0);
    auto rt = std::make_shared<PropertyTable>();
    rt->name = "road";
    rt->fields = {{Field::Type::String, "name"}};
    rt->rows = {{std::string("Rue de la Paix")}};
    r.table = rt;
    Mesh w;  // a pond of 20 x 30 m east of the building (the shortest path's obstacle)
    w.name = "pond";
    w.role = MeshRole::Water;
    for (double wx : {x.bx + 40, x.bx + 60})
      for (double wy : {x.by - 10, x.by + 20}) {
        w.positions.push_back(float(wx - x0));
        w.positions.push_back(float(wy - y0));
        w.positions.push_back(float(*surface().height(wx, wy)));
      }
    w.indices = {0, 2, 3, 0, 3, 1};
    x.model->meshes = {std::move(b), std::move(r), std::move(w)};
    x.scene = std::make_unique<query::FeatureScene>(x.model, "Theater");
    return x;
  }();
  return f;
}

std::string text(double a, double b) { return std::to_string(a) + "," + std::to_string(b); }

TEST(ServeFeatures, FeaturesHeightAndSightLinesNameTheBuildingsAndRoads) {
  const Fixture& f = fixture();
  serve::ServeOptions o;
  o.features = f.scene.get();
  RunningServer srv(surface(), {}, o);
  auto c = srv.client();
  // a point in the building: it alone, with its attributes
  const Json at = parsed(c.Get("/features?at=" + text(f.bx + 5, f.by + 5)));
  ASSERT_EQ(at["count"], 1) << at.dump();
  EXPECT_EQ(at["features"][0]["kind"], "building");
  EXPECT_EQ(at["features"][0]["attributes"]["name"], "Town Hall");
  EXPECT_EQ(at["model"], "Theater");
  // on the road: the road and its name
  const Json road = parsed(c.Post("/features", Json{{"at", {f.bx - 30, f.ry + 2}}}.dump(), "application/json"));
  ASSERT_EQ(road["count"], 1) << road.dump();
  EXPECT_EQ(road["features"][0]["kind"], "road");
  EXPECT_EQ(road["features"][0]["attributes"]["name"], "Rue de la Paix");
  // a box over both; one away from both
  const Json both = parsed(c.Post("/features", Json{{"box", {f.bx - 40, f.by, f.bx + 2, f.by + 3}}}.dump(), "application/json"));
  EXPECT_EQ(both["count"], 2) << both.dump();
  const Json none = parsed(c.Get("/features?box=" + text(f.bx + 20, f.by) + "," + text(f.bx + 30, f.by + 10)));
  EXPECT_EQ(none["count"], 0) << none.dump();
  // the roof as the top surface beside the terrain's height
  const Json h = parsed(c.Get("/height?at=" + text(f.bx + 5, f.by + 5)));
  EXPECT_EQ(h["top"]["kind"], "building");
  EXPECT_NEAR(h["top"]["height"].get<double>(), f.roof, 1e-4);
  EXPECT_NEAR(h["height"].get<double>(), *surface().height(f.bx + 5, f.by + 5), 1e-9);
  const Json off = parsed(c.Get("/height?at=" + text(f.bx + 30, f.by + 5)));
  EXPECT_EQ(off["top"]["kind"], "terrain");
  EXPECT_EQ(off["top"]["height"], off["height"]);
  // a line 5 m under the roof from 40 m west of the building into it: blocked by its west wall
  const Point3 a{f.bx - 40, f.by + 5, f.roof - 5}, b{f.bx + 5, f.by + 5, f.roof - 5};
  const Json los = parsed(c.Get("/los?from=" + text(a.x, a.y) + "," + std::to_string(a.z) + "&to=" + text(b.x, b.y) + "," + std::to_string(b.z)));
  ASSERT_FALSE(los["visible"].get<bool>()) << los.dump();
  EXPECT_EQ(los["obstruction"]["blocked_by"]["kind"], "building");
  EXPECT_EQ(los["obstruction"]["blocked_by"]["attributes"]["name"], "Town Hall");
  EXPECT_NEAR(los["obstruction"]["distance"].get<double>(), 40, 1e-6);
  EXPECT_NEAR(los["obstruction"]["point"][0].get<double>(), f.bx, 1e-6);
  const query::Obstructed lib = query::lineOfSight(surface(), f.scene.get(), a, b);
  EXPECT_DOUBLE_EQ(los["obstruction"]["distance"].get<double>(), lib.sight.distance);
  const Json batch = parsed(c.Post("/los/batch", Json{{"from", {{a.x, a.y, a.z}, {a.x, a.y, f.roof + 5}}}, {"to", {{b.x, b.y, b.z}, {b.x + 20, b.y, f.roof + 5}}}}.dump(),
                                   "application/json"));
  ASSERT_EQ(batch["results"].size(), 2u);
  EXPECT_EQ(batch["results"][0]["obstruction"]["blocked_by"]["kind"], "building");
  EXPECT_DOUBLE_EQ(batch["results"][0]["obstruction"]["distance"].get<double>(), lib.sight.distance);
  EXPECT_TRUE(batch["results"][1]["visible"].get<bool>()) << "5 m over the roof: " << batch["results"][1].dump();
  // the OpenAPI document has the endpoint and its parameters
  const Json doc = parsed(c.Get("/openapi.json"));
  ASSERT_TRUE(doc["paths"].contains("/features"));
  for (const char* p : {"at", "box", "crs"}) EXPECT_TRUE(doc["paths"]["/features"]["post"]["requestBody"]["content"]["application/json"]["schema"]["properties"].contains(p)) << p;
  EXPECT_TRUE(doc["components"]["schemas"].contains("features"));
  // bad requests: 400 with an error and a hint, and the server keeps serving
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"/features", "needs --at"}, {"/features?box=1,2,3", "4 numbers"}, {"/features?box=nan,5170100,1840100,5170200", "not finite"},
      {"/features?boxx=1,2,3,4", "did you mean 'box'"}, {"/features?at=" + text(f.bx, f.by) + "&box=1,2,3,4", "one of them"},
      {"/features?box=1840200,5170100,1840100,5170200", "XMIN > XMAX"}, {"/features?at=0,0", "outside the terrain"}};
  for (const auto& [url, why] : bad) {
    const auto r = c.Get(url);
    ASSERT_TRUE(r) << url;
    EXPECT_EQ(r->status, 400) << url;
    const Json j = Json::parse(r->body, nullptr, false);
    EXPECT_NE((j.value("error", "") + " " + j.value("hint", "")).find(why.substr(0, 6) == "needs " ? "needs " : why), std::string::npos) << url << ": " << r->body;
    EXPECT_TRUE(j.contains("hint")) << url;
    EXPECT_EQ(c.Get("/height?at=" + text(f.bx + 5, f.by + 5))->status, 200) << "still serving after " << url;
  }
}

// /los and /los/batch read above_ground Z above the roof by default (above=top) and above the
// terrain with above=terrain; /viewshed's eye is above the roof; a bad 'above' is a 400; /distance
// goes round the pond of the obstacle mask and names it.
TEST(ServeFeatures, AboveGroundIsAboveTheRoofAndPathsGoRoundWater) {
  const Fixture& f = fixture();
  const std::vector<std::uint8_t> mask = f.scene->obstacleMask(surface().raster().grid);
  serve::ServeOptions o;
  o.features = f.scene.get();
  o.blocked = mask;
  RunningServer srv(surface(), {}, o);
  auto c = srv.client();
  const std::string from = text(f.bx + 5, f.by + 5) + ",2", to = text(f.bx - 60, f.by + 5) + ",2";
  const Json top = parsed(c.Get("/los?from=" + from + "&to=" + to + "&above_ground=true"));
  EXPECT_NEAR(top["from"][2].get<double>(), f.roof + 2, 1e-3) << top.dump();
  EXPECT_EQ(top["above_ground"]["surface"], "top");
  EXPECT_EQ(top["above_ground"]["from"]["attributes"]["name"], "Town Hall");
  const Json low = parsed(c.Get("/los?from=" + from + "&to=" + to + "&above=terrain"));
  EXPECT_NEAR(low["from"][2].get<double>(), *surface().height(f.bx + 5, f.by + 5) + 2, 1e-3) << low.dump();
  EXPECT_EQ(low["visible"], false);
  EXPECT_EQ(low["obstruction"]["blocked_by"]["kind"], "building") << "inside the building, its wall blocks";
  const Json batch = parsed(c.Post("/los/batch", Json{{"from", {{f.bx + 5, f.by + 5, 2}}}, {"to", {{f.bx - 60, f.by + 5, 2}}}, {"above", "top"}}.dump(), "application/json"));
  EXPECT_EQ(batch["results"][0]["from"], top["from"]) << batch.dump();
  const Json vs = parsed(c.Get("/viewshed?at=" + text(f.bx + 5, f.by + 5) + "&radius=60&observer_height=1.5"));
  EXPECT_NEAR(vs["eye"][2].get<double>(), f.roof + 1.5, 1e-3) << vs.dump().substr(0, 400);
  EXPECT_EQ(vs["above"], "top");
  EXPECT_GT(vs["roof_cells"].get<int>(), 50) << "the roof's cells are targets on the roof";
  for (const std::string& url : {"/los?from=" + from + "&to=" + to + "&above=roof", "/viewshed?at=" + text(f.bx + 5, f.by + 5) + "&radius=60&above=1"}) {
    const auto r = c.Get(url);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << url;
    EXPECT_NE(r->body.find("not \\\"top\\\" or \\\"terrain\\\""), std::string::npos) << r->body;
  }
  const Json d = parsed(c.Get("/distance?from=" + text(f.bx + 30, f.by + 5) + "&to=" + text(f.bx + 70, f.by + 5) + "&max_slope=60"));
  ASSERT_EQ(d["shortest"]["reachable"], true) << d.dump().substr(0, 400);
  EXPECT_GT(d["obstacles"]["water_cells"].get<int>(), 400) << d["obstacles"].dump();
  EXPECT_EQ(d["obstacles"]["model"], "Theater");
  for (const Json& v : d["path"]["geometry"]["coordinates"]) {
    const double x = v[0].get<double>(), y = v[1].get<double>();
    EXPECT_FALSE(x > f.bx + 40.5 && x < f.bx + 59.5 && y > f.by - 9.5 && y < f.by + 19.5) << "a vertex in the pond at " << x << ", " << y;
  }
  EXPECT_GT(d["shortest"]["horizontal"].get<double>(), 45) << "round the pond";
}

TEST(ServeFeatures, WithoutAModelFeaturesIsA400AndSightLinesAreTheTerrains) {
  RunningServer srv(surface(), {});
  auto c = srv.client();
  const auto r = c.Get("/features?at=" + text(fixture().bx + 5, fixture().by + 5));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("no model"), std::string::npos) << r->body;
  const Json h = parsed(c.Get("/height?at=" + text(fixture().bx + 5, fixture().by + 5)));
  EXPECT_FALSE(h.contains("top")) << "no top surface without a model";
}

}  // namespace
}  // namespace tg::test

namespace tg::test {
namespace {

// serve --landcover: /height carries the class and its properties at the point, as query's.
TEST(ServeFeatures, HeightCarriesTheLandCoverClass) {
  const Fixture& f = fixture();
  LandCoverRaster lc;
  lc.grid.width = lc.grid.height = 320;
  lc.grid.x0 = -10;
  lc.grid.y0 = 310;
  lc.grid.dx = 1;
  lc.grid.dy = -1;
  lc.layers.emplace_back();
  std::vector<std::uint8_t>& classes = lc.layers[0].classes;
  classes.assign(lc.grid.cells(), 0);
  for (int r = 0; r < 320; ++r)
    for (int c = 0; c < 160; ++c) classes[std::size_t(r) * 320 + std::size_t(c)] = 1;  // the west half: forest
  auto table = std::make_shared<PropertyTable>();
  table->fields = {{Field::Type::String, "class"}, {Field::Type::Real, "friction"}};
  table->rows = {{std::string("none"), std::monostate{}}, {std::string("forest"), 0.6}};
  lc.layers[0].table = table;
  serve::ServeOptions o;
  o.landCover = &lc;
  o.landCoverFrame = f.model->frame;
  RunningServer srv(surface(), {}, o);
  auto c = srv.client();
  const double x0 = f.model->frame.origin[0], y0 = f.model->frame.origin[1];
  const Json west = parsed(c.Get("/height?at=" + text(x0 + 40, y0 + 100)));
  EXPECT_EQ(west["landcover"]["value"], 1) << west.dump();
  EXPECT_EQ(west["landcover"]["class"], "forest");
  EXPECT_DOUBLE_EQ(west["landcover"]["friction"].get<double>(), 0.6);
  const Json east = parsed(c.Get("/height?at=" + text(x0 + 250, y0 + 100)));
  EXPECT_EQ(east["landcover"]["value"], 0) << east.dump();
  EXPECT_EQ(east["landcover"]["class"], "none");
  EXPECT_TRUE(parsed(c.Get("/openapi.json"))["components"]["schemas"]["height"]["properties"].contains("landcover"));
}

}  // namespace
}  // namespace tg::test
