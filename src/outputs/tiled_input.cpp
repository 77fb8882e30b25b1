// The listed data and ground of a tiled output (outputs/tiled_input.hpp).
#include "outputs/tiled_input.hpp"

#include "core/atomic_file.hpp"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <optional>

namespace tg {

namespace {

// What is listed: one terrain model, at most one image.
void readListed(const OutputContext& c, const std::string& fmt, TiledInput& in, std::size_t& modelIndex) {
  for (std::size_t i = 0; i < c.decl.data.size(); ++i) {
    const std::string& id = c.decl.data[i];
    const DataNode* n = c.graph.find(id);
    DataKind k = n ? n->kind : DataKind::Any;
    std::optional<DataValue> value;
    if (k != DataKind::Model) {  // e.g. an acquisition whose kind is known once read
      value = c.eval.get(id);
      k = kindOf(*value);
    }
    if (k == DataKind::Image) {
      if (in.common.image) c.fail("/data/" + std::to_string(i), id, fmt + " drapes one image, got two", "keep one image");
      in.common.image = std::get<std::shared_ptr<const Image>>(*value);
      in.imageId = id;
      continue;
    }
    if (k != DataKind::Model)
      c.fail("/data/" + std::to_string(i), id, fmt + " takes one terrain model (and an image to drape); '" + id + "' is " + toString(k),
             "mesh it first with HeightMapToMesh");
    if (!in.modelId.empty())
      c.fail("/data/" + std::to_string(i), id, fmt + " tiles one model, got '" + in.modelId + "' and '" + id + "'",
             "add the buildings to the terrain (addBuildingsToMesh) and list that model alone");
    in.modelId = id;
    modelIndex = i;
  }
  if (in.modelId.empty()) c.fail("/data", {}, fmt + " has no terrain model", "list a model made by HeightMapToMesh");
}

// The ground: the raster the listed model's operations changed (held whole, road cells lowered by
// the leaf bound), else the recipe's elevation data, window by window when it is an acquisition.
void openGround(const OutputContext& c, const TerrainInfo& recipe, TiledInput& in) {
  if (in.model && recipe.raster) {
    std::shared_ptr<const ElevationRaster> ground = recipe.raster;
    const auto& keep = recipe.keepBelow;
    if (!keep.empty() && keep.size() == ground->grid.cells() && in.leafBound > 0) {
      // the leaves may stray leafBound above a cell: lower the cells a road lies on by that much
      auto lowered = std::make_shared<ElevationRaster>(*ground);
      const double drop = in.leafBound / (lowered->verticalUnit > 0 ? lowered->verticalUnit : 1.0);
      for (std::size_t i = 0; i < keep.size(); ++i)
        if (keep[i]) lowered->z[i] = static_cast<float>(lowered->z[i] - drop);
      ground = lowered;
    }
    in.dem = std::make_shared<MemoryHeightSampler>(ground);
    in.note += "the ground of '" + in.modelId + "' as its operations changed it, held whole. ";
    return;
  }
  ElevationWindows windows;
  if (c.openElevation) windows = c.openElevation(recipe.source);
  if (windows.sampler) {
    in.dem = windows.sampler;
    in.note += "'" + recipe.source + "' read window by window. ";
    return;
  }
  auto raster = std::get<std::shared_ptr<const ElevationRaster>>(c.eval.get(recipe.source));
  in.dem = std::make_shared<MemoryHeightSampler>(raster);
  in.note += "'" + recipe.source + "' read whole (" + windows.whyNot + "). ";
}

// Settings every tile shares: threads, resume identity, overlay meshes, drape and glTF options.
void setCommon(const OutputContext& c, TiledInput& in) {
  TilingCommon& common = in.common;
  common.threads = c.threads;
  common.identity = c.identity;
  // Buildings, roads and other non-terrain meshes of the model.
  const Model* overlay = nullptr;
  if (in.model && (std::any_of(in.model->meshes.begin(), in.model->meshes.end(),
                               [](const Mesh& m) { return m.role != MeshRole::Terrain && !m.indices.empty(); }) ||
                   !in.model->instances.empty()))
    overlay = in.model.get();
  // (in another CRS than the tiles', e.g. a degree DEM's UTM zone: the tiler reprojects them)
  common.overlay = overlay;
  // Land cover (addLandCover): every tile drapes its crop of the terrain's class raster.
  if (in.model && in.model->landCover) {
    common.landCover = in.model->landCover;
    common.landCoverFrame = in.model->frame;
  }
  common.drape.maxSize = static_cast<int>(c.constraints.integer("texture_max_size"));
  common.drape.format = c.constraints.string("texture_format");
  common.drape.quality = static_cast<int>(c.constraints.integer("texture_quality"));
  common.gltf.maxTextureSize = common.drape.maxSize;
  common.gltf.jpegQuality = common.drape.quality;
  if (common.image) common.gltf.textureFormat = resolveTextureFormat(common.drape.format, *common.image);
  common.gltf.unlitTerrain = c.constraints.boolean("unlit");
  common.gltf.compress = c.constraints.boolean("compress");  // the tiler gives the position step of each level
  common.gltf.webpFallback = c.constraints.boolean("texture_fallback");
  common.progress = c.progress;
  Json lineage = Json::array();
  lineage.push_back(in.modelId);
  for (const auto& a : c.graph.ancestors(in.modelId)) lineage.push_back(a);
  common.gltf.extras["theatergen"] = {{"data", in.modelId}, {"lineage", lineage}};
}

}  // namespace

TiledInput prepareGround(const OutputContext& c, const std::string& fmt, const std::function<double(const TerrainInfo&)>& leafBound) {
  TiledInput in;
  std::size_t modelIndex = 0;
  readListed(c, fmt, in, modelIndex);

  // The terrain recipe: declared by the operation that made the model when it is its terrain
  // alone (nothing is meshed here), else carried by the evaluated model.
  std::optional<TerrainInfo> recipe = c.eval.plannedTerrain(in.modelId);
  if (!recipe) {
    in.model = std::get<std::shared_ptr<const Model>>(c.eval.get(in.modelId));
    recipe = in.model->terrain;
  }
  if (recipe->mode.empty() || recipe->source.empty())
    c.fail("/data/" + std::to_string(modelIndex), in.modelId, fmt + ": '" + in.modelId + "' does not come from HeightMapToMesh",
           "tiles re-mesh the terrain from its elevation raster: list a model whose lineage has HeightMapToMesh");
  in.leafBound = leafBound(*recipe);
  openGround(c, *recipe, in);
  return in;
}

TiledInput prepareTiled(const OutputContext& c, bool tileset) {
  const std::string fmt = tileset ? "output 3DTILES" : "output GLTF with \"tiles\"";
  // The bound of the leaf meshes: the output's max_error; a split without one keeps the terrain's
  // own (adaptive: its bound, or the default bound when it was made to a budget alone; grid: the
  // full grid).
  TiledInput in = prepareGround(c, fmt, [&](const TerrainInfo& recipe) {
    double bound = c.constraints.number("max_error");
    if (!tileset && bound <= 0) {
      const TerrainMeshSettings& s = recipe.settings;
      bound = s.mode == "adaptive" ? (s.maxError > 0 ? s.maxError : kDefaultTerrainMaxError) : 0.0;
    }
    return bound;
  });
  setCommon(c, in);
  return in;
}

void copyToAskedName(const OutputContext& c, const std::filesystem::path& written) {
  if (c.file.filename() == written.filename()) return;
  const std::filesystem::path temp = tempPathFor(c.file);
  std::error_code ec;
  std::filesystem::copy_file(stagedPath(written), temp, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(temp, ec);
    c.fail("/file", {}, "cannot copy " + written.string() + " to " + c.file.string() + ": " + why, {});
  }
  commitTempFile(temp, c.file, Publish::WithBuild);
}

}  // namespace tg
