// tileset.json from the tile records (tiles/tileset_writer.hpp).
#include "tiles/tileset_writer.hpp"

#include <cmath>

#include "core/diagnostics.hpp"
#include "tiles/implicit_writer.hpp"
#include "tiles/tile_parts.hpp"

namespace tg::tiling {
namespace fs = std::filesystem;

namespace {

// The counts of a tile with content, for the report.
void count(const TileRecord& r, bool leaf, TilesetReport& report) {
  ++report.tiles;
  report.triangles += r.triangles + r.overlayTriangles;
  report.vertices += r.vertices;
  report.buildingTriangles += r.overlayTriangles;
  report.bytes += r.bytes;
  if (r.reused) ++report.reused;
  if (leaf) {
    report.leafTriangles += r.triangles;
    report.leafMaxError = std::max(report.leafMaxError, r.measured);
  }
}

// The four children of implicit tile (x, y), Morton order.
std::pair<int, int> childOf(int x, int y, int c) { return {2 * x + (c & 1), 2 * y + (c >> 1)}; }

// The tree of tiles with content or descendants with content, leaves first; counts the tiles
// with content into `report`.
TileTree summarize(const std::vector<LevelRecords>& records, TilesetReport& report) {
  const int D = static_cast<int>(records.size()) - 1;
  TileTree tree(records.size());
  for (int l = D; l >= 0; --l)
    for (const auto& [key, r] : records[std::size_t(l)]) {
      const int x = key.first, y = implicitY(l, key.second);
      TreeTile t;
      t.box = r.box;
      bool children = false;
      for (int c = 0; l < D && c < 4; ++c) {
        auto it = tree[std::size_t(l + 1)].find(childOf(x, y, c));
        if (it == tree[std::size_t(l + 1)].end()) continue;
        children = true;
        t.box.add(it->second.box);
        t.error = std::max(t.error, it->second.error);
      }
      if (!r.content && !children) continue;
      t.error = std::max(t.error, r.error);
      if (r.content) {
        count(r, l == D, report);
        if (!r.uris.empty()) t.uri = r.uris.front();  // one content per tile
      }
      tree[std::size_t(l)][{x, y}] = std::move(t);
    }
  return tree;
}

// Tile (l, x, y) of `tree` and its descendants as an explicit tileset node.
Json explicitNode(const TileTree& tree, int l, int x, int y) {
  const TreeTile& t = tree[std::size_t(l)].at({x, y});
  Json j;
  j["boundingVolume"] = {{"box", t.box.json()}};
  j["geometricError"] = t.error;
  j["refine"] = "REPLACE";
  if (!t.uri.empty()) j["content"] = {{"uri", t.uri}};
  Json children = Json::array();
  for (int c = 0; l + 1 < int(tree.size()) && c < 4; ++c) {
    const auto [cx, cy] = childOf(x, y, c);
    if (tree[std::size_t(l + 1)].count({cx, cy})) children.push_back(explicitNode(tree, l + 1, cx, cy));
  }
  if (!children.empty()) j["children"] = std::move(children);
  return j;
}

}  // namespace

void writeTilesetJson(const std::vector<LevelRecords>& records, const TilesetLayout& layout, const LocalFrame& frame,
                      const EnuFrame& enuRoot, const fs::path& folder, TilesetReport& report) {
  const TileTree tree = summarize(records, report);
  if (tree.empty() || tree[0].empty()) throw Error("the elevation raster has no valid cell: no tile to write", "check the raster's NoData");
  const bool implicit = layout.tiling == TilingMode::Implicit || (layout.tiling == TilingMode::Auto && report.tiles >= kImplicitFromTiles);
  Json tileset;
  tileset["asset"] = {{"version", "1.1"}, {"generator", "theatergen"}};
  Json root = implicit ? writeImplicitTiles(tree, layout, enuRoot, folder, tileset, &report.subtrees) : explicitNode(tree, 0, 0, 0);
  const auto m = enuRoot.transform();
  root["transform"] = Json(std::vector<double>(m.begin(), m.end()));
  report.rootError = tree[0].at({0, 0}).error;
  const Box& rootBox = tree[0].at({0, 0}).box;
  const double halfDiagonal = 0.5 * std::hypot(rootBox.hi[0] - rootBox.lo[0], rootBox.hi[1] - rootBox.lo[1]);
  tileset["geometricError"] = std::max(2.0 * root["geometricError"].get<double>(), halfDiagonal);  // nothing shown at all
  tileset["root"] = root;
  tileset["extras"] = Json::object();
  if (!frame.crs.verticalName().empty()) {
    tileset["extras"]["vertical_crs"] = frame.crs.verticalName();
    if (enuRoot.heightsApproximate())
      report.warning = "PROJ has no grid for the vertical CRS '" + frame.crs.verticalName() +
                       "': heights are placed on the globe as ellipsoidal heights (off by the geoid undulation)";
  }
  tileset["extras"].update({{"crs", frame.crs.epsgCode().value_or(frame.crs.definition())},
                            {"origin", {frame.origin[0], frame.origin[1], frame.origin[2]}},
                            {"origin_lon_lat", {enuRoot.longitude(), enuRoot.latitude()}},
                            {"origin_ellipsoidal_height", enuRoot.height()},
                            {"georeference", georeferenceJson(enuRoot.operation())},
                            {"levels", layout.levels},
                            {"tile_cells", layout.tileCells},
                            {"leaf_size_m", layout.leafSizeMetres},
                            {"leaf_max_error_m", layout.leafBound},
                            {"tiling", implicit ? "implicit" : "explicit"}});
  if (layout.extras.is_object()) tileset["extras"].update(layout.extras);
  report.implicit = implicit;
  report.tileset = folder / "tileset.json";
  writeJsonAtomic(report.tileset, tileset, 1, Publish::WithBuild);  // the entry point: with the build's other outputs
}

}  // namespace tg::tiling
