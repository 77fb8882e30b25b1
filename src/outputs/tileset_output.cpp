// Output format 3DTILES: an OGC 3D Tiles 1.1 tileset of the listed terrain model (paper section 5,
// "georeferenced tiling"; tiles/tiles.hpp writes it, docs/tiles.md describes it).
#include <chrono>
#include <sstream>

#include "core/atomic_file.hpp"
#include "outputs/output.hpp"
#include "outputs/tiled_input.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr const char* kBothSizes = "output 3DTILES: give \"tile_size\" or \"levels\", not both";

OutputSignature tilesetSignature() {
  OutputSignature s;
  s.format = "3DTILES";
  s.aliases = {"3D Tiles", "3DTiles", "3dtiles", "Cesium3DTiles", "tileset"};
  s.description =
      "OGC 3D Tiles 1.1 tileset: tileset.json (root transform ENU -> ECEF) and one GLB per tile, a quadtree with coarser "
      "adaptive meshes higher up and full detail at the leaves; buildings in the tiles of every level from their own (one GLB per tile), roads in the leaves; an image "
      "listed in \"data\" is draped, cropped per tile. \"file\" is the tileset.json path; tiles go to the folder holding it";
  s.extensions = {".json"};
  s.constraints = {
      option("tile_size", OptionType::Number, "side of a leaf tile, rounded to whole cells (0 = from \"levels\", else 512 cells compressed, 256 uncompressed)").def(0.0).range(0.0, std::nullopt).unit("m"),
      option("levels", OptionType::Integer, "number of levels of the quadtree, root included (0 = as many as \"tile_size\" needs)").def(0).range(0.0, 21.0),
      option("max_error", OptionType::Number, "largest vertical error of a leaf mesh vs the elevation raster (0 = full grid at the leaves); level k above the leaves meshes its 2^k-coarser lattice to 2^k times this").def(0.5).range(0.0, std::nullopt).unit("m"),
      option("skirt_depth", OptionType::Number, "depth of the walls hanging from tile borders that hide cracks between levels (0 = automatic: 2 x the level's error bound, at least one cell)").def(0.0).range(0.0, std::nullopt).unit("m"),
      option("resume", OptionType::Bool, "reuse the complete tiles of an interrupted build with the same settings").def(true),
      enumOption("tiling", {"auto", "explicit", "implicit"},
                 "how tileset.json lists the tiles: explicit = every tile in it (about 0.5 KB each); implicit = 3D Tiles 1.1 implicit "
                 "tiling (a quadtree root, availability and each tile's exact box and error in subtree files); auto = implicit from 200 "
                 "tiles with content")
          .def("auto"),
  };
  for (auto& o : textureOptionSpecs()) {
    if (o.name == "texture_max_size") o.def(1024);
    s.constraints.push_back(std::move(o));
  }
  s.constraints.push_back(unlitOption());
  s.constraints.push_back(textureFallbackOption());
  s.constraints.push_back(compressOption(true));
  s.checkConstraints = [](const Args& a, const std::string& pointer, const std::string& id, Diagnostics& d) {
    if (a.number("tile_size") > 0 && a.integer("levels") > 0) d.error(pointer, id, kBothSizes, "drop one of them");
  };
  s.tilesTerrain = [](const Args&) { return true; };
  return s;
}

OutputReport writeTilesetOutput(const OutputContext& c) {
  const auto t0 = std::chrono::steady_clock::now();
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  rep.recordable = false;  // the tiles resume themselves (records beside them)
  const TiledInput in = prepareTiled(c, true);
  rep.note = in.note;
  TilesetOptions o;
  static_cast<TilingCommon&>(o) = in.common;
  o.tileSize = c.constraints.number("tile_size");
  o.levels = static_cast<int>(c.constraints.integer("levels"));
  o.maxError = in.leafBound;
  o.skirtDepth = c.constraints.number("skirt_depth");
  o.resume = c.constraints.boolean("resume");
  const std::string tiling = c.constraints.string("tiling");
  o.tiling = tiling == "explicit" ? TilingMode::Explicit : tiling == "implicit" ? TilingMode::Implicit : TilingMode::Auto;
  if (o.tileSize > 0 && o.levels > 0) c.fail("/constraints", {}, kBothSizes, "drop one of them");  // check reports it too
  o.shard = c.shard;
  o.shards = c.shards;
  o.tilesetExtras["theatergen"] = {{"description", c.portablePath(c.description)}, {"data", c.lineage()}};  // as GLTF's asset.extras
  if (c.shards > 1 && (c.identity.empty() || !o.resume))
    c.fail("/constraints", {}, "a share of a tileset (--shard) is finished by a build that reuses its tiles, which needs the build cache and \"resume\"",
           "drop --no-cache and \"resume\": false");
  const TilesetReport r = writeTileset(*in.dem, o, c.file.parent_path());
  if (c.shards > 1) {
    rep.note += "share " + std::to_string(c.shard) + " of " + std::to_string(c.shards) + ": " + std::to_string(r.tiles) +
                " tiles with content, levels " + std::to_string(r.splitLevel) + " to " + std::to_string(r.levels - 1) + " (" +
                std::to_string(r.reused) + " reused); tileset.json is written by the build without --shard, which reuses them. ";
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rep;
  }
  if (!r.warning.empty())
    c.diags.warning(c.decl.pointer, in.modelId, r.warning,
                    "install the grid (PROJ's projsync, or a package with it) or give the heights above the ellipsoid");
  if (const std::string w = georeferenceWarning(r.georef, in.dem->crs()); !w.empty())
    c.diags.warning(c.decl.pointer, in.modelId, w, kGeoreferenceHint);
  copyToAskedName(c, r.tileset);  // tileset.json in its folder, and the name the description asked for
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  rep.bytes = r.bytes;
  rep.maxError = r.leafMaxError;
  std::ostringstream note;
  note.setf(std::ios::fixed);
  note.precision(2);
  note << r.tiles << " tiles in " << r.levels << " levels";
  if (r.implicit) note << " (implicit tiling, " << r.subtrees << " subtree files)";
  note << " (leaf " << r.leafSizeMetres << " m, " << r.tileCells << " cells), "
       << r.leafTriangles << " leaf triangles, " << r.buildingTriangles << " building and road triangles, root geometric error "
       << r.rootError << " m";
  if (r.reused > 0) note << ", " << r.reused << " tiles reused from an interrupted build";
  if (r.noDataRecorded > 0) note << " (the NoData of " << r.noDataRecorded << " leaves known from their records, not read again)";
  if (r.rebuiltLeaves > 0) note << " (" << r.rebuiltLeaves << " leaves beside NoData built again to share their border)";
  note << "; seconds per level, root first:";
  for (double t : r.levelSeconds) note << " " << t;
  note << ". Georeference: '" << r.georef.name << "', accuracy " << r.georef.accuracyText() << ". ";
  if (in.common.image) note << "'" << in.imageId << "' draped per tile. ";
  rep.note += note.str();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace

OutputFormatDef tilesetOutput() { return {tilesetSignature(), writeTilesetOutput}; }

}  // namespace tg
