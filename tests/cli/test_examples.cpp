// The real-data example descriptions in examples/real/ (issue 3): taunton (DTM + OSM buildings,
// flattened), delft (two AHN3 LAS tiles -> DEM, BGT footprints with LiDAR roof heights), autzen
// (LiDAR -> DEM in US feet + orthophoto drape). Each is built as shipped, with only the `data`
// variable pointed at the shared folder, and its output checked against the data; autzen also
// from its LAZ twin (byte-identical GLB but for the lineage's file name).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "cli/app.hpp"
#include "core/diagnostics.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::App;
using tg::Diagnostics;
using tg::test::Gltf;

namespace {

struct Built {
  App::BuildReport report;
  Gltf gltf;
};

Built buildExample(const std::string& name, const fs::path& data, const std::string& glb) {
  const fs::path out = tg::test::scratchDir("examples_" + name);
  App app;
  Diagnostics d;
  Built b;
  b.report = app.build(tg::test::sourceDir() / "examples" / "real" / (name + ".json"), out, {{"data", data.string()}}, d);
  const auto rep = tg::test::validateGltf(out / glb);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
  b.gltf = tg::test::readGltf(out / glb);
  return b;
}

// Heights (glTF y) of every TRIANGLES primitive of the meshes whose name contains `part`.
std::pair<double, double> heightRange(const Gltf& g, const std::string& part) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
    if (g.json["meshes"][m].value("name", "").find(part) == std::string::npos) continue;
    for (std::size_t p = 0; p < g.json["meshes"][m]["primitives"].size(); ++p) {
      if (g.json["meshes"][m]["primitives"][p].value("mode", 4) != 4) continue;
      const auto pos = g.positions(int(m), int(p));
      for (std::size_t i = 1; i < pos.size(); i += 3) {
        lo = std::min(lo, pos[i]);
        hi = std::max(hi, pos[i]);
      }
    }
  }
  return {lo, hi};
}

std::size_t featureCount(const Gltf& g) {
  std::size_t n = 0;
  if (!g.json.contains("extensions") || !g.json["extensions"].contains("EXT_structural_metadata")) return 0;
  for (const auto& t : g.json["extensions"]["EXT_structural_metadata"]["propertyTables"]) n += t["count"].get<std::size_t>();
  return n;
}

std::string meshNames(const Gltf& g) {
  std::string s;
  for (const auto& m : g.json["meshes"]) s += m.value("name", "?") + " ";
  return s;
}

TEST(RealExamples, TauntonTerrainWithFlattenedBuildings) {
  TG_REQUIRE_SHARED(data, "taunton");
  const Built b = buildExample("taunton", data, "taunton.glb");
  EXPECT_EQ(b.gltf.json["asset"]["extras"]["crs"], "EPSG:27700");
  // 401 OSM footprints, a few crossing the DTM's edge; every one inside the bbox has an id.
  const std::size_t n = featureCount(b.gltf);
  EXPECT_GE(n, 380u);
  EXPECT_LE(n, 401u);
  // The DTM holds whole metres from 44 to 198; flattening pads stay inside that range, and
  // roofs (no height attribute: default 7.5 m) stand at most that far above it.
  const auto [lo, hi] = heightRange(b.gltf, "");
  EXPECT_GE(lo, 43.0) << meshNames(b.gltf);
  EXPECT_LE(hi, 198.0 + 7.5 + 0.01) << meshNames(b.gltf);
}

TEST(RealExamples, DelftTwoLidarTilesAndLidarRoofHeights) {
  TG_REQUIRE_SHARED(data, "delft");
  const Built b = buildExample("delft", data, "delft.glb");
  EXPECT_EQ(b.gltf.json["asset"]["extras"]["crs"], "EPSG:28992");
  // The terrain spans both tiles (split at x = 85000): its east edge is past 85050.
  const auto& ex = b.gltf.json["asset"]["extras"];
  ASSERT_TRUE(ex.contains("bbox")) << ex.dump();
  EXPECT_LT(ex["bbox"][0].get<double>(), 84820.0);
  EXPECT_GT(ex["bbox"][2].get<double>(), 85050.0) << "the second LAS tile is part of the terrain";
  // 160 BGT footprints, all inside the bbox; roofs from class-6 points: NAP heights of Delft's
  // centre (ground about -0.6..2 m, roofs up to 26 m), never the 10 m default everywhere.
  EXPECT_GE(featureCount(b.gltf), 155u);
  const auto [lo, hi] = heightRange(b.gltf, "");
  EXPECT_GE(lo, -1.5);
  EXPECT_GT(hi, 12.0) << "90th-percentile roofs of the tallest buildings (about 14 m)";
  EXPECT_LE(hi, 27.0);
}

TEST(RealExamples, AutzenFeetLidarTerrainWithOrthophoto) {
  TG_REQUIRE_SHARED(data, "autzen");
  const Built b = buildExample("autzen", data, "autzen.glb");
  EXPECT_EQ(b.gltf.json["images"].size(), 1u);
  // Ground points lie at 406-~430 ft: in metres (the output's unit), about 123.8-131.
  const auto [lo, hi] = heightRange(b.gltf, "");
  EXPECT_GE(lo, 406.0 * 0.3048 - 0.5);
  EXPECT_LE(hi, 440.0 * 0.3048);
  // The terrain covers the LAS extent: 1177 x 562 ft = 359 x 171 m.
  const auto pos = b.gltf.positions();
  double x0 = 1e300, x1 = -1e300;
  for (std::size_t i = 0; i < pos.size(); i += 3) {
    x0 = std::min(x0, pos[i]);
    x1 = std::max(x1, pos[i]);
  }
  EXPECT_NEAR(x1 - x0, 1177.0 * 0.3048, 3.0);
}

// The same example with the LAS replaced by its LAZ twin (laz_samples/autzen_trim.laz, issue 17):
// the GLB's binary chunk (geometry, texture) is byte-identical, its JSON differs only in the
// lineage's source file name.
TEST(RealExamples, AutzenFromLazIsByteIdentical) {
  TG_REQUIRE_SHARED(data, "autzen");
  TG_REQUIRE_SHARED(laz, "laz_samples/autzen_trim.laz");
  const fs::path dir = tg::test::scratchDir("examples_autzen_laz");
  const std::string shipped = tg::test::readFile(tg::test::sourceDir() / "examples" / "real" / "autzen.json");
  std::string desc = shipped;
  const std::string las = "${data}/autzen_trim.las";
  ASSERT_NE(desc.find(las), std::string::npos);
  desc.replace(desc.find(las), las.size(), laz.string());
  const auto build = [&](const std::string& name, const std::string& text) {
    fs::create_directories(dir / name);
    { std::ofstream(dir / name / "autzen.json") << text; }
    App app;
    Diagnostics d;
    app.build(dir / name / "autzen.json", dir / name / "out", {{"data", data.string()}}, d);
    EXPECT_FALSE(d.hasErrors());
    return tg::test::readFile(dir / name / "out" / "autzen.glb");
  };
  const std::string fromLas = build("las", shipped);
  std::string fromLaz = build("laz", desc);
  ASSERT_FALSE(fromLaz.empty());
  ASSERT_EQ(fromLaz.size(), fromLas.size());
  const std::size_t name = fromLaz.find("autzen_trim.laz");
  ASSERT_NE(name, std::string::npos);
  fromLaz[name + 14] = 's';
  EXPECT_TRUE(fromLaz == fromLas);
}

}  // namespace
