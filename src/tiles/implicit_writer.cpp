// 3D Tiles 1.1 implicit tiling: the implicit root and the subtree files (tiles/implicit_writer.hpp).
// Specification: 3D Tiles 1.1, "Implicit Tiling" (availability bitstreams in Morton order, level
// by level; the binary subtree format; tile metadata semantics TILE_BOUNDING_BOX and
// TILE_GEOMETRIC_ERROR from "3D Metadata Semantic Reference").
#include "tiles/implicit_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"

namespace tg::tiling {
namespace fs = std::filesystem;

namespace {

// One subtree's binary chunk and JSON, built piece by piece.
class SubtreeFile {
 public:
  // A buffer view of `bytes`, 8-byte aligned; returns its index.
  int view(const void* bytes, std::size_t n) {
    while (bin_.size() % 8) bin_.push_back(0);
    views_.push_back({{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", n}});
    const auto* p = static_cast<const unsigned char*>(bytes);
    bin_.insert(bin_.end(), p, p + n);
    return int(views_.size()) - 1;
  }
  // Availability: a constant when every bit is the same, else a bitstream (LSB first).
  Json availability(const std::vector<bool>& bits) {
    const std::size_t ones = std::size_t(std::count(bits.begin(), bits.end(), true));
    if (ones == 0 || ones == bits.size()) return {{"constant", ones ? 1 : 0}};
    std::vector<unsigned char> packed((bits.size() + 7) / 8, 0);
    for (std::size_t i = 0; i < bits.size(); ++i)
      if (bits[i]) packed[i / 8] = static_cast<unsigned char>(packed[i / 8] | (1u << (i % 8)));
    return {{"bitstream", view(packed.data(), packed.size())}, {"availableCount", ones}};
  }
  // Writes the binary subtree file: header, JSON (space-padded to 8), binary (zero-padded to 8).
  void write(Json json, const fs::path& file) {
    while (bin_.size() % 8) bin_.push_back(0);
    if (!bin_.empty()) {
      json["buffers"] = Json::array({{{"byteLength", bin_.size()}}});
      json["bufferViews"] = views_;
    }
    std::string text = json.dump();
    while ((24 + text.size()) % 8) text += ' ';
    AtomicFile out(file, Publish::WithBuild);
    const std::uint32_t head[2] = {0x74627573u, 1u};
    const std::uint64_t lengths[2] = {text.size(), bin_.size()};
    out.stream().write(reinterpret_cast<const char*>(head), sizeof head);
    out.stream().write(reinterpret_cast<const char*>(lengths), sizeof lengths);
    out.stream() << text;
    out.stream().write(reinterpret_cast<const char*>(bin_.data()), std::streamsize(bin_.size()));
    out.commit();
  }

 private:
  std::vector<unsigned char> bin_;
  Json views_ = Json::array();
};

class ImplicitWriter {
 public:
  ImplicitWriter(const TileTree& tree, const fs::path& folder) : tree_(tree), folder_(folder) {
    levels_ = int(tree.size());
    subtreeLevels_ = std::min(levels_, kSubtreeLevels);
    hasContent_ = std::any_of(tree.begin(), tree.end(), [](const auto& level) {
      return std::any_of(level.begin(), level.end(), [](const auto& t) { return !t.second.uri.empty(); });
    });
  }

  [[nodiscard]] int subtreeLevels() const { return subtreeLevels_; }
  [[nodiscard]] bool hasContent() const { return hasContent_; }
  [[nodiscard]] std::size_t written() const { return written_; }

  // The subtree rooted at tile (l, x, y) and, recursively, every available child subtree.
  void subtree(int l, std::uint32_t x, std::uint32_t y) {
    SubtreeFile f;
    std::vector<bool> tiles, contents, children(std::size_t(1) << (2 * subtreeLevels_), false);
    std::vector<double> boxes, errors;
    for (int d = 0; d < subtreeLevels_ && l + d < levels_; ++d)
      for (std::uint64_t m = 0; m < (std::uint64_t(1) << (2 * d)); ++m) {
        const TreeTile* t = at(l + d, x, y, d, m);
        tiles.push_back(t != nullptr);
        contents.push_back(t && !t->uri.empty());
        if (!t) continue;
        const Json b = t->box.json();
        for (const auto& v : b) boxes.push_back(v.get<double>());
        errors.push_back(t->error);
      }
    // a shallower last subtree: its bitstreams still cover subtreeLevels levels
    tiles.resize((std::size_t(1) << (2 * subtreeLevels_)) / 3, false);
    contents.resize(tiles.size(), false);
    const bool deeper = l + subtreeLevels_ < levels_;
    for (std::uint64_t m = 0; deeper && m < children.size(); ++m) children[m] = at(l + subtreeLevels_, x, y, subtreeLevels_, m) != nullptr;
    Json j;
    j["tileAvailability"] = f.availability(tiles);
    if (hasContent_) j["contentAvailability"] = Json::array({f.availability(contents)});
    j["childSubtreeAvailability"] = f.availability(children);
    const int boxView = f.view(boxes.data(), boxes.size() * sizeof(double));
    const int errorView = f.view(errors.data(), errors.size() * sizeof(double));
    j["propertyTables"] = Json::array(
        {{{"class", "tile"}, {"count", errors.size()}, {"properties", {{"box", {{"values", boxView}}}, {"geometric_error", {{"values", errorView}}}}}}});
    j["tileMetadata"] = 0;
    f.write(std::move(j), folder_ / "subtrees" / std::to_string(l) / std::to_string(x) / (std::to_string(y) + ".subtree"));
    ++written_;
    for (std::uint64_t m = 0; m < children.size(); ++m)
      if (children[m]) {
        std::uint32_t cx = 0, cy = 0;
        demorton(m, cx, cy);
        subtree(l + subtreeLevels_, (x << subtreeLevels_) + cx, (y << subtreeLevels_) + cy);
      }
  }

 private:
  // The tile of level l at depth d below the subtree root (x0, y0) with Morton index m in that
  // depth; null when the tree has none there.
  [[nodiscard]] const TreeTile* at(int l, std::uint32_t x0, std::uint32_t y0, int d, std::uint64_t m) const {
    std::uint32_t lx = 0, ly = 0;
    demorton(m, lx, ly);
    const auto& level = tree_[std::size_t(l)];
    auto it = level.find({int((x0 << d) + lx), int((y0 << d) + ly)});
    return it == level.end() ? nullptr : &it->second;
  }

  const TileTree& tree_;
  const fs::path& folder_;
  int levels_ = 0, subtreeLevels_ = 0;
  bool hasContent_ = false;
  std::size_t written_ = 0;
};

// The implicit root box: the grid square of the quadtree (N * 2^D cells a side) in ENU, its axes
// the grid's column and reversed-row directions at its centre, its height every tile's.
Json rootBox(const TileTree& tree, const TilesetLayout& layout, const EnuFrame& enu) {
  const double S = double(layout.tileCells) * std::ldexp(1.0, layout.levels - 1);
  const auto enuOf = [&](double col, double row) {
    const auto p = layout.samplePosition(col, row);
    return enu.toEnu(p[0], p[1], 0.0);
  };
  // samples i = 0..S sit at fractional positions i + 0.5
  const auto west = enuOf(0.5, 0.5 + S / 2), east = enuOf(0.5 + S, 0.5 + S / 2);
  const auto north = enuOf(0.5 + S / 2, 0.5), south = enuOf(0.5 + S / 2, 0.5 + S);
  const double ex = east[0] - west[0], ey = east[1] - west[1], len = std::hypot(ex, ey);
  if (!(len > 0)) throw Error("cannot place the implicit root box: the grid has no extent in ENU");
  const double ux[2] = {ex / len, ey / len}, uy[2] = {-ux[1], ux[0]};
  const double hx = 0.5 * len, hy = 0.5 * ((north[0] - south[0]) * uy[0] + (north[1] - south[1]) * uy[1]);
  const double cx = 0.25 * (west[0] + east[0] + north[0] + south[0]), cy = 0.25 * (west[1] + east[1] + north[1] + south[1]);
  const Box& all = tree[0].begin()->second.box;
  const double cz = 0.5 * (all.lo[2] + all.hi[2]), hz = std::max(0.5 * (all.hi[2] - all.lo[2]), 0.01) + 1e-3;
  return {cx, cy, cz, ux[0] * hx, ux[1] * hx, 0.0, uy[0] * hy, uy[1] * hy, 0.0, 0.0, 0.0, hz};
}

}  // namespace

Json writeImplicitTiles(const TileTree& tree, const TilesetLayout& layout, const EnuFrame& enu, const fs::path& folder, Json& tileset,
                        std::size_t* subtrees) {
  ImplicitWriter w(tree, folder);
  w.subtree(0, 0, 0);
  if (subtrees) *subtrees = w.written();
  double rootError = 0;  // every tile's error at most the implicit one (the root's halved per level)
  for (std::size_t l = 0; l < tree.size(); ++l)
    for (const auto& [key, t] : tree[l]) rootError = std::max(rootError, std::ldexp(t.error, int(l)));
  tileset["schema"] = {
      {"id", "theatergen_tiles"},
      {"classes",
       {{"tile",
         {{"description", "the exact bounding box and geometric error of a tile, where implicit subdivision only approximates them"},
          {"properties",
           {{"box", {{"type", "SCALAR"}, {"componentType", "FLOAT64"}, {"array", true}, {"count", 12}, {"semantic", "TILE_BOUNDING_BOX"}}},
            {"geometric_error", {{"type", "SCALAR"}, {"componentType", "FLOAT64"}, {"semantic", "TILE_GEOMETRIC_ERROR"}}}}}}}}}};
  Json root;
  root["boundingVolume"] = {{"box", rootBox(tree, layout, enu)}};
  root["geometricError"] = rootError;
  root["refine"] = "REPLACE";
  if (w.hasContent()) root["content"] = {{"uri", "t/{level}/{x}/{y}.glb"}};
  root["implicitTiling"] = {{"subdivisionScheme", "QUADTREE"},
                            {"availableLevels", int(tree.size())},
                            {"subtreeLevels", w.subtreeLevels()},
                            {"subtrees", {{"uri", "subtrees/{level}/{x}/{y}.subtree"}}}};
  return root;
}

}  // namespace tg::tiling
