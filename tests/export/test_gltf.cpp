// glTF writer: validator-clean output, axis convention, georeference extras, atomic failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>

#include "core/diagnostics.hpp"
#include "export/gltf.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::Json;

namespace {

// A w x h grid mesh (east, north, up) with a gentle slope, CCW seen from above.
tg::Mesh gridMesh(int w, int h, double step, bool uvs) {
  tg::Mesh m;
  m.name = "terrain";
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const float e = static_cast<float>(c * step), n = static_cast<float>((h - 1 - r) * step);
      m.positions.insert(m.positions.end(), {e, n, static_cast<float>(0.1 * e + 0.05 * n + 100.0)});
      if (uvs) m.uvs.insert(m.uvs.end(), {static_cast<float>(c) / static_cast<float>(w - 1), static_cast<float>(r) / static_cast<float>(h - 1)});
    }
  for (int r = 0; r + 1 < h; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const auto i = static_cast<std::uint32_t>(r * w + c), iw = static_cast<std::uint32_t>(w);
      // row r is north of row r+1: (r,c) -> (r+1,c) -> (r,c+1) is CCW seen from above
      m.indices.insert(m.indices.end(), {i, i + iw, i + 1, i + 1, i + iw, i + iw + 1});
    }
  tg::computeNormals(m);
  return m;
}

tg::Model model(int w, int h, bool texture) {
  tg::Model mdl;
  mdl.frame.crs = tg::Crs::fromUser("EPSG:3946");
  mdl.frame.origin = {1840000.0, 5170000.0, 0.0};
  mdl.meshes.push_back(gridMesh(w, h, 2.0, texture));
  if (texture) {
    auto img = std::make_shared<tg::Image>();
    img->grid.width = 37;
    img->grid.height = 23;
    img->channels = 3;
    img->pixels.resize(37 * 23 * 3);
    for (std::size_t i = 0; i < img->pixels.size(); ++i) img->pixels[i] = static_cast<std::uint8_t>(i * 7);
    mdl.meshes[0].texture = img;
  }
  return mdl;
}

struct Glb {
  Json json;
  std::vector<std::uint8_t> bin;
};

Glb readGlb(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Glb g;
  EXPECT_GE(b.size(), 20u);
  auto u32 = [&](std::size_t o) { std::uint32_t v; std::memcpy(&v, b.data() + o, 4); return v; };
  EXPECT_EQ(std::memcmp(b.data(), "glTF", 4), 0);
  EXPECT_EQ(u32(4), 2u);
  EXPECT_EQ(u32(8), b.size());
  const std::uint32_t jl = u32(12);
  EXPECT_EQ(u32(16), 0x4E4F534Au);
  EXPECT_EQ(jl % 4, 0u);
  g.json = Json::parse(std::string(reinterpret_cast<const char*>(b.data() + 20), jl));
  const std::size_t bo = 20 + jl;
  if (bo < b.size()) {
    const std::uint32_t bl = u32(bo);
    EXPECT_EQ(u32(bo + 4), 0x004E4942u);
    g.bin.assign(b.begin() + static_cast<std::ptrdiff_t>(bo + 8), b.begin() + static_cast<std::ptrdiff_t>(bo + 8 + bl));
  }
  return g;
}

template <class T>
std::vector<T> accessorData(const Glb& g, int accessor) {
  const auto& a = g.json["accessors"][static_cast<std::size_t>(accessor)];
  const auto& v = g.json["bufferViews"][a["bufferView"].get<std::size_t>()];
  const std::size_t comps = a["type"] == "VEC3" ? 3 : a["type"] == "VEC2" ? 2 : 1;
  std::vector<T> out(a["count"].get<std::size_t>() * comps);
  const std::size_t off = v.value("byteOffset", std::size_t{0}) + a.value("byteOffset", std::size_t{0});
  EXPECT_LE(off + out.size() * sizeof(T), g.bin.size());
  std::memcpy(out.data(), g.bin.data() + off, out.size() * sizeof(T));
  return out;
}

void expectValid(const fs::path& p) {
  const auto r = tg::test::validateGltf(p);
  EXPECT_EQ(r.errors, 0) << r.json.dump(1).substr(0, 4000);
  EXPECT_EQ(r.warnings, 0) << r.json.dump(1).substr(0, 4000);
}

}  // namespace

TEST(Gltf, GlbSmallIsValidAndRoundTrips) {
  const auto dir = tg::test::scratchDir("gltf_small");
  const tg::Model mdl = model(20, 15, false);
  tg::GltfOptions opt;
  opt.extras = {{"lineage", "unit test"}};
  tg::writeGltf(mdl, dir / "a.glb", opt);
  expectValid(dir / "a.glb");

  const Glb g = readGlb(dir / "a.glb");
  const auto& prim = g.json["meshes"][0]["primitives"][0];
  const int pa = prim["attributes"]["POSITION"];
  EXPECT_EQ(g.json["accessors"][static_cast<std::size_t>(prim["indices"].get<int>())]["componentType"], 5123);  // uint16
  const auto pos = accessorData<float>(g, pa);
  const auto& src = mdl.meshes[0].positions;
  ASSERT_EQ(pos.size(), src.size());
  for (std::size_t v = 0; v < src.size() / 3; ++v) {
    EXPECT_EQ(pos[3 * v], src[3 * v]);            // x = east
    EXPECT_EQ(pos[3 * v + 1], src[3 * v + 2]);    // y = up
    EXPECT_EQ(pos[3 * v + 2], -src[3 * v + 1]);   // z = -north
  }
  // Normals of an up-facing terrain point +y; the geometric normal of each triangle agrees
  // (winding stays CCW after the axis change).
  const auto nrm = accessorData<float>(g, prim["attributes"]["NORMAL"]);
  const auto idx = accessorData<std::uint16_t>(g, prim["indices"]);
  for (std::size_t t = 0; t < idx.size(); t += 3) {
    const float* a = &pos[3 * idx[t]];
    const float* b = &pos[3 * idx[t + 1]];
    const float* c = &pos[3 * idx[t + 2]];
    const float ux = b[0] - a[0], uz = b[2] - a[2];
    const float vx = c[0] - a[0], vz = c[2] - a[2];
    const float ny = uz * vx - ux * vz;
    ASSERT_GT(ny, 0.0f) << "triangle " << t / 3 << " faces down";
    EXPECT_GT(nrm[3 * idx[t] + 1], 0.9f);
  }
  // Georeference.
  const auto& ex = g.json["asset"]["extras"];
  EXPECT_EQ(g.json["asset"]["version"], "2.0");
  EXPECT_EQ(g.json["asset"]["generator"].get<std::string>().rfind("theatergen ", 0), 0u);
  EXPECT_EQ(ex["crs"], "EPSG:3946");
  EXPECT_NE(ex["crs_wkt"].get<std::string>().find("CC46"), std::string::npos);
  EXPECT_EQ(ex["origin"][0].get<double>(), 1840000.0);
  EXPECT_EQ(ex["origin"][1].get<double>(), 5170000.0);
  EXPECT_EQ(ex["unit_metres"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(ex["bbox"][0].get<double>(), 1840000.0);
  EXPECT_DOUBLE_EQ(ex["bbox"][1].get<double>(), 5170000.0);
  EXPECT_DOUBLE_EQ(ex["bbox"][2].get<double>(), 1840000.0 + 19 * 2.0);
  EXPECT_DOUBLE_EQ(ex["bbox"][3].get<double>(), 5170000.0 + 14 * 2.0);
  EXPECT_EQ(ex["lineage"], "unit test");
  EXPECT_EQ(ex["axes"], "x=east, y=up, z=-north (metres)");
  // POSITION min/max present and right.
  const auto& acc = g.json["accessors"][static_cast<std::size_t>(pa)];
  EXPECT_FLOAT_EQ(acc["min"][2].get<float>(), -28.0f);
  EXPECT_FLOAT_EQ(acc["max"][0].get<float>(), 38.0f);
  EXPECT_EQ(g.json["nodes"][0]["name"], "terrain");
  EXPECT_EQ(g.json["materials"][0]["pbrMetallicRoughness"]["metallicFactor"].get<double>(), 0.0);
}

TEST(Gltf, Uint32IndicesAndTexturedGltf) {
  const auto dir = tg::test::scratchDir("gltf_big");
  const tg::Model mdl = model(300, 230, true);  // 69000 vertices -> uint32
  ASSERT_GE(mdl.meshes[0].vertexCount(), 65536u);
  tg::writeGltf(mdl, dir / "b.glb");
  expectValid(dir / "b.glb");
  const Glb g = readGlb(dir / "b.glb");
  const auto& prim = g.json["meshes"][0]["primitives"][0];
  EXPECT_EQ(g.json["accessors"][prim["indices"].get<std::size_t>()]["componentType"], 5125);
  EXPECT_TRUE(prim["attributes"].contains("TEXCOORD_0"));
  ASSERT_EQ(g.json["images"].size(), 1u);
  EXPECT_EQ(g.json["images"][0]["mimeType"], "image/png");
  EXPECT_EQ(g.json["samplers"][0]["wrapS"], 33071);
  const auto idx = accessorData<std::uint32_t>(g, prim["indices"]);
  EXPECT_EQ(std::vector<std::uint32_t>(idx.begin(), idx.end()), mdl.meshes[0].indices);

  tg::GltfOptions text;
  text.binary = false;
  text.textureFormat = "jpeg";
  text.jpegQuality = 80;
  text.maxTextureSize = 16;
  tg::writeGltf(mdl, dir / "b.gltf", text);
  expectValid(dir / "b.gltf");
  std::ifstream in(dir / "b.gltf");
  const Json j = Json::parse(in);
  EXPECT_EQ(j["buffers"].size(), 1u);
  EXPECT_EQ(j["buffers"][0]["uri"].get<std::string>().rfind("data:application/octet-stream;base64,", 0), 0u);
  EXPECT_EQ(j["images"][0]["mimeType"], "image/jpeg");
  const auto r = tg::test::validateGltf(dir / "b.gltf");
  // The validator reports the decoded image size: downsampled to fit 16 px.
  const auto& info = r.json["info"]["resources"];
  bool sawImage = false;
  for (const auto& res : info)
    if (res.value("pointer", "") == "/images/0") {
      sawImage = true;
      EXPECT_EQ(res["image"]["width"], 16);
      EXPECT_EQ(res["image"]["height"], 10);
    }
  EXPECT_TRUE(sawImage) << r.json["info"].dump(1);
}

TEST(Gltf, SmallTextGltfUint16) {
  const auto dir = tg::test::scratchDir("gltf_text");
  tg::GltfOptions o;
  o.binary = false;
  tg::writeGltf(model(5, 4, false), dir / "c.gltf", o);
  expectValid(dir / "c.gltf");
}

TEST(Gltf, EmptyModelAndMeshAreErrors) {
  const auto dir = tg::test::scratchDir("gltf_err");
  tg::Model empty;
  EXPECT_THROW(tg::writeGltf(empty, dir / "e.glb"), tg::Error);
  tg::Model noTri = model(3, 3, false);
  noTri.meshes[0].indices.clear();
  try {
    tg::writeGltf(noTri, dir / "e.glb");
    ADD_FAILURE() << "expected an error";
  } catch (const tg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("terrain"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no triangles"), std::string::npos) << e.what();
  }
  tg::Model bad = model(3, 3, false);
  bad.meshes[0].indices[0] = 99;
  EXPECT_THROW(tg::writeGltf(bad, dir / "e.glb"), tg::Error);
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(Gltf, FailedWriteLeavesNoFile) {
  const auto dir = tg::test::scratchDir("gltf_ro");
  fs::create_directories(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec, fs::perm_options::replace);
  // root ignores permissions: use a path whose parent is a regular file instead.
  { std::ofstream(dir / "file") << "x"; }
  EXPECT_THROW(tg::writeGltf(model(4, 4, false), dir / "file" / "out.glb"), tg::Error);
  EXPECT_FALSE(fs::exists(dir / "file" / "out.glb"));
  try {
    tg::writeGltf(model(4, 4, false), dir / "ro" / "out.glb");
  } catch (const tg::Error&) {
  }
  for (const auto& e : fs::directory_iterator(dir / "ro"))
    EXPECT_EQ(e.path().filename(), "out.glb") << "stray temporary " << e.path();
  fs::permissions(dir / "ro", fs::perms::owner_all, fs::perm_options::replace);
}

// Table 1 row "a" of the paper: a 1418 x 1418 grid (2.0M vertices, 4.0M triangles). Prints the
// write time (not asserted: tests never assert wall times) and checks the output's structure.
TEST(Gltf, LargeGridGlb) {
  const auto dir = tg::test::scratchDir("gltf_large");
  tg::Model mdl = model(1418, 1418, false);
  const auto t0 = std::chrono::steady_clock::now();
  tg::writeGltf(mdl, dir / "large.glb");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[ timing ] writeGltf 1418x1418 grid (" << mdl.meshes[0].vertexCount() << " vertices, "
            << mdl.triangleCount() << " triangles): " << s << " s, " << fs::file_size(dir / "large.glb") / 1e6
            << " MB\n";
  const Glb g = readGlb(dir / "large.glb");
  EXPECT_EQ(g.json["accessors"][0]["count"], 1418 * 1418);
  EXPECT_EQ(g.bin.size(), 1418u * 1418u * 24u + 1417u * 1417u * 2u * 3u * 4u);
}

namespace {

// model(w, h, true) with an RGBA texture whose alpha is `alpha(pixel index)`, the terrain's role.
tg::Model rgbaModel(const std::function<std::uint8_t(std::size_t)>& alpha) {
  tg::Model mdl = model(12, 9, true);
  auto img = std::make_shared<tg::Image>(*mdl.meshes[0].texture);
  img->channels = 4;
  img->pixels.resize(img->grid.cells() * 4);
  for (std::size_t i = 0; i < img->grid.cells(); ++i) {
    img->pixels[4 * i] = static_cast<std::uint8_t>(i * 5);
    img->pixels[4 * i + 1] = static_cast<std::uint8_t>(i * 3);
    img->pixels[4 * i + 2] = 90;
    img->pixels[4 * i + 3] = alpha(i);
  }
  mdl.meshes[0].texture = img;
  mdl.meshes[0].role = tg::MeshRole::Terrain;
  return mdl;
}

// The material of the first primitive of mesh `m`.
const Json& materialOf(const Glb& g, std::size_t m) {
  return g.json["materials"][g.json["meshes"][m]["primitives"][0]["material"].get<std::size_t>()];
}

}  // namespace

// A texture with transparency is not drawn opaque: MASK when its alpha is only 0 or 255 (NoData
// cut out), BLEND when some alpha lies between; an opaque RGBA, an RGB and a JPEG (which has no
// alpha) leave the default OPAQUE. Samplers are mipmapped. All validator-clean.
TEST(Gltf, TransparentTexturesSetAlphaModeAndSamplersAreMipmapped) {
  const auto dir = tg::test::scratchDir("gltf_alpha");
  struct Case {
    std::string name;
    tg::Model mdl;
    std::string format;
    std::string alphaMode;  // "" = absent (OPAQUE)
  };
  std::vector<Case> cases;
  cases.push_back({"mask", rgbaModel([](std::size_t i) { return i % 851 < 440 ? 0 : 255; }), "png", "MASK"});  // 52 % cut out
  cases.push_back({"blend", rgbaModel([](std::size_t i) { return i % 3 == 0 ? 128 : 255; }), "png", "BLEND"});
  cases.push_back({"opaque_rgba", rgbaModel([](std::size_t) { return 255; }), "png", ""});
  cases.push_back({"rgb", model(12, 9, true), "png", ""});
  cases.push_back({"jpeg_drops_alpha", rgbaModel([](std::size_t i) { return i % 2 ? 0 : 255; }), "jpeg", ""});
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    tg::GltfOptions opt;
    opt.textureFormat = c.format;
    const fs::path file = dir / (c.name + ".glb");
    tg::writeGltf(c.mdl, file, opt);
    expectValid(file);
    const Glb g = readGlb(file);
    const Json& mat = materialOf(g, 0);
    ASSERT_TRUE(mat["pbrMetallicRoughness"].contains("baseColorTexture"));
    if (c.alphaMode.empty()) {
      EXPECT_EQ(mat.value("alphaMode", std::string("OPAQUE")), "OPAQUE") << mat.dump();
    } else {
      EXPECT_EQ(mat.value("alphaMode", std::string()), c.alphaMode) << mat.dump();
    }
    if (c.alphaMode == "MASK") {
      EXPECT_DOUBLE_EQ(mat["alphaCutoff"].get<double>(), 0.5);
    } else {
      EXPECT_FALSE(mat.contains("alphaCutoff")) << mat.dump();
    }
    ASSERT_EQ(g.json["samplers"].size(), 1u);
    EXPECT_EQ(g.json["samplers"][0]["magFilter"], 9729);  // LINEAR
    EXPECT_EQ(g.json["samplers"][0]["minFilter"], 9987);  // LINEAR_MIPMAP_LINEAR
  }
  // Downsampling by area averaging turns a hard 0/255 edge into partial alpha: BLEND then.
  tg::GltfOptions small;
  small.maxTextureSize = 8;
  tg::writeGltf(cases[0].mdl, dir / "mask_downsampled.glb", small);
  expectValid(dir / "mask_downsampled.glb");
  EXPECT_EQ(materialOf(readGlb(dir / "mask_downsampled.glb"), 0).value("alphaMode", std::string()), "BLEND");
}

// unlitTerrain: KHR_materials_unlit on the textured terrain's material alone (buildings and
// untextured meshes stay lit), listed in extensionsUsed, not required; off: no trace of it.
TEST(Gltf, UnlitTerrainMaterial) {
  const auto dir = tg::test::scratchDir("gltf_unlit");
  tg::Model mdl = rgbaModel([](std::size_t) { return 255; });
  tg::Mesh bld = gridMesh(3, 3, 1.0, false);
  bld.name = "buildings";
  bld.role = tg::MeshRole::Buildings;
  mdl.meshes.push_back(bld);
  tg::Mesh bare = gridMesh(3, 3, 1.0, false);  // terrain outside the image: untextured
  bare.name = "terrain_untextured";
  bare.role = tg::MeshRole::Terrain;
  mdl.meshes.push_back(bare);
  for (const bool unlit : {true, false}) {
    SCOPED_TRACE(unlit ? "unlit" : "lit");
    tg::GltfOptions opt;
    opt.unlitTerrain = unlit;
    opt.binary = !unlit;  // both containers
    const fs::path file = dir / (unlit ? "unlit.gltf" : "lit.glb");
    tg::writeGltf(mdl, file, opt);
    const auto r = tg::test::validateGltf(file);
    EXPECT_EQ(r.errors, 0) << r.json.dump(1).substr(0, 4000);
    EXPECT_EQ(r.warnings, 0) << r.json.dump(1).substr(0, 4000);
    const auto g = tg::test::readGltf(file);
    const Json& mats = g.json["materials"];
    auto matOf = [&](std::size_t m) { return mats[g.json["meshes"][m]["primitives"][0]["material"].get<std::size_t>()]; };
    const bool terrainUnlit = matOf(0).contains("extensions") && matOf(0)["extensions"].contains("KHR_materials_unlit");
    EXPECT_EQ(terrainUnlit, unlit) << matOf(0).dump();
    EXPECT_FALSE(matOf(1).contains("extensions")) << "buildings stay lit: " << matOf(1).dump();
    EXPECT_FALSE(matOf(2).contains("extensions")) << "untextured terrain stays lit: " << matOf(2).dump();
    const Json used = g.json.value("extensionsUsed", Json::array());
    EXPECT_EQ(std::count(used.begin(), used.end(), "KHR_materials_unlit"), unlit ? 1 : 0) << used.dump();
    EXPECT_FALSE(g.json.contains("extensionsRequired"));
    if (unlit) {  // the validator read the extension (not "unsupported")
      bool seen = false;
      for (const auto& e : r.json["info"].value("extensionsUsed", Json::array())) seen = seen || e == "KHR_materials_unlit";
      EXPECT_TRUE(seen) << r.json["info"].dump(1);
    }
  }
}

// Two feature tables in one file (buildings and roads) also get one table of all their rows
// (export/gltf_feature_table.hpp), so that CesiumJS, which picks every primitive of a model into a
// single table, reads each feature's own row: class "feature", a "feature_kind" column, the
// columns merged by name (an integer and a real column of one name: reals), the second table's
// rows after the first's, read through `_FEATURE_ID_1` (the ids moved by as many) listed first;
// `_FEATURE_ID_0` and the per-kind tables unchanged; a file with one table is as before. The
// merged table, mostly noData, is written compact: strings with few distinct values as enums
// ("(none)" where a kind lacks the column), unique names as strings with UINT16 offsets, reals
// FLOAT32 when exact, integers in the narrowest type.
TEST(Gltf, SeveralFeatureTablesBecomeOneThatCesiumPicks) {
  const auto dir = tg::test::scratchDir("gltf_one_table");
  tg::Model mdl = model(4, 3, false);
  auto buildings = std::make_shared<tg::PropertyTable>();
  buildings->name = "building";
  buildings->fields = {{tg::Field::Type::Integer, "height"}, {tg::Field::Type::String, "name"}, {tg::Field::Type::String, "use"},
                       {tg::Field::Type::Integer, "levels"}};
  constexpr int kHouses = 300;
  for (int i = 0; i < kHouses; ++i)
    buildings->rows.push_back({std::int64_t(10 + i % 7), std::string("house ") + std::to_string(i), std::string(i % 3 ? "residential" : "shop"),
                               std::int64_t(1 + i % 4)});
  auto roads = std::make_shared<tg::PropertyTable>();
  roads->name = "road";
  roads->fields = {{tg::Field::Type::Real, "height"}, {tg::Field::Type::String, "road_class"}};
  for (int i = 0; i < 2; ++i) roads->rows.push_back({0.25 * i, std::string(i ? "primary" : "track")});
  tg::Mesh b = mdl.meshes[0], r = mdl.meshes[0];
  b.name = "Buildings";
  r.name = "Roads";
  b.table = buildings;
  r.table = roads;
  b.featureIds.assign(b.vertexCount(), 2);
  r.featureIds.assign(r.vertexCount(), 1);
  mdl.meshes.push_back(b);
  mdl.meshes.push_back(r);
  tg::writeGltf(mdl, dir / "two.glb", {});
  expectValid(dir / "two.glb");
  const Glb g = readGlb(dir / "two.glb");
  const Json& meta = g.json["extensions"]["EXT_structural_metadata"];
  ASSERT_EQ(meta["propertyTables"].size(), 3u) << meta.dump();
  std::map<std::string, std::size_t> tableOf;
  for (std::size_t t = 0; t < 3; ++t) tableOf[meta["propertyTables"][t]["class"].get<std::string>()] = t;
  ASSERT_TRUE(tableOf.count("building") && tableOf.count("road") && tableOf.count("feature")) << meta.dump();
  const std::size_t all = tableOf["feature"];
  constexpr std::size_t kRows = kHouses + 2;
  EXPECT_EQ(meta["propertyTables"][all]["count"], kRows);
  EXPECT_EQ(meta["propertyTables"][tableOf["building"]]["count"], kHouses);
  const Json& props = meta["schema"]["classes"]["feature"]["properties"];
  const Json& cols = meta["propertyTables"][all]["properties"];
  auto bytesOf = [&](const Json& col, const char* key) {
    const Json& v = g.json["bufferViews"][col[key].get<std::size_t>()];
    return g.bin.data() + v.value("byteOffset", std::size_t{0});
  };
  // an enum column, row by row: its value names ("(none)": the noData)
  auto enumColumn = [&](const char* name) {
    std::vector<std::string> out;
    const Json& def = props[name];
    EXPECT_EQ(def["type"], "ENUM") << name << " " << def.dump();
    if (def["type"] != "ENUM") return out;
    const Json& e = meta["schema"]["enums"][def["enumType"].get<std::string>()];
    EXPECT_EQ(e["valueType"], "UINT8");
    std::map<int, std::string> names;
    for (const auto& v : e["values"]) names[v["value"].get<int>()] = v["name"].get<std::string>();
    const unsigned char* p = bytesOf(cols[name], "values");
    for (std::size_t k = 0; k < kRows; ++k) out.push_back(names.at(p[k]));
    return out;
  };
  const std::vector<std::string> kinds = enumColumn("feature_kind"), use = enumColumn("use"), cls = enumColumn("road_class");
  ASSERT_EQ(kinds.size(), kRows);
  EXPECT_EQ(std::count(kinds.begin(), kinds.begin() + kHouses, "building"), kHouses);
  EXPECT_EQ(kinds[kHouses], "road");
  EXPECT_EQ(kinds[kHouses + 1], "road");
  ASSERT_EQ(use.size(), kRows);
  EXPECT_EQ(use[0], "shop");
  EXPECT_EQ(use[1], "residential");
  EXPECT_EQ(use[kHouses], "(none)");
  EXPECT_EQ(props["use"]["noData"], "(none)");
  ASSERT_EQ(cls.size(), kRows);
  EXPECT_EQ(cls[0], "(none)");
  EXPECT_EQ(cls[kHouses + 1], "primary");
  // unique names: strings, UINT16 offsets; the roads' noData ""
  EXPECT_EQ(props["name"]["type"], "STRING");
  EXPECT_EQ(cols["name"]["stringOffsetType"], "UINT16");
  EXPECT_EQ(props["name"]["noData"], "");
  {
    const unsigned char* o = bytesOf(cols["name"], "stringOffsets");
    const unsigned char* v = bytesOf(cols["name"], "values");
    auto at = [&](std::size_t k) { std::uint16_t x; std::memcpy(&x, o + 2 * k, 2); return x; };
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(v) + at(7), at(8) - at(7)), "house 7");
    EXPECT_EQ(at(kHouses + 1), at(kHouses));  // a road: no name
  }
  // integers and reals of one name: reals, FLOAT32 as each is a float exactly
  EXPECT_EQ(props["height"]["componentType"], "FLOAT32") << props.dump();
  {
    const unsigned char* v = bytesOf(cols["height"], "values");
    float h[3];
    std::memcpy(&h[0], v + 4 * 5, 4);
    std::memcpy(&h[1], v + 4 * kHouses, 4);
    std::memcpy(&h[2], v + 4 * (kHouses + 1), 4);
    EXPECT_EQ(h[0], 15.0f);
    EXPECT_EQ(h[1], 0.0f);
    EXPECT_EQ(h[2], 0.25f);
  }
  // integers 1-4, noData for the roads: INT8, its lowest value the noData
  EXPECT_EQ(props["levels"]["componentType"], "INT8");
  EXPECT_EQ(props["levels"]["noData"], -128);
  EXPECT_EQ(static_cast<std::int8_t>(bytesOf(cols["levels"], "values")[kHouses]), -128);
  // the per-kind tables as before: the buildings' names with UINT32 offsets, heights INT32
  const Json& bprops = meta["schema"]["classes"]["building"]["properties"];
  EXPECT_EQ(bprops["height"]["componentType"], "INT32");
  EXPECT_EQ(meta["propertyTables"][tableOf["building"]]["properties"]["name"]["stringOffsetType"], "UINT32");
  auto firstId = [&](const Json& prim, const char* attr) {
    const auto& a = g.json["accessors"][prim["attributes"][attr].get<std::size_t>()];
    const Json& view = g.json["bufferViews"][a["bufferView"].get<std::size_t>()];
    const unsigned char* p = g.bin.data() + view.value("byteOffset", std::size_t{0}) + a.value("byteOffset", std::size_t{0});
    if (a["componentType"] == 5121) return int(p[0]);  // UNSIGNED_BYTE, 4-byte stride
    EXPECT_EQ(a["componentType"], 5123);  // UNSIGNED_SHORT
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return int(v);
  };
  for (std::size_t m = 1; m <= 2; ++m) {
    const Json& prim = g.json["meshes"][m]["primitives"][0];
    const Json& sets = prim["extensions"]["EXT_mesh_features"]["featureIds"];
    ASSERT_EQ(sets.size(), 2u) << sets.dump();
    EXPECT_EQ(sets[0]["attribute"], 1);  // the merged table first: CesiumJS picks through it
    EXPECT_EQ(sets[0]["propertyTable"], all);
    EXPECT_EQ(sets[1]["attribute"], 0);
    EXPECT_EQ(sets[1]["propertyTable"], tableOf[m == 1 ? "building" : "road"]);
    EXPECT_EQ(firstId(prim, "_FEATURE_ID_0"), m == 1 ? 2 : 1) << g.json["meshes"][m]["name"];
    EXPECT_EQ(firstId(prim, "_FEATURE_ID_1"), m == 1 ? 2 : 1 + kHouses) << g.json["meshes"][m]["name"];  // the roads after the buildings
  }
  // one table: as before (class "building", its own ids)
  mdl.meshes.pop_back();
  tg::writeGltf(mdl, dir / "one.glb", {});
  const Glb g1 = readGlb(dir / "one.glb");
  ASSERT_EQ(g1.json["extensions"]["EXT_structural_metadata"]["propertyTables"].size(), 1u);
  EXPECT_EQ(g1.json["extensions"]["EXT_structural_metadata"]["propertyTables"][0]["class"], "building");
  EXPECT_EQ(g1.json["extensions"]["EXT_structural_metadata"]["propertyTables"][0]["count"], kHouses);
}
