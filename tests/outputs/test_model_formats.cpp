// The model formats of issue 16 (OBJ, OPENFLIGHT, COLLADA) against the GLB of the same build:
// read back with OpenSceneGraph (osg/osg_scene.hpp readOsgScene), each has the GLB's triangle
// count and bounding box (within 1 mm), its groups named terrain/buildings/roads and its
// textures found; the georeference is in the OpenFlight header and in the sidecars; constraints
// a format does not have are check errors with their pointers.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "cli/app.hpp"
#include "osg/osg_scene.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

const fs::path& region() {
  static const fs::path dir = [] {
    const fs::path d = test::scratchDir("model_formats_region");
    RegionOptions o;
    o.width = o.height = 600;  // the smallest size with a town (15 buildings) and roads (7)
    o.resolution = 2;
    o.orthoResolution = 2;
    o.lasDensity = 0;
    generateRegion(o, d);
    return d;
  }();
  return dir;
}

json sources() {
  return {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (region() / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
          {{"id", "Footprints"}, {"type", "localAccess"}, {"path", (region() / "buildings.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}},
          {{"id", "Roads"}, {"type", "localAccess"}, {"path", (region() / "roads.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}},
          {{"id", "Ortho"}, {"type", "localAccess"}, {"path", (region() / "ortho.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}}};
}

// Terrain (adaptive), buildings, roads; the orthophoto draped at the outputs.
fs::path description(const std::string& name, const json& outputs) {
  const fs::path dir = test::scratchDir("model_formats_" + name);
  const json d = {
      {"Sources", sources()},
      {"Populate",
       {{{"source", "Dem"}, {"id", "LoadedHeightMap"}},
        {{"source", "Footprints"}, {"id", "LoadedBuildings"}},
        {{"source", "Roads"}, {"id", "LoadedRoads"}},
        {{"source", "Ortho"}, {"id", "Image"}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}},
        {{"operation", "addBuildingsToMesh"}, {"input", "TerrainMesh"}, {"id", "WithBuildings"}, {"args", {{"features", "LoadedBuildings"}}}},
        {{"operation", "addRoadsToMesh"}, {"input", "WithBuildings"}, {"id", "Theater"}, {"args", {{"features", "LoadedRoads"}}}}}},
      {"Outputs", outputs}};
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << d.dump(2);
  return p;
}

json output(const std::string& format, const std::string& file, const json& constraints = json::object()) {
  return {{"format", format}, {"data", {"Theater", "Image"}}, {"file", file}, {"constraints", constraints}};
}

// Triangle count and box (east, north, up) of a GLB: glTF's y-up undone.
struct Glb {
  std::size_t triangles = 0;
  std::array<double, 6> box{1e300, 1e300, 1e300, -1e300, -1e300, -1e300};
  json extras;
};
Glb readGlb(const fs::path& file) {
  const test::Gltf g = test::readGltf(file);
  Glb r;
  r.extras = g.json["asset"]["extras"];
  for (const auto& mesh : g.json["meshes"])
    for (const auto& p : mesh["primitives"]) {
      if (p.value("mode", 4) != 4) continue;
      r.triangles += g.json["accessors"][p["indices"].get<int>()]["count"].get<std::size_t>() / 3;
      const json& a = g.json["accessors"][p["attributes"]["POSITION"].get<int>()];
      const double e0 = a["min"][0], u0 = a["min"][1], n0 = -a["max"][2].get<double>();
      const double e1 = a["max"][0], u1 = a["max"][1], n1 = -a["min"][2].get<double>();
      r.box = {std::min(r.box[0], e0), std::min(r.box[1], n0), std::min(r.box[2], u0),
               std::max(r.box[3], e1), std::max(r.box[4], n1), std::max(r.box[5], u1)};
    }
  return r;
}

// A group named `s`: a node of that name, or (OSG's OBJ reader) a geode "<group>:<object>" of that object.
bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::any_of(v.begin(), v.end(), [&](const std::string& n) {
    return n == s || (n.size() > s.size() && n.compare(n.size() - s.size() - 1, std::string::npos, ":" + s) == 0);
  });
}

struct Built {
  fs::path out;
  App::BuildReport report;
  Glb glb;
};

const Built& built() {
  static const Built b = [] {
    Built r;
    const fs::path d = description("all", json::array({output("GLTF", "theater.glb"), output("OBJ", "theater.obj"),
                                                       output("OPENFLIGHT", "theater.flt"), output("COLLADA", "theater.dae"),
                                                       output("OPENFLIGHT", "paged/theater.flt", {{"tiles", {3, 2}}})}));
    r.out = d.parent_path() / "out";
    Diagnostics diags;
    App app;
    r.report = app.build(d, r.out, {}, diags);
    EXPECT_FALSE(diags.hasErrors());
    r.glb = readGlb(r.out / "theater.glb");
    return r;
  }();
  return b;
}

void expectLikeTheGlb(const fs::path& file, const std::string& what) {
  const Built& b = built();
  ASSERT_TRUE(fs::exists(file)) << file;
  const OsgSceneSummary s = readOsgScene(file);
  ASSERT_GT(b.glb.triangles, 1000u);
  EXPECT_EQ(s.triangles, b.glb.triangles) << what;
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(s.box[static_cast<std::size_t>(k)], b.glb.box[static_cast<std::size_t>(k)], 1e-3) << what << " box " << k;
  std::string names;
  for (const auto& n : s.names) names += n + " ";
  for (const char* g : {"terrain", "buildings", "roads"}) EXPECT_TRUE(has(s.names, g)) << what << " has no group " << g << "; names: " << names;
  ASSERT_FALSE(s.textures.empty()) << what << ": no texture";
  EXPECT_EQ(s.texturesLoaded, s.textures.size()) << what << ": a texture was not found";
  for (const auto& t : s.textures) EXPECT_TRUE(fs::exists(file.parent_path() / t)) << what << ": " << t << " is not beside the file";
}

// The sidecars hold the GLB's origin and CRS.
void expectSidecars(const fs::path& file) {
  const Built& b = built();
  const fs::path prj = fs::path(file).replace_extension(".prj");
  const std::string wkt = test::readFile(prj);
  EXPECT_EQ(wkt.rfind("PROJCS[", 0), 0u) << prj;
  EXPECT_NE(wkt.find("RGF"), std::string::npos) << wkt;
  const json j = json::parse(test::readFile(fs::path(file.string() + ".geo.json")));
  EXPECT_EQ(j["crs"], "EPSG:3946");
  EXPECT_EQ(j["file"], file.filename().string());
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(j["origin"][k].get<double>(), b.glb.extras["origin"][k].get<double>());
  EXPECT_EQ(j["georeference"]["origin_lon_lat"], b.glb.extras["georeference"]["origin_lon_lat"]);
}

}  // namespace

TEST(ModelFormats, ObjHasTheGlbsTrianglesBoxGroupsAndTextures) {
  const Built& b = built();
  expectLikeTheGlb(b.out / "theater.obj", "OBJ");
  expectSidecars(b.out / "theater.obj");
  const std::string obj = test::readFile(b.out / "theater.obj");
  EXPECT_NE(obj.find("\nmtllib theater.mtl\n"), std::string::npos);
  EXPECT_NE(obj.find("\no terrain\ng TerrainMesh\n"), std::string::npos);
  EXPECT_NE(obj.find("\no buildings\n"), std::string::npos);
  EXPECT_NE(test::readFile(b.out / "theater.mtl").find("map_Kd theater_"), std::string::npos);
}

TEST(ModelFormats, OpenFlightHasTheGlbsTrianglesBoxGroupsTexturesAndGeoreference) {
  const Built& b = built();
  const fs::path flt = b.out / "theater.flt";
  expectLikeTheGlb(flt, "OpenFlight");
  expectSidecars(flt);
  // the texture palette names the file alone, and OSG's .attr files are beside the textures,
  // not in the working folder
  for (const auto& t : readOsgScene(flt).textures) {
    EXPECT_EQ(t.find('/'), std::string::npos) << t;
    EXPECT_TRUE(fs::exists(b.out / (t + ".attr"))) << t;
    EXPECT_FALSE(fs::exists(fs::current_path() / (t + ".attr"))) << t;
  }
  EXPECT_EQ(test::readFile(flt).find(".partial-"), std::string::npos) << "a scratch path is in the file";
  const FltGeoreference g = readFltGeoreference(flt);
  const json& lonLat = b.glb.extras["georeference"]["origin_lon_lat"];
  EXPECT_DOUBLE_EQ(g.originLongitude, lonLat[0].get<double>());
  EXPECT_DOUBLE_EQ(g.originLatitude, lonLat[1].get<double>());
  EXPECT_NEAR(g.originLatitude, 45.7, 0.5);  // the region lies near Lyon (RGF93 / CC46)
  EXPECT_NEAR(g.originLongitude, 4.8, 0.5);
  EXPECT_DOUBLE_EQ(g.deltaX, b.glb.extras["origin"][0].get<double>());
  EXPECT_DOUBLE_EQ(g.deltaY, b.glb.extras["origin"][1].get<double>());
  EXPECT_LT(g.swLatitude, g.originLatitude);
  EXPECT_GT(g.neLatitude, g.originLatitude);
  EXPECT_LT(g.swLongitude, g.neLongitude);
  EXPECT_EQ(g.projection, 0);  // flat earth: a Lambert zone is no UTM zone; the .prj has it
  EXPECT_EQ(g.ellipsoid, -1);  // GRS 80, user defined
  EXPECT_DOUBLE_EQ(g.majorAxis, 6378137.0);
  EXPECT_NEAR(g.minorAxis, 6356752.314140, 1e-5);
}

// A paged database: read through its master (OSG's reader loads the external references), the
// pages together are the GLB: its triangles and box; one LOD node per page, each holding its
// page; every page file beside the master with its own texture crop; the master's header has the
// single file's georeference, each page's the same origin and delta with its own corners.
TEST(ModelFormats, PagedOpenFlightIsTheGlbCutIntoPagesUnderLodNodes) {
  const Built& b = built();
  const fs::path master = b.out / "paged" / "theater.flt";
  expectLikeTheGlb(master, "paged OpenFlight");
  expectSidecars(master);
  const OsgSceneSummary s = readOsgScene(master);
  ASSERT_EQ(s.lods.size(), 6u) << "one LOD node per page of 3 x 2";
  for (const auto& [range, children] : s.lods) {
    EXPECT_EQ(children, 1u) << "the LOD node holds its page";
    EXPECT_GT(range, 100.0);  // 4 x a page's diagonal (the 600 m region: pages of 200 x 300 m)
  }
  std::size_t pageTriangles = 0;
  std::set<std::string> textures;
  const FltGeoreference whole = readFltGeoreference(b.out / "theater.flt");
  EXPECT_DOUBLE_EQ(readFltGeoreference(master).originLatitude, whole.originLatitude);
  EXPECT_DOUBLE_EQ(readFltGeoreference(master).neLongitude, whole.neLongitude);
  for (int col = 0; col < 3; ++col)
    for (int row = 0; row < 2; ++row) {
      const fs::path page = b.out / "paged" / ("theater_" + std::to_string(col) + "_" + std::to_string(row) + ".flt");
      ASSERT_TRUE(fs::exists(page)) << page;
      const OsgSceneSummary p = readOsgScene(page);
      EXPECT_GT(p.triangles, 0u) << page;
      EXPECT_LT(p.triangles, b.glb.triangles) << page;
      pageTriangles += p.triangles;
      for (const auto& t : p.textures) textures.insert(t);
      const FltGeoreference g = readFltGeoreference(page);
      EXPECT_DOUBLE_EQ(g.deltaX, whole.deltaX);
      EXPECT_DOUBLE_EQ(g.originLongitude, whole.originLongitude);
      EXPECT_GE(g.swLongitude, whole.swLongitude - 1e-9);
      EXPECT_LE(g.neLongitude, whole.neLongitude + 1e-9);
      EXPECT_LT(g.neLongitude - g.swLongitude, 0.5 * (whole.neLongitude - whole.swLongitude)) << "a page's own corners";
    }
  EXPECT_EQ(pageTriangles, b.glb.triangles) << "every triangle in exactly one page";
  EXPECT_EQ(textures.size(), 6u) << "a texture crop per page";
  for (const auto& t : textures) EXPECT_LT(test::readFile(b.out / "paged" / t).size(), test::readFile(b.out / "theater_TerrainMesh.jpg").size()) << t;
}

TEST(ModelFormats, ColladaHasTheGlbsTrianglesBoxGroupsAndTextures) {
  const Built& b = built();
  expectLikeTheGlb(b.out / "theater.dae", "COLLADA");
  expectSidecars(b.out / "theater.dae");
  const std::string dae = test::readFile(b.out / "theater.dae");
  EXPECT_NE(dae.find("version=\"1.4.1\""), std::string::npos);
}

TEST(ModelFormats, TheReportCountsWhatWasWritten) {
  const Built& b = built();
  ASSERT_EQ(b.report.outputs.size(), 5u);
  for (const auto& o : b.report.outputs) {
    EXPECT_EQ(o.triangles, b.glb.triangles) << o.format;
    EXPECT_GT(o.bytes, 0u) << o.format;
  }
}

TEST(ModelFormats, WhatAFormatCannotHoldIsACheckError) {
  App app;
  struct Case {
    json output;
    std::string pointer;
  };
  const std::vector<Case> cases = {
      {output("OBJ", "t.obj", {{"tiles", {2, 2}}}), "/Outputs/0/constraints/tiles"},
      {output("OPENFLIGHT", "t.flt", {{"tiles", {2, 2, 2}}}), "/Outputs/0/constraints/tiles"},
      {output("OPENFLIGHT", "t.flt", {{"tiles", {0, 2}}}), "/Outputs/0/constraints/tiles"},
      {output("OPENFLIGHT", "t.flt", {{"page_range", -1}}), "/Outputs/0/constraints/page_range"},
      {output("OPENFLIGHT", "t.flt", {{"unlit", true}}), "/Outputs/0/constraints/unlit"},
      {output("COLLADA", "t.dae", {{"line_lift", 1.0}}), "/Outputs/0/constraints/line_lift"},
      {output("OBJ", "t.obj", {{"texture_max_size", 0}}), "/Outputs/0/constraints/texture_max_size"},
      {output("OPENFLIGHT", "t.flt", {{"texture_format", "webp"}}), "/Outputs/0/constraints/texture_format"},
      {output("COLLADA", "t.dae", {{"texture_format", "webp"}}), "/Outputs/0/constraints/texture_format"},
      {output("OBJ", "t.obj", {{"texture_format", "webp"}}), "/Outputs/0/constraints/texture_format"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path d = description("check_" + std::to_string(i), json::array({cases[i].output}));
    Diagnostics diags;
    app.check(d, {}, diags);
    ASSERT_TRUE(diags.hasErrors()) << cases[i].output.dump();
    EXPECT_EQ(diags.items().front().pointer, cases[i].pointer) << diags.items().front().format();
  }
}

TEST(ModelFormats, FeatureLinesAreRefusedByTheOsgFormatsNamingTheData) {
  json o = output("COLLADA", "t.dae");
  o["data"] = {"Theater", "LoadedRoads"};
  const fs::path d = description("lines", json::array({o}));
  App app;
  Diagnostics diags;
  try {
    app.build(d, d.parent_path() / "out", {}, diags);
    FAIL() << "COLLADA took a feature set";
  } catch (const Error& e) {
    ASSERT_FALSE(e.diagnostics().items().empty());
    EXPECT_EQ(e.diagnostics().items().front().pointer, "/Outputs/0/data/1") << e.what();
  }
  EXPECT_FALSE(fs::exists(d.parent_path() / "out" / "t.dae"));
}

TEST(ModelFormats, AnIncrementalBuildRewritesAnOutputWhoseTextureOrSidecarIsGone) {
  const fs::path d = description("incremental", json::array({output("OBJ", "t.obj"), output("OPENFLIGHT", "t.flt")}));
  const fs::path out = d.parent_path() / "out";
  App app;
  App::BuildOptions o;
  o.incremental = true;
  Diagnostics diags;
  app.build(d, out, {}, diags, o);
  const auto second = app.build(d, out, {}, diags, o);
  ASSERT_EQ(second.outputs.size(), 2u);
  EXPECT_TRUE(second.outputs[0].reused && second.outputs[1].reused) << "nothing changed";
  fs::remove(out / "t.obj.geo.json");
  fs::remove(out / "t_TerrainMesh.jpg.attr");
  const auto third = app.build(d, out, {}, diags, o);
  EXPECT_FALSE(third.outputs[0].reused) << "its sidecar is gone";
  EXPECT_FALSE(third.outputs[1].reused) << "its texture's .attr is gone";
  EXPECT_TRUE(fs::exists(out / "t.obj.geo.json"));
  EXPECT_TRUE(fs::exists(out / "t_TerrainMesh.jpg.attr"));
}
