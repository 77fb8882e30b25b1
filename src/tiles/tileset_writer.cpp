// tileset.json from the tile records (tiles/tileset_writer.hpp).
#include "tiles/tileset_writer.hpp"

#include <cmath>
#include <functional>

#include "core/diagnostics.hpp"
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

// The tile (l, x, y) and its descendants as a tileset node (null when none has content); `box`
// receives the box holding them.
Json node(const std::vector<LevelRecords>& records, int D, int l, int x, int y, Box& box, TilesetReport& report) {
  const TileRecord& r = records[std::size_t(l)].at({x, y});
  Json children = Json::array();
  box = r.box;
  double childError = 0;
  if (l < D)
    for (int c = 0; c < 4; ++c) {
      const int cx = 2 * x + (c & 1), cy = 2 * y + (c >> 1);
      if (!records[std::size_t(l + 1)].count({cx, cy})) continue;
      Box cb;
      Json child = node(records, D, l + 1, cx, cy, cb, report);
      if (child.is_null()) continue;
      box.add(cb);
      childError = std::max(childError, child["geometricError"].get<double>());
      children.push_back(std::move(child));
    }
  if (!r.content && children.empty()) return Json();
  if (r.content) count(r, l == D, report);
  Json t;
  t["boundingVolume"] = {{"box", box.json()}};
  t["geometricError"] = std::max(r.error, childError);
  t["refine"] = "REPLACE";
  if (r.uris.size() == 1) t["content"] = {{"uri", r.uris[0]}};
  else if (r.uris.size() > 1) {
    Json contents = Json::array();
    for (const auto& u : r.uris) contents.push_back({{"uri", u}});
    t["contents"] = contents;
  }
  if (!children.empty()) t["children"] = children;
  return t;
}

}  // namespace

void writeTilesetJson(const std::vector<LevelRecords>& records, const TilesetLayout& layout, const LocalFrame& frame,
                      const EnuFrame& enuRoot, const fs::path& folder, TilesetReport& report) {
  Box rootBox;
  Json root = node(records, layout.levels - 1, 0, 0, 0, rootBox, report);
  if (root.is_null()) throw Error("the elevation raster has no valid cell: no tile to write", "check the raster's NoData");
  const auto m = enuRoot.transform();
  root["transform"] = Json(std::vector<double>(m.begin(), m.end()));
  report.rootError = root["geometricError"].get<double>();
  Json tileset;
  tileset["asset"] = {{"version", "1.1"}, {"generator", "theatergen"}};
  const double halfDiagonal = 0.5 * std::hypot(rootBox.hi[0] - rootBox.lo[0], rootBox.hi[1] - rootBox.lo[1]);
  tileset["geometricError"] = std::max(2.0 * report.rootError, halfDiagonal);  // nothing shown at all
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
                            {"leaf_max_error_m", layout.leafBound}});
  report.tileset = folder / "tileset.json";
  writeJsonAtomic(report.tileset, tileset, 1, Publish::WithBuild);  // the entry point: with the build's other outputs
}

}  // namespace tg::tiling
