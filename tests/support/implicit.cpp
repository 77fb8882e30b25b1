// Expansion of implicit tilesets for tests (support/implicit.hpp).
#include "support/implicit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace tg::test {

namespace {

struct Subtree {
  Json json;
  std::vector<unsigned char> bin;
};

Subtree readSubtree(const fs::path& file) {
  Subtree s;
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::uint32_t magic = 0, version = 0;
  std::uint64_t jsonLength = 0, binLength = 0;
  if (bytes.size() < 24) return s;
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&jsonLength, bytes.data() + 8, 8);
  std::memcpy(&binLength, bytes.data() + 16, 8);
  if (magic != 0x74627573u || version != 1 || 24 + jsonLength + binLength > bytes.size()) return s;
  s.json = Json::parse(bytes.substr(24, jsonLength));
  s.bin.assign(bytes.begin() + std::ptrdiff_t(24 + jsonLength), bytes.begin() + std::ptrdiff_t(24 + jsonLength + binLength));
  return s;
}

const unsigned char* viewData(const Subtree& s, int view, std::size_t& length) {
  const Json& v = s.json.at("bufferViews").at(std::size_t(view));
  const std::size_t offset = v.at("byteOffset").get<std::size_t>();
  length = v.at("byteLength").get<std::size_t>();
  EXPECT_EQ(v.value("buffer", 0), 0) << "the test reader knows the internal buffer only";
  EXPECT_EQ(offset % 8, 0u) << "buffer views start on 8 bytes";
  EXPECT_LE(offset + length, s.bin.size());
  return s.bin.data() + offset;
}

// Bit i of an availability object.
bool available(const Subtree& s, const Json& a, std::size_t i) {
  if (a.contains("constant")) return a.at("constant").get<int>() == 1;
  std::size_t n = 0;
  const unsigned char* p = viewData(s, a.at("bitstream").get<int>(), n);
  return i / 8 < n && ((p[i / 8] >> (i % 8)) & 1u) != 0;
}

std::string fill(std::string t, int level, long long x, long long y) {
  for (const auto& [key, value] : {std::pair<std::string, long long>{"{level}", level}, {"{x}", x}, {"{y}", y}})
    for (std::size_t at = t.find(key); at != std::string::npos; at = t.find(key)) t.replace(at, key.size(), std::to_string(value));
  return t;
}

struct Expander {
  Json root;  // the implicit root tile
  fs::path dir;
  int levels = 0, subtreeLevels = 0;
  Json semantics = Json::object();  // property name -> semantic, of the "tile" metadata class

  Json impliedBox(int l, long long x, long long y) const {
    const Json& b = root.at("boundingVolume").at("box");
    const double f = std::ldexp(1.0, -l), ox = (2.0 * double(x) + 1) * f - 1, oy = (2.0 * double(y) + 1) * f - 1;
    Json out = Json::array();
    for (int k = 0; k < 3; ++k) out.push_back(b[std::size_t(k)].get<double>() + ox * b[std::size_t(3 + k)].get<double>() + oy * b[std::size_t(6 + k)].get<double>());
    for (int k = 3; k < 9; ++k) out.push_back(b[std::size_t(k)].get<double>() * f);
    for (int k = 9; k < 12; ++k) out.push_back(b[std::size_t(k)].get<double>());
    return out;
  }

  // The tiles of the subtree at (l, x, y): fills `tiles` (level -> (x, y) -> tile) recursively.
  void subtree(int l, long long x, long long y, std::map<int, std::map<std::pair<long long, long long>, Json>>& tiles) {
    const fs::path file = dir / fill(root.at("implicitTiling").at("subtrees").at("uri").get<std::string>(), l, x, y);
    const Subtree s = readSubtree(file);
    if (s.json.is_null()) {
      ADD_FAILURE() << "unreadable subtree " << file;
      return;
    }
    const Json* table = s.json.contains("tileMetadata") ? &s.json.at("propertyTables").at(s.json.at("tileMetadata").get<std::size_t>()) : nullptr;
    std::size_t index = 0, bit = 0;
    for (int d = 0; d < subtreeLevels; ++d)
      for (std::uint64_t m = 0; m < (std::uint64_t(1) << (2 * d)); ++m, ++bit) {
        if (!available(s, s.json.at("tileAvailability"), bit)) continue;
        long long lx = 0, ly = 0;
        for (int b = 0; b < 32; ++b) {
          lx |= static_cast<long long>((m >> (2 * b)) & 1u) << b;
          ly |= static_cast<long long>((m >> (2 * b + 1)) & 1u) << b;
        }
        const int level = l + d;
        const long long gx = (x << d) + lx, gy = (y << d) + ly;
        EXPECT_LT(level, levels) << file << ": a tile beyond availableLevels";
        Json t;
        t["extras"] = {{"level", level}, {"x", gx}, {"y", gy}, {"implicit_box", impliedBox(level, gx, gy)},
                       {"implicit_error", std::ldexp(root.at("geometricError").get<double>(), -level)}};
        t["boundingVolume"] = {{"box", t["extras"]["implicit_box"]}};
        t["geometricError"] = t["extras"]["implicit_error"];
        if (table) metadata(s, *table, index, t);
        if (s.json.contains("contentAvailability") && available(s, s.json.at("contentAvailability").at(0), bit))
          t["content"] = {{"uri", fill(root.at("content").at("uri").get<std::string>(), level, gx, gy)}};
        tiles[level][{gx, gy}] = std::move(t);
        ++index;
      }
    const Json& children = s.json.at("childSubtreeAvailability");
    for (std::uint64_t m = 0; m < (std::uint64_t(1) << (2 * subtreeLevels)); ++m)
      if (available(s, children, m)) {
        long long lx = 0, ly = 0;
        for (int b = 0; b < 32; ++b) {
          lx |= static_cast<long long>((m >> (2 * b)) & 1u) << b;
          ly |= static_cast<long long>((m >> (2 * b + 1)) & 1u) << b;
        }
        subtree(l + subtreeLevels, (x << subtreeLevels) + lx, (y << subtreeLevels) + ly, tiles);
      }
  }

  // Tile property `index` of `table` into t's box / error, by semantic.
  void metadata(const Subtree& s, const Json& table, std::size_t index, Json& t) const {
    for (const auto& [name, prop] : table.at("properties").items()) {
      const std::string semantic = semantics.value(name, "");
      std::size_t n = 0;
      const auto* p = reinterpret_cast<const double*>(viewData(s, prop.at("values").get<int>(), n));
      if (semantic == "TILE_BOUNDING_BOX" && (index + 1) * 12 * 8 <= n) {
        Json box = Json::array();
        for (std::size_t k = 0; k < 12; ++k) box.push_back(p[12 * index + k]);
        t["boundingVolume"] = {{"box", box}};
      } else if (semantic == "TILE_GEOMETRIC_ERROR" && (index + 1) * 8 <= n) {
        t["geometricError"] = p[index];
      }
    }
  }
};

Json treeOf(std::map<int, std::map<std::pair<long long, long long>, Json>>& tiles, int l, long long x, long long y) {
  Json t = tiles[l].at({x, y});
  Json children = Json::array();
  for (int c = 0; c < 4; ++c) {
    const long long cx = 2 * x + (c & 1), cy = 2 * y + (c >> 1);
    if (tiles.count(l + 1) && tiles[l + 1].count({cx, cy})) children.push_back(treeOf(tiles, l + 1, cx, cy));
  }
  if (!children.empty()) t["children"] = std::move(children);
  return t;
}

}  // namespace

Json subtreeJson(const fs::path& file) {
  const Subtree s = readSubtree(file);
  return s.json.is_null() ? Json::object() : s.json;
}

Json explicitTileset(const Json& tileset, const fs::path& dir) {
  if (!tileset.contains("root") || !tileset.at("root").contains("implicitTiling")) return tileset;
  Expander e;
  e.root = tileset.at("root");
  e.dir = dir;
  const Json& it = e.root.at("implicitTiling");
  EXPECT_EQ(it.at("subdivisionScheme"), "QUADTREE");
  e.levels = it.at("availableLevels").get<int>();
  e.subtreeLevels = it.at("subtreeLevels").get<int>();
  if (tileset.contains("schema"))
    for (const auto& [name, prop] : tileset.at("schema").at("classes").at("tile").at("properties").items())
      e.semantics[name] = prop.value("semantic", "");
  std::map<int, std::map<std::pair<long long, long long>, Json>> tiles;
  e.subtree(0, 0, 0, tiles);
  Json out = tileset;
  if (!tiles.count(0) || !tiles[0].count({0, 0})) {
    ADD_FAILURE() << "the implicit root tile is not available";
    return out;
  }
  Json root = treeOf(tiles, 0, 0, 0);
  root["refine"] = e.root.value("refine", "REPLACE");
  if (e.root.contains("transform")) root["transform"] = e.root.at("transform");
  out["root"] = std::move(root);
  return out;
}

}  // namespace tg::test
