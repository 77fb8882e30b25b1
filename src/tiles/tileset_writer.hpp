#pragma once
// The tileset writer: tileset.json from the records of a finished quadtree of tiles (the tiler,
// tiler.cpp, builds them). Internal to src/tiles; OGC 3D Tiles 1.1: asset.version "1.1",
// geometricError, root.transform, boundingVolume.box, refine, content (one per tile), children.
#include <filesystem>
#include <map>
#include <utility>
#include <vector>

#include "geo/ecef.hpp"
#include "geo/local_frame.hpp"
#include "tiles/tile_records.hpp"
#include "tiles/tiles.hpp"

namespace tg::tiling {

// The records of one level, by tile (x, y).
using LevelRecords = std::map<std::pair<int, int>, TileRecord>;

// What the tileset describes beyond its tiles.
struct TilesetLayout {
  int levels = 0;           // D + 1
  int tileCells = 0;        // N
  double leafSizeMetres = 0;
  double leafBound = 0;     // the leaves' error bound asked for, metres
};

// Writes `folder`/tileset.json (atomically) from `records` (level 0 = root): boxes bottom-up (a
// tile's box holds its content and its children's), geometric errors, contents; the root
// transform is `enuRoot`'s. Adds the tiles' counts to `report` and sets its tileset path, root
// error and the vertical-datum warning. Throws tg::Error when no tile has content.
void writeTilesetJson(const std::vector<LevelRecords>& records, const TilesetLayout& layout, const LocalFrame& frame,
                      const EnuFrame& enuRoot, const std::filesystem::path& folder, TilesetReport& report);

}  // namespace tg::tiling
