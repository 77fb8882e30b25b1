// Queries over a built theater alone (cli/built_theater.hpp, issue 13: "theatergen query DIR"):
// the synthetic region's theater built once (a GLB and a 3D Tiles output, with the node cache),
// then the same height, los, features and distance queries asked through the description and
// through the output folder, the GLB and the tileset: the JSON answers are identical. Without the
// cache the description the files record answers; without both, a clear error. And degree
// terrains (query/geographic.hpp): the region's DEM loaded in EPSG:4326 answers heights and sight
// lines as the projected original does.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "query/answers.hpp"
#include "query/geographic.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;

RegionOptions options() {
  RegionOptions o;
  o.width = o.height = 600;
  o.ortho = false;
  o.lasDensity = 0;
  return o;
}

std::string xy(double x, double y) { return std::to_string(x) + "," + std::to_string(y); }
std::string xyz(double x, double y, double z) { return xy(x, y) + "," + std::to_string(z); }

// The region's DEM, buildings and roads: meshed, built as theater.glb and tiles (tileset.json)
// into `out`, the description in `dir`.
struct Built {
  fs::path dir, desc, out;
  RegionFiles files;
  RegionLayout layout;
  double roofX = 0, roofY = 0;  // inside the first building's footprint (the mean of its outer ring's corners)
};

fs::path writeDescription(const fs::path& dir, const RegionFiles& f, const std::string& crs, const std::string& demCrs) {
  const Json d = {
      {"Sources",
       {{{"id", "SD"}, {"type", "localAccess"}, {"path", f.dem.string()}, {"format", "GTiff"}, {"crs", crs}},
        {{"id", "SB"}, {"type", "localAccess"}, {"path", f.buildings.string()}, {"crs", crs}},
        {{"id", "SR"}, {"type", "localAccess"}, {"path", f.roads.string()}, {"crs", crs}}}},
      {"Populate",
       {{{"source", "SD"}, {"id", "LoadedDEM"}, {"crs", demCrs}},
        {{"source", "SB"}, {"id", "LoadedBuildings"}, {"crs", crs}},
        {{"source", "SR"}, {"id", "LoadedRoads"}, {"crs", crs}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedDEM"}, {"id", "TerrainMesh"}, {"args", {{"mode", "grid"}}},
         {"then",
          {{{"operation", "addBuildingsToMesh"}, {"id", "WithBuildings"}, {"args", {{"features", "LoadedBuildings"}, {"height_attribute", "height"}}},
            {"then", {{{"operation", "addRoadsToMesh"}, {"id", "Theater"}, {"args", {{"features", "LoadedRoads"}}}}}}}}}}}},
      {"Outputs",
       {{{"format", "GLTF"}, {"data", {"Theater"}}, {"file", "theater.glb"}},
        {{"format", "3DTILES"}, {"data", {"Theater"}}, {"file", "tileset.json"}}}}};
  const fs::path file = dir / "theater.json";
  std::ofstream(file) << d.dump(1);
  return file;
}

const Built& built() {
  static const Built b = [] {
    Built r;
    r.dir = scratchDir("query_built_theater");
    const RegionOptions o = options();
    r.files = generateRegion(o, r.dir);
    r.layout = regionLayout(o);
    r.desc = writeDescription(r.dir, r.files, o.crs, o.crs);
    r.out = r.dir / "out";
    std::string log;
    EXPECT_EQ(run({theatergenExe().string(), "-q", "build", r.desc.string(), "-o", r.out.string()}, &log), 0) << log;
    Diagnostics diags;
    const DataValue v = App().evaluate(r.desc, "LoadedBuildings", {}, diags, App::BuildOptions{});
    const auto* fs = std::get_if<std::shared_ptr<const FeatureSet>>(&v);
    if (fs && *fs && !(*fs)->features.empty() && !(*fs)->features[0].geometry.polygons.empty()) {
      const Ring& ring = (*fs)->features[0].geometry.polygons[0].rings.at(0);
      for (const Point3& c : ring) r.roofX += c.x / double(ring.size()), r.roofY += c.y / double(ring.size());
    }
    return r;
  }();
  return b;
}

Json ask(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {theatergenExe().string(), "-q", "query"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string out;
  const int rc = run(argv, &out);
  EXPECT_EQ(rc, 0) << out;
  try {
    return Json::parse(out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not JSON: " << out;
    return {};
  }
}

// The queries of the comparison: the town's roof and road, a line meeting building 6's wall, the
// features of the town, a short ground distance across it.
std::vector<std::vector<std::string>> queries(const Built& b) {
  const double x = b.layout.townX, y = b.layout.townY;
  return {{"height", "--at", xy(x, y)},
          {"height", "--at", xy(b.roofX, b.roofY)},
          {"height", "--at", xy(x - 37.3, y + 12.9)},
          {"los", "--from", xyz(x - 60, y, 5), "--to", xyz(x + 60, y, 5), "--above-ground"},
          {"los", "--from", xyz(x - 200, y - 150, 30), "--to", xyz(x + 150, y + 120, 2), "--above-ground", "--curvature"},
          {"features", "--box", xy(x - 20, y - 20) + "," + xy(x + 20, y + 20)},
          {"distance", "--from", xy(x - 60, y - 5), "--to", xy(x + 60, y + 5)}};
}

TEST(QueryBuiltTheater, FolderGlbAndTilesetAnswerAsTheDescription) {
  const Built& b = built();
  ASSERT_TRUE(fs::exists(b.out / "theater.glb"));
  ASSERT_TRUE(fs::exists(b.out / "tileset.json"));
  ASSERT_TRUE(fs::exists(b.out / ".theatergen-cache" / "ids.json")) << "the build names its cached nodes";
  int blocked = 0, withTop = 0;
  for (const auto& q : queries(b)) {
    std::vector<std::string> byDesc = {b.desc.string()};
    byDesc.insert(byDesc.end(), q.begin(), q.end());
    const Json want = ask(byDesc);
    ASSERT_TRUE(want.is_object());
    if (want.contains("obstruction")) ++blocked;
    if (want.contains("top") && want["top"]["kind"] == "building") ++withTop;
    for (const fs::path& theater : {b.out, b.out / "theater.glb", b.out / "tileset.json"}) {
      std::vector<std::string> byDir = {theater.string()};
      byDir.insert(byDir.end(), q.begin(), q.end());
      EXPECT_EQ(ask(byDir), want) << theater << " " << q.front();
    }
  }
  EXPECT_GE(blocked, 1) << "a line meets a building";
  EXPECT_GE(withTop, 1) << "a height answers a roof";
  std::printf("%zu queries: identical answers through the description, the folder, the GLB and the tileset\n", queries(b).size());
}

// Without its cache, the folder answers through the description its files record; without both,
// an error saying what is missing and what would work. An empty folder is no theater.
TEST(QueryBuiltTheater, WithoutCacheTheRecordedDescriptionAnswersElseAClearError) {
  const Built& b = built();
  const fs::path copy = b.dir / "out_nocache";
  fs::remove_all(copy);
  fs::create_directories(copy);
  fs::copy_file(b.out / "theater.glb", copy / "theater.glb");
  fs::copy_file(b.desc, copy / "theater.json");  // its sources are absolute paths
  const auto q = queries(b)[3];  // the line meeting building 6's wall
  std::vector<std::string> byDesc = {b.desc.string()}, byCopy = {copy.string()};
  byDesc.insert(byDesc.end(), q.begin(), q.end());
  byCopy.insert(byCopy.end(), q.begin(), q.end());
  // the GLB records its description by name alone (it lay outside the output folder): found beside it
  EXPECT_EQ(ask(byCopy), ask(byDesc));

  const fs::path lone = b.dir / "elsewhere" / "deeper";
  fs::remove_all(b.dir / "elsewhere");
  fs::create_directories(lone);
  fs::copy_file(b.out / "theater.glb", lone / "theater.glb");
  std::string out;
  EXPECT_EQ(run({theatergenExe().string(), "-q", "query", lone.string(), "height", "--at", xy(b.layout.townX, b.layout.townY)}, &out), 1);
  EXPECT_NE(out.find("no build cache holding its terrain and model"), std::string::npos) << out;
  EXPECT_NE(out.find("the description it was built from"), std::string::npos) << out;
  EXPECT_NE(out.find("build it with the cache kept"), std::string::npos) << out;

  const fs::path empty = b.dir / "empty";
  fs::create_directories(empty);
  EXPECT_EQ(run({theatergenExe().string(), "-q", "query", empty.string(), "height", "--at", "0,0"}, &out), 1);
  EXPECT_NE(out.find("no tileset.json and no .glb / .gltf file: it is not a built theater"), std::string::npos) << out;
  EXPECT_EQ(run({theatergenExe().string(), "-q", "serve", empty.string(), "--port", "0"}, &out), 1);
  EXPECT_NE(out.find("it is not a built theater"), std::string::npos) << out;
}

// A degree terrain: the region's DEM reprojected to EPSG:4326 on loading (GDALWarp, bilinear),
// answered on its UTM resampling, with points in lon/lat by default: heights within 0.25 m of
// the projected original (two bilinear resamplings of a 1 m grid) and sight lines agreeing.
TEST(QueryBuiltTheater, DegreeTerrainAnswersAsTheProjectedOriginal) {
  const Built& b = built();
  const fs::path dir = b.dir / "degrees";
  fs::create_directories(dir);
  const RegionOptions o = options();
  App app;
  Diagnostics d;
  const auto rasterOf = [&](const fs::path& desc) {
    const DataValue v = app.evaluate(desc, "LoadedDEM", {}, d, App::BuildOptions{});
    return std::get<std::shared_ptr<const ElevationRaster>>(v);
  };
  const auto projected = rasterOf(b.desc);
  const fs::path degDesc = writeDescription(dir, b.files, o.crs, "EPSG:4326");
  const auto degrees = rasterOf(degDesc);
  ASSERT_TRUE(degrees->crs.isGeographic());
  const query::TerrainSurface ps(*projected), ds(query::projectedTerrain(*degrees));
  EXPECT_EQ(ds.raster().crs.name(), "WGS 84 / UTM zone 31N");
  const query::Terrain pt{"LoadedDEM", ps};
  query::Terrain dt{"LoadedDEM", ds};
  dt.pointsCrs = degrees->crs.definition();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(o.x0 + 30, o.x0 + o.width - 30), uy(o.y0 + 30, o.y0 + o.height - 30);
  double worst = 0, sum = 0;
  const int n = 400;
  const Transformer toLonLat(projected->crs, degrees->crs);
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    query::QueryParams q;
    q.kind = "height";
    q.at = {x, y};
    const double want = query::answer(pt, q).json.at("height").get<double>();
    q.crs = o.crs;  // the same point given in the projected CRS
    const double got = query::answer(dt, q).json.at("height").get<double>();
    const auto ll = toLonLat.transform(x, y);
    q.crs.clear();  // and in lon/lat, the degree terrain's own CRS (the default)
    q.at = {ll[0], ll[1]};
    const Json a = query::answer(dt, q).json;
    EXPECT_NEAR(a.at("height").get<double>(), got, 1e-6);
    EXPECT_NEAR(a.at("in_asked_crs").at("at")[0].get<double>(), ll[0], 1e-9);
    worst = std::max(worst, std::fabs(got - want));
    sum += std::fabs(got - want);
  }
  EXPECT_LT(worst, 0.25);
  // sight lines 2 m above the ground, 100..400 m long: the same answer but within 0.5 m of grazing
  std::vector<std::vector<double>> from, to;
  for (int i = 0; i < 500; ++i) {
    const double x = ux(rng), y = uy(rng), a = std::uniform_real_distribution<double>(0, 6.283)(rng);
    const double len = std::uniform_real_distribution<double>(100, 400)(rng);
    const double x2 = std::clamp(x + len * std::cos(a), o.x0 + 30, o.x0 + o.width - 30), y2 = std::clamp(y + len * std::sin(a), o.y0 + 30, o.y0 + o.height - 30);
    from.push_back({x, y, 2.0});
    to.push_back({x2, y2, 2.0});
  }
  query::QueryParams lq;
  lq.aboveGround = true;
  const Json pw = query::losBatch(pt, from, to, lq);
  lq.crs = o.crs;
  const Json dw = query::losBatch(dt, from, to, lq);
  int agree = 0, visible = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const bool v = pw["results"][i]["visible"].get<bool>();
    visible += v;
    agree += v == dw["results"][i]["visible"].get<bool>();
  }
  std::printf("degree terrain (%d x %d cells of %.3f m in %s): heights within %.3f m (mean %.4f m) of the projected original at %d points; "
              "%d of %zu sight lines agree (%d visible)\n",
              ds.raster().grid.width, ds.raster().grid.height, ds.raster().grid.dx, ds.raster().crs.name().c_str(), worst, sum / n, n, agree,
              from.size(), visible);
  EXPECT_GE(agree, int(from.size()) - 10) << "at most 2 % of the lines differ (grazing within the resamplings' centimetres)";
  EXPECT_GT(visible, 50);
  EXPECT_LT(visible, 450);

  // the command line: lon/lat by default, the UTM frame in the answer
  const auto ll = toLonLat.transform(b.layout.townX, b.layout.townY);
  const Json a = ask({degDesc.string(), "height", "--at", xy(ll[0], ll[1]), "--model", "none"});
  EXPECT_EQ(a["crs"], "WGS 84 / UTM zone 31N");
  EXPECT_NEAR(a["height"].get<double>(), b.layout.padLevel, 0.05) << a.dump();
}

}  // namespace
}  // namespace tg::test
