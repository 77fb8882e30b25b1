// `theatergen view` and the CesiumJS headless-Chromium harness (tests/support/cesium.hpp):
// a GLB from the glTF writer, a minimal 3D Tiles 1.1 tileset around it, and a broken tileset
// that must be reported as failing.
#include <gtest/gtest.h>


#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>

#include "cli/app.hpp"
#include "cli/query.hpp"
#include "cli/view.hpp"
#include "core/strings.hpp"
#include "export/gltf.hpp"
#include "geo/crs.hpp"
#include "geo/globe_placement.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

// A small synthetic terrain (500 m at 4 m, with its LoD1 town of 14 buildings) built into
// dir/out/theater.glb (with "compress": quantized and meshopt-compressed).
fs::path buildSmallTheater(const fs::path& dir, bool compress = false) {
  RegionOptions o;
  o.width = o.height = 500;
  o.resolution = 4;
  o.ortho = false;
  o.lasDensity = 0;
  generateRegion(o, dir / "region");
  const Json bbox = {1840000, 5170000, 1840500, 5170500};
  const Json j = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (dir / "region" / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
        {{"id", "Houses"}, {"type", "localAccess"}, {"path", (dir / "region" / "buildings.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Heights"}, {"bbox", bbox}}, {{"source", "Houses"}, {"id", "Footprints"}, {"bbox", bbox}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "Heights"}, {"id", "Terrain"}, {"args", {{"mode", "grid"}}}},
        {{"operation", "addBuildingsToMesh"}, {"input", "Terrain"}, {"id", "Town"}, {"args", {{"features", "Footprints"}}}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Town"}}, {"file", "theater.glb"}, {"constraints", {{"compress", compress}}}}}}};
  std::ofstream(dir / "theater.json") << j.dump(2);
  App app;
  Diagnostics d;
  app.build(dir / "theater.json", dir / "out", {}, d);
  return dir / "out" / "theater.glb";
}

// buildSmallTheater in the scratch folder `name`, and its terrain as `view --description` and
// `query` load it (through the output folder's build cache).
struct SmallTheater {
  fs::path dir, glb;
  QueryRequest request;  // the description and the output folder
  std::string terrainId;
  std::shared_ptr<const ElevationRaster> terrain;
};

SmallTheater smallTheaterWithTerrain(const std::string& name) {
  SmallTheater t;
  t.dir = tg::test::scratchDir(name);
  t.glb = buildSmallTheater(t.dir);
  t.request.description = (t.dir / "theater.json").string();
  t.request.outDir = (t.dir / "out").string();
  App app;
  Diagnostics d;
  t.terrain = loadTerrain(app, t.request, d, t.terrainId);
  return t;
}

// A minimal 3D Tiles 1.1 tileset: one root tile whose content is `glb` (copied next to it) and
// whose transform is the ENU -> ECEF matrix at the GLB's origin; box from the positions (through
// each node's dequantization when the GLB is compressed).
void writeTileset(const fs::path& dir, const fs::path& glb, const std::string& contentUri) {
  fs::create_directories(dir);
  fs::copy_file(glb, dir / "terrain.glb", fs::copy_options::overwrite_existing);
  const auto g = tg::test::readGltf(glb);
  const Json extras = g.json["asset"]["extras"];
  const auto o = extras["origin"];
  const GlobePlacement p = placeOnGlobe(Crs::fromUser(extras["crs"].get<std::string>()), {o[0].get<double>(), o[1].get<double>(), o[2].get<double>()});
  // glTF y-up (x east, y up, z -north) -> tile z-up: east = x, north = -z, up = y.
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
    const auto pos = g.positions(int(m), 0);
    for (std::size_t v = 0; v + 2 < pos.size(); v += 3) {
      const double q[3] = {pos[v], -pos[v + 2], pos[v + 1]};
      for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], q[i]), hi[i] = std::max(hi[i], q[i]);
    }
  }
  Json box = Json::array();
  for (int i = 0; i < 3; ++i) box.push_back((lo[i] + hi[i]) / 2);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) box.push_back(i == k ? (hi[i] - lo[i]) / 2 * 1.1 + 1.0 : 0.0);  // 10 % + 1 m: grid axes vs ENU
  Json transform = Json::array();
  for (double v : p.enuToEcef) transform.push_back(v);
  const Json tileset = {{"asset", {{"version", "1.1"}, {"generator", "theatergen test_view"}}},
                        {"geometricError", 100.0},
                        {"root", {{"boundingVolume", {{"box", box}}}, {"geometricError", 0.0}, {"refine", "REPLACE"}, {"transform", transform},
                                  {"content", {{"uri", contentUri}}}}}};
  std::ofstream(dir / "tileset.json") << tileset.dump(2);
}

// "X,Y,Z" (ECEF) of the roof centre of the building nearest the origin in `glb` (the mean of
// its top vertices, found through _FEATURE_ID_0), placed with `matrix` (16 numbers,
// column-major, local east/north/up -> ECEF). Empty when the GLB has no mesh with feature ids.
std::string roofCentreEcef(const fs::path& glb, const Json& matrix) {
  const auto g = tg::test::readGltf(glb);
  for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
    const auto& prim = g.json["meshes"][m]["primitives"][0];
    if (!prim["attributes"].contains("_FEATURE_ID_0")) continue;
    const auto pos = g.positions(int(m), 0);
    const auto ids = g.accessor(prim["attributes"]["_FEATURE_ID_0"].get<int>());
    struct Roof { double top = -1e300, sx = 0, sz = 0; int n = 0; };
    std::map<double, Roof> roofs;
    for (std::size_t v = 0; v < ids.size(); ++v) roofs[ids[v]].top = std::max(roofs[ids[v]].top, pos[3 * v + 1]);
    for (std::size_t v = 0; v < ids.size(); ++v) {
      Roof& r = roofs[ids[v]];
      if (pos[3 * v + 1] > r.top - 0.01) r.sx += pos[3 * v], r.sz += pos[3 * v + 2], ++r.n;
    }
    const Roof* best = nullptr;
    for (const auto& [id, r] : roofs)
      if (!best || std::hypot(r.sx / r.n, r.sz / r.n) < std::hypot(best->sx / best->n, best->sz / best->n)) best = &r;
    if (!best) return {};
    const double e = best->sx / best->n, n = -best->sz / best->n, u = best->top;  // glTF (x, y, z) = (east, up, -north)
    std::string out;
    for (int i = 0; i < 3; ++i) {
      const double w = matrix[i].get<double>() * e + matrix[4 + i].get<double>() * n + matrix[8 + i].get<double>() * u + matrix[12 + i].get<double>();
      out += (i ? "," : "") + std::to_string(w);
    }
    return out;
  }
  return {};
}

std::string describe(const tg::test::CesiumCheck& r) { return r.report.dump(1) + "\n" + r.output; }

}  // namespace

TEST(View, PlacesAGlbWhereProjPutsItsPoints) {
  const fs::path dir = tg::test::scratchDir("view_place");
  const fs::path glb = buildSmallTheater(dir);
  const Json scene = viewScene(dir / "out");
  ASSERT_EQ(scene["models"].size(), 1u);
  EXPECT_TRUE(scene["tilesets"].empty());
  const Json& m = scene["models"][0];
  EXPECT_EQ(m["url"], "/data/theater.glb");
  const auto extras = tg::test::readGltf(glb).json["asset"]["extras"];
  const double ox = extras["origin"][0], oy = extras["origin"][1], oz = extras["origin"][2];
  // Local (east 120 m, north -80 m, up 30 m) through the page's matrix vs PROJ directly.
  const double e = 120, n = -80, u = 30;
  double ecef[3];
  for (int i = 0; i < 3; ++i)
    ecef[i] = m["matrix"][i].get<double>() * e + m["matrix"][4 + i].get<double>() * n + m["matrix"][8 + i].get<double>() * u + m["matrix"][12 + i].get<double>();
  Transformer t(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4978"));
  const auto ref = t.transform(ox + e, oy + n, oz + u);
  const double d = std::hypot(ecef[0] - ref[0], ecef[1] - ref[1], ecef[2] - ref[2]);
  EXPECT_LT(d, 0.02) << "frame matrix vs PROJ: " << d << " m";
  // The ENU matrix alone ignores the grid convergence (about 1 degree here): metres off.
  double enu[3];
  for (int i = 0; i < 3; ++i)
    enu[i] = m["enu"][i].get<double>() * e + m["enu"][4 + i].get<double>() * n + m["enu"][8 + i].get<double>() * u + m["enu"][12 + i].get<double>();
  EXPECT_GT(std::hypot(enu[0] - ref[0], enu[1] - ref[1], enu[2] - ref[2]), 0.5);
  const auto geo = Transformer(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4979")).transform(ox, oy, oz);
  EXPECT_NEAR(m["origin"]["lon"].get<double>(), geo[0], 1e-9);
  EXPECT_NEAR(m["origin"]["lat"].get<double>(), geo[1], 1e-9);
  EXPECT_NEAR(m["origin"]["lat"].get<double>(), 45.7, 0.1);  // CC46, 30 km south of its 46 N origin

  // Nothing to show: a clear error naming the folder.
  fs::create_directories(dir / "empty");
  std::string log;
  EXPECT_EQ(tg::test::run({tg::test::theatergenExe().string(), "view", (dir / "empty").string(), "--port", "0"}, &log), 1);
  EXPECT_NE(log.find("no tileset.json and no .glb"), std::string::npos) << log;
}

TEST(View, ChromiumShowsAGlbFromTheWriter) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_glb");
  const fs::path glb = buildSmallTheater(dir);
  tg::test::CesiumCheckOptions o;
  o.screenshot = dir / "glb.png";
  // Click on the roof centre of a building, placed with the page's own matrix: it must hit it.
  o.clickWorld = roofCentreEcef(glb, viewScene(glb)["models"][0]["matrix"]);
  ASSERT_FALSE(o.clickWorld.empty()) << "the GLB has no mesh with feature ids (buildings)";
  const auto r = tg::test::cesiumCheck(glb, o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_EQ(r.report["models"], 1) << describe(r);
  EXPECT_TRUE(r.report["failures"].empty()) << describe(r);
  EXPECT_TRUE(r.report["pageErrors"].empty()) << describe(r);
  EXPECT_GT(r.report["nonBackgroundFraction"].get<double>(), 0.02) << "blank screenshot: " << describe(r);
  EXPECT_TRUE(r.report["ok"]) << describe(r);
  EXPECT_EQ(r.exitCode, 0);
  // A click on a building shows its attributes (EXT_structural_metadata through the page).
  ASSERT_TRUE(r.report["picked"].is_object()) << "no click hit a building: " << describe(r);
  EXPECT_TRUE(r.report["picked"].contains("height")) << describe(r);
  EXPECT_NE(r.report["picked"].value("name", std::string()).find("Building"), std::string::npos) << describe(r);
  // The offline backdrop: CesiumJS's Natural Earth II as the one imagery layer, its tiles served
  // by the view command itself (every other origin is aborted by the harness and listed).
  const Json& base = r.report["baseLayer"];
  ASSERT_TRUE(base.is_object()) << describe(r);
  EXPECT_EQ(base["layers"], 1) << describe(r);
  EXPECT_TRUE(base["ready"].get<bool>()) << describe(r);
  EXPECT_GE(base["tilesLoaded"].get<int>(), 1) << describe(r);
  EXPECT_TRUE(base["errors"].empty()) << describe(r);
  EXPECT_TRUE(r.report["externalRequests"].empty()) << "the page needs the network: " << describe(r);
  // Around the theater the globe shows the imagery (and the sky its stars), not the bare grey:
  // the page as shown has far more non-background pixels than with its backdrop hidden.
  EXPECT_GT(r.report["backdropFraction"].get<double>(), r.report["nonBackgroundFraction"].get<double>() + 0.2) << describe(r);
}

TEST(View, ChromiumLoadsAMinimal3DTilesTileset) {
  TG_REQUIRE_CESIUM();
  // also compressed: CesiumJS decodes the geometry and picks the building's properties through it
  for (const bool compress : {false, true}) {
  SCOPED_TRACE(compress ? "compressed" : "uncompressed");
  const fs::path dir = tg::test::scratchDir(compress ? "view_tileset_compressed" : "view_tileset");
  const fs::path glb = buildSmallTheater(dir, compress);
  writeTileset(dir / "tiles", glb, "terrain.glb");
  tg::test::CesiumCheckOptions o;
  o.screenshot = dir / "tileset.png";
  // The root transform is the plain ENU frame (grid convergence, ~1.3 degrees here, ignored: under
  // 1 m at the building nearest the origin, inside its 7 m roof): a click there still hits it.
  o.clickWorld = roofCentreEcef(glb, viewScene(glb)["models"][0]["enu"]);
  ASSERT_FALSE(o.clickWorld.empty());
  o.backdrop = false;  // the base layer and sky are checked once, with the GLB; tiles here
  const auto r = tg::test::cesiumCheck(dir / "tiles", o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_EQ(r.report["tilesets"], 1) << describe(r);
  EXPECT_GE(r.report["tilesLoaded"].get<int>(), 1) << describe(r);
  EXPECT_TRUE(r.report["failures"].empty()) << describe(r);
  EXPECT_TRUE(r.report["pageErrors"].empty()) << describe(r);
  EXPECT_GT(r.report["nonBackgroundFraction"].get<double>(), 0.02) << "blank screenshot: " << describe(r);
  EXPECT_TRUE(r.report["ok"]) << describe(r);
  ASSERT_TRUE(r.report["picked"].is_object()) << "the click missed the building: " << describe(r);
  EXPECT_TRUE(r.report["picked"].contains("height")) << describe(r);
  }
}

// The 3DTILES output itself (src/tiles): a 4-level quadtree of terrain tiles plus building
// contents, as CesiumJS loads it: every requested tile loads, no page error, not blank.
// Both ways of listing the tiles (issue 12, item 2: implicit tiling, subtree files read by
// CesiumJS as it refines).
TEST(View, ChromiumLoadsTheTilesetTheBuildWrites) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_3dtiles");
  buildSmallTheater(dir);
  Json j = Json::parse(std::ifstream(dir / "theater.json"));
  j["Outputs"] = Json::array({{{"format", "3DTILES"}, {"data", {"Town"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"tile_size", 64}, {"tiling", "explicit"}}}},
                              {{"format", "3DTILES"}, {"data", {"Town"}}, {"file", "implicit/tileset.json"}, {"constraints", {{"tile_size", 64}, {"tiling", "implicit"}}}}});
  std::ofstream(dir / "tiles.json") << j.dump(2);
  App app;
  Diagnostics d;
  app.build(dir / "tiles.json", dir / "out", {}, d);
  for (const std::string name : {"tiles", "implicit"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::exists(dir / "out" / name / "tileset.json"));
    tg::test::CesiumCheckOptions o;
    o.screenshot = dir / (name + ".png");
    o.backdrop = false;
    const auto r = tg::test::cesiumCheck(dir / "out" / name, o);
    ASSERT_TRUE(r.ran) << r.output;
    EXPECT_EQ(r.report["tilesets"], 1) << describe(r);
    EXPECT_GE(r.report["tilesLoaded"].get<int>(), name == "implicit" ? 2 : 1) << "refined past the root: " << describe(r);
    EXPECT_TRUE(r.report["failures"].empty()) << describe(r);
    EXPECT_TRUE(r.report["pageErrors"].empty()) << describe(r);
    EXPECT_GT(r.report["nonBackgroundFraction"].get<double>(), 0.02) << "blank screenshot: " << describe(r);
    EXPECT_TRUE(r.report["ok"]) << describe(r);
    EXPECT_EQ(r.exitCode, 0);
    EXPECT_EQ(r.report["baseLayer"]["layers"], 0) << "?backdrop=off adds no imagery: " << describe(r);
  }
}

TEST(View, ChromiumReportsATileThatFailsToLoad) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_broken");
  const fs::path glb = buildSmallTheater(dir);
  writeTileset(dir / "tiles", glb, "missing.glb");
  tg::test::CesiumCheckOptions o;
  o.backdrop = false;
  const auto r = tg::test::cesiumCheck(dir / "tiles", o);
  ASSERT_TRUE(r.ran) << r.output;
  ASSERT_FALSE(r.report["failures"].empty()) << "a missing content must fail: " << describe(r);
  EXPECT_NE(r.report["failures"][0]["url"].get<std::string>().find("missing.glb"), std::string::npos) << describe(r);
  EXPECT_FALSE(r.report["ok"]);
  EXPECT_EQ(r.exitCode, 1);
}

using tg::test::pixelsOf;

// Issue 10: at the view that frames the whole town (the page's default camera), where coarse
// terrain tiles are drawn, the buildings are drawn too: the screenshot differs from the same view
// of the terrain alone over the town.
TEST(View, ChromiumDrawsTheBuildingsInTheWholeTownView) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_town_lod");
  RegionOptions o;
  o.width = 640;
  o.height = 560;
  o.resolution = 1;
  o.ortho = false;
  o.lasDensity = 0;
  o.seed = 3;
  generateRegion(o, dir / "region");
  const Json j = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (dir / "region" / "dem.tif").string()}},
        {{"id", "Houses"}, {"type", "localAccess"}, {"path", (dir / "region" / "buildings.gpkg").string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "Heights"}}, {{"source", "Houses"}, {"id", "Footprints"}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "Heights"}, {"id", "Terrain"}, {"args", {{"mode", "adaptive"}}}},
        {{"operation", "addBuildingsToMesh"}, {"input", "Terrain"}, {"id", "Town"}, {"args", {{"features", "Footprints"}}}}}},
      {"Outputs",
       {{{"format", "3DTILES"}, {"data", {"Town"}}, {"file", "town/tileset.json"}, {"constraints", {{"tile_size", 128}}}},
        {{"format", "3DTILES"}, {"data", {"Terrain"}}, {"file", "bare/tileset.json"}, {"constraints", {{"tile_size", 128}}}}}}};
  std::ofstream(dir / "town.json") << j.dump(2);
  App app;
  Diagnostics d;
  app.build(dir / "town.json", dir / "out", {}, d);
  ASSERT_TRUE(fs::exists(dir / "out/town/tileset.json") && fs::exists(dir / "out/bare/tileset.json")) << d.format();
  tg::test::CesiumCheckOptions opt;
  opt.screenshot = dir / "town.png";
  const auto town = tg::test::cesiumCheck(dir / "out/town", opt);
  opt.screenshot = dir / "bare.png";
  const auto bare = tg::test::cesiumCheck(dir / "out/bare", opt);
  ASSERT_TRUE(town.ran && bare.ran) << town.output << bare.output;
  ASSERT_TRUE(town.report["ok"]) << describe(town);
  ASSERT_TRUE(bare.report["ok"]) << describe(bare);
  int w1 = 0, h1 = 0, w2 = 0, h2 = 0;
  const auto a = pixelsOf(dir / "town.png", w1, h1), b = pixelsOf(dir / "bare.png", w2, h2);
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i + 2 < a.size(); i += 3) {
    int delta = 0;
    for (std::size_t c = 0; c < 3; ++c) delta += std::abs(int(a[i + c]) - int(b[i + c]));
    differ += delta > 24 ? 1 : 0;
  }
  const double share = double(differ) / (double(w1) * double(h1));
  std::cout << "whole-town view: " << differ << " pixels (" << 100 * share << " %) differ with the buildings\n";
  EXPECT_GT(share, 0.0008) << "no building drawn in the whole-town view";
}

namespace {

// Runs `theatergen view dir --port 0`, GETs each path and prints "path status" lines; then a
// second `view` on the same port, whose exit status is printed as "second N".
const char* kViewProbe = R"py(
import subprocess, sys, urllib.request, urllib.error, re
exe, folder, paths = sys.argv[1], sys.argv[2], sys.argv[3:]
p = subprocess.Popen([exe, "view", folder, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
try:
    line = p.stdout.readline()
    url = re.search(r"(http://\S+/)", line).group(1)
    for path in paths:
        try:
            code = urllib.request.urlopen(url + path, timeout=10).status
        except urllib.error.HTTPError as e:
            code = e.code
        print(path, code)
    port = url.rstrip("/").rsplit(":", 1)[1]
    try:
        second = subprocess.run([exe, "view", folder, "--port", port], capture_output=True, text=True, timeout=5).returncode
    except subprocess.TimeoutExpired:
        second = "still-running"
    print("second", second)
finally:
    p.kill()
)py";

}  // namespace

// Issue 11, items 3 and 19: `view` serves only regular files inside its folder (a symbolic link
// to a file outside it is refused), and a second `view` on a port in use fails.
TEST(View, ServesNothingOutsideItsFolderAndRefusesATakenPort) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_containment");
  const fs::path glb = buildSmallTheater(dir);
  const fs::path served = dir / "out";
  std::ofstream(dir / "secret.txt") << "secret";
  fs::create_symlink(dir / "secret.txt", served / "secret.txt");
  fs::create_symlink(dir, served / "up");
  std::string out;
  const int rc = tg::test::run({"python3", "-c", kViewProbe, tg::test::theatergenExe().string(), served.string(), "data/theater.glb",
                                "data/secret.txt", "data/up/secret.txt", "data/../secret.txt"},
                               &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("data/theater.glb 200"), std::string::npos) << out;
  EXPECT_NE(out.find("data/secret.txt 403"), std::string::npos) << out;
  EXPECT_NE(out.find("data/up/secret.txt 403"), std::string::npos) << out;
  EXPECT_EQ(out.find("data/../secret.txt 200"), std::string::npos) << out;
  EXPECT_EQ(out.find("second 0"), std::string::npos) << "a second view shares the port: " << out;
  EXPECT_EQ(out.find("second still-running"), std::string::npos) << "a second view shares the port: " << out;
}

// Issue 11, item 1: an output folder reached through a symbolic link out of the output folder
// is refused, and nothing is written where the link points.
TEST(View, BuildRefusesAnOutputThroughASymlinkOutOfTheOutputFolder) {
  const fs::path dir = tg::test::scratchDir("out_symlink");
  buildSmallTheater(dir);
  Json j = Json::parse(std::ifstream(dir / "theater.json"));
  j["Outputs"][0]["file"] = "sub/theater.glb";
  std::ofstream(dir / "linked.json") << j.dump(2);
  fs::create_directories(dir / "elsewhere");
  fs::create_directories(dir / "out2");
  fs::create_symlink(dir / "elsewhere", dir / "out2" / "sub");
  App app;
  Diagnostics d;
  try {
    app.build(dir / "linked.json", dir / "out2", {}, d);
    ADD_FAILURE() << "built through the link";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the output folder"), std::string::npos) << e.what();
    EXPECT_EQ(e.diagnostics().items().at(0).pointer, "/Outputs/0/file");
  }
  EXPECT_TRUE(fs::is_empty(dir / "elsewhere"));
}

// KHR_materials_unlit as CesiumJS draws it: a flat terrain draped with a one-colour texture shows
// that colour, the viewer does not light it again. (Lit, its colour depends on the sun at the
// page's clock, i.e. the time the test runs: not compared. Measured once on a Sentinel-2 drape,
// lit: mean (72, 77, 78) for a texture of mean (153, 148, 133); unlit: (153, 148, 134).)
TEST(View, ChromiumShowsUnlitTerrainInTheImageColours) {
  TG_REQUIRE_CESIUM();
  const fs::path dir = tg::test::scratchDir("view_unlit");
  const std::array<int, 3> colour = {200, 120, 60};
  Model mdl;
  mdl.frame.crs = Crs::fromUser("EPSG:3946");
  mdl.frame.origin = {1840000.0, 5170000.0, 200.0};
  Mesh& m = mdl.meshes.emplace_back();
  m.name = "terrain";
  m.role = MeshRole::Terrain;
  const int n = 11;  // 11 x 11 vertices, 400 m x 400 m, flat
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      m.positions.insert(m.positions.end(), {c * 40.0f - 200.0f, (n - 1 - r) * 40.0f - 200.0f, 0.0f});
      m.uvs.insert(m.uvs.end(), {c / float(n - 1), r / float(n - 1)});
    }
  for (int r = 0; r + 1 < n; ++r)
    for (int c = 0; c + 1 < n; ++c) {
      const auto i = static_cast<std::uint32_t>(r * n + c), w = static_cast<std::uint32_t>(n);
      m.indices.insert(m.indices.end(), {i, i + w, i + 1, i + 1, i + w, i + w + 1});
    }
  computeNormals(m);
  auto img = std::make_shared<Image>();
  img->grid.width = img->grid.height = 8;
  img->channels = 3;
  for (int p = 0; p < 64; ++p) img->pixels.insert(img->pixels.end(), {std::uint8_t(colour[0]), std::uint8_t(colour[1]), std::uint8_t(colour[2])});
  m.texture = img;
  GltfOptions go;
  go.unlitTerrain = true;
  writeGltf(mdl, dir / "flat.glb", go);
  // the same compressed (KHR_mesh_quantization, EXT_meshopt_compression) with a WebP texture and no
  // fallback (EXT_texture_webp required): CesiumJS decodes all three
  GltfOptions packed = go;
  packed.compress = true;
  packed.textureFormat = "webp";
  packed.webpFallback = false;
  writeGltf(mdl, dir / "packed" / "flat.glb", packed);
  for (const fs::path& file : {dir / "flat.glb", dir / "packed" / "flat.glb"}) {
    tg::test::CesiumCheckOptions o;
    o.screenshot = file.parent_path() / "flat.png";
    o.backdrop = false;  // measured on the bare globe anyway
    const auto r = tg::test::cesiumCheck(file, o);
    ASSERT_TRUE(r.ran) << r.output;
    EXPECT_TRUE(r.report["ok"]) << file << describe(r);
    const Json mean = r.report["nonBackgroundMean"];
    ASSERT_TRUE(mean.is_array()) << describe(r);
    EXPECT_GT(r.report["nonBackgroundFraction"].get<double>(), 0.1) << file << describe(r);
    for (std::size_t k = 0; k < 3; ++k)
      EXPECT_NEAR(mean[k].get<double>(), colour[k], 4.0) << file << ": unlit, the texture's own colour, got " << mean.dump() << "\n" << describe(r);
  }
}

namespace {

// The lowest clearance (metres) of the sight line a -> b (z absolute) over the surface, sampled
// every metre: > 0 visible with that margin, < 0 blocked that deeply.
double clearance(const query::TerrainSurface& s, const query::Point3& a, const query::Point3& b) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  double low = 1e300;
  for (double d = 1; d < len - 1; d += 1) {
    const double t = d / len;
    if (const auto h = s.height(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y))) low = std::min(low, a.z + t * (b.z - a.z) - *h);
  }
  return low;
}

// "X,Y,Z": ECEF metres of map point (x, y, z) of a scene.json model (its frame and matrix).
std::string ecefText(const Json& m, double x, double y, double z) {
  const Json& origin = m["frame"]["origin"];
  const double e = x - origin[0].get<double>(), n = y - origin[1].get<double>(), u = z - origin[2].get<double>();
  std::string out;
  for (int i = 0; i < 3; ++i)
    out += (i ? "," : "") + std::to_string(m["matrix"][i].get<double>() * e + m["matrix"][4 + i].get<double>() * n +
                                            m["matrix"][8 + i].get<double>() * u + m["matrix"][12 + i].get<double>());
  return out;
}

}  // namespace

// The page's line-of-sight tool (`view --description`): two clicks where two terrain points are
// drawn give the server's answer for eyes 1.8 m above them, drawn green (visible) or red with a
// yellow obstruction mark. The clicked points come back to the map CRS through the inverse of the
// page's placement (within 3 m: a pixel at this range), and a clearly blocked and a clearly
// visible pair come out as the library says.
TEST(View, ChromiumLineOfSightToolDrawsTheServersAnswer) {
  TG_REQUIRE_CESIUM();
  const SmallTheater t = smallTheaterWithTerrain("view_los");
  const fs::path &dir = t.dir, &glb = t.glb;
  const QueryRequest& req = t.request;
  const query::TerrainSurface s(*t.terrain);
  const Json scene = viewScene(glb);
  const Json& m = scene["models"][0];
  ASSERT_EQ(m["frame"]["crs"], "EPSG:3946");
  const auto ecef = [&](double x, double y, double z) { return ecefText(m, x, y, z); };
  // one clearly blocked and one clearly visible pair of points 1.8 m above the ground, in the
  // middle of the theater (away from its buildings' roofs: the click lands on what is drawn)
  struct Pair { query::Point3 a, b; bool found = false; } blocked, visible;
  std::vector<query::Point3> eyes;
  for (double y = 5170100; y <= 5170400; y += 50)
    for (double x = 1840100; x <= 1840400; x += 50)
      if (const auto h = s.height(x, y)) eyes.push_back({x, y, *h + 1.8});
  double lowest = 1e300, highest = -1e300;
  for (std::size_t i = 0; i < eyes.size(); ++i)
    for (std::size_t k = i + 1; k < eyes.size(); ++k) {
      const query::Point3 &a = eyes[i], &b = eyes[k];
      if (std::hypot(b.x - a.x, b.y - a.y) < 150) continue;
      const double c = clearance(s, a, b);
      if (c < lowest) lowest = c, blocked = {a, b, c < -3};        // the most deeply blocked pair
      if (c > highest) highest = c, visible = {a, b, c > 1};       // the pair with the widest margin
    }
  ASSERT_TRUE(blocked.found && visible.found) << "the test region has no clear pair of each kind: clearances " << lowest << " .. " << highest;
  tg::test::CesiumCheckOptions o;
  o.backdrop = false;
  o.viewArgs = {"--description", req.description};
  o.los = ecef(blocked.a.x, blocked.a.y, blocked.a.z - 1.8) + ";" + ecef(blocked.b.x, blocked.b.y, blocked.b.z - 1.8) + ";" +
          ecef(visible.a.x, visible.a.y, visible.a.z - 1.8) + ";" + ecef(visible.b.x, visible.b.y, visible.b.z - 1.8);
  o.screenshot = dir / "before.png";
  o.losScreenshot = dir / "lines.png";
  const auto r = tg::test::cesiumCheck(glb, o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_TRUE(r.report["pageErrors"].empty()) << describe(r);
  const Json& los = r.report["los"];
  ASSERT_TRUE(los.is_object()) << describe(r);
  EXPECT_TRUE(los["errors"].empty()) << describe(r);
  ASSERT_EQ(los["lines"].size(), 2u) << describe(r);
  const Json& red = los["lines"][0];
  const Json& green = los["lines"][1];
  EXPECT_FALSE(red["visible"].get<bool>()) << describe(r);
  EXPECT_EQ(red["color"], "red");
  EXPECT_TRUE(green["visible"].get<bool>()) << describe(r);
  EXPECT_EQ(green["color"], "green");
  // the points the page asked for: where the clicks were, in the map CRS, the eyes above them
  for (const auto& [line, pair] : {std::pair{&red, &blocked}, std::pair{&green, &visible}}) {
    EXPECT_NEAR((*line)["from"][0].get<double>(), pair->a.x, 3.0) << describe(r);
    EXPECT_NEAR((*line)["from"][1].get<double>(), pair->a.y, 3.0);
    EXPECT_NEAR((*line)["to"][0].get<double>(), pair->b.x, 3.0);
    EXPECT_NEAR((*line)["to"][1].get<double>(), pair->b.y, 3.0);
    EXPECT_NEAR((*line)["from"][2].get<double>(), *s.height((*line)["from"][0].get<double>(), (*line)["from"][1].get<double>()) + 1.8, 1e-6);
  }
  // the obstruction is on the blocked line, between its ends
  ASSERT_TRUE(red["obstruction"].is_array()) << describe(r);
  EXPECT_GT(red["distance"].get<double>(), 0.0);
  EXPECT_LT(red["distance"].get<double>(), red["length"].get<double>());
  // drawn: red and green line pixels, the yellow mark
  const Json& px = r.report["losPixels"];
  EXPECT_GT(px["red"].get<int>(), 20) << describe(r);
  EXPECT_GT(px["green"].get<int>(), 20) << describe(r);
  EXPECT_GT(px["yellow"].get<int>(), 5) << describe(r);
}

// The page's viewshed tool (`view --description`): a click where a terrain point is drawn asks
// /viewshed with the draped overlay. The GLB the page draws passes the validator and its texture
// is the library's viewshed from the point the page asked (every cell); the overlay turns pixels
// green and red; and where a cell the server's answer says visible and one it says hidden are
// drawn, the screen is green and red. The cells are chosen so that they, and their 8 neighbours,
// keep their state for an observer anywhere within 2 m of the intended one (the click lands
// within about 1 m), clear of the houses (which hide the ground).
TEST(View, ChromiumViewshedToolDrapesTheServersAnswer) {
  TG_REQUIRE_CESIUM();
  const SmallTheater t = smallTheaterWithTerrain("view_viewshed");
  const fs::path &dir = t.dir, &glb = t.glb;
  const QueryRequest& req = t.request;
  const std::string& id = t.terrainId;
  const query::TerrainSurface s(*t.terrain);
  const GridGeometry& g = s.raster().grid;
  const Json scene = viewScene(glb);
  const Json& m = scene["models"][0];
  // the houses' vertices (map x, y): the observer and the cells keep 25 m off them
  const auto model = tg::test::readGltf(glb);
  const Json& ext = model.json["asset"]["extras"]["origin"];
  std::vector<std::array<double, 2>> houses;
  for (std::size_t i = 0; i < model.json["meshes"].size(); ++i) {
    if (toLower(model.json["meshes"][i].value("name", std::string())).find("terrain") != std::string::npos) continue;  // e.g. "Terrain"
    const auto p = model.positions(int(i));
    for (std::size_t k = 0; k < p.size(); k += 3) houses.push_back({ext[0].get<double>() + p[k], ext[1].get<double>() - p[k + 2]});
  }
  ASSERT_FALSE(houses.empty()) << "the theater has no houses";
  const auto clear = [&](double x, double y) {
    return std::none_of(houses.begin(), houses.end(), [&](const auto& h) { return std::hypot(h[0] - x, h[1] - y) < 25; });
  };
  double ox = 0, oy = 0;
  for (double r = 0; r <= 100 && ox == 0; r += 10)
    for (double a = 0; a < 6.28 && ox == 0; a += 0.5)
      if (clear(1840250 + r * std::cos(a), 5170250 + r * std::sin(a))) ox = 1840250 + r * std::cos(a), oy = 5170250 + r * std::sin(a);
  ASSERT_NE(ox, 0) << "no observer clear of the houses";
  const double radius = 150;
  const auto viewshedFrom = [&](double x, double y) {
    query::QueryParams q;
    q.kind = "viewshed";
    q.at = {x, y};
    q.radius = radius;
    return query::answer({id, s}, q);
  };
  std::vector<query::Answer> shots;
  for (double dx : {-2.0, 0.0, 2.0})
    for (double dy : {-2.0, 0.0, 2.0}) shots.push_back(viewshedFrom(ox + dx, oy + dy));
  const auto visibleIn = [&](const query::Answer& a, int c, int r) { return a.viewshed->pixels[std::size_t(r) * std::size_t(g.width) + std::size_t(c)] == 255; };
  std::array<int, 2> cell[2] = {{-1, -1}, {-1, -1}};  // [0] visible, [1] hidden
  for (int r = 1; r + 1 < g.height; ++r)
    for (int c = 1; c + 1 < g.width; ++c) {
      const double dist = std::hypot(g.cellX(c) - ox, g.cellY(r) - oy);
      if (dist < 40 || dist > radius - 15 || !clear(g.cellX(c), g.cellY(r))) continue;
      const bool v = visibleIn(shots[0], c, r);
      if (cell[v ? 0 : 1][0] >= 0) continue;
      bool same = true;
      for (const auto& a : shots)
        for (int j = -1; j <= 1; ++j)
          for (int i = -1; i <= 1; ++i) same = same && visibleIn(a, c + i, r + j) == v;
      if (same) cell[v ? 0 : 1] = {c, r};
    }
  ASSERT_TRUE(cell[0][0] >= 0 && cell[1][0] >= 0) << "no steady visible and hidden cell to probe";
  const auto onGround = [&](double x, double y, double above) { return ecefText(m, x, y, *s.height(x, y) + above); };
  tg::test::CesiumCheckOptions o;
  o.backdrop = false;
  o.viewArgs = {"--description", req.description};
  o.screenshot = dir / "before.png";
  o.checkArgs = {"--viewshed", onGround(ox, oy, 0), "--viewshed-radius", "150",
                 "--viewshed-probe", onGround(g.cellX(cell[0][0]), g.cellY(cell[0][1]), 0.5) + ";" + onGround(g.cellX(cell[1][0]), g.cellY(cell[1][1]), 0.5),
                 "--viewshed-screenshot", (dir / "overlay.png").string(), "--viewshed-glb", (dir / "overlay.glb").string(),
                 "--viewshed-tiff", (dir / "viewshed.tif").string()};
  const auto r = tg::test::cesiumCheck(glb, o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_TRUE(r.report["pageErrors"].empty()) << describe(r);
  const Json& vs = r.report["viewshed"];
  ASSERT_TRUE(vs.is_object()) << describe(r);
  EXPECT_TRUE(vs["errors"].empty()) << describe(r);
  ASSERT_EQ(vs["results"].size(), 1u) << describe(r);
  const Json& res = vs["results"][0];
  const double ax = res["at"][0].get<double>(), ay = res["at"][1].get<double>();
  EXPECT_NEAR(ax, ox, 2.0) << "where the click landed";
  EXPECT_NEAR(ay, oy, 2.0);
  EXPECT_NEAR(res["observer"][2].get<double>(), *s.height(ax, ay) + 1.8, 1e-6);
  // the overlay the page drew: valid, and the library's viewshed from the asked point, cell by cell
  EXPECT_EQ(tg::test::validateGltf(dir / "overlay.glb").errors, 0);
  {  // the GeoTIFF the page was given: a TIFF (its cells are the overlay's, checked below); DEFLATE makes it small
    std::ifstream tif(dir / "viewshed.tif", std::ios::binary);
    char magic[4] = {};
    tif.read(magic, 4);
    EXPECT_TRUE((magic[0] == 'I' && magic[1] == 'I' && magic[2] == 42) || (magic[0] == 'M' && magic[1] == 'M' && magic[3] == 42)) << "viewshed.tif is no TIFF";
    EXPECT_GT(fs::file_size(dir / "viewshed.tif"), 200u);
  }
  const auto drawn = tg::test::readGltf(dir / "overlay.glb");
  int w = 0, h = 0;
  const auto rgba = tg::test::imageRgba(drawn, 0, w, h);
  ASSERT_EQ(w, res["overlay"]["cells"][0].get<int>()) << describe(r);
  ASSERT_EQ(h, res["overlay"]["cells"][1].get<int>());
  const int c0 = res["overlay"]["first_cell"][0], r0 = res["overlay"]["first_cell"][1];
  const query::Answer lib = viewshedFrom(ax, ay);
  EXPECT_EQ(res["visible_cells"], lib.json["visible_cells"]);
  const auto texel = [&](int c, int rr) { return &rgba[(std::size_t(rr - r0) * std::size_t(w) + std::size_t(c - c0)) * 4]; };
  std::size_t wrong = 0;
  for (int rr = r0; rr < r0 + h; ++rr)
    for (int c = c0; c < c0 + w; ++c) {
      if (std::hypot(g.cellX(c) - ax, g.cellY(rr) - ay) > radius) continue;
      wrong += texel(c, rr)[1] != (visibleIn(lib, c, rr) ? 255 : 0);
    }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(texel(cell[0][0], cell[0][1])[1], 255) << "the visible probe is green in the server's answer";
  EXPECT_EQ(texel(cell[1][0], cell[1][1])[0], 255) << "the hidden probe is red in the server's answer";
  // drawn: green and red pixels, and the screen's colour at the two cells
  const Json& px = r.report["viewshedPixels"];
  EXPECT_GT(px["green"].get<int>(), 100) << describe(r);
  EXPECT_GT(px["red"].get<int>(), 100) << describe(r);
  const Json& probes = r.report["viewshedProbes"];
  ASSERT_EQ(probes.size(), 2u) << describe(r);
  EXPECT_EQ(probes[0]["colour"], "green") << probes.dump() << describe(r);
  EXPECT_EQ(probes[1]["colour"], "red") << probes.dump();
}
