// The glTF writer's compression (export/gltf.hpp "Compression", issue 12 item 1): the same model
// written with and without it, read back through the tests' reader (which decodes
// EXT_meshopt_compression with meshoptimizer and dequantizes through the node transform):
// positions exactly on the grid (round(p / step) * step), normals, uvs within their bounds,
// triangles and lines the same, feature ids exact, property tables byte for byte, accessor
// min / max those of the data, validator-clean; WebP textures with and without their fallback.
#include <gtest/gtest.h>
#include <webp/decode.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <numbers>
#include <set>

#include "export/gltf.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::Json;
using P3 = std::array<double, 3>;

namespace {

// A w x h terrain grid (step metres, rolling heights, uvs in [0, 1]) with a line along its first row.
tg::Mesh terrain(int w, int h, double step) {
  tg::Mesh m;
  m.name = "terrain";
  m.role = tg::MeshRole::Terrain;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const double e = c * step - 300.0, n = (h - 1 - r) * step + 200.0;
      m.positions.insert(m.positions.end(), {float(e), float(n), float(120.0 + 15.0 * std::sin(e / 37.0) * std::cos(n / 23.0))});
      m.uvs.insert(m.uvs.end(), {float(c) / float(w - 1), float(r) / float(h - 1)});
    }
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const auto i = std::uint32_t(r * w + c), iw = std::uint32_t(w);
      m.indices.insert(m.indices.end(), {i, i + iw, i + 1, i + 1, i + iw, i + iw + 1});
    }
  for (int c = 0; c + 1 < w; ++c) m.lines.insert(m.lines.end(), {std::uint32_t(c), std::uint32_t(c + 1)});
  tg::computeNormals(m);
  return m;
}

// `n` boxes with one feature id each (ids up to `n - 1`) and a property table of the three kinds.
tg::Mesh buildings(int n) {
  tg::Mesh m;
  m.name = "buildings";
  m.role = tg::MeshRole::Buildings;
  auto table = std::make_shared<tg::PropertyTable>();
  table->name = "building";
  table->fields = {{tg::Field::Type::Integer, "id"}, {tg::Field::Type::Real, "height"}, {tg::Field::Type::String, "name"}};
  for (int f = 0; f < n; ++f) {
    const double e = 7.0 * (f % 40) - 150.0, nn = 9.0 * (f / 40) - 100.0, z = 121.0 + 0.01 * f, top = z + 3.0 + f % 5;
    const auto base = std::uint32_t(m.vertexCount());
    for (int k = 0; k < 8; ++k) {
      m.positions.insert(m.positions.end(), {float(e + (k & 1) * 5.0), float(nn + ((k >> 1) & 1) * 6.0), float(k & 4 ? top : z)});
      m.featureIds.push_back(std::uint32_t(f));
    }
    const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) m.indices.insert(m.indices.end(), {base + q[0], base + q[1], base + q[2], base + q[0], base + q[2], base + q[3]});
    table->rows.push_back({std::int64_t(1000 + f), 3.0 + f % 5, std::string("b") + std::to_string(f)});
  }
  m.table = table;
  tg::computeNormals(m);
  return m;
}

tg::Model model(int featureCount) {
  tg::Model mdl;
  mdl.frame.crs = tg::Crs::fromUser("EPSG:3946");
  mdl.frame.origin = {1840000.0, 5170000.0, 0.0};
  mdl.meshes.push_back(terrain(120, 90, 2.0));
  mdl.meshes.push_back(buildings(featureCount));
  return mdl;
}

// A mesh of a read glTF, in glTF axes: positions (node applied), normals, uvs, feature ids,
// triangles and lines as position triples / pairs.
struct Read {
  std::vector<P3> p, n;
  std::vector<std::array<double, 2>> uv;
  std::vector<double> fid;
  std::multiset<std::array<P3, 3>> triangles;  // each rotated to start at its smallest vertex
  std::multiset<std::array<P3, 2>> lines;      // each sorted
};

std::vector<P3> triples(const std::vector<double>& v) {
  std::vector<P3> out;
  for (std::size_t i = 0; i + 2 < v.size(); i += 3) out.push_back({v[i], v[i + 1], v[i + 2]});
  return out;
}

Read readMesh(const tg::test::Gltf& g, int mesh) {
  Read r;
  const Json& prims = g.json["meshes"][std::size_t(mesh)]["primitives"];
  const Json& a = prims[0]["attributes"];
  r.p = triples(g.positions(mesh, 0));
  if (a.contains("NORMAL")) r.n = triples(g.accessor(a["NORMAL"].get<int>()));
  if (a.contains("TEXCOORD_0")) {
    const auto uv = g.accessor(a["TEXCOORD_0"].get<int>());
    for (std::size_t i = 0; i + 1 < uv.size(); i += 2) r.uv.push_back({uv[i], uv[i + 1]});
  }
  if (a.contains("_FEATURE_ID_0")) r.fid = g.accessor(a["_FEATURE_ID_0"].get<int>());
  for (std::size_t k = 0; k < prims.size(); ++k) {
    const auto idx = g.indices(mesh, int(k));
    if (prims[k].value("mode", 4) == 4)
      for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
        std::array<P3, 3> tri = {r.p[std::size_t(idx[t])], r.p[std::size_t(idx[t + 1])], r.p[std::size_t(idx[t + 2])]};
        std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());  // winding kept
        r.triangles.insert(tri);
      }
    else
      for (std::size_t t = 0; t + 1 < idx.size(); t += 2) {
        std::array<P3, 2> seg = {r.p[std::size_t(idx[t])], r.p[std::size_t(idx[t + 1])]};
        std::sort(seg.begin(), seg.end());
        r.lines.insert(seg);
      }
  }
  return r;
}

P3 onGrid(const P3& p, double step) {
  return {std::round(p[0] / step) * step, std::round(p[1] / step) * step, std::round(p[2] / step) * step};
}

// Every accessor with min / max against the data it holds (the validator cannot read compressed views).
void expectMinMaxOfData(const tg::test::Gltf& g) {
  for (std::size_t i = 0; i < g.json["accessors"].size(); ++i) {
    const Json& acc = g.json["accessors"][i];
    if (!acc.contains("min")) continue;
    const auto v = g.accessor(int(i));
    const std::size_t comps = acc["min"].size();
    for (std::size_t k = 0; k < comps; ++k) {
      double lo = 1e300, hi = -1e300;
      for (std::size_t j = k; j < v.size(); j += comps) lo = std::min(lo, v[j]), hi = std::max(hi, v[j]);
      EXPECT_EQ(acc["min"][k].get<double>(), lo) << "accessor " << i;
      EXPECT_EQ(acc["max"][k].get<double>(), hi) << "accessor " << i;
    }
  }
}

// The bytes of every property-table view (EXT_structural_metadata), in table order.
std::vector<unsigned char> tableBytes(const tg::test::Gltf& g) {
  std::vector<unsigned char> out;
  for (const auto& t : g.json["extensions"]["EXT_structural_metadata"]["propertyTables"])
    for (const auto& [name, col] : t["properties"].items())
      for (const char* key : {"values", "stringOffsets"}) {
        if (!col.contains(key)) continue;
        const Json& v = g.json["bufferViews"][col[key].get<std::size_t>()];
        EXPECT_EQ(v.value("buffer", 0), 0) << "property tables stay uncompressed in the GLB buffer";
        const auto at = g.bin.begin() + v.value("byteOffset", 0L);
        out.insert(out.end(), at, at + v["byteLength"].get<long>());
      }
  return out;
}

void expectValidatorClean(const fs::path& file, std::set<std::string>* infos = nullptr) {
  const auto r = tg::test::validateGltf(file);
  EXPECT_EQ(r.errors, 0) << r.json.dump(1).substr(0, 4000);
  EXPECT_EQ(r.warnings, 0) << r.json.dump(1).substr(0, 4000);
  if (infos && r.json.contains("issues"))
    for (const auto& m : r.json["issues"]["messages"]) infos->insert(m["code"].get<std::string>() + " " + m["message"].get<std::string>());
}

bool contains(const Json& list, const std::string& name) { return std::find(list.begin(), list.end(), name) != list.end(); }

}  // namespace

TEST(GltfCompress, SameGeometryOnTheGridExactIdsAndTables) {
  const auto dir = tg::test::scratchDir("gltf_compress");
  const tg::Model mdl = model(300);  // ids up to 299: UNSIGNED_SHORT slots
  const double step = 1.0 / 128;
  tg::GltfOptions plain, packed;
  packed.compress = true;
  packed.positionStep = step;
  tg::writeGltf(mdl, dir / "plain.glb", plain);
  tg::writeGltf(mdl, dir / "packed.glb", packed);
  const auto a = tg::test::readGltf(dir / "plain.glb"), b = tg::test::readGltf(dir / "packed.glb");
  EXPECT_TRUE(contains(b.json["extensionsRequired"], "KHR_mesh_quantization"));
  EXPECT_TRUE(contains(b.json["extensionsRequired"], "EXT_meshopt_compression"));
  EXPECT_FALSE(a.json.contains("extensionsRequired"));
  ASSERT_EQ(b.json["buffers"].size(), 2u);
  EXPECT_FALSE(b.json["buffers"][1].contains("uri")) << "the fallback buffer holds no data";
  EXPECT_TRUE(b.json["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"].get<bool>());
  double worstPosition = 0, worstNormalDeg = 0, worstUv = 0;
  for (int m = 0; m < 2; ++m) {
    const Read ra = readMesh(a, m), rb = readMesh(b, m);
    ASSERT_EQ(ra.p.size(), rb.p.size());
    const Json& node = b.json["nodes"][std::size_t(m)];
    EXPECT_EQ(node["scale"], Json::array({step, step, step}));
    const Json& pos = b.json["accessors"][b.json["meshes"][std::size_t(m)]["primitives"][0]["attributes"]["POSITION"].get<std::size_t>()];
    EXPECT_EQ(pos["componentType"], 5122) << "SHORT positions";
    EXPECT_FALSE(pos.value("normalized", false));
    // the same vertices (reordered): each on the grid, at most half a step from where it was
    std::map<P3, std::size_t> at;  // grid position -> compressed vertex
    for (std::size_t v = 0; v < rb.p.size(); ++v) at[rb.p[v]] = v;
    std::multiset<std::pair<P3, double>> idsA, idsB;
    for (std::size_t v = 0; v < ra.p.size(); ++v) {
      const P3 q = onGrid(ra.p[v], step);
      auto it = at.find(q);
      ASSERT_NE(it, at.end()) << "vertex " << v << " of mesh " << m << " is not round(p / step) * step in the compressed file";
      for (std::size_t k = 0; k < 3; ++k) worstPosition = std::max(worstPosition, std::fabs(ra.p[v][k] - q[k]));
      const std::size_t w = it->second;
      const double dot = ra.n[v][0] * rb.n[w][0] + ra.n[v][1] * rb.n[w][1] + ra.n[v][2] * rb.n[w][2];
      const double len = std::sqrt(rb.n[w][0] * rb.n[w][0] + rb.n[w][1] * rb.n[w][1] + rb.n[w][2] * rb.n[w][2]);
      worstNormalDeg = std::max(worstNormalDeg, std::acos(std::min(1.0, dot / len)) * 180 / std::numbers::pi);
      if (!ra.uv.empty())
        for (std::size_t k = 0; k < 2; ++k) worstUv = std::max(worstUv, std::fabs(ra.uv[v][k] - rb.uv[w][k]));
      if (!ra.fid.empty()) idsA.insert({q, ra.fid[v]});
    }
    for (std::size_t v = 0; v < rb.fid.size(); ++v) idsB.insert({rb.p[v], rb.fid[v]});
    EXPECT_TRUE(idsA == idsB) << "feature ids are exact and stay with their vertices";
    std::multiset<std::array<P3, 3>> expected;
    for (auto t : ra.triangles) {
      for (auto& p : t) p = onGrid(p, step);
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      expected.insert(t);
    }
    EXPECT_TRUE(expected == rb.triangles) << "mesh " << m << ": the same triangles, same winding";
    std::multiset<std::array<P3, 2>> lines;
    for (auto s : ra.lines) {
      for (auto& p : s) p = onGrid(p, step);
      std::sort(s.begin(), s.end());
      lines.insert(s);
    }
    EXPECT_TRUE(lines == rb.lines) << "mesh " << m << ": the same line segments";
  }
  EXPECT_LE(worstPosition, step / 2);
  EXPECT_LE(worstNormalDeg, 1.25) << "8-bit octahedral normals";
  EXPECT_LE(worstUv, 0.5 / 65535 + 1e-7) << "16-bit uvs";
  // feature ids: EXT_mesh_features allows UNSIGNED_BYTE / UNSIGNED_SHORT / FLOAT, not normalized
  const Json& bprim = b.json["meshes"][1]["primitives"][0];
  const Json& fidAcc = b.json["accessors"][bprim["attributes"]["_FEATURE_ID_0"].get<std::size_t>()];
  EXPECT_EQ(fidAcc["componentType"], 5123);
  EXPECT_FALSE(fidAcc.value("normalized", false));
  EXPECT_EQ(bprim["extensions"], a.json["meshes"][1]["primitives"][0]["extensions"]) << "EXT_mesh_features unchanged";
  const Json &sa = a.json["extensions"]["EXT_structural_metadata"], &sb = b.json["extensions"]["EXT_structural_metadata"];
  EXPECT_EQ(sb["schema"], sa["schema"]) << "EXT_structural_metadata's classes unchanged";
  ASSERT_EQ(sb["propertyTables"].size(), sa["propertyTables"].size());
  for (std::size_t t = 0; t < sa["propertyTables"].size(); ++t)
    for (const char* key : {"name", "class", "count"}) EXPECT_EQ(sb["propertyTables"][t][key], sa["propertyTables"][t][key]);
  EXPECT_EQ(tableBytes(a), tableBytes(b)) << "property tables byte for byte";
  EXPECT_FALSE(tableBytes(b).empty());
  expectMinMaxOfData(b);
  std::set<std::string> infos;
  expectValidatorClean(dir / "plain.glb");
  expectValidatorClean(dir / "packed.glb", &infos);
  for (const auto& i : infos) std::cout << "validator info: " << i << "\n";
  const auto bytesA = fs::file_size(dir / "plain.glb"), bytesB = fs::file_size(dir / "packed.glb");
  std::printf("measured: %ju -> %ju bytes (%.3fx); step %.6f m, worst position error %.6f m, normal %.3f deg, uv %.2e\n",
              std::uintmax_t(bytesA), std::uintmax_t(bytesB), double(bytesB) / double(bytesA), step, worstPosition, worstNormalDeg, worstUv);
  EXPECT_LT(bytesB * 4, bytesA) << "compressed geometry is at most a quarter of float32";
}

TEST(GltfCompress, FeatureIdsAbove65535StayExactFloats) {
  const auto dir = tg::test::scratchDir("gltf_compress_ids");
  tg::Model mdl = model(3);
  for (auto& f : mdl.meshes[1].featureIds) f += 70000;  // FLOAT slots
  mdl.meshes[1].table = nullptr;
  tg::GltfOptions o;
  o.compress = true;
  tg::writeGltf(mdl, dir / "ids.glb", o);
  const auto g = tg::test::readGltf(dir / "ids.glb");
  const Json& prim = g.json["meshes"][1]["primitives"][0];
  EXPECT_EQ(g.json["accessors"][prim["attributes"]["_FEATURE_ID_0"].get<std::size_t>()]["componentType"], 5126);
  std::multiset<double> got;
  for (double f : g.accessor(prim["attributes"]["_FEATURE_ID_0"].get<int>())) got.insert(f);
  std::multiset<double> want;
  for (auto f : mdl.meshes[1].featureIds) want.insert(double(f));
  EXPECT_TRUE(got == want);
  expectValidatorClean(dir / "ids.glb");
}

TEST(GltfCompress, StepFromTheWidestMeshAndFloatPastTheGrid) {
  EXPECT_EQ(tg::tilePositionStep(256.0), 1.0 / 128);
  EXPECT_EQ(tg::tilePositionStep(257.0), 1.0 / 64);
  EXPECT_EQ(tg::tilePositionStep(64.0), 1.0 / 512);
  EXPECT_EQ(tg::tilePositionStep(0.0), 0.0);
  const auto dir = tg::test::scratchDir("gltf_compress_step");
  tg::Model mdl = model(2);  // terrain 238 m x 178 m x ~30 m, the widest: 238 / 65534 -> 2^-8
  tg::GltfOptions o;
  o.compress = true;
  tg::writeGltf(mdl, dir / "auto.glb", o);
  auto g = tg::test::readGltf(dir / "auto.glb");
  EXPECT_EQ(g.json["nodes"][0]["scale"][0].get<double>(), 1.0 / 256);
  EXPECT_EQ(g.json["nodes"][1]["scale"][0].get<double>(), 1.0 / 256) << "one grid for every mesh of the file";
  // a grid too fine for the terrain (65535 steps of 2^-10 m: 64 m): its positions stay FLOAT, on the grid
  o.positionStep = 1.0 / 1024;
  tg::writeGltf(mdl, dir / "fine.glb", o);
  g = tg::test::readGltf(dir / "fine.glb");
  EXPECT_FALSE(g.json["nodes"][0].contains("scale"));
  const Json& pos = g.json["accessors"][g.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<std::size_t>()];
  EXPECT_EQ(pos["componentType"], 5126);
  std::multiset<P3> got, want;
  for (const auto& p : triples(g.positions(0, 0))) got.insert(p);
  const auto& src = mdl.meshes[0].positions;
  for (std::size_t i = 0; i + 2 < src.size(); i += 3) want.insert(onGrid({src[i], src[i + 2], -double(src[i + 1])}, 1.0 / 1024));
  EXPECT_TRUE(got == want);
  EXPECT_EQ(g.json["nodes"][1]["scale"][0].get<double>(), 1.0 / 1024) << "the buildings fit the grid";
  expectValidatorClean(dir / "fine.glb");
  // the .gltf variant: the compressed buffer as a data: URI, the fallback without
  o.binary = false;
  o.positionStep = 0;
  tg::writeGltf(mdl, dir / "text.gltf", o);
  g = tg::test::readGltf(dir / "text.gltf");
  ASSERT_EQ(g.json["buffers"].size(), 2u);
  EXPECT_EQ(g.json["buffers"][0]["uri"].get<std::string>().rfind("data:", 0), 0u);
  EXPECT_EQ(triples(g.positions(0, 0)).size(), mdl.meshes[0].vertexCount());
  expectValidatorClean(dir / "text.gltf");
}

namespace {

// An RGB or RGBA image with smooth colours (alpha: the left quarter transparent).
std::shared_ptr<tg::Image> photo(int channels) {
  auto img = std::make_shared<tg::Image>();
  img->grid.width = 96;
  img->grid.height = 64;
  img->channels = channels;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      img->pixels.insert(img->pixels.end(), {std::uint8_t(2 * x + 20), std::uint8_t(3 * y + 10), std::uint8_t(128 + (x - y) / 2)});
      if (channels == 4) img->pixels.push_back(x < 24 ? 0 : 255);
    }
  return img;
}

// The WebP image of texture 0 decoded, with its mean absolute difference to `img` over the pixels
// that are not transparent (libwebp may change the colour under alpha 0), -1 when there is none.
double webpDifference(const tg::test::Gltf& g, const tg::Image& img, bool* alphaExact) {
  const Json& tex = g.json["textures"][0];
  if (!tex.contains("extensions")) return -1;
  const Json& im = g.json["images"][tex["extensions"]["EXT_texture_webp"]["source"].get<std::size_t>()];
  EXPECT_EQ(im["mimeType"], "image/webp");
  const Json& v = g.json["bufferViews"][im["bufferView"].get<std::size_t>()];
  int w = 0, h = 0;
  std::uint8_t* px = WebPDecodeRGBA(g.bin.data() + v.value("byteOffset", 0L), v["byteLength"].get<std::size_t>(), &w, &h);
  if (!px || w != img.grid.width || h != img.grid.height) return 1e9;
  double sum = 0;
  std::size_t seen = 0;
  const auto ch = std::size_t(img.channels);
  *alphaExact = true;
  for (std::size_t i = 0; i < std::size_t(w * h); ++i) {
    if (ch == 4 && px[4 * i + 3] != img.pixels[ch * i + 3]) *alphaExact = false;
    if (ch == 4 && img.pixels[ch * i + 3] == 0) continue;
    for (std::size_t c = 0; c < 3; ++c) sum += std::fabs(double(px[4 * i + c]) - img.pixels[ch * i + c]);
    ++seen;
  }
  WebPFree(px);
  return sum / (3.0 * double(std::max<std::size_t>(seen, 1)));
}

}  // namespace

TEST(GltfCompress, WebpTexturesWithAndWithoutFallback) {
  const auto dir = tg::test::scratchDir("gltf_webp");
  for (const int channels : {3, 4})
    for (const bool fallback : {true, false}) {
      tg::Model mdl;
      mdl.meshes.push_back(terrain(20, 15, 2.0));
      mdl.meshes[0].texture = photo(channels);
      tg::GltfOptions o;
      o.textureFormat = "webp";
      o.webpFallback = fallback;
      const fs::path file = dir / ("webp_" + std::to_string(channels) + (fallback ? "_fallback.glb" : ".glb"));
      tg::writeGltf(mdl, file, o);
      const auto g = tg::test::readGltf(file);
      const Json& tex = g.json["textures"][0];
      EXPECT_EQ(tex.contains("source"), fallback) << file;
      if (fallback) {
        EXPECT_EQ(g.json["images"][tex["source"].get<std::size_t>()]["mimeType"], channels == 4 ? "image/png" : "image/jpeg");
      }
      EXPECT_TRUE(contains(g.json["extensionsUsed"], "EXT_texture_webp"));
      EXPECT_EQ(g.json.contains("extensionsRequired") && contains(g.json["extensionsRequired"], "EXT_texture_webp"), !fallback) << file;
      bool alphaExact = false;
      const double diff = webpDifference(g, *mdl.meshes[0].texture, &alphaExact);
      EXPECT_GE(diff, 0) << file;
      EXPECT_LT(diff, 4.0) << file << ": quality 90 WebP of a smooth image";
      if (channels == 4) {
        EXPECT_TRUE(alphaExact) << "WebP keeps the NoData mask exactly";
        EXPECT_EQ(g.json["materials"][0]["alphaMode"], "MASK");
      }
      std::printf("measured: %d channels, fallback %d: %ju bytes, WebP mean error %.2f\n", channels, int(fallback),
                  std::uintmax_t(fs::file_size(file)), diff);
      expectValidatorClean(file);
    }
}
