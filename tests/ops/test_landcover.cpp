// Land cover (addLandCover, paper 1.2 / 1.3): polygons with a class become a class raster draped
// on the terrain, written as an EXT_structural_metadata property texture. Every check reads the
// written GLB back: the class at a sample point is found through the point's own texture
// coordinates (interpolated in the terrain triangle under it), the texel of the decoded PNG,
// the enum, and the property table's binary columns.
#include <gtest/gtest.h>
#include <proj.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "cli/app.hpp"
#include "io/writers.hpp"
#include "support/implicit.hpp"
#include "support/landcover_read.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

constexpr double kX0 = 500000, kY0 = 5200000;  // south-west corner of the test area (EPSG:32632)

void writeDem(const fs::path& path, double size = 200, double cell = 2) {
  ElevationRaster r;
  r.grid.width = r.grid.height = static_cast<int>(size / cell);
  r.grid.x0 = kX0;
  r.grid.y0 = kY0 + size;
  r.grid.dx = cell;
  r.grid.dy = -cell;
  r.crs = Crs::fromUser("EPSG:32632");
  r.z.resize(r.grid.cells());
  for (int row = 0; row < r.grid.height; ++row)
    for (int c = 0; c < r.grid.width; ++c)
      r.z[static_cast<std::size_t>(row) * static_cast<std::size_t>(r.grid.width) + static_cast<std::size_t>(c)] =
          static_cast<float>(400.0 + 3.0 * std::sin(c * 0.1) + 0.05 * row);
  writeElevationGeoTiff(r, path);
}

// A polygon feature from local (metres from the SW corner) rings.
Feature poly(std::int64_t fid, const std::string& cls, std::vector<std::vector<std::array<double, 2>>> rings) {
  Feature f;
  f.fid = fid;
  f.geometry.type = Geometry::Type::Polygon;
  Polygon p;
  for (const auto& r : rings) {
    Ring ring;
    for (const auto& q : r) ring.push_back({kX0 + q[0], kY0 + q[1]});
    p.rings.push_back(std::move(ring));
  }
  f.geometry.polygons.push_back(std::move(p));
  f.attributes = {cls};
  return f;
}
std::vector<std::array<double, 2>> box(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }

// The test polygons: forest (priority 1) under meadow (priority 2) in an overlap; a vineyard with
// a hole; a self-intersecting bow tie (scrub); grass and wood overlapping without priorities;
// two polygons of a class missing from the table.
void writePolygons(const fs::path& path) {
  FeatureSet fs;
  fs.layer = "cover";
  fs.crs = Crs::fromUser("EPSG:32632");
  fs.fields = {{Field::Type::String, "landuse"}};
  fs.features.push_back(poly(1, "forest", {box(10, 10, 80, 80)}));
  fs.features.push_back(poly(2, "meadow", {box(60, 60, 120, 120)}));
  fs.features.push_back(poly(3, "vineyard", {box(130, 10, 190, 70), box(150, 30, 170, 50)}));
  fs.features.push_back(poly(4, "scrub", {{{10, 130}, {50, 170}, {50, 130}, {10, 170}}}));  // bow tie
  fs.features.push_back(poly(5, "grass", {box(130, 130, 170, 170)}));
  fs.features.push_back(poly(6, "wood", {box(150, 150, 190, 190)}));
  fs.features.push_back(poly(7, "ufo_base", {box(90, 10, 100, 20)}));
  fs.features.push_back(poly(8, "ufo_base", {box(90, 30, 100, 40)}));
  writeFeatures(fs, path);
}

json classTable() {
  return {{"forest", {{"priority", 1}, {"soil", "loam"}, {"trafficability", 0.3}, {"vegetation_density", 0.9}}},
          {"meadow", {{"priority", 2}, {"soil", "loam"}, {"trafficability", 0.8}, {"vegetation_density", 0.2}}},
          {"vineyard", {{"soil", "gravel"}, {"trafficability", 0.5}, {"rows", true}}},
          {"scrub", {{"soil", "sand"}, {"trafficability", 0.4}}},
          {"grass", {{"trafficability", 0.9}}},
          {"wood", {{"trafficability", 0.2}}}};
}

fs::path describe(const fs::path& dir, const json& outputs, const json& extraArgs = json::object()) {
  writeDem(dir / "dem.tif");
  writePolygons(dir / "cover.gpkg");
  json args = {{"features", "Cover"}, {"classes", classTable()}, {"texel_size", 1.0}};
  for (auto it = extraArgs.begin(); it != extraArgs.end(); ++it) args[it.key()] = it.value();
  const json d = {
      {"Sources", json::array({{{"id", "H"}, {"type", "localAccess"}, {"path", (dir / "dem.tif").string()}, {"format", "GTiff"}},
                               {{"id", "V"}, {"type", "localAccess"}, {"path", (dir / "cover.gpkg").string()}, {"format", "GPKG"}}})},
      {"Populate", json::array({{{"source", "H"}, {"id", "DEM"}}, {{"source", "V"}, {"id", "Cover"}}})},
      {"Build", json::array({{{"operation", "HeightMapToMesh"}, {"input", "DEM"}, {"id", "Terrain"}},
                             {{"operation", "addLandCover"}, {"input", "Terrain"}, {"id", "Covered"}, {"args", args}}})},
      {"Outputs", outputs}};
  const fs::path p = dir / "theater.json";
  std::ofstream(p) << d.dump(2);
  return p;
}

App::BuildReport buildOk(const fs::path& desc, Diagnostics& d) {
  App app;
  try {
    return app.build(desc, desc.parent_path(), {}, d);
  } catch (const Error& e) {
    ADD_FAILURE() << e.what();
    return {};
  }
}

// The land cover of a GLB read back (tests/support/landcover_read.hpp).
using Cover = tg::test::LandCoverRead;
Cover readCover(const fs::path& glb, std::size_t nth = 0) { return tg::test::readLandCover(glb, nth); }
// The class value at (e, n) metres from the test area's SW corner; the GLB's origin at (oE, oN).
int classAt(const Cover& c, double e, double n, double oE, double oN) { return c.classAt(kX0 + e - oE, kY0 + n - oN); }

std::string allMessages(const Diagnostics& d) {
  std::string s;
  for (const auto& i : d.items()) s += i.message + "\n";
  return s;
}

}  // namespace

TEST(LandCover, ClassesAndPropertiesReadBackFromTheGlbPropertyTexture) {
  const fs::path dir = tg::test::scratchDir("landcover_glb");
  const fs::path desc = describe(dir, json::array({{{"format", "GLTF"}, {"data", json::array({"Covered"})}, {"file", "out.glb"}}}));
  Diagnostics d;
  buildOk(desc, d);
  const fs::path glb = dir / "out.glb";
  ASSERT_TRUE(fs::exists(glb)) << d.format();
  const auto rep = tg::test::validateGltf(glb);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump(1).substr(0, 3000);

  const Cover c = readCover(glb);
  ASSERT_FALSE(c.px.empty());
  ASSERT_FALSE(c.table.is_null());
  const auto& ex = c.g.json["asset"]["extras"];
  const double oE = ex["origin"][0], oN = ex["origin"][1];
  struct Sample { double e, n; std::string cls; double trafficability; std::string soil; };
  const std::vector<Sample> samples = {
      {30, 30, "forest", 0.3, "loam"},   {70, 20, "forest", 0.3, "loam"},     {100, 100, "meadow", 0.8, "loam"},
      {70, 70, "meadow", 0.8, "loam"},   // overlap: meadow's priority 2 beats forest's 1
      {140, 20, "vineyard", 0.5, "gravel"}, {180, 60, "vineyard", 0.5, "gravel"},
      {160, 40, "none", 0, ""},          // the vineyard's hole
      {20, 150, "scrub", 0.4, "sand"},   {45, 150, "scrub", 0.4, "sand"},  // both wings of the repaired bow tie
      {135, 140, "grass", 0.9, ""},      {185, 185, "wood", 0.2, ""},
      {95, 15, "none", 0, ""},           // the class missing from the table is left out
      {190, 110, "none", 0, ""},
  };
  for (const auto& s : samples) {
    const int k = classAt(c, s.e, s.n, oE, oN);
    ASSERT_GE(k, 0) << "no terrain under " << s.e << "," << s.n;
    EXPECT_EQ(c.names.at(k), s.cls) << "at " << s.e << "," << s.n;
    EXPECT_EQ(c.text("class", k), s.cls);
    if (s.cls != "none") {
      EXPECT_DOUBLE_EQ(c.number("trafficability", k), s.trafficability) << s.cls;
      if (!s.soil.empty()) {
        EXPECT_EQ(c.text("soil", k), s.soil) << s.cls;
      }
    }
  }
  // every property of the table is a column, typed
  EXPECT_EQ(c.g.json["extensions"]["EXT_structural_metadata"]["schema"]["classes"]["landcover"]["properties"]["rows"]["componentType"], "INT32");

  const std::string msgs = allMessages(d);
  EXPECT_NE(msgs.find("class 'ufo_base' of 2 polygon(s) is not in the class table"), std::string::npos) << msgs;
  EXPECT_NE(msgs.find("(class 'scrub') is invalid"), std::string::npos) << msgs;
  EXPECT_NE(msgs.find("classes 'grass' and 'wood' overlap on 400 texels"), std::string::npos) << msgs;
  EXPECT_EQ(msgs.find("'forest' and 'meadow'"), std::string::npos) << "priorities decide that overlap:\n" << msgs;
}

TEST(LandCover, KeptUnderAnOrthophotoAndWithCompression) {
  const fs::path dir = tg::test::scratchDir("landcover_compressed");
  // an orthophoto over the western 120 m only: the terrain splits into a textured and an untextured part
  Image img;
  img.georeferenced = true;
  img.crs = Crs::fromUser("EPSG:32632");
  img.grid.width = 120;
  img.grid.height = 200;
  img.grid.x0 = kX0;
  img.grid.y0 = kY0 + 200;
  img.grid.dx = 1;
  img.grid.dy = -1;
  img.channels = 3;
  img.pixels.assign(img.grid.cells() * 3, 120);
  writeImage(img, dir / "ortho.tif");
  json outputs = json::array({{{"format", "GLTF"}, {"data", json::array({"Covered", "Ortho"})}, {"file", "out.glb"},
                               {"constraints", {{"compress", true}}}}});
  const fs::path desc = describe(dir, outputs);
  json d0 = json::parse(tg::test::readFile(desc));
  d0["Sources"].push_back({{"id", "O"}, {"type", "localAccess"}, {"path", (dir / "ortho.tif").string()}, {"format", "GTiff"}});
  d0["Populate"].push_back({{"source", "O"}, {"id", "Ortho"}});
  std::ofstream(desc) << d0.dump(2);
  Diagnostics d;
  buildOk(desc, d);
  const fs::path glb = dir / "out.glb";
  ASSERT_TRUE(fs::exists(glb)) << d.format();
  const auto rep = tg::test::validateGltf(glb);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump(1).substr(0, 3000);
  const Cover c = readCover(glb);  // the first terrain mesh with land cover: the textured part
  const auto& j = c.g.json;
  std::vector<int> texCoords;
  for (const auto& m : j["meshes"]) {
    const auto& prim = m["primitives"][0];
    if (!prim.contains("extensions") || !prim["extensions"].contains("EXT_structural_metadata")) continue;
    const int pt = prim["extensions"]["EXT_structural_metadata"]["propertyTextures"][0];
    texCoords.push_back(j["extensions"]["EXT_structural_metadata"]["propertyTextures"][static_cast<std::size_t>(pt)]["properties"]["landcover_class"]["texCoord"]);
  }
  // one land cover set and one property texture per file (CesiumJS compiles every property texture
  // into every primitive: gltf_metadata.hpp FileLandCover): TEXCOORD_1 beside the orthophoto's on
  // the textured part, and on the untextured part too (its TEXCOORD_0 zeros); the two parts' crops
  // merged into one texture
  EXPECT_EQ(texCoords, (std::vector<int>{1, 1}));
  EXPECT_EQ(j["extensions"]["EXT_structural_metadata"]["propertyTextures"].size(), 1u);
  for (const auto& m : j["meshes"])
    for (const auto& prim : m["primitives"])
      EXPECT_TRUE(prim["attributes"].contains("TEXCOORD_0") && prim["attributes"].contains("TEXCOORD_1")) << m.value("name", "");
  EXPECT_TRUE(j["extensionsRequired"].dump().find("EXT_meshopt_compression") != std::string::npos);
  const auto& ex = j["asset"]["extras"];
  EXPECT_EQ(c.names.at(classAt(c, 70, 70, ex["origin"][0], ex["origin"][1])), "meadow");
  EXPECT_EQ(c.names.at(classAt(c, 30, 30, ex["origin"][0], ex["origin"][1])), "forest");
  EXPECT_EQ(c.names.at(classAt(c, 100, 100, ex["origin"][0], ex["origin"][1])), "meadow");
  // the untextured part (east of the orthophoto) reads the merged texture through its remapped uvs
  const Cover east = readCover(glb, 1);
  ASSERT_FALSE(east.pos.empty());
  EXPECT_EQ(east.names.at(classAt(east, 140, 20, ex["origin"][0], ex["origin"][1])), "vineyard");
  EXPECT_EQ(east.names.at(classAt(east, 160, 40, ex["origin"][0], ex["origin"][1])), "none");  // its hole
  EXPECT_EQ(east.names.at(classAt(east, 140, 140, ex["origin"][0], ex["origin"][1])), "grass");
}

TEST(LandCover, BadClassTableIsAnErrorNamingTheKey) {
  const fs::path dir = tg::test::scratchDir("landcover_bad_table");
  json table = classTable();
  table["grass"]["trafficability"] = "good";  // a string where the other classes give numbers
  const fs::path desc = describe(dir, json::array({{{"format", "GLTF"}, {"data", json::array({"Covered"})}, {"file", "out.glb"}}}),
                                 {{"classes", table}});
  App app;
  Diagnostics d;
  try {
    app.build(desc, dir, {}, d);
    FAIL() << "built with a mistyped property";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/args/classes/grass/trafficability"), std::string::npos) << what;
    EXPECT_NE(what.find("property 'trafficability' of class 'grass'"), std::string::npos) << what;
  }
  // `check` refuses the same table, at the same key (the operation's checkArgs)
  Diagnostics c;
  (void)app.check(desc, {}, c, false);
  ASSERT_TRUE(c.hasErrors());
  bool named = false;
  for (const auto& item : c.items()) named = named || item.pointer.find("/args/classes/grass/trafficability") != std::string::npos;
  EXPECT_TRUE(named) << "check did not name the key";
}

namespace {

// The class the test polygons give a point (metres from the SW corner), or "" within 1.5 m of a
// border (a texel there may go either way) or in the bow tie's box.
// `margin`: metres from a polygon border within which nothing is expected ("").
std::string expectedClass(double e, double n, double margin = 1.5) {
  struct B { double x0, y0, x1, y1; };
  auto in = [&](B b) { return e > b.x0 && e < b.x1 && n > b.y0 && n < b.y1; };
  auto near = [&](B b) {
    const double m = margin;
    const bool inX = e > b.x0 - m && e < b.x1 + m, inY = n > b.y0 - m && n < b.y1 + m;
    return (inX && inY) && (std::fabs(e - b.x0) < m || std::fabs(e - b.x1) < m || std::fabs(n - b.y0) < m || std::fabs(n - b.y1) < m);
  };
  const B forest{10, 10, 80, 80}, meadow{60, 60, 120, 120}, vine{130, 10, 190, 70}, hole{150, 30, 170, 50}, scrub{8, 128, 52, 172},
      grass{130, 130, 170, 170}, wood{150, 150, 190, 190};
  for (const B& b : {forest, meadow, vine, hole, grass, wood})
    if (near(b)) return "";
  if (in(scrub)) return "";
  if (in(meadow)) return "meadow";
  if (in(forest)) return "forest";
  if (in(vine)) return in(hole) ? "none" : "vineyard";
  if (in(wood)) return "wood";
  if (in(grass)) return "grass";
  return "none";
}

}  // namespace

TEST(LandCover, EveryTileCarriesItsCropOfTheClassRaster) {
  const fs::path dir = tg::test::scratchDir("landcover_tiles");
  const fs::path desc = describe(dir, json::array({{{"format", "3DTILES"}, {"data", json::array({"Covered"})}, {"file", "tiles/tileset.json"},
                                                     {"constraints", {{"tile_size", 64}, {"max_error", 0.2}}}}}));
  Diagnostics d;
  buildOk(desc, d);
  const fs::path tileset = dir / "tiles" / "tileset.json";
  ASSERT_TRUE(fs::exists(tileset)) << d.format();
  if (const auto schemas = tg::test::sharedData("../schemas/3d-tiles-1.1"); schemas && fs::exists(*schemas / "tileset.schema.json")) {
    std::string out;
    const int rc = tg::test::run({"python3", (tg::test::sourceDir() / "tools/validate-tileset.py").string(), schemas->string(), tileset.string()}, &out);
    ASSERT_TRUE(rc == 0 || rc == 1) << out.substr(0, 2000);
    const json report = json::parse(out);
    EXPECT_TRUE(report.at(0).at("errors").empty()) << report.dump(1);
  } else {
    std::cout << "note: 3D Tiles 1.1 schemas not found beside the shared data: tileset.json not schema-checked\n";
  }
  std::ifstream tin(tileset);
  const json ts = tg::test::explicitTileset(json::parse(tin), tileset.parent_path());
  const json& transform = ts.at("root").at("transform");
  PJ_CONTEXT* pc = proj_context_create();
  PJ* raw = proj_create_crs_to_crs(pc, "EPSG:4978", "EPSG:32632", nullptr);
  ASSERT_TRUE(raw);
  PJ* pj = proj_normalize_for_visualization(pc, raw);
  proj_destroy(raw);

  std::size_t leaves = 0, checked = 0, agree = 0, validated = 0, coarseChecked = 0;
  std::set<std::string> seen;
  std::vector<fs::path> files;
  int D = 0;
  for (const auto& e : fs::recursive_directory_iterator(tileset.parent_path()))
    if (e.path().extension() == ".glb") {
      files.push_back(e.path());
      D = std::max(D, tg::test::readGltf(e.path()).json["asset"]["extras"]["tile"]["level"].get<int>());
    }
  ASSERT_GE(D, 2);
  std::map<int, int> largest;  // level -> largest side of its tiles' class textures, texels
  for (const fs::path& file : files) {
    struct { fs::path file; } lc{file};
    const Cover c = readCover(lc.file);
    ASSERT_FALSE(c.px.empty()) << lc.file << " has no land cover";
    // the level's land cover is 2^(D - l) texels in one (mode): the texture of a 64 m leaf and of
    // every coarser tile holds about 64 + 2 texels a side, not its whole area at 1 m
    const int level = c.g.json["asset"]["extras"]["tile"]["level"];
    const int s = 1 << (D - level);
    largest[level] = std::max({largest[level], c.w, c.h});
    if (level == D) ++leaves;
    if (validated < 3) {  // a few tiles through the validator (each takes a while)
      const auto rep = tg::test::validateGltf(lc.file);
      EXPECT_EQ(rep.errors, 0) << lc.file << "\n" << rep.json.dump(1).substr(0, 3000);
      ++validated;
    }
    tg::test::forEachSample(c, [&](const std::array<double, 3>& p, double u, double v) {
      const auto ecef = tg::test::applyTransform(transform, p);
      PJ_COORD q = proj_trans(pj, PJ_FWD, proj_coord(ecef[0], ecef[1], ecef[2], 0));
      // away from borders by the level's texel (a block's mode) and a bit more
      const std::string want = expectedClass(q.xy.x - kX0, q.xy.y - kY0, 1.5 * s + 0.5);
      if (want.empty()) return;
      if (level < D) ++coarseChecked;
      const std::string got = c.names.at(c.texel(u, v));
      ++checked;
      agree += got == want;
      seen.insert(got);
    });
  }
  proj_destroy(pj);
  proj_context_destroy(pc);
  std::cout << "note: " << leaves << " leaf tiles of " << files.size() << ", " << checked << " points (" << coarseChecked
            << " in coarser tiles) checked against their tile's class texel; largest class texture side per level:";
  for (const auto& [l, side] : largest) std::cout << " " << l << ": " << side;
  std::cout << "\n";
  for (const auto& [l, side] : largest) EXPECT_LE(side, 64 + 3) << "level " << l;
  EXPECT_GT(coarseChecked, 100u);
  EXPECT_GE(leaves, 9u);
  EXPECT_GT(checked, 1000u);
  EXPECT_EQ(agree, checked) << "triangle centroids whose tile texel is not the polygon's class";
  EXPECT_EQ(seen, (std::set<std::string>{"none", "forest", "meadow", "vineyard", "grass", "wood"}));
}

TEST(LandCover, HeightQueryAnswersTheClassAndPropertiesAtThePoint) {
  const fs::path dir = tg::test::scratchDir("landcover_query");
  const fs::path desc = describe(dir, json::array({{{"format", "GLTF"}, {"data", json::array({"Covered"})}, {"file", "out.glb"}}}));
  struct Q { double e, n; std::string cls; double trafficability; };
  for (const Q& q : {Q{70, 70, "meadow", 0.8}, Q{30, 30, "forest", 0.3}, Q{160, 40, "none", 0}}) {
    std::string out;
    const std::string at = std::to_string(kX0 + q.e) + "," + std::to_string(kY0 + q.n);
    const int rc = tg::test::run({tg::test::theatergenExe().string(), "query", desc.string(), "height", "--terrain", "DEM", "--landcover", "Covered",
                                  "--at", at}, &out);
    ASSERT_EQ(rc, 0) << out;
    // the answer is the JSON object on stdout; the build's warnings (stderr, merged here) come first
    const std::size_t start = out.rfind("\n{") == std::string::npos ? 0 : out.rfind("\n{") + 1;
    const json a = json::parse(out.substr(start));
    ASSERT_TRUE(a.contains("landcover")) << out;
    EXPECT_EQ(a["landcover"]["class"], q.cls) << at;
    EXPECT_TRUE(a["height"].is_number());
    if (q.cls != "none") EXPECT_DOUBLE_EQ(a["landcover"]["trafficability"].get<double>(), q.trafficability);
    else EXPECT_EQ(a["landcover"]["value"], 0);
  }
}

// The shipped examples are valid descriptions; Delft (small) also builds, validator-clean, with
// every BGT class of its table on the ground.
TEST(LandCover, ExamplesCheckAndDelftBuilds) {
  App app;
  for (const char* ex : {"landcover_balzers.json", "landcover_delft.json"}) {
    Diagnostics diags;
    (void)app.check(tg::test::sourceDir() / "examples" / ex, {}, diags, false);
    EXPECT_FALSE(diags.hasErrors()) << ex << "\n" << diags.format();
  }
  TG_REQUIRE_SHARED(delft, "delft/ahn3_cropped_1.las");
  const fs::path out = tg::test::scratchDir("landcover_example_delft");
  Diagnostics diags;
  const auto report = app.build(tg::test::sourceDir() / "examples" / "landcover_delft.json", out, {{"data", delft.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  const auto rep = tg::test::validateGltf(report.outputs[0].file);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
  const Cover c = readCover(report.outputs[0].file);
  std::set<int> values(c.px.begin(), c.px.end());
  EXPECT_EQ(values.size(), 12u) << "none and the 11 BGT classes of the table";
  EXPECT_EQ(c.names.size(), 12u);
}
