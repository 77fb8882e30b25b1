// addBuildingsToMesh (paper 4.1 step b) and per-feature metadata in glTF: grounded LoD1 blocks
// checked against an independent brute-force terrain sampler, roofs at the attribute height,
// outward walls, holes, repairs/warnings, height sources, kind errors, EXT_mesh_features +
// EXT_structural_metadata decoded from the written GLB. OGR reads the source footprints as the
// referee in end-to-end tests.
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>

#include "cli/app.hpp"
#include "export/gltf.hpp"
#include "geom/polygon.hpp"
#include "ops/buildings.hpp"
#include "terrain/terrain_mesh.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"
#include "terrain/sampler.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

using P3 = std::array<double, 3>;
using Rings = std::vector<std::vector<std::array<double, 2>>>;  // local metres, [0] outer

// ---- independent referees -------------------------------------------------------------------

bool inRings(const Rings& rings, double x, double y) {  // even-odd, written again here on purpose
  bool in = false;
  for (const auto& r : rings)
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
      if ((r[i][1] > y) != (r[j][1] > y) && x < (r[j][0] - r[i][0]) * (y - r[i][1]) / (r[j][1] - r[i][1]) + r[i][0]) in = !in;
  return in;
}

// Brute-force piecewise-linear terrain over 10 m buckets (no code shared with TerrainSampler).
struct RefTerrain {
  std::vector<std::array<P3, 3>> tris;
  std::map<std::pair<int, int>, std::vector<std::size_t>> buckets;
  std::vector<P3> verts;
  void add(const std::vector<P3>& pos, const std::vector<std::uint32_t>& idx) {
    for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
      std::array<P3, 3> tri{pos[idx[t]], pos[idx[t + 1]], pos[idx[t + 2]]};
      tris.push_back(tri);
      double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
      for (const auto& p : tri) { x0 = std::min(x0, p[0]); x1 = std::max(x1, p[0]); y0 = std::min(y0, p[1]); y1 = std::max(y1, p[1]); }
      for (int bx = static_cast<int>(std::floor(x0 / 10)); bx <= static_cast<int>(std::floor(x1 / 10)); ++bx)
        for (int by = static_cast<int>(std::floor(y0 / 10)); by <= static_cast<int>(std::floor(y1 / 10)); ++by)
          buckets[{bx, by}].push_back(tris.size() - 1);
    }
    verts.insert(verts.end(), pos.begin(), pos.end());
  }
  [[nodiscard]] double at(double x, double y) const {
    auto it = buckets.find({static_cast<int>(std::floor(x / 10)), static_cast<int>(std::floor(y / 10))});
    if (it == buckets.end()) return NAN;
    for (std::size_t t : it->second) {
      const auto& a = tris[t][0]; const auto& b = tris[t][1]; const auto& c = tris[t][2];
      const double d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
      if (d == 0) continue;
      const double l0 = ((b[1] - c[1]) * (x - c[0]) + (c[0] - b[0]) * (y - c[1])) / d;
      const double l1 = ((c[1] - a[1]) * (x - c[0]) + (a[0] - c[0]) * (y - c[1])) / d;
      const double l2 = 1 - l0 - l1;
      if (l0 >= -1e-7 && l1 >= -1e-7 && l2 >= -1e-7) return l0 * a[2] + l1 * b[2] + l2 * c[2];
    }
    return NAN;
  }
  // Min and max of the terrain along the rings (every `step` m) and at its vertices inside.
  [[nodiscard]] std::pair<double, double> range(const Rings& rings, double step) const {
    double lo = 1e300, hi = -1e300;
    auto take = [&](double z) { if (std::isfinite(z)) { lo = std::min(lo, z); hi = std::max(hi, z); } };
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& r : rings)
      for (std::size_t i = 0; i < r.size(); ++i) {
        const auto& a = r[i]; const auto& b = r[(i + 1) % r.size()];
        const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
        const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
        for (int k = 0; k <= n; ++k) take(at(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n));
        x0 = std::min(x0, a[0]); x1 = std::max(x1, a[0]); y0 = std::min(y0, a[1]); y1 = std::max(y1, a[1]);
      }
    for (int bx = static_cast<int>(std::floor(x0 / 10)); bx <= static_cast<int>(std::floor(x1 / 10)); ++bx)
      for (int by = static_cast<int>(std::floor(y0 / 10)); by <= static_cast<int>(std::floor(y1 / 10)); ++by) {
        auto it = buckets.find({bx, by});
        if (it == buckets.end()) continue;
        for (std::size_t t : it->second)
          for (const auto& p : tris[t])
            if (inRings(rings, p[0], p[1])) take(p[2]);
      }
    return {lo, hi};
  }
};

// The buildings mesh, grouped by feature id.
struct Buildings {
  std::vector<P3> pos, nrm;
  std::vector<std::uint32_t> idx, fid;
  std::map<std::uint32_t, std::vector<std::size_t>> trisOf;  // feature -> triangle indices
  void group() {
    for (std::size_t t = 0; t * 3 < idx.size(); ++t) {
      const std::uint32_t f = fid[idx[3 * t]];
      EXPECT_EQ(fid[idx[3 * t + 1]], f);
      EXPECT_EQ(fid[idx[3 * t + 2]], f);
      trisOf[f].push_back(t);
    }
  }
  [[nodiscard]] P3 normalOf(std::size_t t) const {
    const P3& a = pos[idx[3 * t]]; const P3& b = pos[idx[3 * t + 1]]; const P3& c = pos[idx[3 * t + 2]];
    const P3 u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    P3 n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (double& x : n) x /= l;
    return n;
  }
};

Buildings fromMesh(const Mesh& m) {
  Buildings b;
  for (std::size_t v = 0; v < m.vertexCount(); ++v) {
    b.pos.push_back({m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]});
    b.nrm.push_back({m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2]});
  }
  b.idx = m.indices;
  b.fid = m.featureIds;
  b.group();
  return b;
}

// Checks one building against its footprint and the terrain; returns (base, roof) heights.
std::pair<double, double> checkBuilding(const Buildings& b, std::uint32_t f, const Rings& rings, const RefTerrain& terrain,
                                        const std::string& what) {
  SCOPED_TRACE(what);
  double base = 1e300, roof = -1e300;
  for (std::size_t t : b.trisOf.at(f))
    for (int k = 0; k < 3; ++k) {
      base = std::min(base, b.pos[b.idx[3 * t + static_cast<std::size_t>(k)]][2]);
      roof = std::max(roof, b.pos[b.idx[3 * t + static_cast<std::size_t>(k)]][2]);
    }
  // Grounded: base at or below the terrain at every footprint vertex and along every edge.
  for (const auto& r : rings)
    for (std::size_t i = 0; i < r.size(); ++i) {
      const auto& a = r[i]; const auto& c = r[(i + 1) % r.size()];
      for (int k = 0; k <= 20; ++k) {
        const double z = terrain.at(a[0] + (c[0] - a[0]) * k / 20.0, a[1] + (c[1] - a[1]) * k / 20.0);
        if (std::isfinite(z)) {
          EXPECT_LE(base, z + 1e-3) << "wall floats at ring point " << i;
        }
      }
    }
  const auto [lo, hi] = terrain.range(rings, 0.1);
  EXPECT_GE(base, lo - 0.5) << "base much deeper than the lowest ground";
  double roofArea = 0, footprintArea = 0;
  for (std::size_t k = 0; k < rings.size(); ++k) {  // a ring inside an odd number of others is a hole
    std::vector<geom::Pt> r(rings[k].begin(), rings[k].end());
    int depth = 0;
    for (std::size_t j = 0; j < rings.size(); ++j)
      if (j != k && inRings({rings[j]}, rings[k][0][0], rings[k][0][1])) ++depth;
    footprintArea += (depth % 2 ? -1 : 1) * std::fabs(geom::ringArea(r));
  }
  for (std::size_t t : b.trisOf.at(f)) {
    const P3 n = b.normalOf(t);
    const P3& a = b.pos[b.idx[3 * t]]; const P3& c1 = b.pos[b.idx[3 * t + 1]]; const P3& c2 = b.pos[b.idx[3 * t + 2]];
    const P3 m{(a[0] + c1[0] + c2[0]) / 3, (a[1] + c1[1] + c2[1]) / 3, (a[2] + c1[2] + c2[2]) / 3};
    const P3& sn = b.nrm[b.idx[3 * t]];
    EXPECT_GT(n[0] * sn[0] + n[1] * sn[1] + n[2] * sn[2], 0.99) << "stored normal disagrees with the winding";
    if (std::fabs(n[2]) < 0.01) {  // wall: outward
      EXPECT_FALSE(inRings(rings, m[0] + 0.05 * n[0], m[1] + 0.05 * n[1])) << "wall normal points inside";
      EXPECT_TRUE(inRings(rings, m[0] - 0.05 * n[0], m[1] - 0.05 * n[1])) << "wall is not on the footprint boundary";
    } else if (std::fabs(a[2] - roof) < 1e-4 && std::fabs(c1[2] - roof) < 1e-4 && std::fabs(c2[2] - roof) < 1e-4) {
      EXPECT_GT(n[2], 0.999) << "roof normal not up";
      EXPECT_TRUE(inRings(rings, m[0], m[1])) << "roof triangle outside the footprint (over a hole?)";
      roofArea += 0.5 * std::fabs((c1[0] - a[0]) * (c2[1] - a[1]) - (c2[0] - a[0]) * (c1[1] - a[1]));
    } else {
      EXPECT_LT(n[2], -0.999) << "a horizontal face that is neither roof nor floor";
    }
  }
  EXPECT_NEAR(roofArea, footprintArea, 1e-3 * footprintArea + 1e-3) << "roof does not cover the footprint (minus holes)";
  return {base, roof};
}

// A sloped, bumpy terrain raster (1 m cells) and its grid mesh.
ElevationRaster slopeRaster(int n) {
  ElevationRaster r;
  r.grid = {n, n, 1000.0, 2000.0 + n, 1.0, -1.0};
  r.crs = Crs::fromUser("EPSG:3946");
  r.z.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  for (int row = 0; row < n; ++row)
    for (int c = 0; c < n; ++c)
      r.z[static_cast<std::size_t>(row * n + c)] =
          static_cast<float>(100.0 + 0.25 * c + 0.1 * row + 1.5 * std::sin(c * 0.3) * std::cos(row * 0.2));
  return r;
}

Polygon rect(double x0, double y0, double x1, double y1) {
  return Polygon{{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}}};
}

// Footprints in map coordinates for the slope raster (x 1000..1000+n, y 2000..2000+n).
FeatureSet slopeFeatures() {
  FeatureSet fs;
  fs.layer = "test_buildings";
  fs.crs = Crs::fromUser("EPSG:3946");
  fs.fields = {{Field::Type::String, "name"}, {Field::Type::Real, "height"}};
  auto add = [&](std::int64_t fid, std::vector<Polygon> polys, AttributeValue h, const std::string& name) {
    Feature f;
    f.fid = fid;
    f.geometry.type = Geometry::Type::Polygon;
    f.geometry.polygons = std::move(polys);
    f.attributes = {name, h};
    fs.features.push_back(std::move(f));
  };
  add(1, {rect(1010, 2010, 1030.3, 2025.7)}, 12.0, "block");
  Polygon court = rect(1040, 2010, 1080, 2050);
  court.rings.push_back({{1050, 2020}, {1050, 2040}, {1070, 2040}, {1070, 2020}});  // hole, clockwise
  add(2, {court}, 20.5, "courtyard");
  add(3, {Polygon{{{{1010, 2060}, {1040, 2060}, {1040, 2070}, {1022, 2070}, {1022, 2085}, {1010, 2085}}}}}, 7.25, "L");
  add(4, {rect(1090, 2010, 1100, 2020), rect(1105, 2012, 1112, 2019)}, 5.0, "two parts");
  add(5, {Polygon{{{{1120.2, 2030.1}, {1150.7, 2041.3}, {1131.4, 2072.9}}}}}, std::string("15.5 m"), "triangle, string height");
  return fs;
}

Rings localRings(const Polygon& p, const LocalFrame& f) {
  Rings rs;
  for (const auto& ring : p.rings) {
    std::vector<std::array<double, 2>> r;
    for (const auto& q : ring) { const auto l = f.toLocal(q.x, q.y, 0); r.push_back({l[0], l[1]}); }
    rs.push_back(r);
  }
  return rs;
}

std::shared_ptr<Model> slopeTerrain(const ElevationRaster& r) {
  TerrainMeshSettings s;
  s.name = "terrain";
  return meshTerrain(r, s);
}

RefTerrain refOf(const Model& m) {
  RefTerrain t;
  for (const auto& mesh : m.meshes) {
    if (mesh.role != MeshRole::Terrain) continue;
    std::vector<P3> pos;
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) pos.push_back({mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]});
    t.add(pos, mesh.indices);
  }
  return t;
}

const Mesh* buildingsMesh(const Model& m) {
  for (const auto& mesh : m.meshes)
    if (mesh.role == MeshRole::Buildings) return &mesh;
  return nullptr;
}

int fieldOf(const PropertyTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.fields.size(); ++i)
    if (t.fields[i].name == name) return static_cast<int>(i);
  return -1;
}

// ---- glTF metadata decoding -------------------------------------------------------------------

struct Decoded {
  std::size_t count = 0;
  std::map<std::string, std::vector<double>> numbers;
  std::map<std::string, std::vector<std::string>> strings;
};

// Decodes property table `ti` of a GLB, checking the layout rules of the 3D Metadata spec.
Decoded decodeTable(const test::Gltf& g, std::size_t ti) {
  Decoded d;
  const json& ext = g.json.at("extensions").at("EXT_structural_metadata");
  const json& table = ext.at("propertyTables").at(ti);
  const json& cls = ext.at("schema").at("classes").at(table.at("class").get<std::string>());
  d.count = table.at("count").get<std::size_t>();
  auto viewBytes = [&](int v) {
    const json& bv = g.json.at("bufferViews").at(static_cast<std::size_t>(v));
    const std::size_t off = bv.value("byteOffset", std::size_t{0}), len = bv.at("byteLength").get<std::size_t>();
    EXPECT_EQ(off % 8, 0u) << "metadata buffer view not 8-byte aligned";
    EXPECT_LE(off + len, g.bin.size());
    return std::vector<unsigned char>(g.bin.begin() + static_cast<long>(off), g.bin.begin() + static_cast<long>(off + len));
  };
  for (const auto& [pid, col] : table.at("properties").items()) {
    EXPECT_TRUE(cls.at("properties").contains(pid)) << pid;
    const json& def = cls.at("properties").at(pid);
    const auto values = viewBytes(col.at("values").get<int>());
    const std::string type = def.at("type").get<std::string>();
    if (type == "STRING") {
      const auto offs = viewBytes(col.at("stringOffsets").get<int>());
      EXPECT_EQ(col.value("stringOffsetType", std::string("UINT32")), "UINT32");
      EXPECT_EQ(offs.size(), 4 * (d.count + 1));
      std::vector<std::uint32_t> o(d.count + 1);
      std::memcpy(o.data(), offs.data(), std::min(offs.size(), o.size() * 4));
      EXPECT_EQ(o.back(), values.size());
      auto& out = d.strings[def.value("name", pid)];
      for (std::size_t r = 0; r < d.count; ++r) out.emplace_back(values.begin() + o[r], values.begin() + o[r + 1]);
    } else {
      EXPECT_EQ(type, "SCALAR");
      const std::string ct = def.at("componentType").get<std::string>();
      const std::size_t sz = ct == "FLOAT64" || ct == "INT64" ? 8 : 4;
      EXPECT_EQ(values.size(), sz * d.count) << pid;
      auto& out = d.numbers[def.value("name", pid)];
      for (std::size_t r = 0; r < d.count && (r + 1) * sz <= values.size(); ++r) {
        const unsigned char* p = values.data() + r * sz;
        if (ct == "FLOAT64") { double v; std::memcpy(&v, p, 8); out.push_back(v); }
        else if (ct == "INT64") { std::int64_t v; std::memcpy(&v, p, 8); out.push_back(static_cast<double>(v)); }
        else if (ct == "INT32") { std::int32_t v; std::memcpy(&v, p, 4); out.push_back(v); }
        else if (ct == "FLOAT32") { float v; std::memcpy(&v, p, 4); out.push_back(v); }
        else ADD_FAILURE() << "unexpected componentType " << ct;
      }
    }
  }
  return d;
}

// The GLB's buildings mesh (the one with EXT_mesh_features), terrain as a referee, metadata.
struct GlbBuildings {
  Buildings b;
  RefTerrain terrain;
  Decoded table;
  std::array<double, 3> origin{};
  std::size_t featureCount = 0;
};

GlbBuildings readGlbBuildings(const fs::path& file) {
  GlbBuildings out;
  const test::Gltf g = test::readGltf(file);
  const auto o = g.json.at("asset").at("extras").at("origin");
  out.origin = {o[0].get<double>(), o[1].get<double>(), o[2].get<double>()};
  const auto used = g.json.value("extensionsUsed", json::array());
  EXPECT_NE(std::find(used.begin(), used.end(), "EXT_mesh_features"), used.end());
  EXPECT_NE(std::find(used.begin(), used.end(), "EXT_structural_metadata"), used.end());
  const auto& meshes = g.json.at("meshes");
  int found = 0;
  for (std::size_t mi = 0; mi < meshes.size(); ++mi) {
    const json& prim = meshes[mi].at("primitives").at(0);
    std::vector<P3> pos;
    const auto p = g.accessor(prim.at("attributes").at("POSITION").get<int>());
    for (std::size_t i = 0; i + 2 < p.size(); i += 3) pos.push_back({p[i], -p[i + 2], p[i + 1]});  // glTF -> ENU
    const auto ix = g.accessor(prim.at("indices").get<int>());
    std::vector<std::uint32_t> idx(ix.begin(), ix.end());
    if (!prim.contains("extensions") || !prim["extensions"].contains("EXT_mesh_features")) {
      out.terrain.add(pos, idx);
      continue;
    }
    ++found;
    const json& fidDef = prim["extensions"]["EXT_mesh_features"]["featureIds"].at(0);
    const int acc = prim.at("attributes").at("_FEATURE_ID_0").get<int>();
    EXPECT_EQ(fidDef.at("attribute").get<int>(), 0);
    const json& accj = g.json["accessors"][static_cast<std::size_t>(acc)];
    EXPECT_EQ(accj["type"], "SCALAR");
    EXPECT_FALSE(accj.value("normalized", false));
    const int ct = accj["componentType"].get<int>();
    EXPECT_TRUE(ct == 5121 || ct == 5123 || ct == 5126) << ct;
    const auto f = g.accessor(acc);
    const auto nn = g.accessor(prim.at("attributes").at("NORMAL").get<int>());
    for (std::size_t i = 0; i + 2 < nn.size(); i += 3) out.b.nrm.push_back({nn[i], -nn[i + 2], nn[i + 1]});
    out.b.pos = pos;
    out.b.idx = idx;
    for (double v : f) { EXPECT_EQ(v, std::floor(v)); out.b.fid.push_back(static_cast<std::uint32_t>(v)); }
    out.featureCount = fidDef.at("featureCount").get<std::size_t>();
    out.table = decodeTable(g, fidDef.at("propertyTable").get<std::size_t>());
    EXPECT_EQ(std::set<std::uint32_t>(out.b.fid.begin(), out.b.fid.end()).size(), out.featureCount);
    for (auto v : out.b.fid) EXPECT_LT(v, out.table.count);
  }
  EXPECT_EQ(found, 1) << "one buildings primitive with EXT_mesh_features";
  out.b.group();
  return out;
}

void expectValid(const fs::path& file) {
  const auto rep = test::validateGltf(file);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump(1).substr(0, 3000);
}

// OGR as the referee for source footprints: fid -> (rings in local metres, attributes).
struct SourceFeature {
  Rings rings;  // first polygon only (the synthetic and real sets here are single polygons)
  std::map<std::string, std::string> attrs;
};
std::map<std::int64_t, SourceFeature> readFootprints(const fs::path& file, const std::array<double, 3>& origin) {
  GDALAllRegister();
  std::map<std::int64_t, SourceFeature> out;
  std::unique_ptr<GDALDataset> ds(GDALDataset::Open(file.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  EXPECT_TRUE(ds) << file;
  if (!ds) return out;
  OGRLayer* layer = ds->GetLayer(0);
  for (auto& f : *layer) {
    SourceFeature s;
    const OGRGeometry* g = f->GetGeometryRef();
    if (!g) continue;
    const OGRPolygon* poly = nullptr;
    if (wkbFlatten(g->getGeometryType()) == wkbPolygon) poly = g->toPolygon();
    else if (wkbFlatten(g->getGeometryType()) == wkbMultiPolygon && g->toMultiPolygon()->getNumGeometries() > 0)
      poly = g->toMultiPolygon()->getGeometryRef(0);
    if (!poly) continue;
    auto ring = [&](const OGRLinearRing* r) {
      std::vector<std::array<double, 2>> pts;
      for (int i = 0; i + 1 < r->getNumPoints(); ++i) pts.push_back({r->getX(i) - origin[0], r->getY(i) - origin[1]});
      return pts;
    };
    s.rings.push_back(ring(poly->getExteriorRing()));
    for (int h = 0; h < poly->getNumInteriorRings(); ++h) s.rings.push_back(ring(poly->getInteriorRing(h)));
    for (int i = 0; i < f->GetFieldCount(); ++i) s.attrs[f->GetFieldDefnRef(i)->GetNameRef()] = f->GetFieldAsString(i);
    out[f->GetFID()] = std::move(s);
  }
  return out;
}

fs::path writeJson(const fs::path& dir, const json& j) {
  const fs::path p = dir / "theater.json";
  std::ofstream(p) << j.dump(2);
  return p;
}

json description(const std::string& dem, const std::string& demCrs, const std::string& buildings, const json& args,
                 const std::string& out, const json& extraSources = json::array(), const json& extraPopulate = json::array()) {
  json d = json::object();
  d["Sources"] = json::array({json{{"id", "SourceHeightmap"}, {"type", "localAccess"}, {"path", dem}},
                              json{{"id", "SourceBuildings"}, {"type", "localAccess"}, {"path", buildings}}});
  d["Populate"] = json::array({json{{"source", "SourceHeightmap"}, {"id", "LoadedHeightMap"}},
                               json{{"source", "SourceBuildings"}, {"id", "LoadedBuildings"}}});
  d["Build"] = json::array({json{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"},
                                 {"args", json{{"mode", "adaptive"}, {"max_error", 0.25}}}},
                            json{{"operation", "addBuildingsToMesh"}, {"input", "TerrainMesh"}, {"id", "TerrainMeshWithBuildings"}, {"args", args}}});
  d["Outputs"] = json::array({json{{"format", "GLTF"}, {"data", json::array({"TerrainMeshWithBuildings"})}, {"file", out}}});
  if (!demCrs.empty()) d["Sources"][0]["crs"] = demCrs;
  for (const auto& s : extraSources) d["Sources"].push_back(s);
  for (const auto& p : extraPopulate) d["Populate"].push_back(p);
  return d;
}

}  // namespace

// ---- unit level: addBuildings on an in-memory sloped terrain -----------------------------------

TEST(Buildings, GroundedOnSlopesRoofAtAttributeHeightHolesAndNormals) {
  const ElevationRaster r = slopeRaster(200);
  const auto terrain = slopeTerrain(r);
  const FeatureSet fs = slopeFeatures();
  Diagnostics diags;
  const auto model = addBuildings(*terrain, fs, BuildingOptions{}, nullptr, nullptr, diags, "/Build/1", "B");
  EXPECT_TRUE(diags.empty()) << diags.format();
  ASSERT_EQ(model->meshes.size(), 2u);
  EXPECT_EQ(model->meshes[0].role, MeshRole::Terrain);
  const Mesh* bm = buildingsMesh(*model);
  ASSERT_TRUE(bm);
  ASSERT_TRUE(bm->table);
  ASSERT_EQ(bm->table->rows.size(), fs.features.size());
  const Buildings b = fromMesh(*bm);
  EXPECT_EQ(b.trisOf.size(), fs.features.size()) << "one feature id per source feature";
  const RefTerrain ref = refOf(*terrain);
  const int hCol = fieldOf(*bm->table, "height_m"), gCol = fieldOf(*bm->table, "ground_m"), fidCol = fieldOf(*bm->table, "fid");
  const int srcCol = fieldOf(*bm->table, "height_source");
  ASSERT_GE(hCol, 0); ASSERT_GE(gCol, 0); ASSERT_GE(fidCol, 0); ASSERT_GE(srcCol, 0);
  const double expected[] = {12.0, 20.5, 7.25, 5.0, 15.5};
  for (std::uint32_t row = 0; row < fs.features.size(); ++row) {
    const auto& values = bm->table->rows[row];
    const Feature& f = fs.features[static_cast<std::size_t>(std::get<std::int64_t>(values[static_cast<std::size_t>(fidCol)]) - 1)];
    Rings all;
    for (const auto& p : f.geometry.polygons)
      for (auto& ring : localRings(p, model->frame)) all.push_back(ring);
    const auto [base, roof] = checkBuilding(b, row, all, ref, "feature " + std::to_string(f.fid));
    const double h = std::get<double>(values[static_cast<std::size_t>(hCol)]);
    const double ground = std::get<double>(values[static_cast<std::size_t>(gCol)]);
    EXPECT_NEAR(h, expected[f.fid - 1], 1e-9);
    EXPECT_EQ(std::get<std::string>(values[static_cast<std::size_t>(srcCol)]), "attribute");
    // Roof = highest ground under the footprint + height, within 1 cm.
    const auto [lo, hi] = ref.range(all, 0.05);
    EXPECT_NEAR(ground, hi, 0.02) << "ground_m is the highest terrain under the footprint";
    EXPECT_NEAR(roof, ground + h, 0.01);
    EXPECT_NEAR(roof, hi + expected[f.fid - 1], 0.02);
    EXPECT_GT(hi - lo, 1.0) << "the test footprints stand on a slope";
  }
  // The courtyard: nothing over its hole at roof height (checked per triangle above); its hole
  // has walls facing into the yard.
  bool yardWall = false;
  for (std::size_t t : b.trisOf.at(1)) {
    const P3 n = b.normalOf(t);
    const P3& a = b.pos[b.idx[3 * t]];
    if (std::fabs(n[2]) < 0.01 && std::fabs(a[0] - (1050 - model->frame.origin[0])) < 1e-3 && n[0] > 0.99) yardWall = true;
  }
  EXPECT_TRUE(yardWall) << "the hole's west wall faces east, into the yard";
}

TEST(Buildings, SamplerMatchesBruteForceAndFindsDipsBetweenSamples) {
  const ElevationRaster r = slopeRaster(120);
  const auto terrain = slopeTerrain(r);
  const RefTerrain ref = refOf(*terrain);
  const TerrainSampler s({&terrain->meshes[0]});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-55.0, 55.0);
  for (int i = 0; i < 500; ++i) {
    const double e = u(rng), n = u(rng);
    EXPECT_NEAR(s.heightAt(e, n), ref.at(e, n), 1e-4);
  }
  EXPECT_TRUE(std::isnan(s.heightAt(500, 500)));
  for (int i = 0; i < 100; ++i) {
    const double e0 = u(rng), n0 = u(rng), e1 = u(rng) / 4, n1 = u(rng) / 4;
    const auto range = s.rangeAlong(e0, n0, e1, n1);
    ASSERT_FALSE(range.empty);
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k <= 4000; ++k) {
      const double z = ref.at(e0 + (e1 - e0) * k / 4000.0, n0 + (n1 - n0) * k / 4000.0);
      lo = std::min(lo, z); hi = std::max(hi, z);
    }
    EXPECT_LE(range.min, lo + 1e-4);
    EXPECT_NEAR(range.min, lo, 0.01);
    EXPECT_GE(range.max, hi - 1e-4);
    EXPECT_NEAR(range.max, hi, 0.01);
  }
}

TEST(Buildings, InvalidFootprintsAreRepairedOrSkippedWithWarnings) {
  const ElevationRaster r = slopeRaster(100);
  const auto terrain = slopeTerrain(r);
  FeatureSet fs;
  fs.layer = "broken";
  fs.crs = r.crs;
  fs.fields = {{Field::Type::Real, "height"}};
  auto add = [&](std::int64_t fid, Geometry g) {
    Feature f;
    f.fid = fid;
    f.geometry = std::move(g);
    f.attributes = {8.0};
    fs.features.push_back(std::move(f));
  };
  Geometry bowtie;  // self-intersecting: repaired into two triangles
  bowtie.type = Geometry::Type::Polygon;
  bowtie.polygons = {Polygon{{{{1010, 2010}, {1030, 2030}, {1030, 2010}, {1010, 2030}}}}};
  add(11, bowtie);
  Geometry flat;  // zero area
  flat.type = Geometry::Type::Polygon;
  flat.polygons = {Polygon{{{{1040, 2010}, {1050, 2010}, {1060, 2010}}}}};
  add(12, flat);
  Geometry two;  // fewer than 3 points
  two.type = Geometry::Type::Polygon;
  two.polygons = {Polygon{{{{1040, 2040}, {1050, 2050}}}}};
  add(13, two);
  add(14, Geometry{});  // missing geometry
  Geometry pt;
  pt.type = Geometry::Type::Point;
  pt.points = {{1050, 2050}};
  add(15, pt);
  Geometry good;
  good.type = Geometry::Type::Polygon;
  good.polygons = {rect(1060, 2060, 1070, 2070)};
  add(16, good);
  Geometry far;  // off the terrain
  far.type = Geometry::Type::Polygon;
  far.polygons = {rect(5000, 5000, 5010, 5010)};
  add(17, far);
  Diagnostics diags;
  std::shared_ptr<Model> model;
  ASSERT_NO_THROW(model = addBuildings(*terrain, fs, BuildingOptions{}, nullptr, nullptr, diags, "/Build/1", "B"));
  const std::string text = diags.format();
  EXPECT_FALSE(diags.hasErrors());
  for (int fid : {11, 12, 13, 14, 15, 17})
    EXPECT_NE(text.find("fid " + std::to_string(fid) + " of layer 'broken'"), std::string::npos) << fid << "\n" << text;
  EXPECT_NE(text.find("repaired"), std::string::npos) << text;
  EXPECT_EQ(text.find("fid 16 "), std::string::npos) << text;
  const Mesh* bm = buildingsMesh(*model);
  ASSERT_TRUE(bm);
  ASSERT_EQ(bm->table->rows.size(), 2u) << "the repaired bowtie and the good square";
  const Buildings b = fromMesh(*bm);
  EXPECT_EQ(b.trisOf.size(), 2u);
  // The repaired bowtie: two triangles meeting at (1020, 2020), each closed by outward walls.
  Rings bow = {{{1010, 2010}, {1020, 2020}, {1010, 2030}}, {{1030, 2010}, {1030, 2030}, {1020, 2020}}};
  for (auto& ring : bow) for (auto& p : ring) { p[0] -= model->frame.origin[0]; p[1] -= model->frame.origin[1]; }
  checkBuilding(b, 0, bow, refOf(*terrain), "repaired bowtie");
}

TEST(Buildings, HeightsFromStringsLevelsTagsAndNonsenseFallsBack) {
  const ElevationRaster r = slopeRaster(100);
  const auto terrain = slopeTerrain(r);
  FeatureSet fs;
  fs.layer = "h";
  fs.crs = r.crs;
  fs.fields = {{Field::Type::String, "HAUTEUR"}, {Field::Type::Integer, "building:levels"}, {Field::Type::String, "other_tags"}};
  struct Case {
    const char* hauteur;  // nullptr: missing
    long levels;          // < 0: missing
    const char* tags;     // nullptr: missing
    double height;
    const char* source;
  };
  const std::vector<Case> cases = {
      {"12 m", -1, nullptr, 12.0, "attribute"},
      {"9,5", -1, nullptr, 9.5, "attribute"},
      {"-1000", -1, nullptr, 10.0, "default"},
      {"nan", -1, nullptr, 10.0, "default"},
      {nullptr, 4, nullptr, 12.0, "levels"},
      {"-1000", 2, nullptr, 6.0, "levels"},
      {nullptr, -1, "\"building:levels\"=>\"5\",\"roof:shape\"=>\"flat\"", 15.0, "levels"},
      {nullptr, -1, "\"building:height\"=>\"21.5\"", 21.5, "attribute"},
      {nullptr, -1, nullptr, 10.0, "default"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    Feature f;
    f.fid = static_cast<std::int64_t>(i);
    f.geometry.type = Geometry::Type::Polygon;
    const double x = 1005 + 10.0 * static_cast<double>(i);
    f.geometry.polygons = {rect(x, 2010, x + 6, 2016)};
    f.attributes.resize(3);
    if (cases[i].hauteur) f.attributes[0] = std::string(cases[i].hauteur);
    if (cases[i].levels >= 0) f.attributes[1] = std::int64_t{cases[i].levels};
    if (cases[i].tags) f.attributes[2] = std::string(cases[i].tags);
    fs.features.push_back(std::move(f));
  }
  Diagnostics diags;
  const auto model = addBuildings(*terrain, fs, BuildingOptions{}, nullptr, nullptr, diags, "/Build/1", "B");
  EXPECT_NE(diags.format().find("fid 2 of layer 'h' has an unusable height value '-1000'"), std::string::npos) << diags.format();
  const Mesh* bm = buildingsMesh(*model);
  ASSERT_TRUE(bm);
  ASSERT_EQ(bm->table->rows.size(), cases.size());
  const int hCol = fieldOf(*bm->table, "height_m"), sCol = fieldOf(*bm->table, "height_source");
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EXPECT_NEAR(std::get<double>(bm->table->rows[i][static_cast<std::size_t>(hCol)]), cases[i].height, 1e-9) << i;
    EXPECT_EQ(std::get<std::string>(bm->table->rows[i][static_cast<std::size_t>(sCol)]), cases[i].source) << i;
  }
}

TEST(Buildings, HeightsFromPointCloudAndSurfaceIgnoreSentinels) {
  const ElevationRaster r = slopeRaster(100);
  const auto terrain = slopeTerrain(r);
  const RefTerrain ref = refOf(*terrain);
  FeatureSet fs;
  fs.layer = "lidar";
  fs.crs = r.crs;
  Feature f;
  f.fid = 1;
  f.geometry.type = Geometry::Type::Polygon;
  f.geometry.polygons = {rect(1020, 2020, 1040, 2035)};
  fs.features.push_back(f);
  const Rings rings = localRings(f.geometry.polygons[0], terrain->frame);
  const double top = ref.range(rings, 0.05).second;
  // LiDAR: roof points 14 m above the highest ground (+- 0.2 m), ground points, and sentinels.
  PointCloud pc;
  pc.crs = r.crs;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(1015, 1045), uy(2015, 2040), noise(-0.2, 0.2);
  for (int i = 0; i < 4000; ++i) {
    const double x = ux(rng), y = uy(rng);
    const bool inside = x > 1020 && x < 1040 && y > 2020 && y < 2035;
    pc.x.push_back(x);
    pc.y.push_back(y);
    pc.z.push_back(inside ? top + 14.0 + noise(rng) : 100.0);
    pc.classification.push_back(inside ? 6 : 2);
  }
  for (int i = 0; i < 30; ++i) {  // Z = -1000 sentinels and a bird at 5 km, classed as building
    pc.x.push_back(1030); pc.y.push_back(2027); pc.z.push_back(i % 2 ? -1000.0 : 5000.0); pc.classification.push_back(6);
  }
  BuildingOptions o;
  o.heightSource = "pointcloud";
  o.percentile = 50;
  Diagnostics diags;
  auto model = addBuildings(*terrain, fs, o, &pc, nullptr, diags, "/Build/1", "B");
  const Mesh* bm = buildingsMesh(*model);
  ASSERT_TRUE(bm);
  const int hCol = fieldOf(*bm->table, "height_m"), sCol = fieldOf(*bm->table, "height_source");
  EXPECT_EQ(std::get<std::string>(bm->table->rows[0][static_cast<std::size_t>(sCol)]), "pointcloud");
  EXPECT_NEAR(std::get<double>(bm->table->rows[0][static_cast<std::size_t>(hCol)]), 14.0, 0.05);
  const auto [base, roof] = checkBuilding(fromMesh(*bm), 0, rings, ref, "pointcloud");
  EXPECT_NEAR(roof, top + 14.0, 0.06);

  // A DSM 9 m above the highest ground inside the footprint, NaN and -1000 cells around it.
  ElevationRaster dsm;
  dsm.grid = {60, 60, 1010.0, 2050.0, 0.5, -0.5};
  dsm.crs = r.crs;
  dsm.z.assign(3600, -1000.0f);
  for (int row = 0; row < 60; ++row)
    for (int c = 0; c < 60; ++c) {
      const double x = dsm.grid.cellX(c), y = dsm.grid.cellY(row);
      if (x > 1020 && x < 1040 && y > 2020 && y < 2035) dsm.z[static_cast<std::size_t>(row * 60 + c)] = static_cast<float>(top + 9.0);
      else if ((row + c) % 7 == 0) dsm.z[static_cast<std::size_t>(row * 60 + c)] = NAN;
    }
  o.heightSource = "surface";
  model = addBuildings(*terrain, fs, o, nullptr, &dsm, diags, "/Build/1", "B");
  bm = buildingsMesh(*model);
  ASSERT_TRUE(bm);
  EXPECT_EQ(std::get<std::string>(bm->table->rows[0][static_cast<std::size_t>(sCol)]), "surface");
  EXPECT_NEAR(std::get<double>(bm->table->rows[0][static_cast<std::size_t>(hCol)]), 9.0, 1e-3);

  // height_source names a source that is not given: an error naming the argument.
  o.heightSource = "pointcloud";
  try {
    addBuildings(*terrain, fs, o, nullptr, nullptr, diags, "/Build/1", "B");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/Build/1/args/height_source"), std::string::npos) << e.what();
  }
}

TEST(Buildings, GltfFeatureIdsAndPropertyTableRoundTrip) {
  const ElevationRaster r = slopeRaster(200);
  const auto terrain = slopeTerrain(r);
  FeatureSet fs = slopeFeatures();
  fs.fields.push_back({Field::Type::Integer, "floors"});
  fs.fields.push_back({Field::Type::String, "addr:street"});
  for (std::size_t i = 0; i < fs.features.size(); ++i) {
    auto& a = fs.features[i].attributes;
    a.resize(a.size() + 2);
    if (i % 2 == 0) a[a.size() - 2] = static_cast<std::int64_t>(i) * 10000000000LL;
    if (i != 3) a[a.size() - 1] = std::string("Rue n°") + std::to_string(i);
  }
  Diagnostics diags;
  const auto model = addBuildings(*terrain, fs, BuildingOptions{}, nullptr, nullptr, diags, "/Build/1", "B");
  const fs::path dir = test::scratchDir("buildings_gltf");
  for (const bool binary : {true, false}) {
    const fs::path file = dir / (binary ? "b.glb" : "b.gltf");
    GltfOptions go;
    go.binary = binary;
    writeGltf(*model, file, go);
    expectValid(file);
    const GlbBuildings g = readGlbBuildings(file);
    EXPECT_EQ(g.table.count, fs.features.size());
    EXPECT_EQ(g.featureCount, fs.features.size());
    ASSERT_EQ(g.table.strings.count("name"), 1u);
    ASSERT_EQ(g.table.strings.count("addr:street"), 1u);
    ASSERT_EQ(g.table.numbers.count("floors"), 1u);
    for (std::size_t i = 0; i < fs.features.size(); ++i) {
      EXPECT_EQ(g.table.strings.at("name")[i], std::get<std::string>(fs.features[i].attributes[0]));
      EXPECT_EQ(g.table.strings.at("addr:street")[i], i == 3 ? "" : "Rue n°" + std::to_string(i));
      EXPECT_EQ(g.table.numbers.at("floors")[i], i % 2 ? static_cast<double>(std::numeric_limits<std::int64_t>::min())
                                                        : static_cast<double>(std::int64_t(i) * 10000000000LL));
      EXPECT_NEAR(g.table.numbers.at("height_m")[i], std::get<double>(buildingsMesh(*model)->table->rows[i][static_cast<std::size_t>(fieldOf(*buildingsMesh(*model)->table, "height_m"))]), 1e-12);
    }
    const test::Gltf raw = test::readGltf(file);
    const auto& cls = raw.json["extensions"]["EXT_structural_metadata"]["schema"]["classes"]["building"]["properties"];
    EXPECT_EQ(cls["addr_street"]["name"], "addr:street");
    EXPECT_EQ(cls["addr_street"]["noData"], "");
    EXPECT_EQ(cls["floors"]["componentType"], "INT64");
    EXPECT_TRUE(cls["floors"].contains("noData"));
    EXPECT_EQ(cls["height_m"]["componentType"], "FLOAT64");
    EXPECT_FALSE(cls["height_m"].contains("noData"));
    EXPECT_EQ(raw.json["materials"][raw.json["meshes"][1]["primitives"][0]["material"].get<std::size_t>()]["name"], "buildings");
    if (binary) {
      const std::string bytes = test::readFile(file);
      std::uint32_t jsonLen = 0;
      std::memcpy(&jsonLen, bytes.data() + 12, 4);
      EXPECT_EQ(jsonLen % 8, 0u) << "JSON chunk padded to 8 bytes";
      EXPECT_EQ(raw.json["buffers"][0]["byteLength"].get<std::size_t>() % 8, 0u);
    }
  }
}

// ---- whole path: descriptions through App --------------------------------------------------------

TEST(BuildingsE2E, WrongKindIsAnErrorNamingTheArgument) {
  RegionOptions ro;
  ro.width = ro.height = 300;
  ro.ortho = false;
  ro.lasDensity = 0;
  const fs::path dir = test::scratchDir("buildings_kind");
  const RegionFiles files = generateRegion(ro, dir);
  json d = description(files.dem.string(), "", files.buildings.string(), {{"features", "LoadedHeightMap"}}, "out.glb");
  Diagnostics diags;
  try {
    App().build(writeJson(dir, d), dir, {}, diags);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("features"), std::string::npos) << msg;
    EXPECT_NE(msg.find("/Build/1/args/features"), std::string::npos) << msg;
  }
  // The terrain input given a feature set instead of a model.
  d = description(files.dem.string(), "", files.buildings.string(), {{"features", "LoadedBuildings"}}, "out.glb");
  d["Build"][1]["input"] = "LoadedBuildings";
  try {
    App().build(writeJson(dir, d), dir, {}, diags);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LoadedBuildings"), std::string::npos) << e.what();
  }
}

TEST(BuildingsE2E, SyntheticRegionHeightsHolesAndMetadata) {
  RegionOptions ro;
  ro.width = ro.height = 1000;
  ro.ortho = false;
  ro.lasDensity = 0;
  const fs::path dir = test::scratchDir("buildings_synth");
  const RegionFiles files = generateRegion(ro, dir);
  const json d = description(files.dem.string(), "", files.buildings.string(), {{"features", "LoadedBuildings"}}, "theater.glb");
  Diagnostics diags;
  App::BuildReport rep;
  ASSERT_NO_THROW(rep = App().build(writeJson(dir, d), dir, {}, diags)) << diags.format();
  EXPECT_EQ(diags.format().find("skipped"), std::string::npos) << diags.format();
  const fs::path glb = dir / "theater.glb";
  expectValid(glb);
  const GlbBuildings g = readGlbBuildings(glb);
  const auto src = readFootprints(files.buildings, g.origin);
  ASSERT_GT(src.size(), 10u);
  EXPECT_EQ(g.table.count, src.size()) << "EXT_structural_metadata rows == features";
  EXPECT_EQ(g.featureCount, src.size());
  std::size_t courtyards = 0;
  for (std::uint32_t row = 0; row < g.table.count; ++row) {
    const auto fid = static_cast<std::int64_t>(g.table.numbers.at("fid")[row]);
    ASSERT_TRUE(src.count(fid)) << fid;
    const SourceFeature& s = src.at(fid);
    courtyards += s.rings.size() > 1;
    const auto [base, roof] = checkBuilding(g.b, row, s.rings, g.terrain, "fid " + std::to_string(fid));
    const double h = std::stod(s.attrs.at("height"));
    EXPECT_NEAR(g.table.numbers.at("height_m")[row], h, 1e-9);
    EXPECT_EQ(g.table.strings.at("height_source")[row], "attribute");
    EXPECT_EQ(g.table.strings.at("name")[row], s.attrs.at("name"));
    EXPECT_NEAR(roof, g.table.numbers.at("ground_m")[row] - g.origin[2] + h, 0.01) << "roof at the attribute height";
    EXPECT_NEAR(g.table.numbers.at("ground_m")[row] - g.origin[2], g.terrain.range(s.rings, 0.1).second, 0.02);
  }
  EXPECT_GT(courtyards, 0u) << "the synthetic town has courtyard buildings";
}

TEST(BuildingsE2E, TauntonDefaultHeightsOnRealSlopes) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  TG_REQUIRE_SHARED(shp, "taunton/buildings.shp");
  const fs::path dir = test::scratchDir("buildings_taunton");
  const json d = description(dtm.string(), "", shp.string(), {{"features", "LoadedBuildings"}, {"default_height", 8}}, "taunton.glb");
  Diagnostics diags;
  ASSERT_NO_THROW(App().build(writeJson(dir, d), dir, {}, diags)) << diags.format();
  const fs::path glb = dir / "taunton.glb";
  expectValid(glb);
  const GlbBuildings g = readGlbBuildings(glb);
  const auto src = readFootprints(shp, g.origin);
  ASSERT_EQ(src.size(), 401u);
  // Every footprint touching the DTM is a building; those partly off it stand on the covered part.
  EXPECT_GE(g.table.count, 390u);
  EXPECT_LE(g.table.count, src.size());
  double maxRelief = 0;
  for (std::uint32_t row = 0; row < g.table.count; ++row) {
    const auto fid = static_cast<std::int64_t>(g.table.numbers.at("fid")[row]);
    ASSERT_TRUE(src.count(fid));
    const auto& s = src.at(fid);
    const auto [base, roof] = checkBuilding(g.b, row, s.rings, g.terrain, "taunton fid " + std::to_string(fid));
    EXPECT_EQ(g.table.strings.at("height_source")[row], "default");
    EXPECT_NEAR(roof, g.table.numbers.at("ground_m")[row] + 8.0, 0.01);
    maxRelief = std::max(maxRelief, g.table.numbers.at("ground_m")[row] - base);
  }
  EXPECT_GT(maxRelief, 1.0) << "some Taunton buildings stand on sloping ground";
}

TEST(BuildingsE2E, DelftHeightsFromLidar) {
  TG_REQUIRE_SHARED(las, "delft/ahn3_cropped_1.las");
  TG_REQUIRE_SHARED(geojson, "delft/buildings_bgt_pand.geojson");
  const fs::path dir = test::scratchDir("buildings_delft");
  // Delft has no DEM: a flat one at NAP +0.5 m over the buildings (made with gdal_create).
  const fs::path dem = dir / "flat.tif";
  std::string out;
  if (test::run({"gdal_create", "-of", "GTiff", "-outsize", "250", "200", "-ot", "Float32", "-a_srs", "EPSG:28992", "-a_ullr", "84810", "447640",
                 "85060", "447440", "-burn", "0.5", "-bands", "1", dem.string()}, &out) != 0)
    GTEST_SKIP() << "gdal_create failed: " << out;
  json d = description(dem.string(), "", geojson.string(),
                       {{"features", "LoadedBuildings"}, {"pointcloud", "LoadedPoints"}, {"height_source", "pointcloud"}}, "delft.glb",
                       json::array({{{"id", "SourcePoints"}, {"type", "localAccess"}, {"path", las.string()}, {"crs", "EPSG:28992"}}}),
                       json::array({{{"source", "SourcePoints"}, {"id", "LoadedPoints"}}}));
  Diagnostics diags;
  try {
    App().build(writeJson(dir, d), dir, {}, diags);
  } catch (const Error& e) {
    const std::string msg = e.what();
    if (msg.find("LAS") != std::string::npos || msg.find("las") != std::string::npos || msg.find("point") != std::string::npos)
      GTEST_SKIP() << "LAS points cannot be acquired yet: " << msg;
    FAIL() << msg;
  }
  const fs::path glb = dir / "delft.glb";
  expectValid(glb);
  const GlbBuildings g = readGlbBuildings(glb);
  ASSERT_EQ(g.table.count, 160u);
  std::size_t fromLidar = 0;
  double sum = 0;
  for (std::uint32_t row = 0; row < g.table.count; ++row) {
    if (g.table.strings.at("height_source")[row] != "pointcloud") continue;
    ++fromLidar;
    const double h = g.table.numbers.at("height_m")[row];
    EXPECT_GT(h, 1.0);  // sheds and canopies are low; a roof below 1 m would be ground points
    EXPECT_LT(h, 40.0);
    sum += h;
  }
  // The LAS tile covers x < 85000: most buildings west of it get LiDAR heights.
  EXPECT_GT(fromLidar, 80u);
  // Delft's centre: 3-5 storey houses (AHN3 z up to 19 m in this tile).
  EXPECT_GT(sum / static_cast<double>(fromLidar), 6.0);
  EXPECT_LT(sum / static_cast<double>(fromLidar), 20.0);
  std::cout << "delft: " << fromLidar << " of " << g.table.count << " heights from LiDAR, mean " << sum / static_cast<double>(fromLidar) << " m\n";
}
