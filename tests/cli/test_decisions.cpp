// Decisions in the language on real data (issue 15): quality measures, choosing a source by
// nodata_share, rmse_vs a trusted copy and resolution, conditions that skip a branch, and
// incremental rebuilds that follow the decision. The Devils Tower DEM (227 x 228 cells of 2 m)
// is copied by GDAL with holes, noise, a 1 m shift and a coarser grid.
#include <gtest/gtest.h>

#include <gdal.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>

#include "cli/app.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

struct Grid {
  int w = 0, h = 0;
  double gt[6] = {};
  std::vector<double> z;  // -9999 = NoData
  std::string wkt;
};

Grid readDem(const fs::path& file) {
  Grid g;
  GDALAllRegister();
  GDALDatasetH ds = GDALOpen(file.c_str(), GA_ReadOnly);
  EXPECT_TRUE(ds);
  g.w = GDALGetRasterXSize(ds);
  g.h = GDALGetRasterYSize(ds);
  GDALGetGeoTransform(ds, g.gt);
  g.wkt = GDALGetProjectionRef(ds);
  g.z.resize(static_cast<std::size_t>(g.w) * static_cast<std::size_t>(g.h));
  EXPECT_EQ(GDALRasterIO(GDALGetRasterBand(ds, 1), GF_Read, 0, 0, g.w, g.h, g.z.data(), g.w, g.h, GDT_Float64, 0, 0), CE_None);
  GDALClose(ds);
  return g;
}

void writeDem(const Grid& g, const fs::path& file) {
  GDALDatasetH ds = GDALCreate(GDALGetDriverByName("GTiff"), file.c_str(), g.w, g.h, 1, GDT_Float32, nullptr);
  ASSERT_TRUE(ds);
  double gt[6];
  std::copy(std::begin(g.gt), std::end(g.gt), gt);
  GDALSetGeoTransform(ds, gt);
  GDALSetProjection(ds, g.wkt.c_str());
  GDALRasterBandH b = GDALGetRasterBand(ds, 1);
  GDALSetRasterNoDataValue(b, -9999);
  std::vector<double> z = g.z;
  EXPECT_EQ(GDALRasterIO(b, GF_Write, 0, 0, g.w, g.h, z.data(), g.w, g.h, GDT_Float64, 0, 0), CE_None);
  GDALClose(ds);
}

constexpr double kSigma = 0.5;  // the noise of the noisy copy, metres

struct Copies {
  fs::path dir, original, holes, noisy, shifted, coarse;
  std::size_t holeCells = 0, nodataCells = 0;
  int w = 0, h = 0;
};

// Original (as GeoTIFF float32), Holes (a 40 x 40 NoData block inside), Noisy (N(0, kSigma)
// added), Shifted (geotransform moved 1 m east), Coarse (2 x 2 means: 4 m cells).
Copies makeCopies(const fs::path& dem, const std::string& name) {
  Copies c;
  c.dir = tg::test::scratchDir(name);
  const Grid g = readDem(dem);
  c.w = g.w;
  c.h = g.h;
  for (double v : g.z) c.nodataCells += v == -9999;
  c.original = c.dir / "original.tif";
  writeDem(g, c.original);
  Grid holes = g;
  for (int r = 100; r < 140; ++r)
    for (int col = 100; col < 140; ++col) {
      auto& v = holes.z[static_cast<std::size_t>(r * g.w + col)];
      if (v != -9999) ++c.holeCells;
      v = -9999;
    }
  c.holes = c.dir / "holes.tif";
  writeDem(holes, c.holes);
  Grid noisy = g;
  std::mt19937 rng(15);
  std::normal_distribution<double> n(0.0, kSigma);
  for (auto& v : noisy.z)
    if (v != -9999) v += n(rng);
  c.noisy = c.dir / "noisy.tif";
  writeDem(noisy, c.noisy);
  Grid shifted = g;
  shifted.gt[0] += 1.0;
  c.shifted = c.dir / "shifted.tif";
  writeDem(shifted, c.shifted);
  Grid coarse = g;
  coarse.w = g.w / 2;
  coarse.h = g.h / 2;
  coarse.gt[1] *= 2;
  coarse.gt[5] *= 2;
  coarse.z.assign(static_cast<std::size_t>(coarse.w * coarse.h), -9999);
  for (int r = 0; r < coarse.h; ++r)
    for (int col = 0; col < coarse.w; ++col) {
      double s = 0;
      bool ok = true;
      for (int k = 0; k < 4; ++k) {
        const double v = g.z[static_cast<std::size_t>((2 * r + k / 2) * g.w + 2 * col + k % 2)];
        ok = ok && v != -9999;
        s += v;
      }
      if (ok) coarse.z[static_cast<std::size_t>(r * coarse.w + col)] = s / 4;
    }
  c.coarse = c.dir / "coarse.tif";
  writeDem(coarse, c.coarse);
  return c;
}

// Sources and acquisitions of the five copies, whole (Original trusted).
Json baseDescription(const Copies& c) {
  Json j;
  for (const auto& [id, file] : std::vector<std::pair<std::string, fs::path>>{
           {"Original", c.original}, {"Holes", c.holes}, {"Noisy", c.noisy}, {"Shifted", c.shifted}, {"Coarse", c.coarse}}) {
    j["Sources"].push_back({{"id", "S" + id}, {"type", "localAccess"}, {"path", file.string()}, {"format", "GTiff"}});
    Json a = {{"source", "S" + id}, {"id", id}};
    if (id == "Original") a["trusted"] = true;
    j["Populate"].push_back(a);
  }
  return j;
}

Json choose(const std::string& id, const std::vector<std::string>& candidates, const std::string& criterion, const std::string& goal = "minimise") {
  return {{"operation", "choose"}, {"input", candidates}, {"id", id}, {"args", {{"criterion", criterion}, {"goal", goal}}}};
}
Json mesh(const std::string& input, const std::string& id) {
  return {{"operation", "HeightMapToMesh"}, {"input", input}, {"id", id}, {"args", {{"mode", "grid"}}}};
}
Json gltf(const std::string& data, const std::string& file) { return {{"format", "GLTF"}, {"data", {data}}, {"file", file}}; }

std::map<std::string, App::NodeReport> byId(const App::BuildReport& r) {
  std::map<std::string, App::NodeReport> m;
  for (const auto& n : r.nodes) m[n.id] = n;
  return m;
}

// The candidate's value in a decision's report.
double candidateValue(const Json& decision, const std::string& id) {
  for (const auto& c : decision["candidates"])
    if (c["id"] == id) return c["value"].is_number() ? c["value"].get<double>() : std::nan("");
  ADD_FAILURE() << "no candidate " << id << " in " << decision.dump();
  return std::nan("");
}

App::BuildReport buildJson(const Json& j, const fs::path& dir, const std::string& name, bool incremental = false, const Variables& vars = {}) {
  const fs::path desc = dir / (name + ".json");
  std::ofstream(desc) << j.dump(2);
  App app;
  Diagnostics d;
  App::BuildOptions o;
  o.incremental = incremental;
  return app.build(desc, dir / "out", vars, d, o);
}

}  // namespace

TEST(Decisions, ChoosesByNodataShareRmseVsTrustedAndResolution) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_choose");
  Json j = baseDescription(c);
  j["Build"] = {choose("FewestHoles", {"Holes", "Noisy"}, "nodata_share"), choose("Closest", {"Shifted", "Noisy"}, "rmse_vs:Original"),
                choose("Finest", {"Coarse", "Holes"}, "resolution"), choose("Coarsest", {"Holes", "Coarse"}, "resolution", "maximise"),
                mesh("FewestHoles", "T1"), mesh("Closest", "T2"), mesh("Finest", "T3"), mesh("Coarsest", "T4")};
  j["Outputs"] = {gltf("T1", "t1.glb"), gltf("T2", "t2.glb"), gltf("T3", "t3.glb"), gltf("T4", "t4.glb")};
  const auto report = buildJson(j, c.dir, "choose");
  auto nodes = byId(report);

  // nodata_share: Holes has the 40 x 40 block more than Noisy (which keeps the 40 border cells)
  const Json& d1 = nodes["FewestHoles"].decision;
  ASSERT_TRUE(d1.is_object());
  EXPECT_EQ(d1["chosen"], "Noisy");
  const double cells = static_cast<double>(c.w) * c.h;
  EXPECT_NEAR(candidateValue(d1, "Holes"), (c.nodataCells + c.holeCells) / cells, 1e-9);
  EXPECT_NEAR(candidateValue(d1, "Noisy"), c.nodataCells / cells, 1e-9);
  EXPECT_EQ(c.holeCells, 1600u);

  // rmse_vs the trusted original: the noise's sigma for Noisy; the 1 m shift costs more on this
  // steep ground (the tower's flanks)
  const Json& d2 = nodes["Closest"].decision;
  ASSERT_TRUE(d2.is_object());
  const double rmseNoisy = candidateValue(d2, "Noisy"), rmseShifted = candidateValue(d2, "Shifted");
  EXPECT_NEAR(rmseNoisy, kSigma, 0.02 * kSigma);
  EXPECT_GT(rmseShifted, rmseNoisy);
  EXPECT_EQ(d2["chosen"], "Noisy");
  for (const auto& cand : d2["candidates"]) {
    const Json& vs = cand["measures"]["vs"]["Original"];
    if (cand["id"] == "Noisy") {
      EXPECT_NEAR(vs["bias"].get<double>(), 0.0, 0.02);  // zero-mean noise
      EXPECT_GT(vs["max_diff"].get<double>(), 3 * kSigma);  // 51 716 draws reach beyond 3 sigma
      EXPECT_LT(vs["max_diff"].get<double>(), 6 * kSigma);
      EXPECT_NEAR(vs["compared_share"].get<double>(), 1.0 - c.nodataCells / cells, 2e-3);
    }
  }

  // resolution: 2 m against 4 m, in both directions
  const Json& d3 = nodes["Finest"].decision;
  EXPECT_EQ(d3["chosen"], "Holes");
  EXPECT_NEAR(candidateValue(d3, "Coarse"), 4.0, 1e-9);
  EXPECT_NEAR(candidateValue(d3, "Holes"), 2.0, 1e-9);
  EXPECT_EQ(nodes["Coarsest"].decision["chosen"], "Coarse");

  // every measured raster reports its measures: the original covers its bbox, no reprojection
  const Json& q = nodes["Original"].quality;
  ASSERT_TRUE(q.is_object()) << nodes["Original"].status;
  EXPECT_EQ(q["kind"], "elevation");
  EXPECT_NEAR(q["resolution"].get<double>(), 2.0, 1e-9);
  EXPECT_GT(q["coverage"].get<double>(), 0.99);
  EXPECT_EQ(q["crs_accuracy"], 0.0);
  EXPECT_NEAR(q["min"].get<double>(), 1297.51, 0.01);
  EXPECT_NEAR(q["max"].get<double>(), 1557.86, 0.01);
  EXPECT_FALSE(q.contains("vs"));  // not compared with itself
  EXPECT_EQ(report.outputs.size(), 4u);

  // the JSON report and the GLB's asset.extras carry the same measures
  const Json rj = report.toJson();
  bool found = false;
  for (const auto& n : rj["nodes"])
    if (n["id"] == "Closest") found = n["decision"]["chosen"] == "Noisy";
  EXPECT_TRUE(found);
  const auto glb = tg::test::readGltf(c.dir / "out" / "t2.glb");
  const Json& extras = glb.json["asset"]["extras"]["theatergen"]["data"]["T2"]["quality"];
  ASSERT_TRUE(extras.contains("Noisy")) << extras.dump();
  EXPECT_NEAR(extras["Noisy"]["vs"]["Original"]["rmse"].get<double>(), rmseNoisy, 1e-12);

  // `theatergen graph --quality` prints the same measures and decisions, a line per node
  std::string log;
  ASSERT_EQ(tg::test::run({tg::test::theatergenExe().string(), "graph", (c.dir / "choose.json").string(), "--quality"}, &log), 0) << log;
  std::map<std::string, Json> printed, decided;
  std::string last;
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("  decision: ", 0) == 0 && !last.empty()) decided[last] = Json::parse(line.substr(12));
    const auto colon = line.find(": {");
    if (line[0] != ' ' && colon != std::string::npos) {
      last = line.substr(0, colon);
      printed[last] = Json::parse(line.substr(colon + 2));
    }
  }
  ASSERT_TRUE(printed.count("Original")) << log;
  EXPECT_NEAR(printed["Original"]["resolution"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(printed["Original"]["crs_accuracy"], 0.0);
  ASSERT_TRUE(decided.count("Closest")) << log;
  EXPECT_EQ(decided["Closest"]["chosen"], "Noisy");
  EXPECT_EQ(decided["FewestHoles"]["chosen"], "Noisy");
}

TEST(Decisions, AFalseConditionSkipsItsBranchAndItsOnlyOutput) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_when");
  Json j = baseDescription(c);
  j["Variables"] = {{"detail", "high"}};
  Json t1 = mesh("Holes", "HolesMesh");
  t1["when"] = "quality(Holes).nodata_share < 0.01";  // 0.032: false
  Json t2 = mesh("Original", "HighMesh");
  t2["when"] = "detail == 'high'";
  j["Build"] = {t1, t2};
  Json o3 = gltf("HighMesh", "guarded.glb");
  o3["when"] = "quality(Original).resolution > 3";  // 2 m: false
  j["Outputs"] = {gltf("HolesMesh", "holes.glb"), gltf("HighMesh", "high.glb"), o3};
  fs::remove_all(c.dir / "out");
  auto report = buildJson(j, c.dir, "when");
  EXPECT_FALSE(fs::exists(c.dir / "out" / "holes.glb"));
  EXPECT_TRUE(fs::exists(c.dir / "out" / "high.glb"));
  EXPECT_FALSE(fs::exists(c.dir / "out" / "guarded.glb"));
  ASSERT_EQ(report.skipped.size(), 2u);
  EXPECT_NE(report.skipped[0].reason.find("'HolesMesh' is skipped"), std::string::npos) << report.skipped[0].reason;
  EXPECT_NE(report.skipped[0].reason.find("quality(Holes).nodata_share = 0.03"), std::string::npos) << report.skipped[0].reason;
  EXPECT_NE(report.skipped[1].reason.find("quality(Original).resolution = 2"), std::string::npos) << report.skipped[1].reason;
  auto nodes = byId(report);
  EXPECT_EQ(nodes["HolesMesh"].status, "skipped");
  EXPECT_NE(report.toText().find("skipped HolesMesh: its condition"), std::string::npos) << report.toText();
  // the report names the outputs not written, in text and JSON
  EXPECT_NE(report.toText().find("skipped " + (c.dir / "out" / "holes.glb").string() + ": 'HolesMesh' is skipped"), std::string::npos)
      << report.toText();
  const Json skippedOutputs = report.toJson()["skipped_outputs"];
  ASSERT_EQ(skippedOutputs.size(), 2u);
  EXPECT_EQ(skippedOutputs[0]["pointer"], "/Outputs/0");
  EXPECT_EQ(skippedOutputs[1]["pointer"], "/Outputs/2");

  // with --var detail=low the other branch is skipped too, and nothing is written
  fs::remove_all(c.dir / "out");
  report = buildJson(j, c.dir, "when", false, {{"detail", "low"}});
  EXPECT_FALSE(fs::exists(c.dir / "out" / "high.glb"));
  EXPECT_EQ(report.skipped.size(), 3u);
  EXPECT_NE(byId(report)["HighMesh"].reason.find("detail = \"low\""), std::string::npos) << byId(report)["HighMesh"].reason;
}

TEST(Decisions, CheckRefusesUnknownMeasuresAndCandidates) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_check");
  Json j = baseDescription(c);
  Json t = mesh("Holes", "HolesMesh");
  t["when"] = "quality(Holes).nodata_shar < 0.05";
  j["Build"] = {t, choose("Best", {"Holes", "Noisyy"}, "rmse_vs:Original"), choose("Best2", {"Holes", "Noisy"}, "rsme_vs:Original"),
                choose("Best3", {"Holes", "Noisy"}, "rmse_vs:Holes"), choose("Best4", {"Holes"}, "resolution")};
  j["Outputs"] = {gltf("HolesMesh", "a.glb")};
  const fs::path desc = c.dir / "check.json";
  std::ofstream(desc) << j.dump(2);
  App app;
  Diagnostics d;
  app.check(desc, {}, d);
  const std::string text = d.format();
  EXPECT_NE(text.find("/Build/0/when: error [HolesMesh]: condition: unknown quality measure 'nodata_shar' of elevation raster 'Holes'"),
            std::string::npos) << text;
  EXPECT_NE(text.find("did you mean 'nodata_share'?"), std::string::npos) << text;
  EXPECT_NE(text.find("'Noisyy'"), std::string::npos) << text;
  EXPECT_NE(text.find("did you mean 'rmse_vs'?"), std::string::npos) << text;
  EXPECT_NE(text.find("'Holes' is not marked trusted"), std::string::npos) << text;
  EXPECT_NE(text.find("chooses among its inputs, and has 1"), std::string::npos) << text;
  // build refuses what check refuses
  EXPECT_THROW(app.build(desc, c.dir / "out", {}, d), Error);
}

TEST(Decisions, ChangingACriterionOrAConditionRebuildsOnlyWhatTheDecisionReaches) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_incremental");
  auto describe = [&](const std::string& criterion, const std::string& goal, const std::string& when) {
    Json j = baseDescription(c);
    Json other = mesh("Original", "OtherMesh");
    other["when"] = when;
    j["Build"] = {choose("Best", {"Holes", "Coarse"}, criterion, goal), mesh("Best", "BestMesh"), other};
    j["Outputs"] = {gltf("BestMesh", "best.glb"), gltf("OtherMesh", "other.glb")};
    return j;
  };
  auto rebuilt = [](const App::BuildReport& r) {
    std::vector<std::string> ids;
    for (const auto& n : r.nodes)
      if (n.status == "rebuilt") ids.push_back(n.id);
    return ids;
  };
  auto kept = [](const App::BuildReport& r) {
    std::size_t k = 0;
    for (const auto& o : r.outputs) k += o.reused;
    return k;
  };
  fs::remove_all(c.dir / "out");
  auto r = buildJson(describe("nodata_share", "minimise", "1 < 2"), c.dir, "inc", true);
  EXPECT_EQ(byId(r)["Best"].decision["chosen"], "Coarse");  // its 2 x 2 means drop fewer cells than the block of holes
  EXPECT_EQ(rebuilt(r).size(), 5u) << testing::PrintToString(rebuilt(r));  // Holes, Coarse, Original, BestMesh, OtherMesh

  // the same decision by another criterion, and another condition that holds: nothing rebuilt
  r = buildJson(describe("nodata_share * 10 + 1", "minimise", "2 > 1 and not false"), c.dir, "inc", true);
  EXPECT_TRUE(rebuilt(r).empty()) << testing::PrintToString(rebuilt(r));
  EXPECT_EQ(kept(r), 2u);

  // another decision: only the mesh of the new choice is built (Holes is cached), the other output kept
  r = buildJson(describe("resolution", "minimise", "1 < 2"), c.dir, "inc", true);
  EXPECT_EQ(byId(r)["Best"].decision["chosen"], "Holes");
  EXPECT_EQ(rebuilt(r), std::vector<std::string>{"BestMesh"});
  EXPECT_EQ(kept(r), 1u);

  // back to the first decision: its entries are still there, nothing rebuilt
  r = buildJson(describe("nodata_share", "minimise", "1 < 2"), c.dir, "inc", true);
  EXPECT_TRUE(rebuilt(r).empty()) << testing::PrintToString(rebuilt(r));
}

// rmse_vs a trusted raster in another CRS: a copy gdalwarp reprojects to EPSG:4326 (bilinear,
// exact transformation) is compared with the UTM original cell by cell through PROJ; and the
// original acquired in EPSG:4326 ("crs" on its Populate: a pure conversion) has crs_accuracy 0.
TEST(Decisions, RmseVsATrustedRasterInAnotherCrs) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_reprojected");
  std::string out;
  const fs::path warped = c.dir / "warped_4326.tif";
  const int rc = tg::test::run({"gdalwarp", "-q", "-overwrite", "-et", "0", "-t_srs", "EPSG:4326", "-r", "bilinear", "-srcnodata", "-9999",
                                "-dstnodata", "-9999", c.original.string(), warped.string()},
                               &out);
  ASSERT_EQ(rc, 0) << out;
  const Grid w = readDem(warped);
  std::size_t warpedValid = 0;
  for (double v : w.z) warpedValid += v != -9999;
  Json j = baseDescription(c);
  j["Sources"].push_back({{"id", "SWarped"}, {"type", "localAccess"}, {"path", warped.string()}, {"format", "GTiff"}});
  j["Populate"].push_back({{"source", "SWarped"}, {"id", "Warped"}});
  j["Populate"].push_back({{"source", "SOriginal"}, {"id", "OriginalLonLat"}, {"crs", "EPSG:4326"}});
  j["Build"] = {choose("Closest", {"Noisy", "Warped"}, "rmse_vs:Original"), mesh("Closest", "T"), mesh("OriginalLonLat", "T2")};
  j["Outputs"] = {gltf("T", "t.glb"), gltf("T2", "t2.glb")};
  const auto report = buildJson(j, c.dir, "reprojected");
  auto nodes = byId(report);
  const Json& d = nodes["Closest"].decision;
  ASSERT_TRUE(d.is_object()) << nodes["Closest"].status;
  EXPECT_EQ(d["chosen"], "Warped");
  const Json& q = nodes["Warped"].quality;
  ASSERT_TRUE(q.is_object());
  const Json& vs = q["vs"]["Original"];
  const double share = vs["compared_share"].get<double>(), validShare = static_cast<double>(warpedValid) / static_cast<double>(w.z.size());
  std::cout << "[ measure ] warped to EPSG:4326 (" << w.w << " x " << w.h << ") vs the UTM original: bias " << vs["bias"] << " m, rmse "
            << vs["rmse"] << " m, max " << vs["max_diff"] << " m, compared share " << share << " of cells (" << validShare << " valid)\n";
  // gdalwarp's bilinear value at a cell centre is the original's bilinear value there: only the
  // cells next to NoData (where the comparison takes the nearest cell) differ
  EXPECT_LT(std::abs(vs["bias"].get<double>()), 0.01);
  // (gdalwarp widens its bilinear kernel along the latitude, where the copy's cells are coarser)
  EXPECT_LT(vs["rmse"].get<double>(), 0.25);
  EXPECT_LT(vs["rmse"].get<double>(), 0.5 * candidateValue(d, "Noisy"));
  EXPECT_NEAR(candidateValue(d, "Warped"), vs["rmse"].get<double>(), 1e-12);
  // every valid cell of the copy whose centre falls inside the original's cell centres is compared
  EXPECT_LE(share, validShare + 1e-12);
  EXPECT_GT(share, validShare - 0.02);
  EXPECT_GT(share, 0.4);
  // a projection change on one datum is exact
  const Json& ql = nodes["OriginalLonLat"].quality;
  ASSERT_TRUE(ql.is_object()) << nodes["OriginalLonLat"].status;
  EXPECT_EQ(ql["crs_accuracy"], 0.0) << ql.dump();
  EXPECT_EQ(ql["crs_operation"], "Inverse of UTM zone 13N") << ql.dump();
  EXPECT_LT(ql["vs"]["Original"]["rmse"].get<double>(), 0.5);
}

// Features' invalid geometries (GEOS validity as read, through OGR) and the repairs of the
// operations using them (addBuildingsToMesh and addLandCover repair with GEOS MakeValid), in the report; the text
// report lists the share of the attributes an operation uses only ("height", and "name" once addLandCover
// names it in class_attributes; not "survey").
TEST(Decisions, FeaturesInvalidAndRepairedGeometries) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const fs::path dir = tg::test::scratchDir("decisions_invalid");
  auto ring = [](std::vector<std::array<double, 2>> pts) {
    Json r = Json::array();
    for (const auto& p : pts) r.push_back({522391.0 + p[0], 4937733.0 - 456.0 + p[1]});
    r.push_back(r.front());
    return r;
  };
  auto feature = [](const Json& rings, double height, const std::string& name) {
    return Json{{"type", "Feature"}, {"properties", {{"height", height}, {"name", name}, {"survey", "2019"}}}, {"geometry", {{"type", "Polygon"}, {"coordinates", rings}}}};
  };
  Json fc = {{"type", "FeatureCollection"},
             {"crs", {{"type", "name"}, {"properties", {{"name", "urn:ogc:def:crs:EPSG::32613"}}}}},
             {"features",
              {feature(Json::array({ring({{50, 50}, {70, 50}, {70, 70}, {50, 70}})}), 10, "square"),
               feature(Json::array({ring({{100, 50}, {120, 70}, {120, 50}, {100, 70}})}), 12, "bowtie"),  // self-intersecting
               feature(Json::array({ring({{150, 50}, {170, 50}, {170, 70}, {150, 70}}), ring({{160, 60}, {180, 60}, {180, 65}, {160, 65}})}), 8,
                       "")}}};  // a hole crossing its shell
  std::ofstream(dir / "buildings.geojson") << fc.dump();
  Json j;
  j["Sources"] = {{{"id", "SDem"}, {"type", "localAccess"}, {"path", dem}},
                  {{"id", "SB"}, {"type", "localAccess"}, {"path", (dir / "buildings.geojson").string()}}};
  j["Populate"] = {{{"source", "SDem"}, {"id", "Dem"}}, {{"source", "SB"}, {"id", "Buildings"}}};
  j["Build"] = {mesh("Dem", "Terrain"),
                {{"operation", "addBuildingsToMesh"}, {"input", "Terrain"}, {"id", "WithBuildings"},
                 {"args", {{"features", "Buildings"}, {"height_attribute", "height"}}}},
                // the same polygons as land cover by name: the bow tie repaired (the nameless one has no class)
                {{"operation", "addLandCover"}, {"input", "WithBuildings"}, {"id", "WithCover"},
                 {"args", {{"features", "Buildings"}, {"class_attributes", "name"}, {"classes", {{"square", Json::object()}, {"bowtie", Json::object()}}}}}}};
  j["Outputs"] = {gltf("WithCover", "b.glb")};
  for (bool incremental : {false, true, true}) {  // the second incremental build reuses every node
    const auto report = buildJson(j, dir, "invalid", incremental);
    auto nodes = byId(report);
    const Json& q = nodes["Buildings"].quality;
    ASSERT_TRUE(q.is_object()) << nodes["Buildings"].status;
    EXPECT_EQ(q["count"], 3) << q.dump();
    EXPECT_EQ(q["invalid"], 2) << q.dump();
    EXPECT_NE(q["invalid_check"].get<std::string>().find("GEOS"), std::string::npos);
    EXPECT_EQ(q["repaired"], 3) << q.dump();
    EXPECT_EQ(q["repaired_by"]["WithBuildings"], 2) << q.dump();
    EXPECT_EQ(q["repaired_by"]["WithCover"], 1) << q.dump();
    EXPECT_NEAR(q["attributes"]["name"].get<double>(), 2.0 / 3.0, 1e-12);
    const std::string text = report.toText();
    EXPECT_NE(text.find("attribute_share:height 1"), std::string::npos) << text;
    EXPECT_NE(text.find("attribute_share:name"), std::string::npos) << text;  // addLandCover's class_attributes uses it
    EXPECT_EQ(text.find("attribute_share:survey"), std::string::npos) << text;  // no operation names it
    EXPECT_NE(text.find("1 other field(s) in the JSON report"), std::string::npos) << text;
    EXPECT_NE(text.find("repaired 3"), std::string::npos) << text;
  }
}

// A 3DTILES output carries the same quality measures in tileset.json's extras as a GLTF output
// in its asset.extras, and stays valid against the 3D Tiles 1.1 schemas.
TEST(Decisions, TilesetExtrasCarryTheQualityMeasures) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const Copies c = makeCopies(dem, "decisions_tileset");
  Json j = baseDescription(c);
  j["Build"] = {choose("Closest", {"Shifted", "Noisy"}, "rmse_vs:Original"), mesh("Closest", "T")};
  j["Outputs"] = {gltf("T", "t.glb"), {{"format", "3DTILES"}, {"data", {"T"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"levels", 2}}}}};
  const auto report = buildJson(j, c.dir, "tileset");
  ASSERT_EQ(report.outputs.size(), 2u);
  const fs::path tileset = c.dir / "out" / "tiles" / "tileset.json";
  const Json ts = Json::parse(std::ifstream(tileset));
  const Json& data = ts["extras"]["theatergen"]["data"];
  ASSERT_TRUE(data.contains("T")) << ts["extras"].dump();
  const auto glb = tg::test::readGltf(c.dir / "out" / "t.glb");
  const Json& fromGlb = glb.json["asset"]["extras"]["theatergen"]["data"]["T"];
  EXPECT_EQ(data["T"]["quality"], fromGlb["quality"]);
  EXPECT_EQ(data["T"]["lineage"], fromGlb["lineage"]);
  EXPECT_TRUE(data["T"]["quality"]["Noisy"]["vs"]["Original"]["rmse"].is_number()) << data.dump();
  EXPECT_EQ(data["T"]["quality"]["Noisy"]["crs_accuracy"], 0.0);
  if (const auto schemas = tg::test::sharedData("../schemas/3d-tiles-1.1"); schemas && fs::exists(*schemas / "tileset.schema.json")) {
    std::string out;
    const int rc = tg::test::run({"python3", (tg::test::sourceDir() / "tools/validate-tileset.py").string(), schemas->string(), tileset.string()}, &out);
    ASSERT_TRUE(rc == 0 || rc == 1) << out.substr(0, 2000);
    const Json v = Json::parse(out);
    EXPECT_TRUE(v.at(0).at("errors").empty()) << v.dump(1);
  } else {
    std::cout << "note: 3D Tiles 1.1 schemas not found beside the shared data: tileset.json not schema-checked\n";
  }
}
