// Issue 11, items 15-18 ("nothing lies"): NoData sentinels are never heights, a declared `crs`
// conflicting with the file's is a warning (`override_crs` forces it), every dropped feature, row
// or record is counted in a warning, and `check` refuses what `build` would from headers alone.
// Fixtures are written here with GDAL (GeoTIFF, XYZ, GeoJSON, CSV) and by hand (LAS).
#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "io/las_test_helpers.hpp"
#include "io/sources.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;
using json = nlohmann::json;
using tg::test::run;

namespace {

std::string exe() { return tg::test::theatergenExe().string(); }

// A north-up Float32 GeoTIFF of `n` x `n` 1 m cells from (x0, y0 + n) with heights 100 + c + r,
// `crs` (may be empty) and the given cells replaced.
fs::path writeTiff(const fs::path& file, int n, double x0, double y0, const std::string& crs,
                   const std::vector<std::pair<int, float>>& cells = {}) {
  GDALAllRegister();
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  GDALDataset* ds = drv->Create(file.c_str(), n, n, 1, GDT_Float32, nullptr);
  double gt[6] = {x0, 1, 0, y0 + n, 0, -1};
  ds->SetGeoTransform(gt);
  if (!crs.empty()) {
    OGRSpatialReference srs;
    srs.SetFromUserInput(crs.c_str());
    ds->SetSpatialRef(&srs);
  }
  std::vector<float> z(static_cast<std::size_t>(n * n));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) z[static_cast<std::size_t>(r * n + c)] = static_cast<float>(100 + c + r);
  for (const auto& [i, v] : cells) z[static_cast<std::size_t>(i)] = v;
  EXPECT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, n, n, z.data(), n, n, GDT_Float32, 0, 0), CE_None);
  GDALClose(ds);
  return file;
}

fs::path writeText(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

json terrainDescription(const json& source, const json& acquisitionArgs = json::object()) {
  json acq = {{"source", "S"}, {"id", "H"}};
  if (!acquisitionArgs.empty()) acq["args"] = acquisitionArgs;
  return {{"Sources", json::array({source})},
          {"Populate", json::array({acq})},
          {"Build", json::array({{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}, {"args", {{"mode", "grid"}}}}})},
          {"Outputs", json::array({{{"format", "GLTF"}, {"data", {"T"}}, {"file", "t.glb"}}})}};
}

fs::path writeDescription(const fs::path& dir, const json& j) { return writeText(dir / "theater.json", j.dump(2)); }

// The lowest and highest vertex heights of the terrain GLB (metres, origin added).
std::pair<double, double> heightRange(const fs::path& glb) {
  const tg::test::Gltf g = tg::test::readGltf(glb);
  const double oz = g.json.at("asset").at("extras").at("origin")[2];
  const auto pos = g.positions();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 1; i < pos.size(); i += 3) lo = std::min(lo, pos[i] + oz), hi = std::max(hi, pos[i] + oz);
  return {lo, hi};
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

// Item 15: an XYZ DEM with -9999 for NoData and no "nodata" gave vertices at -9999 m, silently.
TEST(HonestData, NoDataSentinelsAreNeverHeights) {
  const fs::path dir = tg::test::scratchDir("honest_sentinels");
  std::string xyz;  // 8 x 8 cells, 1 m, heights 100..114; 5 cells -9999
  int sentinels = 0;
  for (int r = 0; r < 8; ++r)
    for (int c = 0; c < 8; ++c) {
      const bool hole = (r == 2 && c >= 2 && c < 6) || (r == 7 && c == 0);
      sentinels += hole ? 1 : 0;
      xyz += std::to_string(1000.5 + c) + " " + std::to_string(2007.5 - r) + " " + (hole ? "-9999" : std::to_string(100 + r + c)) + "\n";
    }
  ASSERT_EQ(sentinels, 5);
  writeText(dir / "dem.xyz", xyz);
  const json source = {{"id", "S"}, {"type", "localAccess"}, {"path", "dem.xyz"}, {"format", "XYZ"}};
  std::string out;
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, terrainDescription(source)).string(), "-o", (dir / "out").string()}, &out), 0) << out;
  EXPECT_NE(out.find("NoData.Sentinel: 5 cells hold -9999 (the band declares no NoData)"), std::string::npos) << out;
  EXPECT_NE(out.find("/Populate/0"), std::string::npos) << out;
  auto [lo, hi] = heightRange(dir / "out" / "t.glb");
  EXPECT_GE(lo, 100.0 - 1e-3) << out;
  EXPECT_LE(hi, 114.0 + 1e-3);

  // Told otherwise: "sentinels": "heights" keeps them (and says nothing).
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, terrainDescription(source, {{"sentinels", "heights"}})).string(), "-o",
                 (dir / "kept").string()},
                &out),
            0)
      << out;
  EXPECT_EQ(out.find("NoData.Sentinel"), std::string::npos) << out;
  EXPECT_NEAR(heightRange(dir / "kept" / "t.glb").first, -9999.0, 1e-3);

  // NaN, ±Inf and the float maximum in a GeoTIFF without NoData: NoData, named, never "max error inf".
  const float inf = std::numeric_limits<float>::infinity(), fmax = std::numeric_limits<float>::max();
  writeTiff(dir / "dem.tif", 8, 1000, 2000, "EPSG:3946",
            {{9, std::nanf("")}, {10, inf}, {11, -inf}, {12, -fmax}, {13, -fmax}, {20, -32768.0f}});
  const json tif = {{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}};
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, terrainDescription(tif)).string(), "-o", (dir / "tif").string()}, &out), 0) << out;
  EXPECT_NE(out.find("NoData.Sentinel: 1 cell holds -Inf, 2 cells hold -3.40282347e+38, 1 cell holds -32768, 1 cell holds +Inf and 1 cell holds NaN"),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("inf m"), std::string::npos) << out;
  std::tie(lo, hi) = heightRange(dir / "tif" / "t.glb");
  EXPECT_GE(lo, 100.0 - 1e-3) << out;
  EXPECT_LE(hi, 114.0 + 1e-3);

  // Tiled (the raster read window by window): counted once when the window is opened, never heights.
  json tiled = terrainDescription(tif);
  // (with a GLB of the same data too, which reads it whole: still one warning)
  tiled["Outputs"].push_back({{"format", "3DTILES"}, {"data", {"T"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"tile_size", 4}}}});
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, tiled).string(), "-o", (dir / "tiled").string()}, &out), 0) << out;
  EXPECT_EQ(count(out, "NoData.Sentinel: 1 cell holds -Inf"), 1u) << out;
  EXPECT_NE(out.find("read window by window"), std::string::npos) << out;
  const auto leaves = tg::test::readLeafContents(dir / "tiled" / "tiles" / "tileset.json");
  ASSERT_FALSE(leaves.empty());
  double tlo = std::numeric_limits<double>::infinity(), thi = -tlo;
  for (const auto& leaf : leaves)
    for (const auto& [name, mesh] : leaf.meshes)
      for (const auto& v : mesh.v) tlo = std::min(tlo, v[2]), thi = std::max(thi, v[2]);  // ENU: the spread
  EXPECT_LT(thi - tlo, 20.0) << "a sentinel became a height: " << tlo << " .. " << thi;

  // Reprojected (warped): the sentinels are taken out before resampling, not blended in.
  Diagnostics diags;
  const SourceDecl s = [&] {
    SourceDecl d;
    d.id = "S";
    d.path = dir / "dem.tif";
    d.pointer = "/Sources/0";
    return d;
  }();
  AcquisitionDecl a;
  a.source = "S";
  a.id = "H";
  a.pointer = "/Populate/0";
  a.crs = "EPSG:2154";
  const auto warped = std::get<std::shared_ptr<const ElevationRaster>>(acquire(a, s, RemoteOptions{}, diags));
  float wlo = std::numeric_limits<float>::infinity();
  for (float z : warped->z)
    if (!std::isnan(z)) wlo = std::min(wlo, z);
  EXPECT_GE(wlo, 100.0f - 1e-3f);
  EXPECT_NE(diags.format().find("NoData.Sentinel"), std::string::npos) << diags.format();
}

// Item 16: "crs": EPSG:2154 on a file that says EPSG:3946 silently won (Lyon in Libya).
TEST(HonestData, DeclaredCrsConflictingWithTheFileIsAWarningAndOverrideCrsForcesIt) {
  const fs::path dir = tg::test::scratchDir("honest_crs");
  writeTiff(dir / "dem.tif", 8, 1840000, 5170000, "EPSG:3946");
  json source = {{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}, {"crs", "EPSG:2154"}};
  std::string out;
  const fs::path desc = writeDescription(dir, terrainDescription(source));
  ASSERT_EQ(run({exe(), "check", desc.string()}, &out), 0) << out;
  EXPECT_NE(out.find("/Sources/0/crs"), std::string::npos) << out;
  EXPECT_NE(out.find("Crs.Conflict: source 'S' declares \"crs\": EPSG:2154"), std::string::npos) << out;
  EXPECT_NE(out.find("says EPSG:3946"), std::string::npos) << out;
  EXPECT_NE(out.find("the file's EPSG:3946 (RGF93 v1 / CC46) is used"), std::string::npos) << out;
  EXPECT_NE(out.find("override_crs"), std::string::npos) << out;
  ASSERT_EQ(run({exe(), "build", desc.string(), "-o", (dir / "default").string()}, &out), 0) << out;
  EXPECT_EQ(count(out, "Crs.Conflict"), 1u) << out;  // once, not once per reader
  EXPECT_EQ(tg::test::readGltf(dir / "default" / "t.glb").json["asset"]["extras"]["crs"], "EPSG:3946");

  // A "crs" that agrees (here with a vertical datum added) is no conflict and is used.
  source["crs"] = "EPSG:3946+5720";
  ASSERT_EQ(run({exe(), "check", writeDescription(dir, terrainDescription(source)).string()}, &out), 0) << out;
  EXPECT_EQ(out.find("Crs.Conflict"), std::string::npos) << out;

  // "override_crs" forces the declared one, without a warning.
  source.erase("crs");
  source["override_crs"] = "EPSG:2154";
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, terrainDescription(source)).string(), "-o", (dir / "forced").string()}, &out), 0)
      << out;
  EXPECT_EQ(out.find("Crs.Conflict"), std::string::npos) << out;
  EXPECT_EQ(tg::test::readGltf(dir / "forced" / "t.glb").json["asset"]["extras"]["crs"], "EPSG:2154");

  // Both is an error at the key.
  source["crs"] = "EPSG:3946";
  ASSERT_EQ(run({exe(), "check", writeDescription(dir, terrainDescription(source)).string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Sources/0/override_crs"), std::string::npos) << out;
}

// Item 17: features without geometry, CSV rows that fail to parse and LAS records past the
// header's count were dropped or ignored silently.
TEST(HonestData, DroppedFeaturesRowsAndRecordsAreCounted) {
  const fs::path dir = tg::test::scratchDir("honest_dropped");
  auto read = [&](const fs::path& file, Diagnostics& diags, const std::string& format = {}) {
    SourceDecl s;
    s.id = "S";
    s.path = file;
    s.format = format;
    s.pointer = "/Sources/0";
    AcquisitionDecl a;
    a.source = "S";
    a.id = "F";
    a.pointer = "/Populate/0";
    return acquire(a, s, RemoteOptions{}, diags);
  };
  writeText(dir / "f.geojson", R"({"type": "FeatureCollection", "features": [
    {"type": "Feature", "properties": {"n": 1}, "geometry": {"type": "Point", "coordinates": [1, 2]}},
    {"type": "Feature", "properties": {"n": 2}, "geometry": null},
    {"type": "Feature", "properties": {"n": 3}, "geometry": {"type": "Point", "coordinates": [3, 4]}},
    {"type": "Feature", "properties": {"n": 4}}]})");
  Diagnostics diags;
  auto fs1 = std::get<std::shared_ptr<const FeatureSet>>(read(dir / "f.geojson", diags));
  EXPECT_EQ(fs1->features.size(), 2u);
  EXPECT_NE(diags.format().find("Features.NoGeometry: 2 of 4 features have no geometry"), std::string::npos) << diags.format();
  EXPECT_NE(diags.format().find("/Populate/0"), std::string::npos) << diags.format();

  writeText(dir / "rows.csv", "WKT,name\n\"POINT (1 2)\",a\n\"POINT (3 oops)\",b\n\"POINT (5 6)\",c\n");
  Diagnostics csv;
  auto fs2 = std::get<std::shared_ptr<const FeatureSet>>(read(dir / "rows.csv", csv, "CSV"));
  EXPECT_EQ(fs2->features.size(), 2u);
  EXPECT_NE(csv.format().find("Features.NoGeometry: 1 of 3 features"), std::string::npos) << csv.format();

  // A LAS 1.4 file of 5 records whose header says 3: the 3 are read, the 2 others counted.
  tg::test::LasBuilder b;
  for (int i = 0; i < 5; ++i) {
    std::string r(30, '\0');
    tg::test::LasBuilder::put<std::int32_t>(r, 0, i * 100);
    tg::test::LasBuilder::put<std::int32_t>(r, 4, i * 100);
    tg::test::LasBuilder::put<std::uint8_t>(r, 14, 0x11);
    tg::test::LasBuilder::put<std::uint8_t>(r, 16, 2);
    b.records.push_back(r);
  }
  b.bounds[3] = b.bounds[4] = 1e4;
  b.vlrs.push_back({"LASF_Projection", 2112, Crs::fromUser("EPSG:2154").wkt(), false});
  std::string las = b.build();
  tg::test::LasBuilder::put<std::uint64_t>(las, 247, 3);
  writeText(dir / "p.las", las);
  Diagnostics lasDiags;
  auto pc = std::get<std::shared_ptr<const PointCloud>>(read(dir / "p.las", lasDiags));
  EXPECT_EQ(pc->size(), 3u);
  EXPECT_NE(lasDiags.format().find("Las.UnreadRecords: the header of 'p.las' declares 3 points but its point data holds 5 records"),
            std::string::npos)
      << lasDiags.format();
}

// Item 17: footprints reaching past the DEM were extruded over the void without a warning.
TEST(HonestData, FootprintsPastTheTerrainAreCounted) {
  const fs::path dir = tg::test::scratchDir("honest_footprints");
  writeTiff(dir / "dem.tif", 40, 1000, 2000, "EPSG:3946");
  writeText(dir / "b.geojson", R"({"type": "FeatureCollection",
    "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::3946"}}, "features": [
    {"type": "Feature", "properties": {"height": 10}, "geometry": {"type": "Polygon", "coordinates": [[[1010, 2010], [1020, 2010], [1020, 2020], [1010, 2020], [1010, 2010]]]}},
    {"type": "Feature", "properties": {"height": 10}, "geometry": {"type": "Polygon", "coordinates": [[[1030, 2030], [1050, 2030], [1050, 2035], [1030, 2035], [1030, 2030]]]}}]})");
  const json d = {
      {"Sources", json::array({{{"id", "D"}, {"type", "localAccess"}, {"path", "dem.tif"}}, {{"id", "B"}, {"type", "localAccess"}, {"path", "b.geojson"}}})},
      {"Populate", json::array({{{"source", "D"}, {"id", "H"}}, {{"source", "B"}, {"id", "F"}}})},
      {"Build", json::array({{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}},
                             {{"operation", "addBuildingsToMesh"}, {"input", "T"}, {"id", "M"}, {"args", {{"features", "F"}}}}})},
      {"Outputs", json::array({{{"format", "GLTF"}, {"data", {"M"}}, {"file", "m.glb"}}})}};
  std::string out;
  ASSERT_EQ(run({exe(), "build", writeDescription(dir, d).string(), "-o", (dir / "out").string()}, &out), 0) << out;
  EXPECT_NE(out.find("Buildings.PastTheTerrain: 1 of 2 footprints reach past the terrain (2 of their vertices over no terrain)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("/Build/1"), std::string::npos) << out;
}

// Item 18: `check` said ok where `build` refused on what the headers say.
TEST(HonestData, CheckRefusesWhatBuildWouldFromHeaders) {
  const fs::path dir = tg::test::scratchDir("honest_check");
  tg::test::LasBuilder b;  // a LAS whose CRS record is two bytes ("''")
  std::string r(30, '\0');
  tg::test::LasBuilder::put<std::uint8_t>(r, 14, 0x11);
  b.records.push_back(r);
  b.vlrs.push_back({"LASF_Projection", 2112, "''", false});
  writeText(dir / "p.las", b.build());
  const json las = {{"Sources", json::array({{{"id", "L"}, {"type", "localAccess"}, {"path", "p.las"}}})},
                    {"Populate", json::array({{{"source", "L"}, {"id", "P"}}})},
                    {"Build", json::array({{{"operation", "PointCloudToDEM"}, {"input", "P"}, {"id", "H"}},
                                           {{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}}})},
                    {"Outputs", json::array({{{"format", "GLTF"}, {"data", {"T"}}, {"file", "t.glb"}}})}};
  std::string out;
  const fs::path lasDesc = writeDescription(dir, las);
  EXPECT_EQ(run({exe(), "check", lasDesc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Sources/0"), std::string::npos) << out;
  EXPECT_NE(out.find("[L]"), std::string::npos) << out;
  EXPECT_NE(out.find("has an OGC WKT record of only 2 bytes, so its coordinates cannot be placed"), std::string::npos) << out;
  EXPECT_EQ(run({exe(), "build", lasDesc.string(), "-o", (dir / "out").string()}, &out), 1) << out;
  // With "crs" declared, both pass that point.
  json withCrs = las;
  withCrs["Sources"][0]["crs"] = "EPSG:2154";
  EXPECT_EQ(run({exe(), "check", writeDescription(dir, withCrs).string()}, &out), 0) << out;

  // A raster without CRS, read in another CRS: refused at the acquisition's "crs".
  writeTiff(dir / "dem.tif", 8, 1000, 2000, "");
  json tif = terrainDescription({{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}});
  tif["Populate"][0]["crs"] = "EPSG:4326";
  const fs::path tifDesc = writeDescription(dir, tif);
  EXPECT_EQ(run({exe(), "check", tifDesc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Populate/0/crs"), std::string::npos) << out;
  EXPECT_NE(out.find("source 'S' has no CRS"), std::string::npos) << out;
  EXPECT_EQ(run({exe(), "build", tifDesc.string(), "-o", (dir / "out2").string()}, &out), 1) << out;

  // The same raster tiled for the globe (3DTILES, or GLTF "tiles"): refused at the output.
  json tiled = terrainDescription({{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}});
  tiled["Outputs"] = json::array({{{"format", "3DTILES"}, {"data", {"T"}}, {"file", "tiles/tileset.json"}},
                                  {{"format", "GLTF"}, {"data", {"T"}}, {"file", "s.glb"}, {"constraints", {{"tiles", 2}}}},
                                  {{"format", "GLTF"}, {"data", {"T"}}, {"file", "whole.glb"}}});
  const fs::path tiledDesc = writeDescription(dir, tiled);
  EXPECT_EQ(run({exe(), "check", tiledDesc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Outputs/0: error [tiles/tileset.json]: output 3DTILES places its terrain's tiles on the globe, but elevation 'H'"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("/Outputs/1: error [s.glb]: output GLTF"), std::string::npos) << out;
  EXPECT_EQ(out.find("/Outputs/2"), std::string::npos) << out;  // a single GLB takes coordinates as metres
  EXPECT_NE(out.find("2 error(s)"), std::string::npos) << out;
  tiled["Sources"][0]["crs"] = "EPSG:3946";
  EXPECT_EQ(run({exe(), "check", writeDescription(dir, tiled).string()}, &out), 0) << out;

  // A rotated raster without CRS (warped when read, which needs one): refused at the source.
  {
    GDALDataset* ds = GDALDataset::Open((dir / "dem.tif").c_str(), GDAL_OF_RASTER | GDAL_OF_UPDATE);
    ASSERT_NE(ds, nullptr);
    double gt[6] = {1000, 0.9, 0.1, 2008, 0.1, -0.9};
    ds->SetGeoTransform(gt);
    GDALClose(ds);
  }
  const fs::path rotated = writeDescription(dir, terrainDescription({{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}}));
  EXPECT_EQ(run({exe(), "check", rotated.string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Sources/0: error [S]"), std::string::npos) << out;
  EXPECT_NE(out.find("is not north-up (its geotransform rotates or flips it) and has no CRS to warp it in"), std::string::npos) << out;
  EXPECT_EQ(run({exe(), "build", rotated.string(), "-o", (dir / "out3").string()}, &out), 1) << out;
}
