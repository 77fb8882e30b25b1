#pragma once
// 3D Tiles 1.1 implicit tiling for the tileset writer (tileset_writer.hpp): the root tile with
// `implicitTiling` (QUADTREE) and the binary subtree files. Internal to src/tiles.
//
// What a client reads, and how it matches the tiles:
// - Tile coordinates (level, x, y): x along the root box's +x half-axis (the grid's columns,
//   about east), y along +y (the grid's rows reversed, about north); the content files are
//   t/{level}/{x}/{y}.glb in those coordinates (tileset_writer.hpp implicitY).
// - The implicit root box follows the grid square the quadtree covers (N * 2^D cells a side), its
//   axes the grid's directions in the root's ENU frame at the centre, its height every tile's, so
//   the boxes implicit subdivision gives lie on the tiles to first order (the map -> ENU mapping
//   is not affine: the offset grows with the area, docs/tiles.md gives the measured one).
// - Every available tile carries its exact box (TILE_BOUNDING_BOX, the same as an explicit
//   tileset's) and geometric error (TILE_GEOMETRIC_ERROR) in the subtree's tile property table;
//   clients that ignore the semantics get the implicit ones: the subdivided box, and the root
//   error halved per level, which is at least every tile's measured error (the root error is the
//   largest error * 2^level of any tile).
// - Subtrees of kSubtreeLevels levels (fewer for a shallower tree), binary (.subtree), written
//   with the build's other outputs (Publish::WithBuild).
#include <filesystem>

#include "core/options.hpp"
#include "geo/ecef.hpp"
#include "tiles/tileset_writer.hpp"

namespace tg::tiling {

constexpr int kSubtreeLevels = 5;  // up to 341 tiles per subtree file

// Writes `folder`/subtrees/<level>/<x>/<y>.subtree for `tree` and returns the implicit root tile
// (without transform); adds the tile metadata schema to `tileset`. *subtrees (when given): the
// number of subtree files written. Throws tg::Error on a failed write.
Json writeImplicitTiles(const TileTree& tree, const TilesetLayout& layout, const EnuFrame& enu, const std::filesystem::path& folder,
                        Json& tileset, std::size_t* subtrees = nullptr);

}  // namespace tg::tiling
