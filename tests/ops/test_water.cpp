// addWaterToMesh end to end on a small synthetic slope (200 x 160 m, 1 m cells): a lake on the
// hillside, a river digitised downstream (west, downhill) crossing a road, and a stream digitised
// uphill. Properties checked on the written GLB (and the 3D Tiles of the same model):
//   the lake's surface is flat within 1 cm; the river's surface never rises downstream (ordered
//   by the projection of its vertices on its centreline, 1 mm for float rounding);
//   the terrain is at or below the water (1 cm) at every vertex, edge midpoint and centroid of
//   every water triangle; at every shore vertex (a vertex on a boundary edge of the water mesh)
//   the terrain is within 1 cm of the water: no gap;
//   no road vertex lies under a water triangle (roads are not flooded);
//   the uphill stream is a warning naming it; the Khronos validator reports no error; the leaf
//   tiles together hold every water triangle of the GLB.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "cli/app.hpp"
#include "core/diagnostics.hpp"
#include "io/writers.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

constexpr double kX0 = 500000, kY0 = 5200000;  // south-west corner, EPSG:32632
constexpr int kW = 200, kH = 160;

double groundAt(double x, double y) {  // local metres from the south-west corner
  return 100.0 + 0.05 * x + 0.02 * y + 0.6 * std::sin(x / 7.0) * std::cos(y / 9.0);
}

struct V3 { double e, n, u; };
struct MeshData {
  std::vector<V3> v;
  std::vector<std::uint32_t> idx;
  std::vector<std::uint32_t> fid;
};

// The GLB's meshes by node name, in metres east and north of (x0, y0) and absolute height.
std::map<std::string, MeshData> readMeshes(const fs::path& file, double x0 = kX0, double y0 = kY0) {
  const test::Gltf g = test::readGltf(file);
  const auto& ex = g.json.at("asset").at("extras");
  const double ox = ex.at("origin")[0], oy = ex.at("origin")[1], oz = ex.at("origin")[2];
  std::map<std::string, MeshData> out;
  for (const auto& node : g.json.at("nodes")) {
    if (!node.contains("mesh")) continue;
    const int m = node.at("mesh");
    const auto pos = g.positions(m);
    const auto idx = g.indices(m);
    auto& md = out[node.value("name", std::string())];
    for (std::size_t i = 0; i + 2 < pos.size(); i += 3) md.v.push_back({pos[i] + ox - x0, -pos[i + 2] + oy - y0, pos[i + 1] + oz});
    for (double x : idx) md.idx.push_back(std::uint32_t(x));
    const auto& attrs = g.json.at("meshes")[std::size_t(m)].at("primitives")[0].at("attributes");
    if (attrs.contains("_FEATURE_ID_0"))
      for (double f : g.accessor(attrs.at("_FEATURE_ID_0").get<int>())) md.fid.push_back(std::uint32_t(f));
  }
  return out;
}

// z of a mesh at (e, n) by brute-force point-in-triangle over a bucket grid; NaN outside.
class Surface {
 public:
  explicit Surface(const MeshData& m) : m_(m) {
    buckets_.resize(std::size_t(kW / 4 + 2) * std::size_t(kH / 4 + 2));
    for (std::uint32_t t = 0; t + 2 < m.idx.size(); t += 3) {
      const V3 &a = m.v[m.idx[t]], &b = m.v[m.idx[t + 1]], &c = m.v[m.idx[t + 2]];
      for (int j = bj(std::min({a.n, b.n, c.n})); j <= bj(std::max({a.n, b.n, c.n})); ++j)
        for (int i = bi(std::min({a.e, b.e, c.e})); i <= bi(std::max({a.e, b.e, c.e})); ++i)
          buckets_[std::size_t(j) * std::size_t(kW / 4 + 2) + std::size_t(i)].push_back(t);
    }
  }
  [[nodiscard]] double at(double e, double n, double tol = 1e-7) const {
    for (std::uint32_t t : buckets_[std::size_t(bj(n)) * std::size_t(kW / 4 + 2) + std::size_t(bi(e))]) {
      const V3 &a = m_.v[m_.idx[t]], &b = m_.v[m_.idx[t + 1]], &c = m_.v[m_.idx[t + 2]];
      const double det = (b.e - a.e) * (c.n - a.n) - (c.e - a.e) * (b.n - a.n);
      if (std::fabs(det) < 1e-12) continue;
      const double l1 = ((e - a.e) * (c.n - a.n) - (c.e - a.e) * (n - a.n)) / det;
      const double l2 = ((b.e - a.e) * (n - a.n) - (e - a.e) * (b.n - a.n)) / det;
      if (l1 >= -tol && l2 >= -tol && l1 + l2 <= 1 + tol) return a.u + l1 * (b.u - a.u) + l2 * (c.u - a.u);
    }
    return std::nan("");
  }

 private:
  [[nodiscard]] static int bi(double e) { return std::clamp(int(e / 4) + 1, 0, kW / 4 + 1); }
  [[nodiscard]] static int bj(double n) { return std::clamp(int(n / 4) + 1, 0, kH / 4 + 1); }
  const MeshData& m_;
  std::vector<std::vector<std::uint32_t>> buckets_;
};

using Line = std::vector<std::array<double, 2>>;
const Line kRiver = {{195, 82}, {150, 78}, {100, 84}, {50, 76}, {5, 80}};  // downstream = west = downhill
const Line kUphill = {{20, 25}, {100, 28}, {180, 24}};                     // digitised uphill (east)
const Line kRoad = {{100, 0}, {100, 160}};

double arcOf(const Line& l, double x, double y) {
  double best = 1e300, s = 0, at = 0;
  for (std::size_t k = 0; k + 1 < l.size(); ++k) {
    const double dx = l[k + 1][0] - l[k][0], dy = l[k + 1][1] - l[k][1], L = std::hypot(dx, dy);
    const double t = std::clamp(((x - l[k][0]) * dx + (y - l[k][1]) * dy) / (L * L), 0.0, 1.0);
    const double d = std::hypot(x - l[k][0] - t * dx, y - l[k][1] - t * dy);
    if (d < best) best = d, at = s + t * L;
    s += L;
  }
  return at;
}

Feature lineFeature(std::int64_t fid, const Line& l, std::vector<AttributeValue> attrs) {
  Feature f;
  f.fid = fid;
  f.geometry.type = Geometry::Type::Line;
  f.geometry.lines.emplace_back();
  for (const auto& p : l) f.geometry.lines.back().push_back({kX0 + p[0], kY0 + p[1]});
  f.attributes = std::move(attrs);
  return f;
}

struct Inputs {
  fs::path dir;
};

const Inputs& inputs() {
  static const Inputs in = [] {
    Inputs r;
    r.dir = test::scratchDir("water");
    ElevationRaster dem;
    dem.grid = {kW, kH, kX0, kY0 + kH, 1.0, -1.0};
    dem.crs = Crs::fromUser("EPSG:32632");
    dem.z.resize(dem.grid.cells());
    for (int row = 0; row < kH; ++row)
      for (int c = 0; c < kW; ++c) dem.z[std::size_t(row) * kW + std::size_t(c)] = float(groundAt(c + 0.5, kH - row - 0.5));
    writeElevationGeoTiff(dem, r.dir / "dem.tif");

    FeatureSet water;
    water.layer = "water";
    water.crs = dem.crs;
    water.fields = {{Field::Type::String, "name"}, {Field::Type::String, "waterway"}, {Field::Type::String, "natural"}};
    Feature lake;
    lake.fid = 1;
    lake.geometry.type = Geometry::Type::Polygon;
    lake.geometry.polygons.emplace_back();
    lake.geometry.polygons[0].rings.emplace_back();
    for (int k = 0; k < 10; ++k) {
      const double a = 2 * M_PI * k / 10;
      lake.geometry.polygons[0].rings[0].push_back({kX0 + 55 + 18 * std::cos(a), kY0 + 128 + 14 * std::sin(a)});
    }
    lake.attributes = {std::string("Hill Pond"), AttributeValue(), std::string("water")};
    water.features.push_back(lake);
    water.features.push_back(lineFeature(2, kRiver, {std::string("Test River"), std::string("river"), AttributeValue()}));
    water.features.push_back(lineFeature(3, kUphill, {std::string("Uphill Brook"), std::string("stream"), AttributeValue()}));
    writeFeatures(water, r.dir / "water.geojson");

    FeatureSet roads;
    roads.layer = "roads";
    roads.crs = dem.crs;
    roads.fields = {{Field::Type::String, "highway"}};
    roads.features.push_back(lineFeature(10, kRoad, {std::string("residential")}));
    writeFeatures(roads, r.dir / "roads.geojson");
    return r;
  }();
  return in;
}

fs::path writeDescription(const fs::path& out, const json& meshArgs, bool tiles) {
  const Inputs& in = inputs();
  json outputs = json::array({{{"format", "GLTF"}, {"data", {"Water"}}, {"file", "water.glb"}}});
  if (tiles) outputs.push_back({{"format", "3DTILES"}, {"data", {"Water"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"compress", false}}}});
  json d;
  d["Sources"] = json::array({{{"id", "Dem"}, {"type", "localAccess"}, {"path", (in.dir / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:32632"}},
                              {{"id", "W"}, {"type", "localAccess"}, {"path", (in.dir / "water.geojson").string()}, {"format", "GeoJSON"}, {"crs", "EPSG:32632"}},
                              {{"id", "R"}, {"type", "localAccess"}, {"path", (in.dir / "roads.geojson").string()}, {"format", "GeoJSON"}, {"crs", "EPSG:32632"}}});
  d["Populate"] = json::array({{{"source", "Dem"}, {"id", "Height"}}, {{"source", "W"}, {"id", "WaterFeatures"}}, {{"source", "R"}, {"id", "Roads"}}});
  json water = {{"operation", "addWaterToMesh"}, {"id", "Water"}, {"args", {{"features", "WaterFeatures"}}}};
  json conform = {{"operation", "conformTerrainToRoads"}, {"id", "Conformed"}, {"args", {{"ditch_depth", 0}}}};
  conform["then"] = json::array({water});
  json roads = {{"operation", "addRoadsToMesh"}, {"id", "WithRoads"}, {"args", {{"features", "Roads"}}}};
  roads["then"] = json::array({conform});
  json mesh = {{"operation", "HeightMapToMesh"}, {"input", "Height"}, {"id", "Terrain"}, {"args", meshArgs}};
  mesh["then"] = json::array({roads});
  d["Build"] = json::array({mesh});
  d["Outputs"] = outputs;
  fs::create_directories(out);
  std::ofstream(out / "water.json") << d.dump(2);
  return out / "water.json";
}

struct Measured {
  double lakeSpread = 0, riverRise = 0, aboveWater = -1e300, shoreGap = 0;
  std::size_t lakeVertices = 0, riverVertices = 0, samples = 0, shoreVertices = 0, floodedRoadVertices = 0, roadVertices = 0;
};

Measured measure(const std::map<std::string, MeshData>& meshes) {
  Measured m;
  const MeshData& terrain = meshes.at("Water");
  const MeshData& water = meshes.at("Water_water");
  const MeshData& road = meshes.at("WithRoads");
  const Surface ts(terrain), ws(water);
  // lake (row 0): flat; river (row 1): never rising downstream
  double lo = 1e300, hi = -1e300;
  std::vector<std::pair<double, double>> river;
  for (std::size_t v = 0; v < water.v.size(); ++v) {
    if (water.fid[v] == 0) lo = std::min(lo, water.v[v].u), hi = std::max(hi, water.v[v].u), ++m.lakeVertices;
    if (water.fid[v] == 1) river.emplace_back(arcOf(kRiver, water.v[v].e, water.v[v].n), water.v[v].u);
  }
  m.lakeSpread = hi - lo;
  std::sort(river.begin(), river.end());
  double lowest = 1e300;
  for (const auto& [s, z] : river) {
    m.riverRise = std::max(m.riverRise, z - lowest);
    lowest = std::min(lowest, z);
  }
  m.riverVertices = river.size();
  // terrain under the water
  const auto sample = [&](double e, double n, double wz) {
    const double t = ts.at(e, n);
    if (std::isnan(t)) return;
    m.aboveWater = std::max(m.aboveWater, t - wz);
    ++m.samples;
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (std::size_t t = 0; t + 2 < water.idx.size(); t += 3) {
    const V3 &a = water.v[water.idx[t]], &b = water.v[water.idx[t + 1]], &c = water.v[water.idx[t + 2]];
    for (const V3* p : {&a, &b, &c}) sample(p->e, p->n, p->u);
    sample((a.e + b.e + c.e) / 3, (a.n + b.n + c.n) / 3, (a.u + b.u + c.u) / 3);
    for (auto [p, q] : {std::pair{&a, &b}, std::pair{&b, &c}, std::pair{&c, &a}}) sample((p->e + q->e) / 2, (p->n + q->n) / 2, (p->u + q->u) / 2);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = water.idx[t + std::size_t(k)], j = water.idx[t + std::size_t((k + 1) % 3)];
      ++edges[{std::min(i, j), std::max(i, j)}];
    }
  }
  std::set<std::uint32_t> shore;
  for (const auto& [e, uses] : edges)
    if (uses == 1) shore.insert(e.first), shore.insert(e.second);
  for (std::uint32_t v : shore) {
    const double t = ts.at(water.v[v].e, water.v[v].n);
    if (std::isnan(t)) continue;
    m.shoreGap = std::max(m.shoreGap, water.v[v].u - t);  // water above the terrain at its edge
    ++m.shoreVertices;
  }
  for (const V3& p : road.v) {
    ++m.roadVertices;
    const double w = ws.at(p.e, p.n, 1e-9);
    if (!std::isnan(w)) ++m.floodedRoadVertices;
  }
  return m;
}

}  // namespace

class WaterE2E : public ::testing::TestWithParam<std::string> {};

TEST_P(WaterE2E, LakeFlatRiverDownhillNoGapRoadsDry) {
  const json meshArgs = GetParam() == "grid" ? json{{"mode", "grid"}} : json{{"mode", "adaptive"}, {"max_error", 0.3}};
  const fs::path out = inputs().dir / ("out_" + GetParam());
  const bool tiles = GetParam() == "adaptive";
  App app;
  Diagnostics diags;
  const auto report = app.build(writeDescription(out, meshArgs, tiles), out, {}, diags);
  ASSERT_EQ(report.outputs.size(), tiles ? 2u : 1u);
  // the uphill stream is named in a warning, the river is not
  std::size_t uphill = 0;
  for (const auto& d : diags.items())
    if (d.message.find("uphill") != std::string::npos) {
      EXPECT_NE(d.message.find("Uphill Brook"), std::string::npos) << d.message;
      EXPECT_EQ(d.message.find("Test River"), std::string::npos) << d.message;
      ++uphill;
    }
  EXPECT_EQ(uphill, 1u);

  const auto meshes = readMeshes(out / "water.glb");
  ASSERT_TRUE(meshes.count("Water_water"));
  const Measured m = measure(meshes);
  std::printf("[%s] lake: %zu vertices, spread %.4f m; river: %zu vertices, max rise %.5f m; terrain above water %.4f m (%zu samples); "
              "shore: %zu vertices, max gap %.4f m; road vertices under water %zu of %zu\n",
              GetParam().c_str(), m.lakeVertices, m.lakeSpread, m.riverVertices, m.riverRise, m.aboveWater, m.samples, m.shoreVertices,
              m.shoreGap, m.floodedRoadVertices, m.roadVertices);
  EXPECT_GT(m.lakeVertices, 500u);
  EXPECT_LE(m.lakeSpread, 0.01);
  EXPECT_GT(m.riverVertices, 1000u);
  EXPECT_LE(m.riverRise, 0.001);
  EXPECT_GT(m.samples, 10000u);
  EXPECT_LE(m.aboveWater, 0.01);
  EXPECT_GT(m.shoreVertices, 200u);
  EXPECT_LE(m.shoreGap, 0.01);
  EXPECT_GT(m.roadVertices, 100u);
  EXPECT_EQ(m.floodedRoadVertices, 0u);
  // the lake was carved: its surface is below the original ground somewhere (the hillside) and the bed 1 m below it
  const Surface ts(meshes.at("Water"));
  const MeshData& water = meshes.at("Water_water");
  double deepest = 0;
  for (std::size_t v = 0; v < water.v.size(); ++v)
    if (water.fid[v] == 0) deepest = std::max(deepest, water.v[v].u - ts.at(water.v[v].e, water.v[v].n));
  EXPECT_NEAR(deepest, 1.0, 0.02);

  const auto rep = test::validateGltf(out / "water.glb");
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
  // the metadata: name and class per water (EXT_structural_metadata), the opaque water material
  const test::Gltf g = test::readGltf(out / "water.glb");
  const auto& schema = g.json.at("extensions").at("EXT_structural_metadata").at("schema");
  ASSERT_TRUE(schema.at("classes").contains("water")) << schema.dump();
  const auto& props = schema.at("classes").at("water").at("properties");
  for (const char* p : {"name", "class", "kind", "level_m", "width_m", "depth_m"}) EXPECT_TRUE(props.contains(p)) << p;
  bool material = false;
  for (const auto& mat : g.json.at("materials"))
    if (mat.value("name", "") == "water") material = mat.value("alphaMode", "OPAQUE") == "OPAQUE";
  EXPECT_TRUE(material);
  if (tiles) {
    std::size_t tiled = 0;
    for (const auto& leaf : test::readLeafContents(out / "tiles" / "tileset.json"))
      for (const auto& [name, mesh] : leaf.meshes)
        if (name.find("water") != std::string::npos) tiled += mesh.idx.size() / 3;
    EXPECT_EQ(tiled, water.idx.size() / 3);
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, WaterE2E, ::testing::Values("grid", "adaptive"));

// A model without a terrain recipe is refused with the operation's name.
TEST(Water, NeedsATerrain) {
  const Inputs& in = inputs();
  const fs::path out = in.dir / "bad";
  fs::create_directories(out);
  json d;
  d["Sources"] = json::array({{{"id", "W"}, {"type", "localAccess"}, {"path", (in.dir / "water.geojson").string()}, {"format", "GeoJSON"}, {"crs", "EPSG:32632"}}});
  d["Populate"] = json::array({{{"source", "W"}, {"id", "WaterFeatures"}}});
  d["Build"] = json::array({{{"operation", "addWaterToMesh"}, {"input", "WaterFeatures"}, {"id", "Water"}, {"args", {{"features", "WaterFeatures"}}}}});
  d["Outputs"] = json::array({{{"format", "GLTF"}, {"data", {"Water"}}, {"file", "w.glb"}}});
  std::ofstream(out / "bad.json") << d.dump(2);
  App app;
  Diagnostics diags;
  bool refused = false;
  try {
    (void)app.build(out / "bad.json", out, {}, diags);
  } catch (const Error& e) {
    refused = std::string(e.what()).find("addWaterToMesh") != std::string::npos || diags.hasErrors();
  }
  EXPECT_TRUE(refused || diags.hasErrors()) << diags.format();
}

// The shipped example is a valid description.
TEST(Water, ExampleChecks) {
  App app;
  Diagnostics diags;
  (void)app.check(test::sourceDir() / "examples" / "water_balzers.json", {}, diags, false);
  EXPECT_FALSE(diags.hasErrors()) << diags.format();
}

// The Liechtenstein OSM water (the Saegaweier, ponds and streams near Triesen) on a 600 m
// synthetic terrain placed there: the terrain is under the water and meets its shore (1 cm), the
// GLB is validator-clean.
TEST(Water, LiechtensteinCrop) {
  TG_REQUIRE_SHARED(pbf, "balzers_osm/liechtenstein-2013-08-03.osm.pbf");
  const fs::path dir = test::scratchDir("water_balzers");
  std::string log;
  ASSERT_EQ(test::run({test::theatergenExe().string(), "synth", (dir / "region").string(), "--size", "600", "--crs", "EPSG:32632", "--x0",
                       "539300", "--y0", "5214600", "--las-density", "0"},
                      &log),
            0)
      << log;
  const json bbox = {539300, 5214600, 539900, 5215200};
  json d;
  d["Sources"] = json::array({{{"id", "Dem"}, {"type", "localAccess"}, {"path", (dir / "region" / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:32632"}},
                              {{"id", "Osm"}, {"type", "localAccess"}, {"path", pbf.string()}, {"format", "OSM"}, {"crs", "EPSG:4326"}}});
  d["Populate"] = json::array({{{"source", "Dem"}, {"id", "Height"}},
                               {{"source", "Osm"}, {"id", "Areas"}, {"crs", "EPSG:32632"}, {"bbox", bbox}, {"args", {{"layer", "multipolygons"}, {"where", "\"natural\" = 'water'"}}}},
                               {{"source", "Osm"}, {"id", "Lines"}, {"crs", "EPSG:32632"}, {"bbox", bbox}, {"args", {{"layer", "lines"}, {"where", "waterway IS NOT NULL"}}}}});
  json water = {{"operation", "addWaterToMesh"}, {"id", "Water"}, {"args", {{"features", "Areas"}, {"centrelines", "Lines"}}}};
  json mesh = {{"operation", "HeightMapToMesh"}, {"input", "Height"}, {"id", "Terrain"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}};
  mesh["then"] = json::array({water});
  d["Build"] = json::array({mesh});
  d["Outputs"] = json::array({{{"format", "GLTF"}, {"data", {"Water"}}, {"file", "water.glb"}}});
  std::ofstream(dir / "water.json") << d.dump(2);
  App app;
  Diagnostics diags;
  const auto report = app.build(dir / "water.json", dir / "out", {}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  // local metres from the crop's south-west corner
  const std::map<std::string, MeshData> meshes = readMeshes(dir / "out" / "water.glb", 539300, 5214600);
  ASSERT_TRUE(meshes.count("Water_water"));
  const MeshData& terrain = meshes.at("Water");
  const MeshData& w = meshes.at("Water_water");
  EXPECT_GT(w.idx.size() / 3, 1000u);
  // the terrain's height at every water vertex (exact: the water's vertices are terrain vertices)
  std::map<std::pair<long long, long long>, double> tz;
  for (const V3& p : terrain.v) tz[{std::llround(p.e * 100), std::llround(p.n * 100)}] = p.u;
  double above = -1e300, below = -1e300;
  std::size_t matched = 0;
  for (const V3& p : w.v) {
    const auto it = tz.find({std::llround(p.e * 100), std::llround(p.n * 100)});
    if (it == tz.end()) continue;
    ++matched;
    above = std::max(above, it->second - p.u);  // terrain above the water
    below = std::max(below, p.u - it->second);
  }
  std::printf("Liechtenstein crop: %zu water triangles, %zu of %zu vertices on terrain vertices, terrain at most %.4f m above the water\n",
              w.idx.size() / 3, matched, w.v.size(), above);
  EXPECT_EQ(matched, w.v.size());
  EXPECT_LE(above, 0.01);
  EXPECT_GT(below, 0.4);  // the bed is carved
  const auto rep = test::validateGltf(dir / "out" / "water.glb");
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
}

// The Delft example: the BGT canals (waterdeel polygons) on the ground DEM gridded from the AHN3
// LiDAR, beside the BGT buildings raised from the LiDAR. Each water body is flat within 1 cm,
// every water vertex is a terrain vertex at or below the surface (1 cm), no building stands in
// the water (no building vertex inside a water triangle), validator-clean.
TEST(Water, DelftExample) {
  TG_REQUIRE_SHARED(delft, "delft/water_bgt_waterdeel.geojson");
  const fs::path dir = test::scratchDir("water_delft");
  App app;
  Diagnostics diags;
  const auto report = app.build(test::sourceDir() / "examples" / "water_delft.json", dir, {{"data", delft.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 2u) << diags.format();
  const std::map<std::string, MeshData> meshes = readMeshes(dir / "water_delft.glb", 0, 0);
  ASSERT_TRUE(meshes.count("TerrainWithWater_water") && meshes.count("TerrainWithBuildings") && meshes.count("TerrainWithWater"));
  const MeshData& terrain = meshes.at("TerrainWithWater");
  const MeshData& w = meshes.at("TerrainWithWater_water");
  const MeshData& b = meshes.at("TerrainWithBuildings");
  ASSERT_EQ(w.fid.size(), w.v.size());
  EXPECT_GT(w.idx.size() / 3, 500u);
  // flat per water body
  std::map<std::uint32_t, std::pair<double, double>> range;
  for (std::size_t i = 0; i < w.v.size(); ++i) {
    auto [it, fresh] = range.try_emplace(w.fid[i], w.v[i].u, w.v[i].u);
    it->second.first = std::min(it->second.first, w.v[i].u);
    it->second.second = std::max(it->second.second, w.v[i].u);
  }
  EXPECT_GE(range.size(), 2u);
  for (const auto& [fid, r] : range) {
    EXPECT_LE(r.second - r.first, 0.01) << "water feature " << fid;
    std::printf("Delft water feature %u at %.3f m\n", fid, r.first);
  }
  // on terrain vertices, terrain at or below the water
  std::map<std::pair<long long, long long>, double> tz;
  for (const V3& p : terrain.v) tz[{std::llround(p.e * 100), std::llround(p.n * 100)}] = p.u;
  std::size_t matched = 0;
  double above = -1e300;
  for (const V3& p : w.v) {
    const auto it = tz.find({std::llround(p.e * 100), std::llround(p.n * 100)});
    if (it == tz.end()) continue;
    ++matched;
    above = std::max(above, it->second - p.u);
  }
  EXPECT_EQ(matched, w.v.size());
  EXPECT_LE(above, 0.01);
  // no building vertex strictly inside a water triangle (in plan)
  std::size_t wet = 0;
  for (std::size_t t = 0; t + 2 < w.idx.size(); t += 3) {
    const V3 &p0 = w.v[w.idx[t]], &p1 = w.v[w.idx[t + 1]], &p2 = w.v[w.idx[t + 2]];
    const double xmin = std::min({p0.e, p1.e, p2.e}), xmax = std::max({p0.e, p1.e, p2.e});
    const double ymin = std::min({p0.n, p1.n, p2.n}), ymax = std::max({p0.n, p1.n, p2.n});
    for (const V3& q : b.v) {
      if (q.e <= xmin || q.e >= xmax || q.n <= ymin || q.n >= ymax) continue;
      const double d0 = (p1.e - p0.e) * (q.n - p0.n) - (p1.n - p0.n) * (q.e - p0.e);
      const double d1 = (p2.e - p1.e) * (q.n - p1.n) - (p2.n - p1.n) * (q.e - p1.e);
      const double d2 = (p0.e - p2.e) * (q.n - p2.n) - (p0.n - p2.n) * (q.e - p2.e);
      wet += ((d0 > 1e-6 && d1 > 1e-6 && d2 > 1e-6) || (d0 < -1e-6 && d1 < -1e-6 && d2 < -1e-6)) ? 1 : 0;
    }
  }
  EXPECT_EQ(wet, 0u);
  EXPECT_GT(b.idx.size() / 3, 1000u);
  std::printf("Delft: %zu water triangles in %zu bodies, %zu building triangles, terrain at most %.4f m above the water\n", w.idx.size() / 3,
              range.size(), b.idx.size() / 3, above);
  const auto rep = test::validateGltf(dir / "water_delft.glb");
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
}

// 3D Tiles of three levels (tiles of 50 m, uncompressed): every level carries water. Over the
// lake's box the water area of each coarser level is within 10 % of the leaves'; every water
// vertex of a coarser level is a vertex of the leaves' water (same plan position within 1 mm,
// height within 1 cm: at its body's level, a lake flat at exactly its level); the lake's leaf
// vertices are level within 1 cm; the validator reports no error on any tile.
TEST(Water, CoarseLevelsCarryTheWater) {
  const Inputs& in = inputs();
  const fs::path out = in.dir / "out_levels";
  const fs::path desc = writeDescription(out, json{{"mode", "adaptive"}, {"max_error", 0.3}}, false);
  json d;
  std::ifstream(desc) >> d;
  d["Outputs"] = json::array({{{"format", "3DTILES"}, {"data", {"Water"}}, {"file", "tiles/tileset.json"},
                               {"constraints", {{"compress", false}, {"levels", 3}}}}});
  std::ofstream(desc) << d.dump(2);
  App app;
  Diagnostics diags;
  const auto report = app.build(desc, out, {}, diags);
  ASSERT_EQ(report.outputs.size(), 1u) << diags.format();
  const auto tiles = test::readTileContents(out / "tiles" / "tileset.json");
  // the ENU frame's origin is the area's centre: the lake's box (centre 55, 128; radii 18, 14) around it
  const double le0 = 55 - 100 - 22, le1 = 55 - 100 + 22, ln0 = 128 - 80 - 18, ln1 = 128 - 80 + 18;
  std::map<int, double> lakeArea;
  std::map<int, std::size_t> waterTris;
  std::map<std::pair<long long, long long>, double> leafZ;  // leaf water vertex -> height
  double lakeLo = 1e300, lakeHi = -1e300;
  int deepest = 0;
  for (const auto& t : tiles) deepest = std::max(deepest, t.depth);
  ASSERT_EQ(deepest, 2);
  std::size_t errors = 0, validated = 0;
  for (const auto& t : tiles) {
    const auto rep = test::validateGltf(t.file);
    errors += std::size_t(rep.errors);
    ++validated;
    for (const auto& [name, m] : t.meshes) {
      if (name.find("water") == std::string::npos) continue;
      waterTris[t.depth] += m.idx.size() / 3;
      for (std::size_t k = 0; k + 2 < m.idx.size(); k += 3) {
        const auto &a = m.v[m.idx[k]], &b = m.v[m.idx[k + 1]], &c = m.v[m.idx[k + 2]];
        const double ce = (a[0] + b[0] + c[0]) / 3, cn = (a[1] + b[1] + c[1]) / 3;
        if (ce < le0 || ce > le1 || cn < ln0 || cn > ln1) continue;
        lakeArea[t.depth] += 0.5 * std::fabs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
      }
      if (t.depth != deepest) continue;
      for (const auto& p : m.v) {
        leafZ[{std::llround(p[0] * 1000), std::llround(p[1] * 1000)}] = p[2];
        if (p[0] > le0 && p[0] < le1 && p[1] > ln0 && p[1] < ln1) lakeLo = std::min(lakeLo, p[2]), lakeHi = std::max(lakeHi, p[2]);
      }
    }
  }
  EXPECT_EQ(errors, 0u);
  EXPECT_EQ(validated, tiles.size());
  EXPECT_LE(lakeHi - lakeLo, 0.01);
  // every coarse water vertex is a leaf water vertex (off by at most 1 mm in plan, 1 cm in height)
  std::size_t coarse = 0, matched = 0;
  double worst = 0, lakeWorst = 0;
  for (const auto& t : tiles) {
    if (t.depth == deepest) continue;
    for (const auto& [name, m] : t.meshes) {
      if (name.find("water") == std::string::npos) continue;
      for (const auto& p : m.v) {
        ++coarse;
        const long long ke = std::llround(p[0] * 1000), kn = std::llround(p[1] * 1000);
        double best = 1e300;
        for (long long de = -1; de <= 1; ++de)
          for (long long dn = -1; dn <= 1; ++dn)
            if (auto it = leafZ.find({ke + de, kn + dn}); it != leafZ.end()) best = std::min(best, std::fabs(it->second - p[2]));
        if (best > 1e299) continue;
        ++matched;
        worst = std::max(worst, best);
        if (p[0] > le0 && p[0] < le1 && p[1] > ln0 && p[1] < ln1) lakeWorst = std::max(lakeWorst, std::max(p[2] - lakeHi, lakeLo - p[2]));
      }
    }
  }
  for (int l = 0; l <= deepest; ++l)
    std::printf("level %d: %zu water triangles, lake area %.1f m2 (leaves %.1f m2, ratio %.3f)\n", l, waterTris[l], lakeArea[l],
                lakeArea[deepest], lakeArea[l] / lakeArea[deepest]);
  std::printf("coarse water vertices: %zu, %zu on leaf water vertices, height off by at most %.4f m; lake vertices off its level by %.4f m\n",
              coarse, matched, worst, lakeWorst);
  EXPECT_GT(lakeArea[deepest], 500.0);
  for (int l = 0; l < deepest; ++l) {
    EXPECT_GT(waterTris[l], 0u) << "level " << l;
    EXPECT_LT(waterTris[l], waterTris[deepest]) << "level " << l << " is simplified";
    EXPECT_NEAR(lakeArea[l] / lakeArea[deepest], 1.0, 0.1) << "level " << l;
  }
  EXPECT_GT(coarse, 0u);
  EXPECT_EQ(matched, coarse);
  EXPECT_LE(worst, 0.01);
  EXPECT_LE(lakeWorst, 0.01);
}

// Rivers crossing roads (docs/landscape.md "Bridges, culverts and fords"): a river digitised west
// (downhill) crosses a bridge (bridge=yes, x = 150), a ford (ford=yes, x = 100) and an untagged road
// (x = 50); a culvert stream (tunnel=culvert) crosses the untagged road too. Under the bridge the
// water runs on under the deck, which lies at least bridge_clearance above it; over the ford the
// road lies ford_depth under the water; the untagged crossing interrupts the river and is a warning
// naming both; the culvert stream's water passes under the road; the river never rises downstream;
// the note counts each kind; the validator reports no error.
TEST(Water, BridgesCulvertsFords) {
  const fs::path dir = test::scratchDir("water_crossings");
  const Inputs& in = inputs();
  const Line river = {{195, 80}, {5, 80}};
  const Line culvert = {{70, 40}, {30, 36}};
  FeatureSet water;
  water.layer = "water";
  water.crs = Crs::fromUser("EPSG:32632");
  water.fields = {{Field::Type::String, "name"}, {Field::Type::String, "waterway"}, {Field::Type::String, "tunnel"}};
  water.features.push_back(lineFeature(1, river, {std::string("Cross River"), std::string("river"), AttributeValue()}));
  water.features.push_back(lineFeature(2, culvert, {std::string("Pipe Brook"), std::string("stream"), std::string("culvert")}));
  writeFeatures(water, dir / "water.geojson");
  FeatureSet roads;
  roads.layer = "roads";
  roads.crs = water.crs;
  roads.fields = {{Field::Type::String, "name"}, {Field::Type::String, "highway"}, {Field::Type::String, "bridge"}, {Field::Type::String, "ford"}};
  roads.features.push_back(lineFeature(10, {{150, 60}, {150, 100}}, {std::string("Bridge Lane"), std::string("residential"), std::string("yes"), AttributeValue()}));
  roads.features.push_back(lineFeature(11, {{100, 60}, {100, 100}}, {std::string("Ford Lane"), std::string("residential"), AttributeValue(), std::string("yes")}));
  roads.features.push_back(lineFeature(12, {{50, 20}, {50, 100}}, {std::string("Plain Lane"), std::string("residential"), AttributeValue(), AttributeValue()}));
  writeFeatures(roads, dir / "roads.geojson");
  const fs::path out = dir / "out";
  const fs::path desc = writeDescription(out, json{{"mode", "adaptive"}, {"max_error", 0.3}}, false);
  json d;
  std::ifstream(desc) >> d;
  d["Sources"][1]["path"] = (dir / "water.geojson").string();
  d["Sources"][2]["path"] = (dir / "roads.geojson").string();
  auto& water_op = d["Build"][0]["then"][0]["then"][0]["then"][0];
  ASSERT_EQ(water_op.at("operation"), "addWaterToMesh");
  water_op["args"]["bridge_clearance"] = 1.5;
  water_op["args"]["ford_depth"] = 0.25;
  std::ofstream(desc) << d.dump(2);
  (void)in;
  App app;
  Diagnostics diags;
  const auto report = app.build(desc, out, {}, diags);
  ASSERT_EQ(report.outputs.size(), 1u) << diags.format();
  std::size_t stops = 0, notes = 0;
  for (const auto& dg : diags.items()) {
    if (dg.message.find("stops at road") != std::string::npos) {
      ++stops;
      EXPECT_NE(dg.message.find("Cross River"), std::string::npos) << dg.message;
      EXPECT_NE(dg.message.find("Plain Lane"), std::string::npos) << dg.message;
    }
    if (dg.message.find("river/road crossings") != std::string::npos) {
      ++notes;
      std::printf("%s\n", dg.message.c_str());
      EXPECT_NE(dg.message.find("4 river/road crossings: 1 bridges, 1 culverts, 1 fords"), std::string::npos) << dg.message;
      EXPECT_NE(dg.message.find("1 untagged"), std::string::npos) << dg.message;
    }
  }
  EXPECT_EQ(stops, 1u) << diags.format();
  EXPECT_EQ(notes, 1u) << diags.format();

  const auto meshes = readMeshes(out / "water.glb");
  const MeshData& w = meshes.at("Water_water");
  const MeshData& road = meshes.at("WithRoads");
  const Surface ws(w);
  // water triangles (centroids) in boxes: under each road's footprint and beside it, on the river
  const auto trianglesIn = [&](double e0, double e1, double n0, double n1) {
    std::size_t n = 0;
    for (std::size_t t = 0; t + 2 < w.idx.size(); t += 3) {
      const double ce = (w.v[w.idx[t]].e + w.v[w.idx[t + 1]].e + w.v[w.idx[t + 2]].e) / 3;
      const double cn = (w.v[w.idx[t]].n + w.v[w.idx[t + 1]].n + w.v[w.idx[t + 2]].n) / 3;
      n += (ce > e0 && ce < e1 && cn > n0 && cn < n1) ? 1 : 0;
    }
    return n;
  };
  const std::size_t underBridge = trianglesIn(148.5, 151.5, 72, 88), beforeBridge = trianglesIn(155, 165, 72, 88),
                    afterBridge = trianglesIn(135, 145, 72, 88), overFord = trianglesIn(98.5, 101.5, 72, 88),
                    underPlain = trianglesIn(48.5, 51.5, 72, 88), underCulvert = trianglesIn(48.5, 51.5, 34, 41);
  std::printf("water triangles: under the bridge %zu (before %zu, after %zu), over the ford %zu, under the plain road %zu, culvert %zu\n",
              underBridge, beforeBridge, afterBridge, overFord, underPlain, underCulvert);
  EXPECT_GT(underBridge, 20u);
  EXPECT_GT(beforeBridge, 20u);
  EXPECT_GT(afterBridge, 20u);
  EXPECT_GT(overFord, 20u);
  EXPECT_EQ(underPlain, 0u);
  EXPECT_GT(underCulvert, 4u);
  // the road's top at each plan position over water, against the water there
  std::map<std::pair<long long, long long>, std::pair<double, std::uint32_t>> top;
  for (std::size_t v = 0; v < road.v.size(); ++v) {
    auto& t = top.try_emplace({std::llround(road.v[v].e * 1000), std::llround(road.v[v].n * 1000)}, -1e300, 0u).first->second;
    if (road.v[v].u > t.first) t = {road.v[v].u, road.fid.empty() ? 0 : road.fid[v]};
  }
  double bridgeMin = 1e300, fordLo = 1e300, fordHi = -1e300, culvertMin = 1e300;
  std::size_t bridgeOver = 0, fordOver = 0, plainOver = 0, culvertOver = 0;
  for (const auto& [k, t] : top) {
    const double e = k.first / 1000.0, n = k.second / 1000.0, lv = ws.at(e, n, 1e-9);
    if (std::isnan(lv)) continue;
    if (std::fabs(e - 150) < 4) bridgeMin = std::min(bridgeMin, t.first - lv), ++bridgeOver;
    else if (std::fabs(e - 100) < 4) fordLo = std::min(fordLo, lv - t.first), fordHi = std::max(fordHi, lv - t.first), ++fordOver;
    else if (n < 50) culvertMin = std::min(culvertMin, t.first - lv), ++culvertOver;
    else ++plainOver;
  }
  std::printf("bridge: %zu deck vertices over water, at least %.3f m above it; ford: %zu road vertices under water, %.3f..%.3f m deep; "
              "plain: %zu; culvert: %zu road vertices over water, at least %.3f m above it\n",
              bridgeOver, bridgeMin, fordOver, fordLo, fordHi, plainOver, culvertOver, culvertMin);
  EXPECT_GT(bridgeOver, 5u);
  EXPECT_GE(bridgeMin, 1.5 - 0.01);
  EXPECT_GT(fordOver, 5u);
  EXPECT_NEAR(fordLo, 0.25, 0.01);
  EXPECT_NEAR(fordHi, 0.25, 0.01);
  EXPECT_EQ(plainOver, 0u);
  EXPECT_GT(culvertOver, 2u);
  EXPECT_GE(culvertMin, 1.5 - 0.01);
  // the river (row 0) never rises downstream, across the crossings too
  std::vector<std::pair<double, double>> along;
  for (std::size_t v = 0; v < w.v.size(); ++v)
    if (w.fid[v] == 0) along.emplace_back(arcOf(river, w.v[v].e, w.v[v].n), w.v[v].u);
  std::sort(along.begin(), along.end());
  double lowest = 1e300, rise = 0;
  for (const auto& [s, z] : along) rise = std::max(rise, z - lowest), lowest = std::min(lowest, z);
  EXPECT_GT(along.size(), 500u);
  EXPECT_LE(rise, 0.001);
  const auto rep = test::validateGltf(out / "water.glb");
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
}
