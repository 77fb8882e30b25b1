// One georeference per output (issue 10): the tileset's origin, root transform and every vertex
// go through ONE PROJ operation, the most accurate one for the area (geo/ecef.hpp).
//
// S-JTSK / Krovak (EPSG:5514) is the case that showed it: PROJ's direct EPSG:5514 -> EPSG:4978
// operation (6 m) and its EPSG:5514 -> EPSG:4326 one (1 m) put the same point 7.47 m apart, so
// origin_lon_lat and the root transform disagreed and leaf vertices taken back landed up to
// 1.8 m off the DEM. Checked here on a generated 1 km x 1 km DEM with relief near Brno.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <fstream>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "geo/ecef.hpp"
#include "geo/globe_placement.hpp"
#include "support/support.hpp"
#include "tiles/tiles.hpp"

namespace {
namespace fs = std::filesystem;
using Json = nlohmann::json;

// A DEM of w x h cells of `cell` CRS units from the north-west corner (x0, y0), with relief.
std::shared_ptr<tg::ElevationRaster> reliefDem(const std::string& crs, double x0, double y0, double cell, int w, int h) {
  auto r = std::make_shared<tg::ElevationRaster>();
  r->crs = tg::Crs::fromUser(crs);
  r->grid = {w, h, x0, y0, cell, -cell};
  r->z.resize(r->grid.cells());
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      r->z[std::size_t(j) * std::size_t(w) + std::size_t(i)] = static_cast<float>(250 + 40 * std::sin(i * 0.09) * std::cos(j * 0.07) + 0.3 * i);
  return r;
}

// The DEM's height at map point (x, y), bilinear between cell centres.
double demAt(const tg::ElevationRaster& r, double x, double y) {
  const double fc = (x - r.grid.x0) / r.grid.dx - 0.5, fr = (y - r.grid.y0) / r.grid.dy - 0.5;
  const int c = std::clamp(static_cast<int>(std::floor(fc)), 0, r.grid.width - 2);
  const int k = std::clamp(static_cast<int>(std::floor(fr)), 0, r.grid.height - 2);
  const double u = fc - c, v = fr - k;
  return (1 - u) * (1 - v) * r.at(c, k) + u * (1 - v) * r.at(c + 1, k) + (1 - u) * v * r.at(c, k + 1) + u * v * r.at(c + 1, k + 1);
}

std::array<double, 3> rootToEcef(const Json& m, const std::array<double, 3>& p) {
  std::array<double, 3> e{};
  for (std::size_t r = 0; r < 3; ++r)
    e[r] = m[r].get<double>() * p[0] + m[4 + r].get<double>() * p[1] + m[8 + r].get<double>() * p[2] + m[12 + r].get<double>();
  return e;
}

TEST(Georef, KrovakTilesetHasOneGeoreference) {
  // 1 km x 1 km at 10 m around x = -687 600, y = -1 081 650 (EPSG:5514, Brno)
  auto raster = reliefDem("EPSG:5514", -688100.0, -1081150.0, 10.0, 100, 100);
  const tg::MemoryHeightSampler dem(raster);
  tg::TilesetOptions o;
  o.tileCells = 25;
  o.maxError = 0.3;
  const fs::path dir = tg::test::scratchDir("georef_krovak");
  const tg::TilesetReport rep = tg::writeTileset(dem, o, dir);
  const Json ts = Json::parse(tg::test::readFile(dir / "tileset.json"));
  const Json& ex = ts["extras"];
  const Json& m = ts["root"]["transform"];

  // the operation is named with its accuracy: S-JTSK's 1 m one, not the 6 m direct one to ECEF
  ASSERT_TRUE(ex.contains("georeference")) << ex.dump();
  const std::string name = ex["georeference"]["operation"].get<std::string>();
  EXPECT_NE(name.find("S-JTSK to WGS 84"), std::string::npos) << name;
  EXPECT_EQ(ex["georeference"]["accuracy_m"].get<double>(), 1.0);
  EXPECT_EQ(ex["georeference"]["accuracy"], "1 m");
  EXPECT_FALSE(ex["georeference"]["ballpark"].get<bool>());
  EXPECT_EQ(rep.georef.name, name);
  EXPECT_TRUE(tg::georeferenceWarning(rep.georef, raster->crs).empty()) << "1 m is not worse than 1 m";

  // the root translation is the ECEF of origin_lon_lat (PROJ's exact geodetic -> geocentric conversion)
  const tg::Transformer geoToEcef(tg::Crs::fromUser("EPSG:4979"), tg::Crs::fromUser("EPSG:4978"));
  const auto oe = geoToEcef.transform(ex["origin_lon_lat"][0].get<double>(), ex["origin_lon_lat"][1].get<double>(),
                                      ex["origin_ellipsoidal_height"].get<double>());
  const double gap = std::hypot(m[12].get<double>() - oe[0], m[13].get<double>() - oe[1], m[14].get<double>() - oe[2]);
  EXPECT_LT(gap, 0.01) << "root translation " << gap << " m from the ECEF of origin_lon_lat";
  // ... which the direct EPSG:5514 -> EPSG:4978 operation PROJ picks by itself is not
  const tg::Transformer direct(raster->crs, tg::Crs::fromUser("EPSG:4978"));
  const auto de = direct.transform(ex["origin"][0].get<double>(), ex["origin"][1].get<double>(), ex["origin"][2].get<double>());
  const double before = std::hypot(m[12].get<double>() - de[0], m[13].get<double>() - de[1], m[14].get<double>() - de[2]);
  std::printf("root translation vs origin_lon_lat: %.4f m; vs PROJ's direct EPSG:5514 -> EPSG:4978: %.2f m\n", gap, before);
  // theatergen view places a GLB of the same area the same way
  const tg::Extent area = raster->grid.extent();
  const tg::GlobePlacement view = tg::placeOnGlobe(raster->crs, {ex["origin"][0], ex["origin"][1], ex["origin"][2]}, 1.0, area);
  EXPECT_EQ(view.operation.name, name);
  EXPECT_LT(std::hypot(view.ecef[0] - m[12].get<double>(), view.ecef[1] - m[13].get<double>(), view.ecef[2] - m[14].get<double>()), 0.01);

  // leaf vertices taken back (ENU -> ECEF -> EPSG:5514 through the same operation inverted) lie on the DEM
  const tg::Transformer op = tg::Transformer::best(raster->crs, tg::Crs::fromUser("EPSG:4979"), true, area);
  ASSERT_EQ(op.operation().name, name);
  const tg::Transformer ecefToGeo(tg::Crs::fromUser("EPSG:4978"), tg::Crs::fromUser("EPSG:4979"));
  const double bound = ex["leaf_max_error_m"].get<double>() + 0.01;
  std::size_t checked = 0;
  double worstUp = 0, worstPlan = -1e300, worstQuantized = 0;
  for (const auto& leaf : tg::test::readLeafContents(dir / "tileset.json")) {
    const auto g = tg::test::readGltf(leaf.file);
    EXPECT_EQ(g.json["asset"]["extras"]["georeference"]["operation"], name) << leaf.file;
    auto it = leaf.meshes.find("terrain");
    if (it == leaf.meshes.end()) continue;
    // compressed tiles: a vertex moved by up to half the quantization step on each axis
    const double quantized = std::sqrt(0.5) * it->second.step;
    worstQuantized = std::max(worstQuantized, quantized);
    for (const auto& v : it->second.v) {
      auto q = ecefToGeo.transform(rootToEcef(m, v)[0], rootToEcef(m, v)[1], rootToEcef(m, v)[2]);
      ASSERT_TRUE(op.inverse(&q[0], &q[1], &q[2], 1));
      // a leaf vertex is a cell centre with its height
      const double fc = (q[0] - raster->grid.x0) / 10.0 - 0.5, fr = (raster->grid.y0 - q[1]) / 10.0 - 0.5;
      worstPlan = std::max(worstPlan, 10.0 * std::hypot(fc - std::round(fc), fr - std::round(fr)) - quantized);
      worstUp = std::max(worstUp, std::fabs(q[2] - demAt(*raster, q[0], q[1])));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
  EXPECT_LT(worstUp, bound) << "a leaf vertex lands " << worstUp << " m off the DEM";
  EXPECT_LT(worstPlan, 0.01) << "a leaf vertex lands " << worstPlan << " m from its cell centre, beyond the quantization";
  std::printf("leaf vertices back in EPSG:5514: %zu, worst %.4f m off the DEM, %.4f m from their cell centre beyond the quantization (<= %.4f m)\n",
              checked, worstUp, worstPlan, worstQuantized);
}

TEST(Georef, BallparkOrCoarseOperationsWarnWithACode) {
  // NGF-IGN69 heights without PROJ's RAF grid: the best operation to WGS 84 3D is a ballpark one
  auto raster = reliefDem("EPSG:3946+5720", 1840000.0, 5172000.0, 10.0, 40, 40);
  const tg::EnuFrame f(raster->crs, 1840200.0, 5171800.0, 0.0, raster->grid.extent());
  EXPECT_TRUE(f.operation().ballpark);
  EXPECT_TRUE(f.heightsApproximate());
  const std::string w = tg::georeferenceWarning(f.operation(), raster->crs);
  EXPECT_EQ(w.rfind("Georeference.InaccurateOperation", 0), 0u) << w;
  EXPECT_NE(w.find("ballpark"), std::string::npos) << w;
  tg::OperationInfo six{"S-JTSK to WGS 84 (3)", 6.0, false};
  EXPECT_NE(tg::georeferenceWarning(six, raster->crs).find("6 m"), std::string::npos);
  // the same projected CRS without the vertical part: RGF93 is WGS 84 to a metre, no warning
  const tg::EnuFrame plain(tg::Crs::fromUser("EPSG:3946"), 1840200.0, 5171800.0, 0.0, raster->grid.extent());
  EXPECT_FALSE(plain.operation().ballpark) << plain.operation().name;
  EXPECT_TRUE(tg::georeferenceWarning(plain.operation(), tg::Crs::fromUser("EPSG:3946")).empty())
      << plain.operation().name << " " << plain.operation().accuracyText();
}

std::vector<fs::path> glbFiles(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().extension() == ".glb") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// A degree DEM (EPSG:4326) is tiled as the GLTF output meshes it: in the UTM zone of its centre,
// every sample projected there. Its tiles are validator-clean and its leaf vertices, taken back
// to lon/lat, stand on the DEM's samples.
TEST(Georef, GeographicDemTilesIn3DTilesThroughItsUtmZone) {
  // 0.0001 degree cells (~7 m x 11 m at 49.2 N), 120 x 100 cells near Brno (UTM 33N)
  const double cell = 1e-4;
  auto raster = reliefDem("EPSG:4326", 16.60, 49.21, cell, 120, 100);
  const tg::MemoryHeightSampler dem(raster);
  tg::TilesetOptions o;
  o.tileCells = 32;
  o.maxError = 0.3;
  const fs::path dir = tg::test::scratchDir("georef_degrees");
  const tg::TilesetReport rep = tg::writeTileset(dem, o, dir);
  EXPECT_GT(rep.tiles, 4u);
  const Json ts = Json::parse(tg::test::readFile(dir / "tileset.json"));
  const Json& ex = ts["extras"];
  EXPECT_EQ(ex["crs"], "EPSG:32633") << "the extras name the UTM zone";
  EXPECT_EQ(ex["georeference"]["accuracy"], "0 m") << ex.dump();  // UTM -> WGS 84 is a conversion
  const Json& m = ts["root"]["transform"];
  const tg::Transformer ecefToGeo(tg::Crs::fromUser("EPSG:4978"), tg::Crs::fromUser("EPSG:4979"));
  const double bound = ex["leaf_max_error_m"].get<double>() + 0.01;
  std::size_t checked = 0;
  double worstUp = 0, worstPlan = -1e300, worstQuantized = 0;
  for (const auto& leaf : tg::test::readLeafContents(dir / "tileset.json")) {
    auto it = leaf.meshes.find("terrain");
    if (it == leaf.meshes.end()) continue;
    const double quantized = std::sqrt(0.5) * it->second.step;  // compressed tiles: half a step on each axis
    worstQuantized = std::max(worstQuantized, quantized);
    for (const auto& v : it->second.v) {
      const auto e = rootToEcef(m, v);
      const auto q = ecefToGeo.transform(e[0], e[1], e[2]);
      const double fc = (q[0] - raster->grid.x0) / cell - 0.5, fr = (raster->grid.y0 - q[1]) / cell - 0.5;
      // metres from the nearest sample (a degree of longitude is cos(lat) shorter)
      worstPlan = std::max(worstPlan, 111320.0 * cell * std::hypot((fc - std::round(fc)) * std::cos(49.2 * M_PI / 180), fr - std::round(fr)) - quantized);
      worstUp = std::max(worstUp, std::fabs(q[2] - demAt(*raster, q[0], q[1])));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
  EXPECT_LT(worstUp, bound) << "a leaf vertex lands " << worstUp << " m off the DEM";
  EXPECT_LT(worstPlan, 0.01) << "a leaf vertex lands " << worstPlan << " m from its sample, beyond the quantization";
  std::printf("degree DEM: %zu leaf vertices back in lon/lat, worst %.4f m off the DEM, %.4f m from their sample beyond the quantization (<= %.4f m)\n",
              checked, worstUp, worstPlan, worstQuantized);
  std::vector<std::string> argv{"node", (tg::test::sourceDir() / "tools/validate-gltf-many.mjs").string()};
  const auto files = glbFiles(dir);
  for (const auto& f : files) argv.push_back(f.string());
  std::string out;
  const int rc = tg::test::run(argv, &out);
  ASSERT_TRUE(rc == 0 || rc == 1) << "validator could not run: " << out.substr(0, 2000);
  const Json report = Json::parse(out);
  ASSERT_EQ(report.size(), files.size());
  for (const auto& r : report) EXPECT_EQ(r["errors"].get<int>(), 0) << r.dump();

  // the GLB split of the same DEM: one UTM frame, files joining on their shared samples
  tg::GlbSplitOptions so;
  so.cols = so.rows = 2;
  so.maxError = 0.3;
  const fs::path split = tg::test::scratchDir("georef_degrees_split");
  const tg::GlbSplitReport sr = tg::writeGlbSplit(dem, so, split / "t.glb");
  ASSERT_EQ(sr.files.size(), 4u);
  const Json index = Json::parse(tg::test::readFile(sr.index));
  EXPECT_EQ(index["crs"], "EPSG:32633");
  const tg::Transformer utmToGeo(tg::Crs::fromUser("EPSG:32633"), tg::Crs::fromUser("EPSG:4326"));
  double splitWorst = 0;
  for (const auto& f : sr.files) {
    const auto g = tg::test::readGltf(f);
    const auto p = g.positions(0, 0);
    for (std::size_t v = 0; v < p.size() / 3; ++v) {
      const auto q = utmToGeo.transform(p[3 * v] + index["origin"][0].get<double>(), -p[3 * v + 2] + index["origin"][1].get<double>());
      splitWorst = std::max(splitWorst, std::fabs(p[3 * v + 1] + index["origin"][2].get<double>() - demAt(*raster, q[0], q[1])));
    }
  }
  EXPECT_LT(splitWorst, 0.3 + 0.01);
}

// What build refuses from the description alone, check refuses, with its JSON pointer.
TEST(Georef, CheckRefusesWhatTheTiledOutputsWouldRefuse) {
  const fs::path dir = tg::test::scratchDir("georef_check");
  const fs::path file = dir / "d.json";
  std::ofstream(file) << R"({
  "Sources": [ { "id": "Dem", "type": "localAccess", "path": "dem.tif" } ],
  "Populate": [ { "source": "Dem", "id": "H" } ],
  "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
  "Outputs": [ { "format": "3DTILES", "data": ["T"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128, "levels": 3 } },
               { "format": "GLTF", "data": ["T"], "file": "split.glb", "constraints": { "tiles": [2, 2, 2] } },
               { "format": "3DTILES", "data": ["T"], "file": "ok/tileset.json", "constraints": { "levels": 3 } } ]
})";
  tg::App app;
  tg::Diagnostics d;
  app.check(file, {}, d, false);
  const std::string text = d.format();
  EXPECT_NE(text.find("/Outputs/0/constraints: error"), std::string::npos) << text;
  EXPECT_NE(text.find("not both"), std::string::npos) << text;
  EXPECT_NE(text.find("/Outputs/1/constraints/tiles: error"), std::string::npos) << text;
  EXPECT_EQ(text.find("/Outputs/2"), std::string::npos) << text;
  EXPECT_EQ(d.errorCount(), 2u) << text;
}

}  // namespace
