// Land cover read back from a written glTF (see landcover_read.hpp).
#include "support/landcover_read.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <set>

// declarations only: stb_image's implementation is compiled once in this library, in
// support/cesium.cpp (a second one here would clash in a test linking both)
#include <stb/stb_image.h>

namespace tg::test {

using nlohmann::json;

int LandCoverRead::texel(double u, double v, std::size_t layer) const {
  const int col = std::clamp(static_cast<int>(std::floor(u * w)), 0, w - 1);
  const int row = std::clamp(static_cast<int>(std::floor(v * h)), 0, h - 1);
  const auto ch = static_cast<std::size_t>(layers.at(layer).channel);
  return all[(static_cast<std::size_t>(row) * static_cast<std::size_t>(w) + static_cast<std::size_t>(col)) * static_cast<std::size_t>(channels) + ch];
}

int LandCoverRead::classAt(double x, double y, std::size_t layer) const {
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
    std::array<std::size_t, 3> v{};
    for (std::size_t k = 0; k < 3; ++k) v[k] = static_cast<std::size_t>(idx[t + k]);
    auto X = [&](std::size_t i) { return pos[3 * i]; };
    auto Y = [&](std::size_t i) { return -pos[3 * i + 2]; };
    const double d = (Y(v[1]) - Y(v[2])) * (X(v[0]) - X(v[2])) + (X(v[2]) - X(v[1])) * (Y(v[0]) - Y(v[2]));
    if (std::fabs(d) < 1e-12) continue;
    const double a = ((Y(v[1]) - Y(v[2])) * (x - X(v[2])) + (X(v[2]) - X(v[1])) * (y - Y(v[2]))) / d;
    const double b = ((Y(v[2]) - Y(v[0])) * (x - X(v[2])) + (X(v[0]) - X(v[2])) * (y - Y(v[2]))) / d;
    const double c = 1 - a - b;
    if (a < -1e-9 || b < -1e-9 || c < -1e-9) continue;
    return texel(a * uv[2 * v[0]] + b * uv[2 * v[1]] + c * uv[2 * v[2]], a * uv[2 * v[0] + 1] + b * uv[2 * v[1] + 1] + c * uv[2 * v[2] + 1], layer);
  }
  return -1;
}

double LandCoverRead::number(const std::string& prop, int r, std::size_t layer) const {
  const auto& col = layers.at(layer).table["properties"][prop];
  const auto& bv = g.json["bufferViews"][col["values"].get<std::size_t>()];
  double v = 0;
  std::memcpy(&v, g.bin.data() + bv.value("byteOffset", 0u) + 8 * static_cast<std::size_t>(r), 8);
  return v;
}

std::string LandCoverRead::text(const std::string& prop, int r, std::size_t layer) const {
  const auto& col = layers.at(layer).table["properties"][prop];
  const auto& vals = g.json["bufferViews"][col["values"].get<std::size_t>()];
  const auto& offs = g.json["bufferViews"][col["stringOffsets"].get<std::size_t>()];
  std::uint32_t o[2];
  std::memcpy(o, g.bin.data() + offs.value("byteOffset", 0u) + 4 * static_cast<std::size_t>(r), 8);
  return std::string(reinterpret_cast<const char*>(g.bin.data() + vals.value("byteOffset", 0u) + o[0]), o[1] - o[0]);
}

void forEachSample(const LandCoverRead& c, const std::function<void(const std::array<double, 3>& p, double u, double v)>& fn) {
  for (std::size_t t = 0; t + 2 < c.idx.size(); t += 3)
    for (int i = 1; i < 8; ++i)
      for (int j = 1; i + j < 8; ++j) {
        const double w[3] = {i / 8.0, j / 8.0, 1.0 - (i + j) / 8.0};
        std::array<double, 3> p{};
        double u = 0, v = 0;
        for (std::size_t k = 0; k < 3; ++k) {
          const auto x = static_cast<std::size_t>(c.idx[t + k]);
          p[0] += w[k] * c.pos[3 * x];
          p[1] += w[k] * -c.pos[3 * x + 2];
          p[2] += w[k] * c.pos[3 * x + 1];
          u += w[k] * c.uv[2 * x];
          v += w[k] * c.uv[2 * x + 1];
        }
        fn(p, u, v);
      }
}

LandCoverRead readLandCover(const std::filesystem::path& glb, std::size_t nth) {
  LandCoverRead c;
  std::size_t seen = 0;
  c.g = readGltf(glb);
  if (!c.g.json.contains("extensions") || !c.g.json["extensions"].contains("EXT_structural_metadata")) return c;
  const json& j = c.g.json;
  const auto& ext = j.at("extensions").at("EXT_structural_metadata");
  for (std::size_t mi = 0; mi < j["meshes"].size(); ++mi) {
    const auto& prim = j["meshes"][mi]["primitives"][0];
    if (!prim.contains("extensions") || !prim["extensions"].contains("EXT_structural_metadata")) continue;
    if (seen++ < nth) continue;
    const int ptIndex = prim["extensions"]["EXT_structural_metadata"]["propertyTextures"][0];
    const auto& pt = ext["propertyTextures"][static_cast<std::size_t>(ptIndex)];
    const auto& first = pt["properties"].begin().value();
    const int texCoord = first.value("texCoord", 0);
    c.uv = c.g.accessor(prim["attributes"]["TEXCOORD_" + std::to_string(texCoord)].get<int>());
    c.pos = c.g.positions(static_cast<int>(mi));
    c.idx = c.g.indices(static_cast<int>(mi));
    const auto& tex = j["textures"][first["index"].get<std::size_t>()];
    const auto& sampler = j["samplers"][tex["sampler"].get<std::size_t>()];
    EXPECT_EQ(sampler["magFilter"], 9728);  // NEAREST
    EXPECT_EQ(sampler["minFilter"], 9728);
    const auto& im = j["images"][tex["source"].get<std::size_t>()];
    EXPECT_EQ(im["mimeType"], "image/png");
    const auto& bv = j["bufferViews"][im["bufferView"].get<std::size_t>()];
    unsigned char* data = stbi_load_from_memory(c.g.bin.data() + bv.value("byteOffset", 0u), bv["byteLength"].get<int>(), &c.w, &c.h, &c.channels, 0);
    EXPECT_TRUE(data);
    if (data) {
      c.all.assign(data, data + static_cast<std::size_t>(c.w) * static_cast<std::size_t>(c.h) * static_cast<std::size_t>(c.channels));
      stbi_image_free(data);
      for (std::size_t p = 0; p < c.all.size(); p += static_cast<std::size_t>(c.channels)) c.px.push_back(c.all[p]);
    }
    c.klass = ext["schema"]["classes"][pt["class"].get<std::string>()];
    for (auto p = pt["properties"].begin(); p != pt["properties"].end(); ++p) {
      LandCoverRead::Layer l;
      l.property = p.key();
      l.channel = p.value()["channels"][0];
      // every property texture shares the texture and the texture coordinates (one per file)
      EXPECT_EQ(p.value()["index"], first["index"]);
      EXPECT_EQ(p.value().value("texCoord", 0), texCoord);
      // a UINT8 scalar (CesiumJS cannot draw ENUM property textures), its values named by the enum
      EXPECT_EQ(c.klass["properties"][l.property]["type"], "SCALAR");
      EXPECT_EQ(c.klass["properties"][l.property]["componentType"], "UINT8");
      const std::string layer = l.property.substr(0, l.property.rfind("_class"));
      if (ext["schema"].contains("enums") && ext["schema"]["enums"].contains(l.property)) {
        const auto& en = ext["schema"]["enums"][l.property];
        EXPECT_EQ(en["valueType"], "UINT8");
        for (const auto& v : en["values"]) l.names[v["value"].get<int>()] = v["name"];
      } else {
        ADD_FAILURE() << glb << ": no enum '" << l.property << "'";
      }
      for (const auto& t : ext["propertyTables"])
        if (t["name"] == layer) l.table = t;
      c.layers.push_back(std::move(l));
    }
    // one enum per layer beside those of ENUM properties (a merged feature table's, gltf_feature_table.hpp)
    std::set<std::string> ofProperties;
    for (const auto& k : ext["schema"].value("classes", json::object()))
      for (const auto& p : k.value("properties", json::object()))
        if (p.contains("enumType")) ofProperties.insert(p["enumType"].get<std::string>());
    EXPECT_EQ(ext["schema"].value("enums", json::object()).size() - ofProperties.size(), c.layers.size()) << glb;
    if (!c.layers.empty()) {
      c.names = c.layers[0].names;
      c.table = c.layers[0].table;
    }
    break;
  }
  return c;
}

}  // namespace tg::test
