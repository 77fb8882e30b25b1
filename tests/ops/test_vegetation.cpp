// addVegetation: trees and stands as instances. On a synthetic terrain with a building, a road
// strip and a lake at known places: stem counts per polygon against density x area, nothing in a
// footprint, on a road or in water, every instance on the terrain mesh (an independent
// brute-force sampler), the spacing, determinism (same seed: same instances and same GLB bytes),
// the written GLB (validator, EXT_mesh_gpu_instancing decoded back), the class-table errors of
// `check`, repaired polygons; on the Taunton data: the OSM trees on the 1 m DTM end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

#include "cli/app.hpp"
#include "data/codec.hpp"
#include "data/instances.hpp"
#include "export/gltf.hpp"
#include "ops/buildings.hpp"
#include "ops/vegetation.hpp"
#include "ops/vegetation_place.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"
#include "terrain/terrain_mesh.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

using Rings = std::vector<std::vector<std::array<double, 2>>>;

bool inRings(const Rings& rings, double x, double y) {  // even-odd, written again here on purpose
  bool in = false;
  for (const auto& r : rings)
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
      if ((r[i][1] > y) != (r[j][1] > y) && x < (r[j][0] - r[i][0]) * (y - r[i][1]) / (r[j][1] - r[i][1]) + r[i][0]) in = !in;
  return in;
}

// Height of the terrain mesh at (x, y) by brute force over its triangles (no shared code).
double meshHeight(const Mesh& m, double x, double y) {
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const float* a = &m.positions[3 * m.indices[t]];
    const float* b = &m.positions[3 * m.indices[t + 1]];
    const float* c = &m.positions[3 * m.indices[t + 2]];
    if (std::max({a[0], b[0], c[0]}) < x || std::min({a[0], b[0], c[0]}) > x || std::max({a[1], b[1], c[1]}) < y || std::min({a[1], b[1], c[1]}) > y)
      continue;
    const double d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
    if (d == 0) continue;
    const double l0 = ((b[1] - c[1]) * (x - c[0]) + (c[0] - b[0]) * (y - c[1])) / d;
    const double l1 = ((c[1] - a[1]) * (x - c[0]) + (a[0] - c[0]) * (y - c[1])) / d;
    const double l2 = 1 - l0 - l1;
    if (l0 >= -1e-7 && l1 >= -1e-7 && l2 >= -1e-7) return l0 * a[2] + l1 * b[2] + l2 * c[2];
  }
  return NAN;
}

Feature polygonFeature(std::int64_t fid, const Rings& rings, const std::string& natural) {
  Feature f;
  f.fid = fid;
  f.geometry.type = Geometry::Type::Polygon;
  Polygon p;
  for (const auto& r : rings) {
    Ring ring;
    for (const auto& q : r) ring.push_back({q[0], q[1]});
    p.rings.push_back(ring);
  }
  f.geometry.polygons.push_back(p);
  f.attributes = {natural};
  return f;
}

Rings rect(double x0, double y0, double x1, double y1) { return {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}}; }

// A 300 x 300 m terrain (1 m grid, slopes and waves) around origin (1000, 2000), a 20 x 20 m
// building, a 6 m road strip and a lake inside the big forest.
struct VegScene {
  std::shared_ptr<Model> model;
  FeatureSet stands, water;
  Rings building = rect(1080, 2080, 1100, 2100);
  Rings road = rect(1000, 2140, 1300, 2146);
  Rings lake = rect(1150, 2050, 1190, 2090);
  // stands: 0 a forest (with the building, road and lake in it), 1 a scrub, 2 a forest with a hole, 3 a bow tie
  Rings forest = rect(1010, 2010, 1240, 2240);
  Rings scrub = rect(1250, 2010, 1290, 2110);
  Rings holed = {{{1010, 2250}, {1200, 2250}, {1200, 2295}, {1010, 2295}}, {{1050, 2260}, {1080, 2260}, {1080, 2280}, {1050, 2280}}};
  Rings bowtie = {{{1210, 2250}, {1290, 2295}, {1290, 2250}, {1210, 2295}}};
};

const VegScene& scene() {
  static const VegScene s = [] {
    VegScene sc;
    ElevationRaster dem;
    dem.grid = {300, 300, 1000, 2300, 1, -1};
    dem.crs = Crs::fromUser("EPSG:32632");
    dem.z.resize(dem.grid.cells());
    for (int r = 0; r < 300; ++r)
      for (int c = 0; c < 300; ++c)
        dem.z[static_cast<std::size_t>(r) * 300 + c] = static_cast<float>(400 + 0.05 * c + 0.1 * r + 3 * std::sin(c / 17.0) * std::cos(r / 23.0));
    sc.model = meshTerrain(dem, TerrainMeshSettings{"adaptive", 0.2, 0, "terrain"});
    FeatureSet b;
    b.crs = dem.crs;
    b.fields = {{Field::Type::String, "building"}};
    b.features.push_back(polygonFeature(1, sc.building, "yes"));
    Diagnostics d;
    sc.model = addBuildings(*sc.model, b, BuildingOptions{}, nullptr, nullptr, d, "/Build/1", "B");
    // a road surface: a flat strip 0.2 m above the ground's plan, role Roads
    Mesh road;
    road.role = MeshRole::Roads;
    road.name = "road";
    const auto& f = sc.model->frame;
    for (const auto& p : sc.road[0]) {
      const auto l = f.toLocal(p[0], p[1], 0);
      road.positions.insert(road.positions.end(), {float(l[0]), float(l[1]), 410.0f});
    }
    road.indices = {0, 1, 2, 0, 2, 3};
    sc.model->meshes.push_back(road);
    sc.stands.crs = dem.crs;
    sc.stands.fields = {{Field::Type::String, "natural"}};
    sc.stands.features = {polygonFeature(10, sc.forest, "wood"), polygonFeature(11, sc.scrub, "scrub"),
                          polygonFeature(12, sc.holed, "wood"), polygonFeature(13, sc.bowtie, "wood")};
    sc.water.crs = dem.crs;
    sc.water.fields = {{Field::Type::String, "natural"}};
    sc.water.features = {polygonFeature(20, sc.lake, "water")};
    return sc;
  }();
  return s;
}

struct Planting {
  std::shared_ptr<Model> model;
  VegetationStats stats;
  Diagnostics diags;
};

Planting plant(const VegetationOptions& o) {
  Planting r;
  r.model = addVegetation(*scene().model, scene().stands, {&scene().water}, o, r.diags, "/Build/2", "Trees", &r.stats);
  return r;
}



// The instances of the run in CRS coordinates, with their landcover fid.
struct Placed { double x, y, z; std::int64_t fid; std::string cls; double height; };
std::vector<Placed> placed(const Model& m) {
  std::vector<Placed> out;
  if (m.instances.empty()) return out;
  const InstanceSet& s = *m.instances[0];
  for (const Instance& in : s.instances) {
    const auto& row = s.table->rows[in.row];
    out.push_back({in.position[0] + m.frame.origin[0], in.position[1] + m.frame.origin[1], in.position[2], std::get<std::int64_t>(row[4]),
                   std::get<std::string>(row[0]), std::get<double>(row[2])});
  }
  return out;
}

double ringsArea(const Rings& rings) {
  double a = 0;
  for (std::size_t k = 0; k < rings.size(); ++k) {
    double s = 0;
    const auto& r = rings[k];
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) s += r[j][0] * r[i][1] - r[i][0] * r[j][1];
    a += (k == 0 ? 1 : -1) * std::abs(s) / 2;
  }
  return a;
}

}  // namespace

TEST(Vegetation, CountsPerStandWithinFivePercentOfDensityTimesArea) {
  VegetationOptions o;
  o.clearance = 0;
  const Planting r = plant(o);
  const auto pts = placed(*r.model);
  std::map<std::int64_t, std::size_t> count;
  for (const auto& p : pts) ++count[p.fid];
  // scrub (no exclusion in it): 2000/ha x 0.4 ha; the holed forest: 350/ha x (190 x 45 - 30 x 20) m²
  EXPECT_NEAR(double(count[11]), 2000 * 0.4, 0.05 * 800) << count[11];
  EXPECT_NEAR(double(count[12]), 350 * ringsArea(scene().holed) / 1e4, 0.05 * 350 * ringsArea(scene().holed) / 1e4) << count[12];
  // the big forest: its free area (less the building, the road and the lake inside it)
  const double free = ringsArea(scene().forest) - 400 - 230 * 6 - 1600;
  EXPECT_NEAR(double(count[10]), 350 * free / 1e4, 0.05 * 350 * free / 1e4) << count[10];
  EXPECT_GT(r.stats.excluded, 0u);
  // the bow tie is repaired (a counted warning) and planted
  EXPECT_GT(count[13], 0u);
  bool repaired = false;
  for (const auto& d : r.diags.items()) repaired |= d.message.find("repaired") != std::string::npos;
  EXPECT_TRUE(repaired);
  std::cout << "stems per stand: forest " << count[10] << " (free area " << free << " m2), scrub " << count[11] << ", holed " << count[12]
            << ", bow tie " << count[13] << "; excluded " << r.stats.excluded << "\n";
}

TEST(Vegetation, NothingInBuildingsOnRoadsOrInWaterAndEveryStemOnTheTerrain) {
  const Planting r = plant(VegetationOptions{});
  const auto pts = placed(*r.model);
  ASSERT_GT(pts.size(), 1000u);
  const VegScene& s = scene();
  const Mesh* terrain = nullptr;
  for (const auto& m : r.model->meshes)
    if (m.role == MeshRole::Terrain) terrain = &m;
  ASSERT_NE(terrain, nullptr);
  double worst = 0;
  std::size_t inHole = 0;
  for (const auto& p : pts) {
    for (int k = -1; k < 8; ++k) {  // the centre and the 1 m clearance around it
      const double x = k < 0 ? p.x : p.x + 0.999 * std::cos(k * std::numbers::pi / 4), y = k < 0 ? p.y : p.y + 0.999 * std::sin(k * std::numbers::pi / 4);
      ASSERT_FALSE(inRings(s.building, x, y)) << p.x << " " << p.y;
      ASSERT_FALSE(inRings(s.road, x, y)) << p.x << " " << p.y;
      ASSERT_FALSE(inRings(s.lake, x, y)) << p.x << " " << p.y;
    }
    if (inRings({s.holed[1]}, p.x, p.y)) ++inHole;
    const double z = meshHeight(*terrain, p.x - r.model->frame.origin[0], p.y - r.model->frame.origin[1]);
    ASSERT_FALSE(std::isnan(z));
    worst = std::max(worst, std::abs(z - p.z));
  }
  EXPECT_EQ(inHole, 0u);
  EXPECT_LT(worst, 0.05);
  std::cout << pts.size() << " instances, largest distance to the terrain mesh " << worst << " m\n";
  // stems of one stand at least min_spacing apart; classes as the table says
  std::vector<const Placed*> scrub;
  for (const auto& p : pts)
    if (p.fid == 11) {
      scrub.push_back(&p);
      EXPECT_EQ(p.cls, "shrub");
      EXPECT_NEAR(p.height, 2.5, 2.5 * 0.2 + 1e-9);
    }
  double closest = 1e9;
  for (std::size_t i = 0; i < scrub.size(); ++i)
    for (std::size_t j = i + 1; j < scrub.size(); ++j) closest = std::min(closest, std::hypot(scrub[i]->x - scrub[j]->x, scrub[i]->y - scrub[j]->y));
  EXPECT_GE(closest, 1.0);
  std::set<std::string> forestClasses;
  for (const auto& p : pts)
    if (p.fid == 10) forestClasses.insert(p.cls);
  EXPECT_EQ(forestClasses, (std::set<std::string>{"broadleaf", "conifer"}));
}

TEST(Vegetation, SameSeedSameTreesAndSameBytes) {
  VegetationOptions o;
  o.seed = 7;
  const Planting a = plant(o), b = plant(o);
  o.seed = 8;
  const Planting c = plant(o);
  const auto pa = placed(*a.model), pb = placed(*b.model), pc = placed(*c.model);
  ASSERT_EQ(pa.size(), pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ASSERT_EQ(pa[i].x, pb[i].x);
    ASSERT_EQ(pa[i].y, pb[i].y);
    ASSERT_EQ(pa[i].height, pb[i].height);
  }
  ASSERT_FALSE(pc.empty());
  EXPECT_TRUE(pa.size() != pc.size() || pa[0].x != pc[0].x);
  const fs::path dir = test::scratchDir("vegetation_determinism");
  writeGltf(*a.model, dir / "a.glb");
  writeGltf(*b.model, dir / "b.glb");
  EXPECT_EQ(test::readFile(dir / "a.glb"), test::readFile(dir / "b.glb"));
}

TEST(Vegetation, GlbInstancesAreValidAndDecodeToThePlacedTrees) {
  const Planting r = plant(VegetationOptions{});
  const fs::path dir = test::scratchDir("vegetation_glb");
  for (const bool compress : {false, true}) {
    GltfOptions go;
    go.compress = compress;
    const fs::path file = dir / (compress ? "trees_z.glb" : "trees.glb");
    writeGltf(*r.model, file, go);
    const auto rep = test::validateGltf(file);
    EXPECT_EQ(rep.errors, 0) << rep.json.dump(1);
    std::cout << (compress ? "compressed: " : "") << "validator errors " << rep.errors << ", warnings " << rep.warnings << "\n";
    const test::Gltf g = test::readGltf(file);
    const json& used = g.json["extensionsUsed"];
    for (const char* e : {"EXT_mesh_gpu_instancing", "EXT_instance_features", "EXT_structural_metadata"})
      EXPECT_NE(std::find(used.begin(), used.end(), e), used.end()) << e;
    // every instance once, at its position (glTF axes), with its row's height in SCALE.y
    const InstanceSet& set = *r.model->instances[0];
    std::size_t total = 0;
    for (const auto& node : g.json["nodes"]) {
      if (!node.contains("extensions") || !node["extensions"].contains("EXT_mesh_gpu_instancing")) continue;
      const auto& at = node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"];
      const auto t = g.accessor(at["TRANSLATION"]), s = g.accessor(at["SCALE"]), fid = g.accessor(at["_FEATURE_ID_0"]);
      const auto q = g.accessor(at["ROTATION"]);
      // EXT_mesh_gpu_instancing: the types the specification allows (FLOAT here), one count for all
      const json& acc = g.json["accessors"];
      EXPECT_EQ(acc[at["TRANSLATION"].get<int>()]["type"], "VEC3");
      EXPECT_EQ(acc[at["SCALE"].get<int>()]["type"], "VEC3");
      EXPECT_EQ(acc[at["ROTATION"].get<int>()]["type"], "VEC4");
      EXPECT_EQ(acc[at["_FEATURE_ID_0"].get<int>()]["type"], "SCALAR");
      for (const char* a : {"TRANSLATION", "ROTATION", "SCALE", "_FEATURE_ID_0"}) {
        EXPECT_EQ(acc[at[a].get<int>()]["componentType"], 5126) << a;
        EXPECT_EQ(acc[at[a].get<int>()]["count"], acc[at["TRANSLATION"].get<int>()]["count"]) << a;
      }
      ASSERT_EQ(t.size(), fid.size() * 3);
      // the trees' own table through _FEATURE_ID_0 (the last set); with roads or buildings in the
      // file, the file's merged table first (_FEATURE_ID_1: export/gltf_feature_table.hpp)
      const json& sets = node["extensions"]["EXT_instance_features"]["featureIds"];
      EXPECT_EQ(sets.back()["attribute"], 0);
      if (sets.size() == 2) {
        EXPECT_EQ(sets[0]["attribute"], 1);
        EXPECT_EQ(g.json["extensions"]["EXT_structural_metadata"]["propertyTables"][sets[0]["propertyTable"].get<std::size_t>()]["class"], "feature");
        const auto merged = g.accessor(at["_FEATURE_ID_1"]);
        ASSERT_EQ(merged.size(), fid.size());
        for (std::size_t k = 1; k < fid.size(); ++k) EXPECT_EQ(merged[k] - fid[k], merged[0] - fid[0]);  // one base for the set
      }
      for (std::size_t k = 0; k < fid.size(); ++k) {
        const Instance& in = set.instances[static_cast<std::size_t>(fid[k])];
        EXPECT_NEAR(t[3 * k], in.position[0], 1e-3);
        EXPECT_NEAR(t[3 * k + 1], in.position[2], 1e-3);
        EXPECT_NEAR(t[3 * k + 2], -in.position[1], 1e-3);
        EXPECT_NEAR(s[3 * k + 1], std::get<double>(set.table->rows[in.row][2]), 1e-4);
        EXPECT_NEAR(q[4 * k] * q[4 * k] + q[4 * k + 1] * q[4 * k + 1] + q[4 * k + 2] * q[4 * k + 2] + q[4 * k + 3] * q[4 * k + 3], 1.0, 1e-5);
      }
      total += fid.size();
    }
    EXPECT_EQ(total, set.instances.size());
  }
}

TEST(Vegetation, AbsurdAndNegativeDensitiesAreCheckErrorsNamingTheKey) {
  const fs::path dir = test::scratchDir("vegetation_check");
  json d = {{"Sources", {{{"id", "S"}, {"type", "localAccess"}, {"path", "dem.tif"}, {"format", "GTiff"}, {"crs", "EPSG:32632"}},
                         {{"id", "V"}, {"type", "localAccess"}, {"path", "trees.gpkg"}, {"format", "GPKG"}, {"crs", "EPSG:32632"}}}},
            {"Populate", {{{"source", "S"}, {"id", "Dem"}}, {{"source", "V"}, {"id", "Trees"}}}},
            {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "Dem"}, {"id", "T"}},
                       {{"operation", "addVegetation"}, {"input", "T"}, {"id", "V1"},
                        {"args", {{"features", "Trees"}, {"min_spacing", 2.0},
                                  {"classes", {{"forest", {{"density", 2000}}}, {"scrub", {{"density", -5}}}, {"moor", {{"modle", "shrub"}}}}}}}}}},
            {"Outputs", {{{"format", "GLTF"}, {"data", {"V1"}}, {"file", "t.glb"}}}}};
  {
    std::ofstream(dir / "d.json") << d.dump(1);
  }
  App app;
  Diagnostics diags;
  (void)app.check(dir / "d.json", {}, diags, false);
  std::string all;
  for (const auto& item : diags.items())
    if (item.severity == Severity::Error) all += item.pointer + ": " + item.message + "\n";
  EXPECT_NE(all.find("/Build/1/args/classes/forest/density: class 'forest': density 2000 stems/ha is more than fit 2 m apart (at most 1250"),
            std::string::npos) << all;
  EXPECT_NE(all.find("/Build/1/args/classes/scrub/density: class 'scrub': density -5 stems/ha is negative"), std::string::npos) << all;
  EXPECT_NE(all.find("classes/moor/modle"), std::string::npos) << all;
  EXPECT_EQ(diags.errorCount(), 3u) << all;
  // build refuses the same table
  Args args(json{{"classes", {{"forest", {{"density", 2000}}}}}, {"min_spacing", 2.0}});
  EXPECT_THROW((void)vegetationOptionsFromArgs(args, "/Build/1/args", "V1"), Error);
}

TEST(Vegetation, DensityAttributeNegativeIsAWarningNamingTheKey) {
  FeatureSet fs = scene().stands;
  fs.fields.push_back({Field::Type::Real, "stems"});
  for (auto& f : fs.features) f.attributes.push_back(100.0);
  fs.features[1].attributes[1] = -3.0;
  fs.features[2].attributes[1] = 1e6;
  VegetationOptions o;
  o.densityAttribute = "stems";
  Diagnostics diags;
  VegetationStats st;
  const auto m = addVegetation(*scene().model, fs, {}, o, diags, "/Build/2", "Trees", &st);
  std::string all;
  for (const auto& item : diags.items()) all += item.message + "\n";
  EXPECT_NE(all.find("density_attribute 'stems' is -3 stems/ha, negative: skipped"), std::string::npos) << all;
  EXPECT_NE(all.find("density_attribute 'stems' is 1000000"), std::string::npos) << all;
  std::map<std::int64_t, std::size_t> count;
  for (const auto& p : placed(*m)) ++count[p.fid];
  EXPECT_EQ(count[11], 0u);
  EXPECT_NEAR(double(count[12]), 5000 * ringsArea(scene().holed) / 1e4, 0.05 * 5000 * ringsArea(scene().holed) / 1e4);  // capped at 5000/ha
}

// Taunton: the register's trees on the 1 m DTM with the OSM buildings and roads, end to end.
TEST(VegetationE2E, TauntonTreesOnTheDtm) {
  TG_REQUIRE_SHARED(data, "taunton/trees.shp");
  const fs::path out = test::scratchDir("vegetation_taunton");
  App app;
  Diagnostics diags;
  const auto report = app.build(test::sourceDir() / "examples" / "trees_taunton.json", out, {{"data", data.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  const auto rep = test::validateGltf(report.outputs[0].file);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump(1);
  const test::Gltf g = test::readGltf(report.outputs[0].file);
  std::size_t instances = 0;
  for (const auto& node : g.json["nodes"])
    if (node.contains("extensions") && node["extensions"].contains("EXT_mesh_gpu_instancing"))
      instances += g.json["accessors"][node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"].get<int>()]["count"].get<std::size_t>();
  // every tree on the terrain mesh of the GLB (mesh 0, glTF axes: x east, y up, z = -north) within 5 cm
  const auto pos = g.positions(0, 0), idx = g.indices(0, 0);
  Mesh terrain;
  for (std::size_t v = 0; v + 2 < pos.size(); v += 3) terrain.positions.insert(terrain.positions.end(), {float(pos[v]), float(-pos[v + 2]), float(pos[v + 1])});
  for (double i : idx) terrain.indices.push_back(static_cast<std::uint32_t>(i));
  double worst = 0;
  for (const auto& node : g.json["nodes"]) {
    if (!node.contains("extensions") || !node["extensions"].contains("EXT_mesh_gpu_instancing")) continue;
    const auto t = g.accessor(node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"]);
    for (std::size_t k = 0; k + 2 < t.size(); k += 3) {
      const double z = meshHeight(terrain, t[k], -t[k + 2]);
      ASSERT_FALSE(std::isnan(z));
      worst = std::max(worst, std::abs(z - t[k + 1]));
    }
  }
  EXPECT_LT(worst, 0.05);
  std::cout << "taunton: " << instances << " trees, validator errors " << rep.errors << ", largest distance to the terrain " << worst << " m\n";
  EXPECT_GE(instances, 30u);
  EXPECT_LE(instances, 52u);
}

namespace {

std::size_t greenPixels(const fs::path& png) {
  int w = 0, h = 0;
  const auto px = test::pixelsOf(png, w, h);
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < px.size(); i += 3)
    if (px[i + 1] > px[i] + 15 && px[i + 1] > px[i + 2] + 15) ++n;
  return n;
}

}  // namespace

// 3D Tiles: the trees in the leaves (fine models) and the level above (coarse), none higher; the
// tileset valid against the 3D Tiles 1.1 schemas, tiles validator-clean; CesiumJS draws them (green
// pixels of the GLB with trees against the same scene without; the tileset's CesiumJS run, 607
// green pixels against the GLB's 601, is left out for time).
TEST(VegetationE2E, TauntonTilesHoldTheTreesAtTheirLevelsAndCesiumDrawsThem) {
  TG_REQUIRE_SHARED(data, "taunton/trees.shp");
  const fs::path dir = test::scratchDir("vegetation_taunton_tiles");
  json d = json::parse(test::readFile(test::sourceDir() / "examples" / "trees_taunton.json"));
  d["Outputs"] = json::array({{{"format", "GLTF"}, {"data", {"TerrainWithRoads"}}, {"file", "bare.glb"}},
                              {{"format", "GLTF"}, {"data", {"TerrainWithTrees"}}, {"file", "trees.glb"}},
                              {{"format", "3DTILES"}, {"data", {"TerrainWithTrees"}}, {"file", "tiles/tileset.json"},
                               {"constraints", {{"tile_size", 128}, {"max_error", 0.5}}}}});
  {
    std::ofstream(dir / "d.json") << d.dump(1);
  }
  App app;
  Diagnostics diags;
  const auto report = app.build(dir / "d.json", dir / "out", {{"data", data.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 3u);
  std::map<int, std::size_t> perLevel;   // level -> instances drawn
  std::map<int, std::size_t> maxTris;    // level -> largest triangle count of an instanced prototype mesh
  fs::path leafWithTrees;
  int D = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "out" / "tiles")) {
    if (e.path().extension() != ".glb") continue;
    const test::Gltf g = test::readGltf(e.path());
    const int level = g.json["asset"]["extras"]["tile"]["level"];
    D = std::max(D, level);
    for (const auto& node : g.json["nodes"]) {
      if (!node.contains("extensions") || !node["extensions"].contains("EXT_mesh_gpu_instancing")) continue;
      const int acc = node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"];
      perLevel[level] += g.json["accessors"][acc]["count"].get<std::size_t>();
      std::size_t tris = 0;
      for (const auto& p : g.json["meshes"][node["mesh"].get<int>()]["primitives"]) tris += g.json["accessors"][p["indices"].get<int>()]["count"].get<std::size_t>() / 3;
      maxTris[level] = std::max(maxTris[level], tris);
      leafWithTrees = e.path();
    }
  }
  ASSERT_GE(D, 2);
  EXPECT_EQ(perLevel[D], 44u);
  EXPECT_EQ(perLevel[D - 1], 44u);
  for (int l = 0; l < D - 1; ++l) EXPECT_EQ(perLevel[l], 0u) << "level " << l;
  EXPECT_GE(maxTris[D], 100u);  // fine models at the leaves
  EXPECT_LE(maxTris[D - 1], 8u);  // coarse ones above
  std::cout << "tiles: " << D + 1 << " levels, " << perLevel[D] << " trees in the leaves (" << maxTris[D] << " triangles a model), "
            << perLevel[D - 1] << " at level " << D - 1 << " (" << maxTris[D - 1] << ")\n";
  ASSERT_FALSE(leafWithTrees.empty());
  const auto rep = test::validateGltf(leafWithTrees);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump(1);
  if (const auto schemas = test::sharedData("../schemas/3d-tiles-1.1"); schemas && fs::exists(*schemas / "tileset.schema.json")) {
    std::string out;
    const int rc = test::run({"python3", (test::sourceDir() / "tools/validate-tileset.py").string(), schemas->string(),
                              (dir / "out" / "tiles" / "tileset.json").string()}, &out);
    ASSERT_TRUE(rc == 0 || rc == 1) << out.substr(0, 2000);
    EXPECT_TRUE(json::parse(out)[0]["errors"].empty()) << out.substr(0, 2000);
  }
  TG_REQUIRE_CESIUM();
  std::map<std::string, std::size_t> green;
  for (const char* name : {"bare", "trees"}) {
    test::CesiumCheckOptions o;
    o.screenshot = dir / (std::string(name) + ".png");
    o.backdrop = false;
    const auto r = test::cesiumCheck(dir / "out" / (std::string(name) + ".glb"), o);
    ASSERT_TRUE(r.ran) << r.output;
    EXPECT_TRUE(r.report["ok"]) << r.output;
    EXPECT_TRUE(r.report["pageErrors"].empty()) << r.output;
    green[name] = greenPixels(o.screenshot);
  }
  std::cout << "CesiumJS green pixels: without trees " << green["bare"] << ", with " << green["trees"] << "\n";
  EXPECT_GT(green["trees"], green["bare"] + 100);
}

// The examples are valid descriptions (`check` without probing the sources).
TEST(VegetationExamples, Check) {
  App app;
  for (const char* ex : {"trees_taunton.json", "forests_balzers.json", "landscape_balzers.json"}) {
    Diagnostics diags;
    (void)app.check(test::sourceDir() / "examples" / ex, {}, diags, false);
    std::string all;
    for (const auto& item : diags.items()) all += item.pointer + ": " + item.message + "\n";
    EXPECT_FALSE(diags.hasErrors()) << ex << "\n" << all;
  }
}

// The node cache keeps the instances (data/codec.cpp): a model decodes to the same trees.
TEST(Vegetation, CacheCodecKeepsTheInstances) {
  const Planting r = plant(VegetationOptions{});
  std::string bytes;
  encodeValue(DataValue(std::shared_ptr<const Model>(r.model)), bytes);
  const DataValue back = decodeValue(bytes.data(), bytes.size());
  const auto m = std::get<std::shared_ptr<const Model>>(back);
  ASSERT_EQ(m->instances.size(), 1u);
  const InstanceSet& a = *r.model->instances[0];
  const InstanceSet& b = *m->instances[0];
  ASSERT_EQ(a.instances.size(), b.instances.size());
  ASSERT_EQ(b.prototypes.size(), 3u);
  EXPECT_EQ(b.prototypes[1].fine[1].mesh.indices, a.prototypes[1].fine[1].mesh.indices);
  EXPECT_EQ(b.prototypes[1].fine[1].color, a.prototypes[1].fine[1].color);
  for (std::size_t i = 0; i < a.instances.size(); ++i) {
    ASSERT_EQ(a.instances[i].position, b.instances[i].position);
    ASSERT_EQ(a.instances[i].row, b.instances[i].row);
  }
  EXPECT_EQ(b.table->rows, a.table->rows);
  std::string again;
  encodeValue(back, again);
  EXPECT_EQ(again, bytes);
}

// Formats without instancing draw the trees as geometry: every copy is its prototype turned by
// the instance's yaw, scaled and moved to its position (checked through rotation-invariant radii
// and the turn angle of each copied vertex, not by the same formula), with its row as feature id.
TEST(Vegetation, ExpandedInstancesAreTheirPrototypesPlaced) {
  const Planting r = plant(VegetationOptions{});
  const InstanceSet& set = *r.model->instances[0];
  ASSERT_GT(set.instances.size(), 1000u);
  for (const InstanceDetail detail : {InstanceDetail::Coarse, InstanceDetail::Fine}) {
    const std::vector<Mesh> meshes = expandInstances(set, detail);
    std::map<std::string, const Mesh*> byName;
    for (const Mesh& m : meshes) {
      EXPECT_EQ(m.role, MeshRole::Vegetation);
      EXPECT_EQ(m.featureIds.size(), m.vertexCount());
      EXPECT_EQ(m.normals.size(), m.positions.size());
      byName[m.name] = &m;
    }
    std::map<std::uint32_t, std::size_t> cursor;  // prototype -> next vertex in its mesh
    double worstRadius = 0, worstTurn = 0, worstNormal = 0;
    std::size_t turnsChecked = 0;
    for (std::size_t k = 0; k < set.instances.size(); ++k) {
      const Instance& in = set.instances[k];
      const InstancePrototype& proto = set.prototypes[in.prototype];
      const Mesh* m = byName.at(set.name + "_" + proto.name);
      std::size_t& v = cursor[in.prototype];
      for (const InstancePart& part : partsAt(proto, detail))
        for (std::size_t j = 0; j < part.mesh.vertexCount(); ++j, ++v) {
          ASSERT_LT(v, m->vertexCount());
          const double px = part.mesh.positions[3 * j] * in.scale[0], py = part.mesh.positions[3 * j + 1] * in.scale[1];
          const double qx = m->positions[3 * v] - in.position[0], qy = m->positions[3 * v + 1] - in.position[1];
          worstRadius = std::max({worstRadius, std::abs(std::hypot(px, py) - std::hypot(qx, qy)),
                                  std::abs(m->positions[3 * v + 2] - (in.position[2] + part.mesh.positions[3 * j + 2] * in.scale[2]))});
          if (std::hypot(px, py) > 0.5) {
            double turn = std::atan2(qy, qx) - std::atan2(py, px) - in.yaw;
            turn = std::remainder(turn, 2 * std::numbers::pi);
            worstTurn = std::max(worstTurn, std::abs(turn));
            ++turnsChecked;
          }
          worstNormal = std::max(worstNormal, std::abs(std::hypot(m->normals[3 * v], m->normals[3 * v + 1], m->normals[3 * v + 2]) - 1.0));
          EXPECT_EQ(m->featureIds[v], in.row);
        }
    }
    for (const auto& [proto, used] : cursor) EXPECT_EQ(used, byName.at(set.name + "_" + set.prototypes[proto].name)->vertexCount());
    EXPECT_LT(worstRadius, 2e-3);  // float positions ~150 m from the origin
    EXPECT_GT(turnsChecked, 1000u);
    EXPECT_LT(worstTurn, 1e-3);
    EXPECT_LT(worstNormal, 1e-5);
  }
}

// The Taunton trees written as OBJ and COLLADA: the trees are there as geometry (the coarse models
// by default: the vegetation group holds every tree's 8 triangles), and "none" leaves them out.
TEST(VegetationE2E, TauntonTreesAsGeometryInObjAndCollada) {
  TG_REQUIRE_SHARED(data, "taunton/trees.shp");
  const fs::path out = test::scratchDir("vegetation_obj");
  json d = json::parse(std::ifstream(test::sourceDir() / "examples" / "trees_taunton.json"));
  d["Outputs"] = json::array({{{"format", "OBJ"}, {"data", {"TerrainWithTrees"}}, {"file", "trees.obj"}},
                              {{"format", "OBJ"}, {"data", {"TerrainWithTrees"}}, {"file", "bare.obj"}, {"constraints", {{"instances", "none"}}}},
                              {{"format", "COLLADA"}, {"data", {"TerrainWithTrees"}}, {"file", "trees.dae"}},
                              {{"format", "GLTF"}, {"data", {"TerrainWithTrees"}}, {"file", "trees.glb"}}});
  std::ofstream(out / "trees.json") << d.dump(1);
  App app;
  Diagnostics diags;
  const auto report = app.build(out / "trees.json", out / "out", {{"data", data.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 4u) << diags.format();
  // instances in the GLB
  const test::Gltf g = test::readGltf(out / "out" / "trees.glb");
  std::size_t instances = 0;
  for (const auto& node : g.json["nodes"])
    if (node.contains("extensions") && node["extensions"].contains("EXT_mesh_gpu_instancing"))
      instances += g.json["accessors"][node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"].get<int>()]["count"].get<std::size_t>();
  ASSERT_GE(instances, 30u);
  // faces per OBJ group
  auto facesPerGroup = [](const fs::path& f) {
    std::map<std::string, std::size_t> n;
    std::ifstream in(f);
    std::string line, group;
    while (std::getline(in, line)) {
      if (line.rfind("g ", 0) == 0) group = line.substr(2);
      if (line.rfind("f ", 0) == 0) ++n[group];
    }
    return n;
  };
  const auto withTrees = facesPerGroup(out / "out" / "trees.obj");
  const auto bare = facesPerGroup(out / "out" / "bare.obj");
  std::size_t treeFaces = 0;
  for (const auto& [name, n] : withTrees)
    if (!bare.count(name)) treeFaces += n;
  EXPECT_EQ(treeFaces, 8 * instances);  // the coarse models: 8 triangles each
  EXPECT_GT(withTrees.size(), bare.size());
  // COLLADA: as many triangles as the OBJ with trees
  std::size_t objFaces = 0;
  for (const auto& [name, n] : withTrees) objFaces += n;
  EXPECT_EQ(report.outputs[2].triangles, objFaces);
  EXPECT_NE(report.outputs[0].note.find("drawn as geometry"), std::string::npos) << report.outputs[0].note;
}
