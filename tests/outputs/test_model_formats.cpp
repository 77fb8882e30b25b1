// The model formats of issue 16 (OBJ, OPENFLIGHT, COLLADA) against the GLB of the same build:
// read back with OpenSceneGraph (osg/osg_scene.hpp readOsgScene), each has the GLB's triangle
// count and bounding box (within 1 mm), its groups named terrain/buildings/roads and its
// textures found; the georeference is in the OpenFlight header and in the sidecars; constraints
// a format does not have are check errors with their pointers.
#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <map>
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
                                                       output("OPENFLIGHT", "paged/theater.flt", {{"tiles", {3, 2}}}),
                                                       output("OPENFLIGHT", "lod/theater.flt", {{"tiles", {4, 4}}, {"level_error", 0.01}}),
                                                       output("OPENFLIGHT", "flat/theater.flt", {{"tiles", {2, 2}}, {"levels", 1}})}));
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

void expectLikeTheGlb(const fs::path& file, const std::string& what, const OsgView& view = {}) {
  const Built& b = built();
  ASSERT_TRUE(fs::exists(file)) << file;
  const OsgSceneSummary s = readOsgScene(file, view);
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

// The eye over the middle of a model's box, `height` metres above its top.
OsgView eyeAbove(const std::array<double, 6>& box, double height) {
  OsgView v;
  v.eye = std::array<double, 3>{0.5 * (box[0] + box[3]), 0.5 * (box[1] + box[4]), box[5] + height};
  return v;
}

// A paged database: read through its master as seen from close by (OSG's reader loads the
// external references), the finest pages together are the GLB: its triangles and box; one LOD
// node per finest page, each holding its page; every page file beside the master with its own
// texture crop; the master's header has the single file's georeference, each page's the same
// origin and delta with its own corners.
TEST(ModelFormats, PagedOpenFlightIsTheGlbCutIntoPagesUnderLodNodes) {
  const Built& b = built();
  const fs::path master = b.out / "paged" / "theater.flt";
  expectLikeTheGlb(master, "paged OpenFlight", eyeAbove(b.glb.box, 10.0));
  expectSidecars(master);
  const OsgSceneSummary s = readOsgScene(master, eyeAbove(b.glb.box, 10.0));
  std::size_t leaves = 0;
  for (const OsgLod& l : s.lods)
    if (l.depth == 2 && l.children.size() == 1 && l.children.front().rfind("theater_", 0) == 0) {
      ++leaves;
      EXPECT_EQ(l.minRange, 0.0) << l.name;
      EXPECT_GT(l.maxRange, 1000.0) << l.name;  // the parent's split (4 x a page's diagonal: pages of 200 x 300 m) and more
    }
  EXPECT_EQ(leaves, 6u) << "one LOD node per page of 3 x 2";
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

namespace {

// The height at (x, y) of the triangles (NaN outside them).
double heightAt(const std::vector<std::array<double, 9>>& tris, double x, double y) {
  for (const auto& t : tris) {
    if (x < std::min({t[0], t[3], t[6]}) || x > std::max({t[0], t[3], t[6]}) || y < std::min({t[1], t[4], t[7]}) || y > std::max({t[1], t[4], t[7]}))
      continue;
    const double d = (t[4] - t[7]) * (t[0] - t[6]) + (t[6] - t[3]) * (t[1] - t[7]);
    if (std::abs(d) < 1e-12) continue;
    const double l0 = ((t[4] - t[7]) * (x - t[6]) + (t[6] - t[3]) * (y - t[7])) / d;
    const double l1 = ((t[7] - t[1]) * (x - t[6]) + (t[0] - t[6]) * (y - t[7])) / d;
    const double l2 = 1 - l0 - l1;
    if (l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9) return l0 * t[2] + l1 * t[5] + l2 * t[8];
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// A page file of the 4 x 4 database: level 2 the finest (theater_c_r), coarser theater_L<k>_c_r.
fs::path lodPage(int level, int col, int row) {
  const std::string lk = level == 2 ? "" : "L" + std::to_string(level) + "_";
  return built().out / "lod" / ("theater_" + lk + std::to_string(col) + "_" + std::to_string(row) + ".flt");
}

}  // namespace

// Levels of detail (4 x 4 pages: levels of 1, 2 x 2 and 4 x 4 pages): the LOD tree has the quadtree's pages per depth; from any eye point exactly one level
// draws each piece of ground (the terrain drawn covers the theater's area once); coarser pages
// have fewer triangles than their children together, heights within their declared error of the
// full-resolution terrain, textures no larger than their children's, small buildings left out,
// and their own georeference.
TEST(ModelFormats, PagedOpenFlightHasCoarserLevelsOfDetailDrawnOneAtATime) {
  const Built& b = built();
  const fs::path master = b.out / "lod" / "theater.flt";
  const OsgSceneSummary all = readOsgScene(master);
  std::map<int, std::size_t> pagesAt;  // depth -> LOD records holding a page file
  std::map<std::string, double> split;  // coarse page file stem -> its switch-out (its children's switch-in inside)
  for (const OsgLod& l : all.lods)
    for (const auto& c : l.children)
      if (c.rfind("theater_", 0) == 0) {
        ++pagesAt[l.depth];
        split[c] = l.minRange;
      }
  std::string tree;
  for (const OsgLod& l : all.lods) {
    tree += std::string(std::size_t(2 * l.depth), ' ') + l.name + " [" + std::to_string(l.minRange) + ", " + std::to_string(l.maxRange) + ")";
    for (const auto& c : l.children) tree += " " + c;
    tree += "\n";
  }
  ASSERT_EQ(pagesAt.size(), 3u) << "levels 0 (one page), 1 (2 x 2), 2 (the 4 x 4 pages); the tree:\n" << tree;
  EXPECT_EQ(pagesAt[0], 1u);
  EXPECT_EQ(pagesAt[1], 4u);
  EXPECT_EQ(pagesAt[2], 16u);
  EXPECT_GT(split["theater_L0_0_0"], split["theater_L1_0_0"]);
  EXPECT_DOUBLE_EQ(split["theater_L0_0_0"], 2 * split["theater_L1_0_0"]) << "the split distance doubles per level";
  EXPECT_EQ(split["theater_0_0"], 0.0);

  // the full resolution: the finest pages, from close by
  const OsgSceneSummary full = readOsgScene(master, eyeAbove(b.glb.box, 1.0));
  ASSERT_EQ(full.triangles, b.glb.triangles);
  const double area = full.terrainArea;
  EXPECT_NEAR(area, (b.glb.box[3] - b.glb.box[0]) * (b.glb.box[4] - b.glb.box[1]), 1e-3 * area);
  const double s0 = split["theater_L0_0_0"], s1 = split["theater_L1_0_0"];
  std::set<std::size_t> drawn;
  for (const double h : {0.5 * s1, 0.9 * s1, 1.1 * s1, 0.7 * s0, 0.95 * s0, 1.05 * s0, 1.5 * s0})
    for (const double dx : {0.0, 0.4 * (b.glb.box[3] - b.glb.box[0])}) {
      OsgView v = eyeAbove(b.glb.box, h);
      (*v.eye)[0] += dx;
      const OsgSceneSummary seen = readOsgScene(master, v);
      EXPECT_NEAR(seen.terrainArea, area, 1e-6 * area) << "eye at " << h << " m, " << dx << " m east: the ground drawn once, no gap";
      EXPECT_LE(seen.triangles, full.triangles);
      drawn.insert(seen.triangles);
    }
  EXPECT_GE(drawn.size(), 4u) << "different levels (and mixes) drawn at different distances";
  EXPECT_EQ(readOsgScene(master, eyeAbove(b.glb.box, 10 * s0)).triangles, 0u) << "beyond the coarsest page's range nothing is drawn";

  // per level: triangles, texture pixels, heights within the declared error
  std::vector<std::array<double, 9>> fullTerrain;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      OsgView v;
      v.terrainTriangles = true;
      const OsgSceneSummary p = readOsgScene(lodPage(2, c, r), v);
      fullTerrain.insert(fullTerrain.end(), p.terrainTriangles.begin(), p.terrainTriangles.end());
    }
  const FltGeoreference whole = readFltGeoreference(master);
  std::array<std::size_t, 3> triangles{}, pixels{};
  std::array<double, 2> worst{};
  std::size_t buildings = 0;
  for (int level = 2; level >= 0; --level) {
    const int n = 1 << level;
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        OsgView v;
        v.terrainTriangles = level < 2;
        const fs::path page = lodPage(level, c, r);
        ASSERT_TRUE(fs::exists(page)) << page;
        const OsgSceneSummary p = readOsgScene(page, v);
        triangles[std::size_t(level)] += p.triangles;
        pixels[std::size_t(level)] += p.texturePixels;
        EXPECT_EQ(p.texturesLoaded, p.textures.size()) << page;
        if (level == 0) buildings = std::count_if(p.names.begin(), p.names.end(), [](const std::string& s) { return s == "buildings"; });
        const FltGeoreference g = readFltGeoreference(page);
        EXPECT_DOUBLE_EQ(g.deltaX, whole.deltaX) << page;
        EXPECT_DOUBLE_EQ(g.deltaY, whole.deltaY) << page;
        EXPECT_DOUBLE_EQ(g.originLatitude, whole.originLatitude) << page;
        // its own corners, inside the whole's (give or take the grid convergence of the corners' meridians)
        EXPECT_GE(g.swLatitude, whole.swLatitude - 1e-4) << page;
        EXPECT_LE(g.neLatitude, whole.neLatitude + 1e-4) << page;
        EXPECT_GE(g.swLongitude, whole.swLongitude - 1e-4) << page;
        EXPECT_LE(g.neLongitude, whole.neLongitude + 1e-4) << page;
        EXPECT_GT(g.neLongitude - g.swLongitude, 0.9 * (whole.neLongitude - whole.swLongitude) / n) << page;
        EXPECT_LT(g.neLongitude - g.swLongitude, 1.1 * (whole.neLongitude - whole.swLongitude) / n) << page;
        if (level == 2) continue;
        // fewer triangles than its four children together
        std::size_t children = 0;
        for (int dr = 0; dr < 2; ++dr)
          for (int dc = 0; dc < 2; ++dc) children += readOsgScene(lodPage(level + 1, 2 * c + dc, 2 * r + dr)).triangles;
        EXPECT_LT(p.triangles, children) << page;
        // heights at a 20 x 20 grid of points over the page, against the finest terrain
        const double bound = 0.01 * split[page.stem().string()];
        ASSERT_GT(bound, 0.0) << page;
        std::size_t sampled = 0;
        for (int i = 0; i < 20; ++i)
          for (int j = 0; j < 20; ++j) {
            const double x = p.box[0] + (p.box[3] - p.box[0]) * (i + 0.5) / 20, y = p.box[1] + (p.box[4] - p.box[1]) * (j + 0.5) / 20;
            const double zc = heightAt(p.terrainTriangles, x, y), zf = heightAt(fullTerrain, x, y);
            if (std::isnan(zc) || std::isnan(zf)) continue;
            ++sampled;
            worst[std::size_t(level)] = std::max(worst[std::size_t(level)], std::abs(zc - zf) / bound);
            EXPECT_LE(std::abs(zc - zf), bound + 1e-3) << page << " at " << x << ", " << y;
          }
        EXPECT_GT(sampled, 250u) << page;  // the page box holds buildings reaching over the ground
      }
  }
  std::cout << "triangles per level " << triangles[0] << " " << triangles[1] << " " << triangles[2] << ", texture pixels " << pixels[0] << " "
            << pixels[1] << " " << pixels[2] << ", worst height error / bound " << worst[0] << " " << worst[1] << "\n";
  EXPECT_EQ(triangles[2], b.glb.triangles);
  EXPECT_LT(triangles[0], triangles[1]);
  EXPECT_LT(triangles[1], triangles[2]);
  EXPECT_LE(pixels[0], pixels[1]);
  EXPECT_LE(pixels[1], pixels[2]);
  EXPECT_GT(pixels[0], 0u);
  EXPECT_EQ(buildings, 0u) << "with a 1 cm per metre error, the coarsest page is far enough to leave the town out";
}

// "levels": 1 is the pages alone: one LOD node per page, in range within 4 x its own diagonal,
// no coarser page file.
TEST(ModelFormats, PagedOpenFlightOfOneLevelIsThePagesAlone) {
  const Built& b = built();
  const fs::path master = b.out / "flat" / "theater.flt";
  expectLikeTheGlb(master, "one-level paged OpenFlight");
  const OsgSceneSummary s = readOsgScene(master);
  ASSERT_EQ(s.lods.size(), 4u);
  for (const OsgLod& l : s.lods) {
    EXPECT_EQ(l.depth, 0) << l.name;
    EXPECT_EQ(l.minRange, 0.0) << l.name;
    EXPECT_GT(l.maxRange, 4 * std::hypot(290.0, 290.0)) << l.name;  // pages of about 300 x 300 m, and their heights
    EXPECT_LT(l.maxRange, 4 * std::hypot(300.0, 300.0, 300.0)) << l.name;
    ASSERT_EQ(l.children.size(), 1u) << l.name;
  }
  for (const auto& e : fs::directory_iterator(master.parent_path())) EXPECT_NE(e.path().filename().string().rfind("theater_L", 0), 0u) << e.path();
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
  ASSERT_EQ(b.report.outputs.size(), 7u);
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
      {output("OPENFLIGHT", "t.flt", {{"levels", 2}}), "/Outputs/0/constraints/levels"},
      {output("OPENFLIGHT", "t.flt", {{"tiles", {4, 3}}, {"levels", 4}}), "/Outputs/0/constraints/levels"},
      {output("OPENFLIGHT", "t.flt", {{"tiles", {4, 3}}, {"levels", -1}}), "/Outputs/0/constraints/levels"},
      {output("OPENFLIGHT", "t.flt", {{"tiles", {4, 3}}, {"level_error", 0}}), "/Outputs/0/constraints/level_error"},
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
