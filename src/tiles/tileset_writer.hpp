#pragma once
// The tileset writer: tileset.json from the records of a finished quadtree of tiles (the tiler,
// tiler.cpp, builds them). Internal to src/tiles; OGC 3D Tiles 1.1: asset.version "1.1",
// geometricError, root.transform, boundingVolume.box, refine, content (one per tile), children.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "geo/ecef.hpp"
#include "geo/local_frame.hpp"
#include "tiles/tile_records.hpp"
#include "tiles/tiles.hpp"

namespace tg::tiling {

// The records of one level, by tile (x, row): rows counted from the north, as the tiler does.
using LevelRecords = std::map<std::pair<int, int>, TileRecord>;

// The y of a level-`level` tile in 3D Tiles implicit tiling order (from the south: along the +y
// half-axis of the implicit root box, which points north) from its row (from the north).
constexpr int implicitY(int level, int row) { return (1 << level) - 1 - row; }

// The Morton index of (x, y): x in the even bits, y in the odd ones (implicit tiling's order,
// and the order a sharded build cuts a level in); and its inverse.
constexpr std::uint64_t morton(std::uint32_t x, std::uint32_t y) {
  std::uint64_t m = 0;
  for (int b = 0; b < 32; ++b) m |= (std::uint64_t((x >> b) & 1u) << (2 * b)) | (std::uint64_t((y >> b) & 1u) << (2 * b + 1));
  return m;
}
constexpr void demorton(std::uint64_t m, std::uint32_t& x, std::uint32_t& y) {
  x = y = 0;
  for (int b = 0; b < 32; ++b) {
    x |= std::uint32_t((m >> (2 * b)) & 1u) << b;
    y |= std::uint32_t((m >> (2 * b + 1)) & 1u) << b;
  }
}

// A tile of the finished tree: one that has content or a descendant with content.
struct TreeTile {
  Box box;            // its content and its descendants', ENU
  double error = 0;   // geometricError, metres: its own, and at least its children's
  std::string uri;    // its content ("" none)
};
// Per level (root 0), the tiles by (x, y) in implicit tiling coordinates (implicitY).
using TileTree = std::vector<std::map<std::pair<int, int>, TreeTile>>;

// What the tileset describes beyond its tiles.
struct TilesetLayout {
  int levels = 0;           // D + 1
  int tileCells = 0;        // N
  double leafSizeMetres = 0;
  double leafBound = 0;     // the leaves' error bound asked for, metres
  TilingMode tiling = TilingMode::Auto;
  Json extras;              // merged into tileset.json's "extras" (TilesetOptions::tilesetExtras)
  // The position in the frame's CRS of a (fractional) sample position of the whole grid: col,
  // row (0.5, 0.5 = the centre of cell 0) -- for the implicit root box, which follows the grid.
  std::function<std::array<double, 2>(double col, double row)> samplePosition;
};

// Writes `folder`/tileset.json (atomically) from `records` (level 0 = root): boxes bottom-up (a
// tile's box holds its content and its children's), geometric errors, contents, listed per
// layout.tiling (implicit: implicit_writer.hpp, with `folder`/subtrees/...); the root
// transform is `enuRoot`'s. Adds the tiles' counts to `report` and sets its tileset path, root
// error and the vertical-datum warning. Throws tg::Error when no tile has content.
void writeTilesetJson(const std::vector<LevelRecords>& records, const TilesetLayout& layout, const LocalFrame& frame,
                      const EnuFrame& enuRoot, const std::filesystem::path& folder, TilesetReport& report);

}  // namespace tg::tiling
