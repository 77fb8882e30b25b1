// Output format QUANTIZED_MESH (issue 16 item 3): quantized-mesh-1.0 terrain and its image
// pyramid. A decoder written here from the specification (CesiumGS/quantized-mesh README; it
// shares no code with src/tiles/quantized_mesh.cpp) reads every tile layer.json lists and checks
// the header (min / max heights, bounding sphere, horizon occlusion point), the vertex and index
// data, the edge lists, both extensions, the heights against the DEM (read here with GDAL)
// within the level's declared error, and that neighbouring tiles share identical edge vertices;
// `check` refuses the format without a terrain; CesiumJS (headless harness) loads layer.json
// with the image layer and draws it.
#include <gtest/gtest.h>
#include <zlib.h>

#include <gdal.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

constexpr double kA = 6378137.0, kF = 1.0 / 298.257223563, kPi = 3.14159265358979323846;

const fs::path& region() {
  static const fs::path dir = [] {
    const fs::path d = test::scratchDir("qmesh_region");
    RegionOptions o;
    o.width = o.height = 400;
    o.resolution = 2;
    o.orthoResolution = 1;
    o.lasDensity = 0;
    generateRegion(o, d);
    return d;
  }();
  return dir;
}

fs::path description(const std::string& name, const json& data, const json& constraints) {
  const fs::path dir = test::scratchDir("qmesh_" + name);
  const json d = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (region() / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
        {{"id", "Ortho"}, {"type", "localAccess"}, {"path", (region() / "ortho.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "LoadedHeightMap"}}, {{"source", "Ortho"}, {"id", "Image"}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}}}},
      {"Outputs", {{{"format", "QUANTIZED_MESH"}, {"data", data}, {"file", "qm/layer.json"}, {"constraints", constraints}}}}};
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << d.dump(2);
  return p;
}

// ---- the decoder (from the specification) ------------------------------------------------------

std::vector<std::uint8_t> gunzip(const std::string& in) {
  std::vector<std::uint8_t> out;
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) return out;
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = uInt(in.size());
  std::uint8_t buf[65536];
  int rc = Z_OK;
  while (rc == Z_OK) {
    zs.next_out = buf;
    zs.avail_out = sizeof buf;
    rc = inflate(&zs, Z_NO_FLUSH);
    out.insert(out.end(), buf, buf + (sizeof buf - zs.avail_out));
  }
  inflateEnd(&zs);
  if (rc != Z_STREAM_END) out.clear();
  return out;
}

struct Tile {
  double centre[3], minH, maxH, sphere[4], horizon[3];
  std::vector<int> u, v, h;
  std::vector<std::uint32_t> indices;
  std::vector<std::uint32_t> edges[4];  // west, south, east, north
  std::vector<std::uint8_t> normals;    // extension 1
  std::vector<std::uint8_t> water;      // extension 2
  bool ok = false;
  std::string why;
  // as CesiumJS decodes it (QuantizedMeshTerrainData: Math.lerp(minimumHeight, maximumHeight, h / 32767))
  [[nodiscard]] double height(std::size_t k) const {
    const double t = double(h[k]) / 32767.0;
    return (1.0 - t) * minH + t * maxH;
  }
};

Tile decode(const std::vector<std::uint8_t>& b) {
  Tile t;
  std::size_t pos = 0;
  auto need = [&](std::size_t n) {
    if (pos + n > b.size()) throw std::runtime_error("truncated at " + std::to_string(pos));
  };
  auto f64 = [&] { need(8); double v; std::memcpy(&v, &b[pos], 8); pos += 8; return v; };
  auto f32 = [&] { need(4); float v; std::memcpy(&v, &b[pos], 4); pos += 4; return double(v); };
  auto u32 = [&] { need(4); std::uint32_t v; std::memcpy(&v, &b[pos], 4); pos += 4; return v; };
  auto u16 = [&] { need(2); std::uint16_t v; std::memcpy(&v, &b[pos], 2); pos += 2; return v; };
  try {
    for (double& c : t.centre) c = f64();
    t.minH = f32();
    t.maxH = f32();
    for (double& c : t.sphere) c = f64();
    for (double& c : t.horizon) c = f64();
    if (pos != 88) throw std::runtime_error("header is not 88 bytes");
    const std::uint32_t n = u32();
    for (auto* arr : {&t.u, &t.v, &t.h}) {
      int acc = 0;
      for (std::uint32_t k = 0; k < n; ++k) {
        const int z = u16();
        acc += (z >> 1) ^ (-(z & 1));
        arr->push_back(acc);
      }
    }
    const bool wide = n > 65536;
    if (pos % (wide ? 4 : 2)) pos += (wide ? 4 : 2) - pos % (wide ? 4 : 2);
    const std::uint32_t triangles = u32();
    std::uint32_t highest = 0;
    for (std::uint32_t k = 0; k < 3 * triangles; ++k) {
      const std::uint32_t code = wide ? u32() : u16();
      t.indices.push_back(highest - code);
      if (code == 0) ++highest;
    }
    for (auto& e : t.edges) {
      const std::uint32_t c = u32();
      for (std::uint32_t k = 0; k < c; ++k) e.push_back(wide ? u32() : u16());
    }
    while (pos < b.size()) {
      need(5);
      const int id = b[pos++];
      const std::uint32_t len = u32();
      need(len);
      std::vector<std::uint8_t> data(b.begin() + std::ptrdiff_t(pos), b.begin() + std::ptrdiff_t(pos + len));
      pos += len;
      if (id == 1) t.normals = std::move(data);
      else if (id == 2) t.water = std::move(data);
    }
    t.ok = true;
  } catch (const std::exception& e) {
    t.why = e.what();
  }
  return t;
}

std::array<double, 3> ecef(double lon, double lat, double h) {
  const double e2 = kF * (2 - kF), lo = lon * kPi / 180, la = lat * kPi / 180;
  const double nr = kA / std::sqrt(1 - e2 * std::sin(la) * std::sin(la));
  return {(nr + h) * std::cos(la) * std::cos(lo), (nr + h) * std::cos(la) * std::sin(lo), (nr * (1 - e2) + h) * std::sin(la)};
}

// The DEM, read with GDAL; bilinear heights on every s-th cell (cells at multiples of s), NaN
// unless the four cells hold data.
struct Dem {
  int w = 0, h = 0;
  double gt[6]{};
  std::vector<float> z;
  double noData = -1e30;
  explicit Dem(const fs::path& file) {
    GDALAllRegister();
    GDALDatasetH ds = GDALOpen(file.string().c_str(), GA_ReadOnly);
    if (!ds) return;
    w = GDALGetRasterXSize(ds), h = GDALGetRasterYSize(ds);
    GDALGetGeoTransform(ds, gt);
    GDALRasterBandH b = GDALGetRasterBand(ds, 1);
    int has = 0;
    const double nd = GDALGetRasterNoDataValue(b, &has);
    if (has) noData = nd;
    z.resize(std::size_t(w) * std::size_t(h));
    if (GDALRasterIO(b, GF_Read, 0, 0, w, h, z.data(), w, h, GDT_Float32, 0, 0) != CE_None) z.clear();
    GDALClose(ds);
  }
  [[nodiscard]] double at(double x, double y, int s) const {
    const double c = (x - gt[0]) / gt[1] - 0.5, r = (y - gt[3]) / gt[5] - 0.5;
    const double fc = c / s, fr = r / s;
    const int i0 = int(std::floor(fc)), j0 = int(std::floor(fr));
    double sum = 0;
    for (int q = 0; q < 4; ++q) {
      const long long ci = (i0 + (q & 1)) * static_cast<long long>(s), ri = (j0 + (q >> 1)) * static_cast<long long>(s);
      if (ci < 0 || ri < 0 || ci >= w || ri >= h) return NAN;
      const float v = z[std::size_t(ri) * std::size_t(w) + std::size_t(ci)];
      if (std::isnan(v) || v == noData) return NAN;
      sum += double(v) * ((q & 1) ? fc - i0 : 1 - (fc - i0)) * ((q >> 1) ? fr - j0 : 1 - (fr - j0));
    }
    return sum;
  }
};

struct Layer {
  json layer;
  fs::path dir;
  std::map<std::array<int, 3>, Tile> tiles;  // (level, x, y)
  std::size_t gzipped = 0;
};

Layer readLayer(const fs::path& dir) {
  Layer L;
  L.dir = dir;
  L.layer = json::parse(test::readFile(dir / "layer.json"));
  const json& av = L.layer["available"];
  for (std::size_t l = 0; l < av.size(); ++l)
    for (const auto& r : av[l])
      for (int y = r["startY"].get<int>(); y <= r["endY"].get<int>(); ++y)
        for (int x = r["startX"].get<int>(); x <= r["endX"].get<int>(); ++x) {
          const std::string raw = test::readFile(dir / std::to_string(l) / std::to_string(x) / (std::to_string(y) + ".terrain"));
          std::vector<std::uint8_t> bytes;
          if (raw.size() > 2 && std::uint8_t(raw[0]) == 0x1f && std::uint8_t(raw[1]) == 0x8b) {
            bytes = gunzip(raw);
            ++L.gzipped;
          } else {
            bytes.assign(raw.begin(), raw.end());
          }
          L.tiles[{int(l), x, y}] = decode(bytes);
        }
  return L;
}

struct Built {
  fs::path out;
  App::BuildReport report;
  Layer layer;
};

const Built& built() {
  static const Built b = [] {
    Built r;
    const fs::path d = description("build", {"TerrainMesh", "Image"}, json::object());
    r.out = d.parent_path() / "out";
    Diagnostics diags;
    App app;
    r.report = app.build(d, r.out, {}, diags);
    EXPECT_FALSE(diags.hasErrors());
    r.layer = readLayer(r.out / "qm");
    return r;
  }();
  return b;
}

}  // namespace

TEST(QuantizedMesh, LayerJsonListsEveryTileAndItsParents) {
  const Built& b = built();
  const json& L = b.layer.layer;
  EXPECT_EQ(L["tilejson"], "2.1.0");
  EXPECT_EQ(L["format"], "quantized-mesh-1.0");
  EXPECT_EQ(L["scheme"], "tms");
  EXPECT_EQ(L["projection"], "EPSG:4326");
  EXPECT_EQ(L["tiles"][0], "{z}/{x}/{y}.terrain?v={version}");
  EXPECT_EQ(L["extensions"], json({"octvertexnormals", "watermask"}));
  const json& av = L["available"];
  ASSERT_EQ(av.size(), L["maxzoom"].get<std::size_t>() + 1);
  EXPECT_EQ(av[0][0], json({{"startX", 0}, {"startY", 0}, {"endX", 1}, {"endY", 0}}));  // the whole globe at level 0
  // 400 m at 2 m cells, 64 samples a tile: level 18 has a lattice step of 1.19 m <= 2 m, 17 of 2.39 m
  EXPECT_EQ(L["maxzoom"], 18);
  for (const auto& [key, t] : b.layer.tiles) {
    EXPECT_TRUE(t.ok) << key[0] << "/" << key[1] << "/" << key[2] << ": " << t.why;
    if (key[0] > 0) {
      EXPECT_TRUE(b.layer.tiles.count({key[0] - 1, key[1] / 2, key[2] / 2})) << "no parent of " << key[0] << "/" << key[1] << "/" << key[2];
    }
  }
  EXPECT_EQ(b.layer.gzipped, b.layer.tiles.size()) << "every tile is gzip-compressed";
  // no other .terrain file in the folder
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(b.out / "qm"))
    if (e.path().extension() == ".terrain") ++files;
  EXPECT_EQ(files, b.layer.tiles.size());
  ASSERT_EQ(b.report.outputs.size(), 1u);
  EXPECT_GT(b.report.outputs[0].triangles, 0u);
  std::printf("[ qmesh ] %zu tiles, %ju bytes (terrain + images), %zu triangles; %s\n", b.layer.tiles.size(),
              std::uintmax_t(b.report.outputs[0].bytes), b.report.outputs[0].triangles, b.report.outputs[0].note.c_str());
}

// Every tile of `layer` against the specification; returns how many horizon checks ran.
std::size_t expectWellFormed(const Layer& layer) {
  std::mt19937 rng(7);
  std::size_t occlusionChecks = 0;
  for (const auto& [key, t] : layer.tiles) {
    EXPECT_TRUE(t.ok) << t.why;
    if (!t.ok) continue;
    const std::string name = std::to_string(key[0]) + "/" + std::to_string(key[1]) + "/" + std::to_string(key[2]);
    const std::size_t n = t.u.size();
    EXPECT_GT(n, 2u) << name;
    EXPECT_EQ(t.indices.size() % 3, 0u);
    double lo = 1e300, hi = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      EXPECT_TRUE(t.u[k] >= 0 && t.u[k] <= 32767 && t.v[k] >= 0 && t.v[k] <= 32767 && t.h[k] >= 0 && t.h[k] <= 32767) << name;
      lo = std::min(lo, t.height(k));
      hi = std::max(hi, t.height(k));
    }
    // header heights: the level's quantum q (a power of two) apart 32767 times, minHeight the
    // multiple of q at or below the lowest vertex, maxHeight at or above the highest
    const double hq = (t.maxH - t.minH) / 32767.0;
    int exponent = 0;
    EXPECT_EQ(std::frexp(hq, &exponent), 0.5) << name << " quantum " << hq;
    EXPECT_EQ(hq, layer.layer["theatergen"]["levels"][std::size_t(key[0])]["height_quantum_m"].get<double>()) << name;
    EXPECT_EQ(std::fmod(t.minH, hq), 0.0) << name;
    EXPECT_GE(lo, t.minH - 1e-9) << name;
    EXPECT_LE(lo, t.minH + hq + 1e-9) << name;  // the lowest vertex rounded up to the next multiple at most
    EXPECT_LE(hi, t.maxH + 1e-9) << name;
    // indices valid, triangles counter-clockwise in (u, v), every vertex used
    std::vector<char> used(n, 0);
    for (std::size_t k = 0; k < t.indices.size(); k += 3) {
      const auto a = t.indices[k], c = t.indices[k + 1], d = t.indices[k + 2];
      EXPECT_TRUE(a < n && c < n && d < n) << name;
      if (a >= n || c >= n || d >= n) continue;
      const double area = double(t.u[c] - t.u[a]) * (t.v[d] - t.v[a]) - double(t.v[c] - t.v[a]) * (t.u[d] - t.u[a]);
      EXPECT_GT(area, 0) << name << " triangle " << k / 3;
      used[a] = used[c] = used[d] = 1;
    }
    EXPECT_TRUE(std::all_of(used.begin(), used.end(), [](char c) { return c != 0; })) << name;
    // edge lists: exactly the vertices on each side
    const int side[4][2] = {{0, 0}, {1, 0}, {0, 32767}, {1, 32767}};  // (coordinate: 0 = u, 1 = v; value)
    for (int e = 0; e < 4; ++e) {
      std::set<std::uint32_t> want, got(t.edges[e].begin(), t.edges[e].end());
      for (std::size_t k = 0; k < n; ++k)
        if ((side[e][0] == 0 ? t.u[k] : t.v[k]) == side[e][1]) want.insert(std::uint32_t(k));
      EXPECT_EQ(got, want) << name << " edge " << e;
      EXPECT_EQ(got.size(), t.edges[e].size()) << name << " edge " << e << " lists a vertex twice";
      EXPECT_GE(got.size(), 2u) << name << " edge " << e;
    }
    // extensions
    EXPECT_EQ(t.normals.size(), 2 * n) << name;
    EXPECT_TRUE(t.water.size() == 1 || t.water.size() == 65536) << name;
    // bounding sphere holds every vertex; the horizon occlusion point is occluded only where every
    // vertex is (random cameras around the tile, in the ellipsoid-scaled frame)
    const int level = key[0];
    const double deg = 180.0 / std::ldexp(1.0, level), west = -180 + key[1] * deg, south = -90 + key[2] * deg;
    std::vector<std::array<double, 3>> pts;
    for (std::size_t k = 0; k < n; ++k) {
      const auto p = ecef(west + t.u[k] / 32767.0 * deg, south + t.v[k] / 32767.0 * deg, t.height(k));
      EXPECT_LE(std::hypot(p[0] - t.sphere[0], p[1] - t.sphere[1], p[2] - t.sphere[2]), t.sphere[3] + 1e-6) << name;
      pts.push_back({p[0] / kA, p[1] / kA, p[2] / (kA * (1 - kF))});
    }
    const auto mid = ecef(west + deg / 2, south + deg / 2, 0);
    std::normal_distribution<double> g(0, 1);
    for (int trial = 0; trial < 200; ++trial) {
      const double r = 1.0 + std::ldexp(1.0, -level) * std::fabs(g(rng)) * 2;  // near the tile
      std::array<double, 3> c = {mid[0] / kA + g(rng) * 0.5 * deg / 57.3, mid[1] / kA + g(rng) * 0.5 * deg / 57.3,
                                 mid[2] / (kA * (1 - kF)) + g(rng) * 0.5 * deg / 57.3};
      const double cl = std::hypot(c[0], c[1], c[2]);
      for (double& x : c) x *= r / cl;
      // CesiumJS's EllipsoidalOccluder.isScaledSpacePointVisible
      const double vh2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] - 1;
      const double vt[3] = {t.horizon[0] - c[0], t.horizon[1] - c[1], t.horizon[2] - c[2]};
      const double vtDotVc = -(vt[0] * c[0] + vt[1] * c[1] + vt[2] * c[2]);
      const bool occluded = vtDotVc > vh2 && vtDotVc * vtDotVc / (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]) > vh2;
      if (!occluded) continue;
      ++occlusionChecks;
      for (const auto& p : pts) {
        // the vertex (on or above the unit sphere) is hidden when the segment to it passes through the sphere
        const double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        const double tc = -(c[0] * d[0] + c[1] * d[1] + c[2] * d[2]) / dd;
        const double q[3] = {c[0] + tc * d[0], c[1] + tc * d[1], c[2] + tc * d[2]};
        const bool hidden = tc > 0 && tc < 1 && q[0] * q[0] + q[1] * q[1] + q[2] * q[2] < 1.0;
        EXPECT_TRUE(hidden) << name << ": the horizon point is occluded, a vertex visible";
      }
    }
  }
  return occlusionChecks;
}

TEST(QuantizedMesh, EveryTileIsWellFormed) { EXPECT_GT(expectWellFormed(built().layer), 0u); }

struct HeightCounts {
  std::size_t vertices = 0, lattice = 0, outside = 0;
};

// Heights of every tile of `layer` against the DEM `demFile` (CRS `demCrs`, heights taken as
// ellipsoidal: a 2D CRS whose datum PROJ takes to WGS 84 without a shift).
HeightCounts expectHeightsOfTheDem(const Layer& layer, const fs::path& demFile, const std::string& demCrs, double leafBound) {
  const Dem dem(demFile);
  EXPECT_FALSE(dem.z.empty());
  const json& extras = layer.layer["theatergen"];
  const int N = extras["tile_samples"].get<int>();
  const Transformer toDem(Crs::fromUser("EPSG:4326"), Crs::fromUser(demCrs));
  std::size_t vertices = 0, lattice = 0, outside = 0;
  double worstVertex = 0, worstMesh = 0;
  const int deepest = layer.layer["maxzoom"].get<int>();
  for (const auto& [key, t] : layer.tiles) {
    const int level = key[0];
    const json& lv = extras["levels"][std::size_t(level)];
    const int s = lv["dem_stride"].get<int>();
    const double declared = lv["measured_error_m"].get<double>();
    const double quantum = lv["height_quantum_m"].get<double>();
    // the mesher's bound leaves room for the quantization: mesh + quantum / 2 within the level's bound
    EXPECT_LE(declared, lv["mesh_bound_m"].get<double>() + 1e-6);
    EXPECT_LE(lv["mesh_bound_m"].get<double>() + quantum / 2, lv["bound_m"].get<double>() + 1e-9);
    const double deg = 180.0 / std::ldexp(1.0, level), west = -180 + key[1] * deg, south = -90 + key[2] * deg;
    const double step = 180.0 / (double(N) * std::ldexp(1.0, level));
    const auto demAt = [&](long long gi, long long gj) {
      double x = -180.0 + double(gi) * step, y = -90.0 + double(gj) * step;
      toDem.transform(&x, &y, nullptr, 1);
      return dem.at(x, y, s);
    };
    // every vertex lies on the lattice and has the DEM's height there (heights in RGF93, which PROJ
    // takes to WGS 84 with a null shift: ellipsoidal = the DEM's)
    for (std::size_t k = 0; k < t.u.size(); ++k) {
      const long long i = std::llround(t.u[k] * double(N) / 32767.0), j = std::llround(t.v[k] * double(N) / 32767.0);
      EXPECT_EQ(t.u[k], std::lround(double(i) * 32767.0 / N));
      EXPECT_EQ(t.v[k], std::lround(double(j) * 32767.0 / N));
      const double z = demAt(key[1] * N + i, key[2] * N + j);
      if (std::isnan(z)) continue;
      worstVertex = std::max(worstVertex, std::fabs(t.height(k) - z));
      EXPECT_NEAR(t.height(k), z, quantum / 2 + 2e-3) << level << "/" << key[1] << "/" << key[2];
      ++vertices;
    }
    // the mesh at every lattice point, against the DEM: within the level's declared error
    for (std::size_t k = 0; k < t.indices.size(); k += 3) {
      const auto a = t.indices[k], c = t.indices[k + 1], d = t.indices[k + 2];
      const double ua = t.u[a], va = t.v[a], ub = t.u[c], vb = t.v[c], uc = t.u[d], vc = t.v[d];
      const double det = (ub - ua) * (vc - va) - (vb - va) * (uc - ua);
      const int i0 = int(std::floor(std::min({ua, ub, uc}) * N / 32767.0)), i1 = int(std::ceil(std::max({ua, ub, uc}) * N / 32767.0));
      const int j0 = int(std::floor(std::min({va, vb, vc}) * N / 32767.0)), j1 = int(std::ceil(std::max({va, vb, vc}) * N / 32767.0));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double pu = std::lround(i * 32767.0 / N), pv = std::lround(j * 32767.0 / N);
          const double l1 = ((ub - pu) * (vc - pv) - (vb - pv) * (uc - pu)) / det;
          const double l2 = ((uc - pu) * (va - pv) - (vc - pv) * (ua - pu)) / det;
          const double l3 = 1 - l1 - l2;
          if (l1 < -1e-12 || l2 < -1e-12 || l3 < -1e-12) continue;
          const double mesh = l1 * t.height(a) + l2 * t.height(c) + l3 * t.height(d);
          const double z = demAt(key[1] * N + i, key[2] * N + j);
          if (std::isnan(z)) {
            // well off the DEM (the lattice point's DEM cell more than 2 cells out): on the ellipsoid
            double x = west + pu / 32767 * deg, y = south + pv / 32767 * deg;
            toDem.transform(&x, &y, nullptr, 1);
            const double col = (x - dem.gt[0]) / dem.gt[1], row = (y - dem.gt[3]) / dem.gt[5];
            if ((col < -2 * s || row < -2 * s || col > dem.w + 2 * s || row > dem.h + 2 * s) &&
                std::fabs(t.height(a)) + std::fabs(t.height(c)) + std::fabs(t.height(d)) < 1e-9) {
              EXPECT_NEAR(mesh, 0.0, 1e-9);
              ++outside;
            }
            continue;
          }
          worstMesh = std::max(worstMesh, std::fabs(mesh - z) - declared);
          EXPECT_LE(std::fabs(mesh - z), declared + quantum / 2 + 2e-3) << level << "/" << key[1] << "/" << key[2] << " at " << i << "," << j;
          ++lattice;
        }
    }
    if (level == deepest) {
      EXPECT_EQ(lv["bound_m"].get<double>(), leafBound);  // the deepest level is meshed within max_error
    }
  }
  std::printf("[ qmesh ] %zu vertices within %.4f m of the DEM; %zu lattice points, worst over the declared error %.4f m; %zu off the DEM at 0\n",
              vertices, worstVertex, lattice, worstMesh, outside);
  return {vertices, lattice, outside};
}

TEST(QuantizedMesh, HeightsAgreeWithTheDemWithinTheLevelsError) {
  const HeightCounts c = expectHeightsOfTheDem(built().layer, region() / "dem.tif", "EPSG:3946", 0.5);
  EXPECT_GT(c.vertices, 1000u);
  EXPECT_GT(c.lattice, 10000u);
  EXPECT_GT(c.outside, 0u);
}

// Every same-level pair of neighbours of `layer` shares its edge vertices; returns the pairs.
std::size_t expectSharedEdges(const Layer& layer) {
  std::size_t pairs = 0, shared = 0, bitIdentical = 0;
  double worst = 0;
  for (const auto& [key, t] : layer.tiles)
    for (int dir = 0; dir < 2; ++dir) {  // 0: the tile to the east, 1: the tile to the north
      const auto it = layer.tiles.find({key[0], key[1] + (dir == 0), key[2] + (dir == 1)});
      if (it == layer.tiles.end()) continue;
      const Tile& o = it->second;
      // east edge of t (index 2) vs west edge of o (0); north of t (3) vs south of o (1)
      const auto& mine = t.edges[dir == 0 ? 2 : 3];
      const auto& theirs = o.edges[dir == 0 ? 0 : 1];
      std::map<int, std::size_t> along;  // the other coordinate -> vertex of o
      for (auto k : theirs) along[dir == 0 ? o.v[k] : o.u[k]] = k;
      EXPECT_EQ(mine.size(), theirs.size()) << key[0] << "/" << key[1] << "/" << key[2] << " dir " << dir;
      for (auto k : mine) {
        const int c = dir == 0 ? t.v[k] : t.u[k];
        const auto f = along.find(c);
        EXPECT_NE(f, along.end()) << "an edge vertex of " << key[0] << "/" << key[1] << "/" << key[2] << " has no twin";
        if (f == along.end()) continue;
        const double dh = std::fabs(t.height(k) - o.height(f->second));
        worst = std::max(worst, dh);
        // the same sample, the same multiple of the level's quantum: decoded as CesiumJS does (in
        // double from the float32 header), the same height but for the lerp's rounding
        EXPECT_LE(dh, 1e-9) << key[0] << "/" << key[1] << "/" << key[2] << " dir " << dir;
        bitIdentical += t.height(k) == o.height(f->second);
        EXPECT_EQ(t.normals[2 * k], o.normals[2 * f->second]);
        EXPECT_EQ(t.normals[2 * k + 1], o.normals[2 * f->second + 1]);
        ++shared;
      }
      ++pairs;
    }
  std::printf("[ qmesh ] %zu neighbour pairs, %zu shared edge vertices (%zu bit-identical), largest height difference %.3g m\n", pairs,
              shared, bitIdentical, worst);
  return pairs;
}

TEST(QuantizedMesh, NeighboursShareIdenticalEdgeVertices) { EXPECT_GT(expectSharedEdges(built().layer), 20u); }

TEST(QuantizedMesh, ImagePyramidMatchesTheTiling) {
  const Built& b = built();
  const json& im = b.layer.layer["theatergen"]["imagery"];
  ASSERT_TRUE(im.is_object());
  EXPECT_TRUE(fs::exists(b.out / "qm" / "imagery" / "tilemapresource.xml"));
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(b.out / "qm" / "imagery"))
    if (e.path().extension() == ".png") ++files;
  EXPECT_EQ(files, im["tiles"].get<std::size_t>());
  // 1 m orthophoto: level 17 has 0.66 m pixels north-south (18: 0.33 m)
  EXPECT_EQ(im["maxzoom"], 17);
  // a deep tile over the middle of the image is drawn (not transparent, not flat)
  const json r = im["rectangle"];
  const double lon = 0.5 * (r[0].get<double>() + r[2].get<double>()), lat = 0.5 * (r[1].get<double>() + r[3].get<double>());
  const int z = im["maxzoom"].get<int>();
  const double deg = 180.0 / std::ldexp(1.0, z);
  const fs::path png = b.out / "qm" / "imagery" / std::to_string(z) / std::to_string(int((lon + 180) / deg)) / (std::to_string(int((lat + 90) / deg)) + ".png");
  int w = 0, h = 0;
  const auto px = test::pixelsOf(png, w, h);
  ASSERT_EQ(w, 256) << png;
  ASSERT_EQ(h, 256);
  double mean = 0, var = 0;
  for (auto c : px) mean += c;
  mean /= double(px.size());
  for (auto c : px) var += (c - mean) * (c - mean);
  EXPECT_GT(var / double(px.size()), 25.0) << "a flat image tile";
}

TEST(QuantizedMesh, UncompressedTilesOnRequest) {
  const fs::path d = description("plain", {"TerrainMesh"}, {{"gzip", false}, {"max_level", 15}});
  Diagnostics diags;
  App app;
  app.build(d, d.parent_path() / "out", {}, diags);
  const Layer L = readLayer(d.parent_path() / "out" / "qm");
  EXPECT_EQ(L.layer["maxzoom"], 15);
  EXPECT_EQ(L.gzipped, 0u);
  ASSERT_FALSE(L.tiles.empty());
  for (const auto& [key, t] : L.tiles) EXPECT_TRUE(t.ok) << t.why;
  EXPECT_FALSE(fs::exists(d.parent_path() / "out" / "qm" / "imagery"));
}

TEST(QuantizedMesh, WaterMaskMarksTheLake) {
  RegionOptions ro;
  ro.width = ro.height = 400;
  ro.resolution = 2;
  const RegionLayout lake = regionLayout(ro);
  ASSERT_GT(lake.lakeMinRadius, 10.0);
  const fs::path d = description("water", {"TerrainMesh"}, {{"water_level", lake.waterLevel + 0.01}});
  Diagnostics diags;
  App app;
  app.build(d, d.parent_path() / "out", {}, diags);
  const Layer L = readLayer(d.parent_path() / "out" / "qm");
  const Dem dem(region() / "dem.tif");
  const Transformer toDem(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:3946"));
  const int deepest = L.layer["maxzoom"].get<int>();
  std::size_t masks = 0, water = 0, inLake = 0;
  for (const auto& [key, t] : L.tiles) {
    if (key[0] != deepest) continue;
    ASSERT_TRUE(t.water.size() == 1 || t.water.size() == 65536);
    const double deg = 180.0 / std::ldexp(1.0, deepest), west = -180 + key[1] * deg, north = -90 + (key[2] + 1) * deg;
    for (int py = 0; py < 256; ++py)
      for (int px = 0; px < 256; ++px) {
        const std::uint8_t m = t.water.size() == 1 ? t.water[0] : t.water[std::size_t(py) * 256 + std::size_t(px)];
        double x = west + (px + 0.5) / 256 * deg, y = north - (py + 0.5) / 256 * deg;  // rows north to south
        toDem.transform(&x, &y, nullptr, 1);
        if (std::hypot(x - lake.lakeX, y - lake.lakeY) < lake.lakeMinRadius - 4) {
          EXPECT_EQ(m, 255) << "dry in the lake";
          ++inLake;
        }
        if (m == 255) {
          ++water;
          const double z = dem.at(x, y, 1);
          if (!std::isnan(z)) {
            EXPECT_LE(z, lake.waterLevel + 0.5) << "water above the level";
          }
        }
      }
    if (t.water.size() == 65536) ++masks;
  }
  EXPECT_GT(masks, 0u);
  EXPECT_GT(inLake, 1000u);
  EXPECT_GE(water, inLake);
  std::printf("[ qmesh ] water mask: %zu tiles with a 256 x 256 mask, %zu water pixels, %zu in the lake\n", masks, water, inLake);
}

TEST(QuantizedMesh, WhatTheFormatCannotHoldIsACheckError) {
  App app;
  struct Case {
    json data, constraints;
    std::string pointer;
  };
  const std::vector<Case> cases = {
      {{"LoadedHeightMap"}, json::object(), "/Outputs/0/data/0"},   // an elevation, no terrain model
      {{"Image"}, json::object(), "/Outputs/0/data"},                // an image alone: no terrain
      {{"TerrainMesh"}, {{"tile_samples", 256}}, "/Outputs/0/constraints/tile_samples"},  // 257^2 vertices: over 16-bit indices
      {{"TerrainMesh"}, {{"image_format", "webp"}}, "/Outputs/0/constraints/image_format"},
      {{"TerrainMesh"}, {{"tiles", {2, 2}}}, "/Outputs/0/constraints/tiles"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path d = description("check_" + std::to_string(i), cases[i].data, cases[i].constraints);
    Diagnostics diags;
    app.check(d, {}, diags);
    ASSERT_TRUE(diags.hasErrors()) << cases[i].data.dump();
    bool found = false;
    for (const auto& it : diags.items()) found = found || it.pointer == cases[i].pointer;
    EXPECT_TRUE(found) << cases[i].pointer << ": " << diags.items().front().format();
    // and build writes nothing
    Diagnostics bd;
    EXPECT_THROW(app.build(d, d.parent_path() / "out", {}, bd), Error);
    EXPECT_FALSE(fs::exists(d.parent_path() / "out" / "qm" / "layer.json"));
  }
}

TEST(QuantizedMesh, ChromiumDrawsTheTerrainWithItsImageLayer) {
  TG_REQUIRE_CESIUM();
  const Built& b = built();
  test::CesiumCheckOptions o;
  o.backdrop = false;
  o.screenshot = b.out / "qmesh.png";
  const auto r = test::cesiumCheck(b.out / "qm" / "layer.json", o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_TRUE(r.report["ok"].get<bool>()) << r.output;
  ASSERT_TRUE(r.report["terrain"].is_object()) << r.output;
  EXPECT_GT(r.report["terrain"]["tilesLoaded"].get<int>(), 4) << r.output;
  EXPECT_TRUE(r.report["terrain"]["imagery"].get<bool>());
  EXPECT_EQ(r.report["failures"].size(), 0u) << r.output;
  EXPECT_GT(r.report["nonBackgroundFraction"].get<double>(), 0.05) << r.output;
  int w = 0, h = 0;
  const auto px = test::pixelsOf(o.screenshot, w, h);
  ASSERT_FALSE(px.empty());
  double mean = 0, var = 0;
  for (auto c : px) mean += c;
  mean /= double(px.size());
  for (auto c : px) var += (c - mean) * (c - mean);
  var /= double(px.size());
  EXPECT_GT(var, 100.0) << "the screenshot is flat";
  std::printf("[ qmesh ] CesiumJS: %d terrain tiles loaded, %.4f of the view drawn, pixel variance %.1f, %.1f s\n",
              r.report["terrain"]["tilesLoaded"].get<int>(), r.report["nonBackgroundFraction"].get<double>(), var,
              r.report["seconds"].get<double>());
}

TEST(QuantizedMesh, TheExampleBuilds) {
  // the example's 2 km region, at 10 m (a few seconds): it checks clean and builds
  const fs::path data = test::scratchDir("qmesh_example_region");
  RegionOptions ro;
  ro.resolution = 10;
  ro.orthoResolution = 5;
  ro.lasDensity = 0;
  ro.vectors = false;
  generateRegion(ro, data);
  App app;
  Diagnostics diags;
  const fs::path example = test::sourceDir() / "examples" / "quantized_mesh.json";
  app.check(example, {{"data", data.string()}}, diags);
  for (const auto& d : diags.items())
    if (d.severity == Severity::Error) ADD_FAILURE() << d.format();
  const fs::path out = test::scratchDir("qmesh_example_out");
  app.build(example, out, {{"data", data.string()}}, diags);
  const Layer L = readLayer(out / "terrain");
  EXPECT_EQ(L.layer["maxzoom"], 15);  // 10 m cells: level 15's step is 9.5 m
  for (const auto& [key, t] : L.tiles) EXPECT_TRUE(t.ok) << t.why;
  EXPECT_TRUE(fs::exists(out / "terrain" / "imagery" / "tilemapresource.xml"));
  EXPECT_EQ(L.layer["theatergen"]["imagery"]["format"], "jpg");
}

TEST(QuantizedMesh, ADegreeDemWithNoDataAndAnImageInItsUtmZone) {
  // khlong_toei: a 1" DEM in EPSG:4326, half NoData (the river), and a Sentinel-2 image in UTM 47N
  TG_REQUIRE_SHARED(dem, "khlong_toei/dem_nasa_1arcsec.tif");
  TG_REQUIRE_SHARED(img, "khlong_toei/sentinel2_rgb_10m.tif");
  const fs::path dir = test::scratchDir("qmesh_khlong");
  const json d = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}, {"format", "GTiff"}},
        {{"id", "S2"}, {"type", "localAccess"}, {"path", img.string()}, {"format", "GTiff"}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "LoadedDem"}}, {{"source", "S2"}, {"id", "Image"}}}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "LoadedDem"}, {"id", "Terrain"}, {"args", {{"mode", "adaptive"}, {"max_error", 1.0}}}}}},
      {"Outputs", {{{"format", "QUANTIZED_MESH"}, {"data", {"Terrain", "Image"}}, {"file", "qm/layer.json"}, {"constraints", {{"max_error", 1.0}}}}}}};
  std::ofstream(dir / "khlong.json") << d.dump(2);
  Diagnostics diags;
  App app;
  const auto report = app.build(dir / "khlong.json", dir / "out", {}, diags);
  ASSERT_FALSE(diags.hasErrors());
  const Layer L = readLayer(dir / "out" / "qm");
  ASSERT_GT(L.tiles.size(), 10u);
  EXPECT_GT(expectWellFormed(L), 0u);
  const HeightCounts c = expectHeightsOfTheDem(L, dem, "EPSG:4326", 1.0);
  EXPECT_GT(c.vertices, 500u);
  EXPECT_GT(c.outside, 0u);
  EXPECT_GT(expectSharedEdges(L), 10u);
  EXPECT_GT(L.layer["theatergen"]["imagery"]["tiles"].get<int>(), 0);
  std::printf("[ qmesh ] khlong_toei: %zu tiles, maxzoom %d; %s\n", L.tiles.size(), L.layer["maxzoom"].get<int>(), report.outputs[0].note.c_str());
}

TEST(QuantizedMesh, CompoundCrsHeightsGoThroughTheGeoid) {
  // the same DEM declared EGM96 heights (EPSG:3946+5773): every tile is the 2D build's raised by
  // the geoid undulation there (about 49.5 m near Lyon, EGM96 in Debian's proj-data)
  const fs::path dir = test::scratchDir("qmesh_geoid");
  json d = json::parse(test::readFile(description("geoid_src", {"TerrainMesh"}, json::object())));
  d["Sources"][0]["crs"] = "EPSG:3946+5773";
  std::ofstream(dir / "geoid.json") << d.dump(2);
  Diagnostics diags;
  App app;
  app.build(dir / "geoid.json", dir / "out", {}, diags);
  const Layer L = readLayer(dir / "out" / "qm");
  const Layer& flat = built().layer;
  std::size_t compared = 0;
  double lo = 1e9, hi = -1e9;
  for (const auto& [key, t] : L.tiles) {
    if (key[0] != L.layer["maxzoom"].get<int>() || t.minH < 1) continue;  // tiles on the DEM alone (no sample at 0)
    const auto f = flat.tiles.find(key);
    ASSERT_NE(f, flat.tiles.end());
    const auto highest = [](const Tile& a) {
      double m = -1e300;
      for (std::size_t k = 0; k < a.h.size(); ++k) m = std::max(m, a.height(k));
      return m;
    };
    const double raised = highest(t) - highest(f->second);
    lo = std::min(lo, raised);
    hi = std::max(hi, raised);
    ++compared;
  }
  ASSERT_GT(compared, 5u);
  EXPECT_GT(lo, 45.0);
  EXPECT_LT(hi, 55.0);
  EXPECT_LT(hi - lo, 0.5) << "the undulation varies by centimetres over 400 m";
  std::printf("[ qmesh ] EGM96 heights: %zu tiles raised by %.3f to %.3f m\n", compared, lo, hi);
}
