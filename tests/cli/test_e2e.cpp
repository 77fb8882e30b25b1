// End-to-end: description -> build -> glTF, checked against the source rasters read by GDAL
// directly (the referee), with the Khronos validator on every file written.
#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iomanip>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "support/support.hpp"
#include "terrain/heightfield.hpp"

namespace fs = std::filesystem;
using namespace tg;
using tg::test::Gltf;

namespace {

struct RefRaster {
  int w = 0, h = 0;
  double gt[6]{};
  std::vector<double> z;
  bool hasNoData = false;
  double nodata = 0;
  [[nodiscard]] bool valid(int c, int r) const { return !(hasNoData && z[static_cast<std::size_t>(r * w + c)] == nodata); }
  [[nodiscard]] double at(int c, int r) const { return z[static_cast<std::size_t>(r * w + c)]; }
};

RefRaster readReference(const fs::path& p) {
  GDALAllRegister();
  RefRaster r;
  std::unique_ptr<GDALDataset> ds(GDALDataset::Open(p.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  EXPECT_TRUE(ds) << p;
  if (!ds) return r;
  r.w = ds->GetRasterXSize();
  r.h = ds->GetRasterYSize();
  ds->GetGeoTransform(r.gt);
  int ok = 0;
  GDALRasterBand* b = ds->GetRasterBand(1);
  r.nodata = b->GetNoDataValue(&ok);
  r.hasNoData = ok != 0;
  r.z.resize(static_cast<std::size_t>(r.w) * static_cast<std::size_t>(r.h));
  EXPECT_EQ(b->RasterIO(GF_Read, 0, 0, r.w, r.h, r.z.data(), r.w, r.h, GDT_Float64, 0, 0), CE_None);
  return r;
}

fs::path writeDescription(const fs::path& dir, const nlohmann::json& j) {
  const fs::path p = dir / "theater.json";
  std::ofstream(p) << j.dump(2);
  return p;
}

nlohmann::json terrainDescription(const std::string& path, const std::string& format, const std::string& crs,
                                  const nlohmann::json& bbox, const nlohmann::json& args, const std::string& file,
                                  const nlohmann::json& constraints = nlohmann::json::object()) {
  nlohmann::json src = {{"id", "SourceHeightmap"}, {"type", "localAccess"}, {"path", path}, {"format", format}};
  if (!crs.empty()) src["crs"] = crs;
  nlohmann::json acq = {{"source", "SourceHeightmap"}, {"id", "LoadedHeightMap"}};
  if (!bbox.is_null()) acq["bbox"] = bbox;
  return {{"Sources", {src}},
          {"Populate", {acq}},
          {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", args}}}},
          {"Outputs", {{{"format", "GLTF"}, {"data", {"TerrainMesh"}}, {"file", file}, {"constraints", constraints}}}}};
}

// Vertex i of a glTF terrain in map coordinates (CRS units), from asset.extras.
struct Placed { double x, y, z; };
std::vector<Placed> mapVertices(const Gltf& g) {
  const auto& ex = g.json.at("asset").at("extras");
  const double ox = ex.at("origin")[0], oy = ex.at("origin")[1], oz = ex.at("origin")[2];
  const double unit = ex.value("unit_metres", 1.0);
  const auto pos = g.positions();
  std::vector<Placed> out;
  for (std::size_t i = 0; i + 2 < pos.size(); i += 3) out.push_back({pos[i] / unit + ox, -pos[i + 2] / unit + oy, pos[i + 1] + oz});
  return out;
}

App::BuildReport buildOk(const fs::path& desc, const fs::path& out) {
  App app;
  Diagnostics d;
  try {
    return app.build(desc, out, {}, d);
  } catch (const Error& e) {
    ADD_FAILURE() << e.what();
    return {};
  }
}

void expectValid(const fs::path& file) {
  const auto rep = tg::test::validateGltf(file);
  EXPECT_EQ(rep.errors, 0) << file << "\n" << rep.json.dump(1).substr(0, 3000);
}

}  // namespace

// Grid mode: every vertex sits on a cell centre and carries that cell's height (<= 1 mm).
TEST(EndToEnd, TauntonGridVerticesMatchTheRaster) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const fs::path dir = tg::test::scratchDir("e2e_taunton_grid");
  const nlohmann::json bbox = {321500, 129500, 321900, 129800};
  const auto desc = writeDescription(dir, terrainDescription(dtm.string(), "GTiff", "", bbox, {{"mode", "grid"}}, "t.glb"));
  const auto report = buildOk(desc, dir);
  ASSERT_EQ(report.outputs.size(), 1u);
  const fs::path glb = dir / "t.glb";
  ASSERT_TRUE(fs::exists(glb));
  expectValid(glb);

  const RefRaster ref = readReference(dtm);
  const Gltf g = tg::test::readGltf(glb);
  EXPECT_EQ(g.json["asset"]["extras"]["crs"], "EPSG:27700");
  const auto verts = mapVertices(g);
  // The window is the cells whose centres fall in the bbox (snapped outward): 400 x 300 cells or
  // one more per axis.
  EXPECT_GE(verts.size(), 400u * 300u);
  EXPECT_LE(verts.size(), 403u * 303u);  // + one cell of margin each side so the mesh covers the bbox
  double worst = 0;
  for (const auto& v : verts) {
    const double c = (v.x - ref.gt[0]) / ref.gt[1] - 0.5, r = (v.y - ref.gt[3]) / ref.gt[5] - 0.5;
    ASSERT_NEAR(c, std::round(c), 1e-3);
    ASSERT_NEAR(r, std::round(r), 1e-3);
    const double h = ref.at(static_cast<int>(std::lround(c)), static_cast<int>(std::lround(r)));
    worst = std::max(worst, std::abs(h - v.z));
  }
  EXPECT_LE(worst, 1e-3);
  const auto idx = g.indices();
  EXPECT_EQ(idx.size() / 3, report.outputs[0].triangles);
}

// Adaptive mode on an XYZ DEM with a ragged NoData border: measured error <= max_error at every
// valid cell, border cells included, and no triangle over NoData.
TEST(EndToEnd, DevilsTowerXyzAdaptiveIsWithinMaxError) {
  TG_REQUIRE_SHARED(xyz, "devils_tower/devils_tower_ground_2m.xyz");
  TG_REQUIRE_SHARED(tif, "devils_tower/devils_tower_ground_2m.tif");
  const fs::path dir = tg::test::scratchDir("e2e_devils_adaptive");
  const double maxError = 0.5;
  const auto desc = writeDescription(dir, terrainDescription(xyz.string(), "XYZ", "EPSG:32613", nullptr,
                                                             {{"mode", "adaptive"}, {"max_error", maxError}}, "d.glb"));
  const auto report = buildOk(desc, dir);
  ASSERT_EQ(report.outputs.size(), 1u);
  expectValid(dir / "d.glb");
  EXPECT_LE(report.outputs[0].maxError, maxError + 1e-9) << std::setprecision(17) << report.outputs[0].maxError;

  // Referee: rebuild the mesh in local metres and measure against the GeoTIFF copy of the grid.
  const RefRaster ref = readReference(tif);
  ElevationRaster raster;
  raster.grid = {ref.w, ref.h, ref.gt[0], ref.gt[3], ref.gt[1], ref.gt[5]};
  raster.z.resize(ref.z.size());
  std::size_t valid = 0;
  for (std::size_t i = 0; i < ref.z.size(); ++i) {
    const bool ok = !(ref.hasNoData && ref.z[i] == ref.nodata);
    raster.z[i] = ok ? static_cast<float>(ref.z[i]) : std::nanf("");
    valid += ok;
  }
  const Gltf g = tg::test::readGltf(dir / "d.glb");
  const auto& ex = g.json["asset"]["extras"];
  const double ox = ex["origin"][0], oy = ex["origin"][1];
  Mesh mesh;
  for (const auto& v : mapVertices(g)) {
    mesh.positions.push_back(static_cast<float>(v.x - ox));
    mesh.positions.push_back(static_cast<float>(v.y - oy));
    mesh.positions.push_back(static_cast<float>(v.z));
  }
  for (double i : g.indices()) mesh.indices.push_back(static_cast<std::uint32_t>(i));
  GridPlacement pl;
  pl.e0 = ref.gt[0] + 0.5 * ref.gt[1] - ox;
  pl.de = ref.gt[1];
  pl.n0 = ref.gt[3] + 0.5 * ref.gt[5] - oy;
  pl.dn = ref.gt[5];
  std::size_t uncovered = 0;
  const double measured = measureMaxError(raster, pl, mesh, &uncovered);
  EXPECT_LE(measured, maxError + 1e-3);  // + float32 position rounding
  EXPECT_LT(static_cast<double>(uncovered), 0.01 * static_cast<double>(valid));
  EXPECT_LT(mesh.triangleCount(), static_cast<std::size_t>(ref.w - 1) * static_cast<std::size_t>(ref.h - 1));
}

// A geographic (degree) DEM is meshed in metres (UTM), and vertices map back to their cells.
TEST(EndToEnd, GeographicDemIsProjectedAndRoundTrips) {
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  const fs::path dir = tg::test::scratchDir("e2e_geographic");
  const auto desc = writeDescription(dir, terrainDescription(dem.string(), "GTiff", "", nullptr, {{"mode", "grid"}}, "k.gltf"));
  buildOk(desc, dir);
  ASSERT_TRUE(fs::exists(dir / "k.gltf"));
  expectValid(dir / "k.gltf");
  const Gltf g = tg::test::readGltf(dir / "k.gltf");
  EXPECT_EQ(g.json["asset"]["extras"]["crs"], "EPSG:32647");
  // one georeference, recorded: UTM -> WGS 84 is a conversion, and origin_lon_lat is the origin's
  const auto& geo = g.json["asset"]["extras"]["georeference"];
  EXPECT_NE(geo["operation"].get<std::string>().find("UTM zone 47N"), std::string::npos) << geo.dump();
  EXPECT_EQ(geo["accuracy"], "0 m") << geo.dump();
  const auto& o = g.json["asset"]["extras"]["origin"];
  const auto ll0 = Transformer(Crs::fromUser("EPSG:32647"), Crs::fromUser("EPSG:4326")).transform(o[0].get<double>(), o[1].get<double>());
  EXPECT_NEAR(geo["origin_lon_lat"][0].get<double>(), ll0[0], 1e-8);
  EXPECT_NEAR(geo["origin_lon_lat"][1].get<double>(), ll0[1], 1e-8);
  const RefRaster ref = readReference(dem);
  const Transformer back(Crs::fromUser("EPSG:32647"), Crs::fromUser("EPSG:4326"));
  const auto verts = mapVertices(g);
  ASSERT_FALSE(verts.empty());
  std::size_t checked = 0;
  for (std::size_t i = 0; i < verts.size(); i += 97) {
    const auto ll = back.transform(verts[i].x, verts[i].y);
    const double c = (ll[0] - ref.gt[0]) / ref.gt[1] - 0.5, r = (ll[1] - ref.gt[3]) / ref.gt[5] - 0.5;
    EXPECT_NEAR(c, std::round(c), 0.01);  // within 1 % of a cell (~0.3 m)
    EXPECT_NEAR(r, std::round(r), 0.01);
    const int ci = static_cast<int>(std::lround(c)), ri = static_cast<int>(std::lround(r));
    ASSERT_TRUE(ref.valid(ci, ri));
    EXPECT_NEAR(ref.at(ci, ri), verts[i].z, 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 10u);
}

// The output's max_triangles is honoured by re-meshing the terrain adaptively.
TEST(EndToEnd, MaxTrianglesConstraintIsHonoured) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const fs::path dir = tg::test::scratchDir("e2e_constraints");
  const auto desc = writeDescription(dir, terrainDescription(dtm.string(), "GTiff", "", {321000, 129000, 321600, 129600},
                                                             {{"mode", "grid"}}, "c.glb", {{"max_triangles", 20000}}));
  const auto report = buildOk(desc, dir);
  ASSERT_EQ(report.outputs.size(), 1u);
  EXPECT_LE(report.outputs[0].triangles, 20000u);
  EXPECT_GT(report.outputs[0].triangles, 10000u);  // the budget is used, not wasted
  expectValid(dir / "c.glb");
  const Gltf g = tg::test::readGltf(dir / "c.glb");
  EXPECT_EQ(g.indices().size() / 3, report.outputs[0].triangles);
}

// A failing build leaves no output file and no temporary file behind.
TEST(EndToEnd, FailedBuildLeavesNothingThatLooksComplete) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const fs::path dir = tg::test::scratchDir("e2e_failure");
  // max_error 0.001 m within 10 triangles cannot be met: the output must fail, not be written.
  const auto desc = writeDescription(dir, terrainDescription(dtm.string(), "GTiff", "", {321000, 129000, 321300, 129300},
                                                             {{"mode", "grid"}}, "f.glb",
                                                             {{"max_triangles", 10}, {"max_error", 0.001}}));
  App app;
  Diagnostics d;
  EXPECT_THROW(app.build(desc, dir, {}, d), Error);
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().extension(), ".json") << e.path();
}
