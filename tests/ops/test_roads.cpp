// Roads (thesis 5.2): extractRoadsFromLidar -> addRoadsToMesh -> conformTerrainToRoads end to end
// on the synthetic region (roads, widths and ditches at known positions), and the parts alone:
// road sources (OSM XML with width / lanes tags, class filter), LiDAR extraction accuracy and
// false positives, bad inputs. Properties checked on the written GLBs: the terrain is below the
// road surface everywhere along it (1 cm) and meets its edges without a gap the skirt does not
// close; the cross slope is within the configured limit; the road surface has no overlapping
// triangles at junctions; the Khronos validator finds no error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>

#include <unistd.h>

#include "cli/app.hpp"
#include "io/sources.hpp"
#include "io/writers.hpp"
#include "ops/roads.hpp"
#include "terrain/terrain_mesh.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

struct V3 { double e, n, u; };
struct MeshData {
  std::vector<V3> v;
  std::vector<std::uint32_t> idx;
};

// Meshes of a GLB by node name, in map coordinates.
std::map<std::string, MeshData> readMeshes(const fs::path& file) {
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
    for (std::size_t i = 0; i + 2 < pos.size(); i += 3) md.v.push_back({pos[i] + ox, -pos[i + 2] + oy, pos[i + 1] + oz});
    for (double x : idx) md.idx.push_back(std::uint32_t(x));
  }
  return out;
}

double planArea2(const V3& a, const V3& b, const V3& c) { return (b.e - a.e) * (c.n - a.n) - (c.e - a.e) * (b.n - a.n); }

// A vertical triangle (a skirt), also after a change of frame that tilts verticals by a few
// microradians (the ENU frame of a tileset): its plan area is under 1 % of its area.
bool steep(const V3& a, const V3& b, const V3& c) {
  const double ue = b.e - a.e, un = b.n - a.n, uu = b.u - a.u, ve = c.e - a.e, vn = c.n - a.n, vu = c.u - a.u;
  const double cx = un * vu - uu * vn, cy = uu * ve - ue * vu, cz = ue * vn - un * ve;
  return std::fabs(cz) < 1e-6 || std::fabs(cz) < 0.01 * std::sqrt(cx * cx + cy * cy + cz * cz);
}

// Height of the non-vertical triangles of a mesh at (e, n): bucketed, NaN outside. `count`
// reports how many triangles strictly contain the point (overlaps).
class Surface {
 public:
  Surface(const MeshData& m) : m_(m) {
    for (const V3& p : m.v) {
      e0_ = std::min(e0_, p.e); n0_ = std::min(n0_, p.n);
      e1_ = std::max(e1_, p.e); n1_ = std::max(n1_, p.n);
    }
    nx_ = std::max(1, int((e1_ - e0_) / kCell) + 1);
    ny_ = std::max(1, int((n1_ - n0_) / kCell) + 1);
    buckets_.resize(std::size_t(nx_) * std::size_t(ny_));
    for (std::uint32_t t = 0; t + 2 < m.idx.size(); t += 3) {
      const V3 &a = m.v[m.idx[t]], &b = m.v[m.idx[t + 1]], &c = m.v[m.idx[t + 2]];
      if (steep(a, b, c)) continue;  // vertical (skirt)
      for (int j = bj(std::min({a.n, b.n, c.n})); j <= bj(std::max({a.n, b.n, c.n})); ++j)
        for (int i = bi(std::min({a.e, b.e, c.e})); i <= bi(std::max({a.e, b.e, c.e})); ++i)
          buckets_[std::size_t(j) * std::size_t(nx_) + std::size_t(i)].push_back(t);
    }
  }
  [[nodiscard]] double at(double e, double n, int* count = nullptr, double tol = 1e-7) const {
    if (count) *count = 0;
    if (e < e0_ || e > e1_ || n < n0_ || n > n1_) return std::nan("");
    double z = std::nan("");
    for (std::uint32_t t : buckets_[std::size_t(bj(n)) * std::size_t(nx_) + std::size_t(bi(e))]) {
      const V3 &a = m_.v[m_.idx[t]], &b = m_.v[m_.idx[t + 1]], &c = m_.v[m_.idx[t + 2]];
      const double det = planArea2(a, b, c);
      const double l1 = ((e - a.e) * (c.n - a.n) - (c.e - a.e) * (n - a.n)) / det;
      const double l2 = ((b.e - a.e) * (n - a.n) - (e - a.e) * (b.n - a.n)) / det;
      if (l1 >= -tol && l2 >= -tol && l1 + l2 <= 1 + tol) {
        if (std::isnan(z)) z = a.u + l1 * (b.u - a.u) + l2 * (c.u - a.u);
        if (count) ++*count;
        else return z;
      }
    }
    return z;
  }

 private:
  static constexpr double kCell = 4.0;
  [[nodiscard]] int bi(double e) const { return std::clamp(int((e - e0_) / kCell), 0, nx_ - 1); }
  [[nodiscard]] int bj(double n) const { return std::clamp(int((n - n0_) / kCell), 0, ny_ - 1); }
  const MeshData& m_;
  double e0_ = 1e300, n0_ = 1e300, e1_ = -1e300, n1_ = -1e300;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<std::uint32_t>> buckets_;
};

// How far a terrain rises above a road surface: the largest (terrain - road) over the samples
// where both exist, and their count.
struct AboveRoad {
  const Surface& terrain;
  const Surface& road;
  double worst = -1e300;
  std::size_t checked = 0;
  void sample(double e, double n) {
    const double r = road.at(e, n), t = terrain.at(e, n);
    if (std::isnan(r) || std::isnan(t)) return;
    worst = std::max(worst, t - r);
    ++checked;
  }
  // The centroid and the vertices of every road triangle that is not vertical (skirts).
  void sampleTriangles(const MeshData& m) {
    for (std::size_t t = 0; t + 2 < m.idx.size(); t += 3) {
      const V3 &a = m.v[m.idx[t]], &b = m.v[m.idx[t + 1]], &c = m.v[m.idx[t + 2]];
      if (steep(a, b, c)) continue;
      sample((a.e + b.e + c.e) / 3, (a.n + b.n + c.n) / 3);
      for (const V3* p : {&a, &b, &c}) sample(p->e, p->n);
    }
  }
};

using Line = std::vector<geom::Pt>;

double distToLine(const Line& l, double x, double y) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    const double de = l[i + 1][0] - l[i][0], dn = l[i + 1][1] - l[i][1], L2 = de * de + dn * dn;
    const double t = L2 > 0 ? std::clamp(((x - l[i][0]) * de + (y - l[i][1]) * dn) / L2, 0.0, 1.0) : 0.0;
    best = std::min(best, std::hypot(x - l[i][0] - t * de, y - l[i][1] - t * dn));
  }
  return best;
}

// Stations every `step` metres along a line: point, unit left normal.
struct Station { double x, y, le, ln; };
std::vector<Station> stations(const Line& l, double step) {
  std::vector<Station> out;
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    const double de = l[i + 1][0] - l[i][0], dn = l[i + 1][1] - l[i][1], L = std::hypot(de, dn);
    if (!(L > 0)) continue;
    for (double s = 0; s < L; s += step) out.push_back({l[i][0] + de * s / L, l[i][1] + dn * s / L, -dn / L, de / L});
  }
  return out;
}

struct Truth {
  std::vector<Line> lines;
  std::vector<double> widths;
  bool nearOther(std::size_t i, double x, double y, double d) const {
    for (std::size_t j = 0; j < lines.size(); ++j)
      if (j != i && distToLine(lines[j], x, y) < d) return true;
    return false;
  }
};

struct Scenario {
  fs::path dir;
  RegionOptions region;
  RegionFiles files;
  std::shared_ptr<const FeatureSet> roads;
  std::shared_ptr<const PointCloud> cloud;
  Truth truth;
  fs::path buildings, coarse;
};

template <class T> std::shared_ptr<const T> load(const fs::path& p, const std::string& format, const std::string& crs, const std::string& layer = {}) {
  SourceDecl src;
  src.id = "S";
  src.path = p.string();
  src.format = format;
  src.crs = crs;
  AcquisitionDecl acq;
  acq.source = "S";
  acq.id = "A";
  if (!layer.empty()) acq.args = {{"layer", layer}};
  return std::get<std::shared_ptr<const T>>(acquire(acq, src));
}

FeatureSet coarse(const FeatureSet& roads, double offset, double wobble);

// The inputs (region, three buildings, coarse centrelines) are made once for every test process
// (CTest runs each test in its own): written to a private folder, then renamed into place.
const Scenario& scenario() {
  static const Scenario s = [] {
    Scenario sc;
    sc.dir = test::scratchDir("roads");
    sc.region.width = sc.region.height = 400;
    sc.region.ortho = false;
    sc.region.lasDensity = 4;
    const fs::path data = fs::path(TG_BINARY_DIR) / "test-scratch" / "roads-inputs-v1";
    if (!fs::exists(data / "coarse.gpkg")) {
      const fs::path tmp = data.string() + ".tmp-" + std::to_string(::getpid());
      fs::remove_all(tmp);
      const RegionFiles files = generateRegion(sc.region, tmp / "region");
      const auto roads = load<FeatureSet>(files.roads, "GPKG", "EPSG:3946");
      // Three buildings away from the roads (a 400 m region has no town buildings).
      FeatureSet b;
      b.layer = "buildings";
      b.crs = roads->crs;
      b.fields = {{Field::Type::Integer, "id"}, {Field::Type::Real, "height"}};
      for (int i = 0; i < 3; ++i) {
        const double x0 = sc.region.x0 + 30 + 20 * i, y0 = sc.region.y0 + 370;
        Feature f;
        f.fid = i + 1;
        f.geometry.type = Geometry::Type::Polygon;
        f.geometry.polygons.push_back({{Ring{{x0, y0}, {x0 + 10, y0}, {x0 + 10, y0 + 8}, {x0, y0 + 8}}}});
        f.attributes = {std::int64_t(i + 1), 8.0};
        b.features.push_back(f);
      }
      writeFeatures(b, tmp / "buildings.gpkg");
      writeFeatures(coarse(*roads, 3.0, 1.5), tmp / "coarse.gpkg");
      std::error_code ec;
      fs::rename(tmp, data, ec);  // another process may have won: its files are the same
      if (ec) fs::remove_all(tmp);
    }
    sc.files.dem = data / "region" / "dem.tif";
    sc.files.roads = data / "region" / "roads.gpkg";
    sc.files.las = data / "region" / "points.las";
    sc.buildings = data / "buildings.gpkg";
    sc.coarse = data / "coarse.gpkg";
    sc.roads = load<FeatureSet>(sc.files.roads, "GPKG", "EPSG:3946");
    sc.cloud = load<PointCloud>(sc.files.las, "LAS", "EPSG:3946");
    const int wf = sc.roads->fieldIndex("width");
    for (const auto& f : sc.roads->features) {
      Line l;
      for (const auto& p : f.geometry.lines.at(0)) l.push_back({p.x, p.y});
      sc.truth.lines.push_back(l);
      sc.truth.widths.push_back(std::get<double>(f.attributes.at(std::size_t(wf))));
    }
    return sc;
  }();
  return s;
}

// The coarse centrelines: the true ones moved `offset` metres to the left plus a sine wobble.
FeatureSet coarse(const FeatureSet& roads, double offset, double wobble) {
  FeatureSet fs = roads;
  const int wf = fs.fieldIndex("width");
  for (auto& f : fs.features) {
    auto& l = f.geometry.lines.at(0);
    std::vector<Point3> out;
    double s = 0;
    for (std::size_t i = 0; i < l.size(); ++i) {
      if (i > 0) s += std::hypot(l[i].x - l[i - 1].x, l[i].y - l[i - 1].y);
      const Point3& a = l[i > 0 ? i - 1 : i];
      const Point3& b = l[i + 1 < l.size() ? i + 1 : i];
      const double de = b.x - a.x, dn = b.y - a.y, L = std::hypot(de, dn);
      const double d = offset + wobble * std::sin(2 * M_PI * s / 120.0);
      out.push_back({l[i].x - dn / L * d, l[i].y + de / L * d});
    }
    l = out;
    f.attributes.at(std::size_t(wf)) = std::monostate{};  // widths unknown: from the LiDAR
  }
  return fs;
}

json description(const fs::path& coarseFile, const json& meshArgs, const json& roadArgs, const json& conformArgs,
                 const std::string& conformInput = "TerrainWithRoads") {
  const Scenario& s = scenario();
  json roads = {{"features", "RefinedRoads"}};
  for (const auto& [k, v] : roadArgs.items()) roads[k] = v;
  return {
      {"Sources",
       {{{"id", "SourceHeightmap"}, {"type", "localAccess"}, {"path", s.files.dem.string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
        {{"id", "SourceRoads"}, {"type", "localAccess"}, {"path", coarseFile.string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}},
        {{"id", "SourceBuildings"}, {"type", "localAccess"}, {"path", s.buildings.string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}},
        {{"id", "SourceLidar"}, {"type", "localAccess"}, {"path", s.files.las.string()}, {"format", "LAS"}, {"crs", "EPSG:3946"}}}},
      {"Populate",
       {{{"source", "SourceHeightmap"}, {"id", "LoadedHeightMap"}},
        {{"source", "SourceRoads"}, {"id", "LoadedRoads"}},
        {{"source", "SourceBuildings"}, {"id", "LoadedBuildings"}},
        {{"source", "SourceLidar"}, {"id", "LoadedLidar"}}}},
      {"Build",
       {{{"operation", "extractRoadsFromLidar"}, {"input", "LoadedRoads"}, {"id", "RefinedRoads"}, {"args", {{"pointcloud", "LoadedLidar"}}}},
        {{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", meshArgs}},
        {{"operation", "addRoadsToMesh"}, {"input", "TerrainMesh"}, {"id", "TerrainWithRoads"}, {"args", roads}},
        {{"operation", "conformTerrainToRoads"}, {"input", conformInput}, {"id", "TerrainConformed"}, {"args", conformArgs}}}},
      {"Outputs",
       {{{"format", "GLTF"}, {"data", {"TerrainWithRoads"}}, {"file", "roads.glb"}},
        {{"format", "GLTF"}, {"data", {"TerrainConformed"}}, {"file", "conformed.glb"}}}}};
}

fs::path writeJson(const fs::path& dir, const json& d) {
  fs::create_directories(dir);
  const fs::path p = dir / "theater.json";
  std::ofstream(p) << d.dump(2);
  return p;
}

const fs::path& coarseFile() { return scenario().coarse; }

constexpr double kMaxCross = 0.02;

void checkConformed(const fs::path& out) {
  const Scenario& s = scenario();
  for (const char* f : {"roads.glb", "conformed.glb"}) {
    const auto rep = test::validateGltf(out / f);
    EXPECT_EQ(rep.errors, 0) << f << ": " << rep.json.dump().substr(0, 2000);
  }
  const auto meshes = readMeshes(out / "conformed.glb");
  ASSERT_TRUE(meshes.count("TerrainConformed"));
  ASSERT_TRUE(meshes.count("TerrainWithRoads"));
  const MeshData& terrainM = meshes.at("TerrainConformed");
  const MeshData& roadM = meshes.at("TerrainWithRoads");
  const Surface terrain(terrainM), road(roadM);

  // 1. Terrain below the road surface (1 cm) at every road vertex, triangle centroid and on a
  //    dense sample across every road, junctions included.
  AboveRoad above{terrain, road};
  above.sampleTriangles(roadM);
  for (std::size_t i = 0; i < s.truth.lines.size(); ++i)
    for (const Station& st : stations(s.truth.lines[i], 0.7))
      for (double d = -s.truth.widths[i] / 2; d <= s.truth.widths[i] / 2; d += 0.3) above.sample(st.x + st.le * d, st.y + st.ln * d);
  EXPECT_GT(above.checked, 20000u);
  EXPECT_LE(above.worst, 0.01) << "the terrain pokes through the road by " << above.worst << " m";

  // 2. The terrain meets the road edges: at every outline vertex (top of the skirt) the terrain
  //    is below the edge by less than the skirt depth (no see-through gap), on average by little.
  double gapMax = 0, gapSum = 0;
  std::size_t edges = 0;
  for (std::size_t t = 0; t + 2 < roadM.idx.size(); t += 3) {
    const V3 &a = roadM.v[roadM.idx[t]], &b = roadM.v[roadM.idx[t + 1]], &c = roadM.v[roadM.idx[t + 2]];
    if (std::fabs(planArea2(a, b, c)) >= 1e-6) continue;
    for (const V3* p : {&a, &b, &c}) {
      const double r = road.at(p->e, p->n, nullptr, 1e-5);
      if (std::isnan(r) || std::fabs(p->u - r) > 1e-3) continue;  // the skirt's bottom
      const double tz = terrain.at(p->e, p->n);
      if (std::isnan(tz)) continue;
      gapMax = std::max(gapMax, r - tz);
      gapSum += r - tz;
      ++edges;
    }
  }
  ASSERT_GT(edges, 1000u);
  EXPECT_LT(gapMax, 0.5) << "gap between the road edge and the terrain deeper than the skirt";
  EXPECT_LT(gapSum / double(edges), 0.12);

  // 3. Cross slope within max_cross_slope away from junctions and ends.
  double crossMax = 0;
  std::size_t crossN = 0;
  for (std::size_t i = 0; i < s.truth.lines.size(); ++i) {
    const auto sts = stations(s.truth.lines[i], 3.0);
    for (std::size_t k = 4; k + 4 < sts.size(); ++k) {
      const Station& st = sts[k];
      const double h = s.truth.widths[i] / 2 - 0.6;
      if (s.truth.nearOther(i, st.x, st.y, 25.0)) continue;
      const double zl = road.at(st.x + st.le * h, st.y + st.ln * h), zr = road.at(st.x - st.le * h, st.y - st.ln * h);
      if (std::isnan(zl) || std::isnan(zr)) continue;
      crossMax = std::max(crossMax, std::fabs(zl - zr) / (2 * h));
      ++crossN;
    }
  }
  EXPECT_GT(crossN, 50u);
  EXPECT_LE(crossMax, kMaxCross + 0.003);

  // 4. No overlapping road triangles (junctions included): no point strictly inside two.
  int maxCover = 0;
  for (std::size_t t = 0; t + 2 < roadM.idx.size(); t += 3) {
    const V3 &a = roadM.v[roadM.idx[t]], &b = roadM.v[roadM.idx[t + 1]], &c = roadM.v[roadM.idx[t + 2]];
    if (std::fabs(planArea2(a, b, c)) < 1e-6) continue;
    int cover = 0;
    (void)road.at((a.e + b.e + c.e) / 3, (a.n + b.n + c.n) / 3, &cover, -1e-6);
    maxCover = std::max(maxCover, cover);
  }
  EXPECT_EQ(maxCover, 1) << "overlapping road triangles";
  std::printf("measured: terrain above road max %.4f m (%zu samples); edge gap max %.3f m, mean %.3f m (%zu outline vertices); "
              "cross slope max %.4f (%zu stations); %zu road triangles\n",
              above.worst, above.checked, gapMax, gapSum / double(edges), edges, crossMax, crossN, roadM.idx.size() / 3);

  // 5. Road metadata: one row per road with class, width and the source name.
  const test::Gltf g = test::readGltf(out / "conformed.glb");
  const json& meta = g.json.at("extensions").at("EXT_structural_metadata");
  const json& props = meta.at("schema").at("classes").at("road").at("properties");
  for (const char* p : {"road_class", "width_m", "width_source", "name", "length_m"}) EXPECT_TRUE(props.contains(p)) << p;
  std::size_t roadTables = 0;
  for (const json& t : meta.at("propertyTables"))
    if (t.at("class") == "road") {
      EXPECT_EQ(t.at("count").get<std::size_t>(), s.roads->features.size());
      ++roadTables;
    }
  EXPECT_EQ(roadTables, 1u);
}

}  // namespace

class RoadsE2E : public ::testing::TestWithParam<std::string> {};

TEST_P(RoadsE2E, LidarRefinedRoadsOnConformedTerrain) {
  const json meshArgs = GetParam() == "grid" ? json{{"mode", "grid"}} : json{{"mode", "adaptive"}, {"max_error", 0.5}};
  const fs::path out = scenario().dir / ("e2e_" + GetParam());
  const fs::path desc = writeJson(out, description(coarseFile(), meshArgs, {{"max_cross_slope", kMaxCross}}, json::object()));
  App app;
  Diagnostics diags;
  const auto report = app.build(desc, out, {}, diags);
  ASSERT_EQ(report.outputs.size(), 2u);
  checkConformed(out);
}

INSTANTIATE_TEST_SUITE_P(Modes, RoadsE2E, ::testing::Values("grid", "adaptive"));

// A 3D Tiles output of the conformed terrain: the road network is cut over the leaf tiles (each
// triangle in the tile holding its centroid, inside that tile's bounding box), every road
// triangle is there once, and the leaves' terrain - re-meshed adaptively (0.5 m) from the
// conformed raster - stays below the road surface (1 cm) at every road vertex and centroid.
TEST(RoadsE2E, TilesetCarriesTheRoadsOnTheirConformedGround) {
  json d = description(coarseFile(), {{"mode", "adaptive"}, {"max_error", 0.5}}, {{"max_cross_slope", kMaxCross}}, json::object());
  d["Outputs"].push_back({{"format", "3DTILES"}, {"data", {"TerrainConformed"}}, {"file", "tiles/tileset.json"},
                          {"constraints", {{"tile_size", 100}, {"max_error", 0.5}}}});
  const fs::path out = scenario().dir / "e2e_tiles";
  App app;
  Diagnostics diags;
  app.build(writeJson(out, d), out, {}, diags);
  const auto whole = readMeshes(out / "conformed.glb");
  ASSERT_TRUE(whole.count("TerrainWithRoads"));
  const std::size_t roadTriangles = whole.at("TerrainWithRoads").idx.size() / 3;

  MeshData terrain, road;
  std::size_t tilesWithRoads = 0, tiledRoadTriangles = 0, outside = 0;
  const auto leaves = test::readLeafContents(out / "tiles" / "tileset.json");
  ASSERT_GT(leaves.size(), 4u);
  for (const auto& leaf : leaves) {
    const auto rep = test::validateGltf(leaf.file);
    EXPECT_EQ(rep.errors, 0) << leaf.file << ": " << rep.json.dump().substr(0, 1000);
    for (const auto& [name, m] : leaf.meshes) {
      if (name == "skirt") continue;
      MeshData& md = name == "terrain" ? terrain : road;
      if (name != "terrain") {
        ++tilesWithRoads;
        tiledRoadTriangles += m.idx.size() / 3;
        for (const auto& p : m.v)
          for (std::size_t k = 0; k < 3; ++k)
            if (std::fabs(p[k] - leaf.box[k].get<double>()) > leaf.box[3 + 4 * k].get<double>() + 1e-3) ++outside;
      }
      const auto base = static_cast<std::uint32_t>(md.v.size());
      for (const auto& p : m.v) md.v.push_back({p[0], p[1], p[2]});
      for (auto i : m.idx) md.idx.push_back(base + i);
    }
  }
  EXPECT_GT(tilesWithRoads, 3u) << "the network is spread over the tiles it crosses";
  EXPECT_EQ(tiledRoadTriangles, roadTriangles) << "every road triangle in exactly one leaf";
  EXPECT_EQ(outside, 0u) << "road vertices outside their tile's bounding box";

  const Surface ground(terrain), surface(road);
  AboveRoad above{ground, surface};
  above.sampleTriangles(road);
  EXPECT_GT(above.checked, 5000u);
  EXPECT_LE(above.worst, 0.01) << "the tiled terrain pokes through the road by " << above.worst << " m";
  std::printf("measured (tiles): terrain above road max %.4f m over %zu samples; %zu road triangles in %zu leaves\n", above.worst, above.checked,
              tiledRoadTriangles, tilesWithRoads);
}

// Issue 10, item 1: roads are drawn at the coarse levels too (from the level whose tile side is at
// most 64 x their width), laid on each coarse tile's own terrain; a tile that omits a road has a
// geometric error of at least 8 x its width.
TEST(RoadsE2E, RoadsAreDrawnAtCoarseLevelsOnTheirTilesTerrain) {
  json d = description(coarseFile(), {{"mode", "adaptive"}, {"max_error", 0.5}}, {{"max_cross_slope", kMaxCross}}, json::object());
  d["Outputs"].push_back({{"format", "3DTILES"}, {"data", {"TerrainConformed"}}, {"file", "tiles/tileset.json"},
                          {"constraints", {{"tile_size", 64}, {"max_error", 0.5}}}});
  const fs::path out = scenario().dir / "e2e_tiles_levels";
  App app;
  Diagnostics diags;
  app.build(writeJson(out, d), out, {}, diags);
  std::map<int, std::size_t> roadTriangles;  // depth -> road triangles drawn there
  std::size_t coarseTiles = 0, checked = 0, checkedBetween = 0;
  double worst = -1e300, worstBetween = -1e300;
  int deepest = 0;
  for (const auto& tile : test::readTileContents(out / "tiles" / "tileset.json")) {
    deepest = std::max(deepest, tile.depth);
    if (!tile.meshes.count("terrain")) continue;
    MeshData terrain, road;
    for (const auto& [name, m] : tile.meshes) {
      if (name == "skirt") continue;
      MeshData& md = name == "terrain" ? terrain : road;
      const auto base = static_cast<std::uint32_t>(md.v.size());
      for (const auto& p : m.v) md.v.push_back({p[0], p[1], p[2]});
      for (auto i : m.idx) md.idx.push_back(base + i);
    }
    if (road.idx.empty()) continue;
    roadTriangles[tile.depth] += road.idx.size() / 3;
    if (tile.leaf) continue;
    ++coarseTiles;
    const Surface ground(terrain), surface(road);
    for (const auto& p : road.v) {  // every road vertex on or above its coarse tile's terrain
      const double g = ground.at(p.e, p.n);
      if (std::isnan(g)) continue;
      worst = std::max(worst, g - p.u);
      ++checked;
    }
    // between the road's vertices: the terrain's own vertices under the road (where a coarse
    // terrain may bulge through a long road triangle) and points along every road edge that is
    // not vertical (those of slivers too: quantized positions, a few mm apart, flatten many slivers
    // into triangles of no plan area, whose edges are still edges of the road)
    AboveRoad between{ground, surface};
    for (const auto& p : terrain.v) between.sample(p.e, p.n);
    for (std::size_t t = 0; t + 2 < road.idx.size(); t += 3)
      for (int k = 0; k < 3; ++k) {
        const V3 &a = road.v[road.idx[t + std::size_t(k)]], &b = road.v[road.idx[t + std::size_t((k + 1) % 3)]];
        if (std::hypot(b.e - a.e, b.n - a.n) < 0.01) continue;
        for (int i = 1; i < 8; ++i) between.sample(a.e + (b.e - a.e) * i / 8.0, a.n + (b.n - a.n) * i / 8.0);
      }
    worstBetween = std::max(worstBetween, between.worst);
    checkedBetween += between.checked;
  }
  std::printf("measured (tiles, levels): road triangles per depth:");
  for (const auto& [depth, n] : roadTriangles) std::printf(" %d: %zu", depth, n);
  std::printf("; %zu coarse tiles with roads, terrain above a road vertex by at most %.4f m over %zu vertices, between them by %.4f m "
              "over %zu points\n",
              coarseTiles, worst, checked, worstBetween, checkedBetween);
  EXPECT_GE(roadTriangles.size(), 2u) << "roads only at one level";
  EXPECT_GT(coarseTiles, 0u);
  EXPECT_GT(checked, 100u);
  EXPECT_LE(worst, -0.04) << "a coarse tile's terrain rises over a road it draws";
  EXPECT_GT(checkedBetween, 5 * checked);
  // measured before the triangles were lifted whole: 0.66 m through long road triangles
  EXPECT_LE(worstBetween, -0.04) << "a coarse tile's terrain rises through a road between its vertices";
  // the tiles above the roads' first level say they omit them
  const json ts = json::parse(std::ifstream(out / "tiles" / "tileset.json"));
  EXPECT_GE(ts["root"]["geometricError"].get<double>(), 8 * 3.0) << "the root omits roads at least 3 m wide";
}

TEST(RoadsE2E, BuildingsInTheLineageAreAddedAgain) {
  json d = description(coarseFile(), {{"mode", "grid"}}, json::object(), {{"ditch_depth", 0}});
  d["Build"][1]["id"] = "TerrainOnly";
  d["Build"].insert(d["Build"].begin() + 2, json{{"operation", "addBuildingsToMesh"}, {"input", "TerrainOnly"}, {"id", "TerrainMesh"},
                                                 {"args", {{"features", "LoadedBuildings"}}}});
  const fs::path out = scenario().dir / "e2e_buildings";
  App app;
  Diagnostics diags;
  app.build(writeJson(out, d), out, {}, diags);
  const auto meshes = readMeshes(out / "conformed.glb");
  EXPECT_EQ(meshes.size(), 3u);  // terrain, buildings, roads
  EXPECT_TRUE(meshes.count("TerrainMesh"));  // the buildings mesh carries its block's id
}

// Roads added to a flattened terrain (heightmap -> buildings -> flattenTerrain -> roads ->
// conform): the conformed terrain keeps the building pads (flat within 1 cm over each
// footprint) and has every property of the road corridor checked above.
TEST(RoadsE2E, RoadsOnAFlattenedTerrainKeepThePads) {
  json d = description(coarseFile(), {{"mode", "adaptive"}, {"max_error", 0.5}}, {{"max_cross_slope", kMaxCross}}, json::object());
  d["Build"][1]["id"] = "TerrainOnly";
  d["Build"].insert(d["Build"].begin() + 2, json{{"operation", "addBuildingsToMesh"}, {"input", "TerrainOnly"}, {"id", "TerrainBuildings"},
                                                 {"args", {{"features", "LoadedBuildings"}}}});
  d["Build"].insert(d["Build"].begin() + 3, json{{"operation", "flattenTerrain"}, {"input", "TerrainBuildings"}, {"id", "TerrainMesh"},
                                                 {"args", {{"transition", 3}}}});
  const fs::path out = scenario().dir / "e2e_flattened";
  App app;
  Diagnostics diags;
  app.build(writeJson(out, d), out, {}, diags);
  checkConformed(out);
  const auto meshes = readMeshes(out / "conformed.glb");
  EXPECT_EQ(meshes.size(), 3u);  // terrain, buildings, roads
  EXPECT_TRUE(meshes.count("TerrainBuildings"));
  const Surface terrain(meshes.at("TerrainConformed"));
  const RegionOptions& o = scenario().region;
  double originalSpread = 0;
  for (int i = 0; i < 3; ++i) {  // the scenario's three 10 m x 8 m buildings
    const double x0 = o.x0 + 30 + 20 * i, y0 = o.y0 + 370;
    double lo = 1e300, hi = -1e300, olo = 1e300, ohi = -1e300;
    for (double y = y0 + 0.05; y < y0 + 8; y += 0.7)
      for (double x = x0 + 0.05; x < x0 + 10; x += 0.7) {
        const double z = terrain.at(x, y), z0 = regionHeight(o, x, y);
        ASSERT_FALSE(std::isnan(z));
        lo = std::min(lo, z), hi = std::max(hi, z), olo = std::min(olo, z0), ohi = std::max(ohi, z0);
      }
    EXPECT_LE(hi - lo, 0.01) << "building " << i << ": its pad is gone";
    originalSpread = std::max(originalSpread, ohi - olo);
  }
  EXPECT_GT(originalSpread, 0.05) << "the ground under the buildings was not flat before";
}

// Thesis 5.2 on synthetic LiDAR with known roads: centrelines 3 m off (plus a 1.5 m wobble),
// no widths. Every road is refined; on straight stretches (away from junctions and ends) the
// refined centreline is within 0.5 m of the true one, and the width within 0.5 m.
TEST(RoadExtract, SyntheticWidthAndCentrelineWithinHalfAMetre) {
  const Scenario& s = scenario();
  const FeatureSet input = coarse(*s.roads, 3.0, 1.5);
  Diagnostics diags;
  const auto ex = extractRoads(input, *s.cloud, ExtractOptions{}, diags, "/Build/0", "RefinedRoads");
  ASSERT_EQ(ex.size(), s.roads->features.size());
  std::size_t straight = 0;
  for (const auto& e : ex) {
    ASSERT_TRUE(e.refined) << "road " << e.feature;
    EXPECT_NEAR(e.width, s.truth.widths[e.feature], 0.5) << "road " << e.feature;
    const Line& truth = s.truth.lines[e.feature];
    const auto sts = stations(e.centreline, 1.0);
    for (std::size_t k = 10; k + 10 < sts.size(); ++k) {
      if (s.truth.nearOther(e.feature, sts[k].x, sts[k].y, 20.0)) continue;
      // straight: the truth's direction changes by < 3 degrees over +-10 m
      const auto& p = sts[k - 10];
      const auto& q = sts[k + 10];
      if (std::fabs(p.le * q.ln - p.ln * q.le) > std::sin(3.0 * M_PI / 180)) continue;
      EXPECT_LT(distToLine(truth, sts[k].x, sts[k].y), 0.5) << "road " << e.feature << " at " << sts[k].x << ", " << sts[k].y;
      ++straight;
    }
  }
  EXPECT_GT(straight, 300u);
  // The input was 3 m off: the refinement really moved the lines.
  const FeatureSet refined = refinedFeatures(input, ex);
  EXPECT_EQ(refined.fieldIndex("tg_refined") >= 0, true);
  EXPECT_GT(refined.features.size(), 0u);
}

// Flat fields (thesis fig. 6.10): the same lines moved 60 m off the roads find (almost) nothing,
// while the thesis's own rule (no edge, planarity or width checks) accepts most scan lines there.
TEST(RoadExtract, FewFalsePositivesAwayFromRoads) {
  const Scenario& s = scenario();
  const FeatureSet decoys = coarse(*s.roads, 60.0, 0.0);
  auto accepted = [&](const ExtractOptions& o) {
    Diagnostics diags;
    std::size_t n = 0, a = 0;
    for (const auto& e : extractRoads(decoys, *s.cloud, o, diags, "/Build/0", "X"))
      for (const auto& sc : e.scans) {
        bool far = true;  // stations near a real road (other streets of the town) are not counted
        for (const auto& t : s.truth.lines) far = far && distToLine(t, sc.station[0], sc.station[1]) > 20.0;
        if (!far) continue;
        ++n;
        a += sc.accepted;
      }
    return double(a) / double(std::max<std::size_t>(n, 1));
  };
  ExtractOptions thesis;
  thesis.minEdgeDrop = thesis.maxRoughness = thesis.proximityWeight = 0;
  thesis.maxWidth = 100;
  thesis.maxShift = 100;
  thesis.skipJunctions = false;
  const double ours = accepted(ExtractOptions{}), theirs = accepted(thesis);
  EXPECT_LT(ours, 0.15);
  EXPECT_GT(theirs, 0.4);
}

// OSM XML (GDAL's OSM driver, layer "lines"): width from the width tag, else lanes x lane width,
// else the class table; footways left out by default, kept when asked for.
TEST(RoadSources, OsmWidthLanesAndClasses) {
  const Scenario& s = scenario();
  const fs::path osm = s.dir / "roads.osm";
  {
    const Transformer toWgs(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4326"));
    const RegionLayout lay = regionLayout(s.region);
    std::ofstream f(osm);
    f << "<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='test'>\n";
    int id = 1;
    auto node = [&](double x, double y) {
      auto ll = toWgs.transform(x, y);  // lon, lat (PROJ normalised for visualisation)
      f << "<node id='" << id << "' version='1' lat='" << std::setprecision(12) << ll[1] << "' lon='" << ll[0] << "'/>\n";
      return id++;
    };
    struct W { const char* highway; const char* extra; double dy; };
    const W ways[] = {{"primary", "<tag k='width' v='8.5'/>", -60}, {"secondary", "<tag k='lanes' v='3'/>", -20},
                      {"residential", "", 20}, {"footway", "", 60}};
    std::vector<std::pair<int, int>> ends;
    for (const W& w : ways) ends.emplace_back(node(lay.townX - 80, lay.townY + w.dy), node(lay.townX + 80, lay.townY + w.dy));
    int wid = 1000;
    for (std::size_t i = 0; i < 4; ++i)
      f << "<way id='" << wid++ << "' version='1'><nd ref='" << ends[i].first << "'/><nd ref='" << ends[i].second << "'/><tag k='highway' v='"
        << ways[i].highway << "'/><tag k='name' v='Road " << i << "'/>" << ways[i].extra << "</way>\n";
    f << "</osm>\n";
  }
  const auto lines = load<FeatureSet>(osm, "OSM", "", "lines");
  ASSERT_EQ(lines->features.size(), 4u);
  ElevationRaster dem = *load<ElevationRaster>(s.files.dem, "GTiff", "EPSG:3946");
  const auto terrain = meshTerrain(dem, TerrainMeshSettings{});
  Diagnostics diags;
  RoadOptions o;
  const RoadBuild b = buildRoads(*terrain, *lines, o, diags, "/Build/1", "R");
  const auto& t = *b.mesh.table;
  auto col = [&](const std::string& n) {
    for (std::size_t i = 0; i < t.fields.size(); ++i)
      if (t.fields[i].name == n) return i;
    ADD_FAILURE() << "no column " << n;
    return std::size_t(0);
  };
  ASSERT_EQ(t.rows.size(), 3u);  // the footway is left out
  std::map<std::string, std::pair<double, std::string>> got;
  for (const auto& r : t.rows) got[std::get<std::string>(r[col("road_class")])] = {std::get<double>(r[col("width_m")]), std::get<std::string>(r[col("width_source")])};
  EXPECT_DOUBLE_EQ(got["primary"].first, 8.5);
  EXPECT_EQ(got["primary"].second, "attribute");
  EXPECT_DOUBLE_EQ(got["secondary"].first, 9.0);
  EXPECT_EQ(got["secondary"].second, "lanes");
  EXPECT_DOUBLE_EQ(got["residential"].first, defaultRoadWidths().at("residential"));
  EXPECT_EQ(got["residential"].second, "class");
  // The surface is as wide as asked: its plan area is about length x width.
  double area = 0;
  for (const auto& p : b.network.area) area += geom::area(p);
  EXPECT_NEAR(area, 160 * (8.5 + 9.0 + 5.0), 160 * 1.0);
  o.classes = {"footway", "primary"};
  o.widths = {{"footway", 2.5}};
  const RoadBuild b2 = buildRoads(*terrain, *lines, o, diags, "/Build/1", "R");
  EXPECT_EQ(b2.mesh.table->rows.size(), 2u);
}

namespace {

std::string buildError(const json& d, const std::string& name) {
  const fs::path out = scenario().dir / name;
  App app;
  Diagnostics diags;
  try {
    app.build(writeJson(out, d), out, {}, diags);
  } catch (const Error& e) {
    EXPECT_FALSE(fs::exists(out / "conformed.glb"));
    return e.what();
  }
  ADD_FAILURE() << "expected an error";
  return {};
}

}  // namespace

TEST(RoadErrors, NotLines) {
  json d = description(coarseFile(), {{"mode", "grid"}}, json::object(), json::object());
  d["Build"][2]["args"]["features"] = "LoadedBuildings";
  const std::string msg = buildError(d, "err_not_lines");
  EXPECT_NE(msg.find("no road to build"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not lines"), std::string::npos) << msg;
  EXPECT_NE(msg.find("TerrainWithRoads"), std::string::npos) << msg;
}

TEST(RoadErrors, NoRoadsInTheLineage) {
  const std::string msg = buildError(description(coarseFile(), {{"mode", "grid"}}, json::object(), json::object(), "TerrainMesh"), "err_lineage");
  EXPECT_NE(msg.find("conformTerrainToRoads needs a mesh made by addRoadsToMesh"), std::string::npos) << msg;
  EXPECT_NE(msg.find("TerrainConformed"), std::string::npos) << msg;
}

TEST(RoadErrors, BadArguments) {
  {
    const std::string msg = buildError(description(coarseFile(), {{"mode", "grid"}}, {{"spacing", 0}}, json::object()), "err_spacing");
    EXPECT_NE(msg.find("spacing"), std::string::npos) << msg;
  }
  {
    json d = description(coarseFile(), {{"mode", "grid"}}, json::object(), json::object());
    d["Build"][0]["args"]["pointcloud"] = "LoadedHeightMap";
    const std::string msg = buildError(d, "err_cloud");
    EXPECT_NE(msg.find("pointcloud"), std::string::npos) << msg;
    EXPECT_NE(msg.find("RefinedRoads"), std::string::npos) << msg;
  }
  {
    json d = description(coarseFile(), {{"mode", "grid"}}, {{"class_attribute", "hihgway"}}, json::object());
    const std::string msg = buildError(d, "err_field");
    EXPECT_NE(msg.find("no field 'hihgway'"), std::string::npos) << msg;
  }
  {
    json d = description(coarseFile(), {{"mode", "grid"}}, {{"classes", "motorway"}}, json::object());
    const std::string msg = buildError(d, "err_classes");
    EXPECT_NE(msg.find("of other classes"), std::string::npos) << msg;
  }
}

// The shipped road examples are valid descriptions; the ones on shared data also build (Delft is
// small: its GLB is validated).
TEST(RoadExamples, CheckAndBuildDelft) {
  App app;
  for (const char* ex : {"roads_synthetic.json", "roads_balzers.json", "roads_taunton.json", "roads_delft.json"}) {
    Diagnostics diags;
    (void)app.check(test::sourceDir() / "examples" / ex, {}, diags, false);
    EXPECT_FALSE(diags.hasErrors()) << ex;
  }
  TG_REQUIRE_SHARED(delft, "delft/ahn3_cropped_1.las");
  const fs::path out = scenario().dir / "example_delft";
  Diagnostics diags;
  const auto report = app.build(test::sourceDir() / "examples" / "roads_delft.json", out,
                                {{"data", delft.parent_path().string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  const auto rep = test::validateGltf(report.outputs[0].file);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
  const auto meshes = readMeshes(report.outputs[0].file);
  EXPECT_TRUE(meshes.count("TerrainWithRoads"));
}
