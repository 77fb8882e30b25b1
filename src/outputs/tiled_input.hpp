#pragma once
// What the tiled outputs (3DTILES, and GLTF split into "tiles") take from a description: one
// terrain model, read through its terrain recipe, and at most one image to drape. They do not
// evaluate a model that is its terrain alone (the recipe is declared: OperationDef::
// plannedTerrain) but read the elevation raster it comes from window by window (tiles/tiles.hpp).
#include <functional>
#include <memory>
#include <string>

#include "outputs/output.hpp"
#include "tiles/tiles.hpp"

namespace tg {

struct TiledInput {
  std::string modelId;                   // the listed model
  std::string imageId;                   // the listed image (empty: none)
  std::shared_ptr<HeightSampler> dem;    // the ground to tile
  std::shared_ptr<const Model> model;    // the listed model when it was evaluated (it holds the overlay)
  TilingCommon common;                   // threads, identity, overlay, image, drape and glTF settings
  double leafBound = 0;                  // the leaf meshes' error bound, metres (0 = full grid)
  std::string note;                      // how the ground was read, for the report
};

// Reads the listed data and the ground of `ctx`'s output. `tileset`: the 3DTILES format (else a
// GLTF split, whose leaves default to the terrain's own bound). Fails naming the block and id.
TiledInput prepareTiled(const OutputContext& ctx, bool tileset);

// A tiled output's entry file is written under its fixed name (tileset.json, layer.json) in the
// output's folder; when the description names it otherwise, a copy under that name too,
// published with the build. Fails at "/file" when the copy cannot be made.
void copyToAskedName(const OutputContext& ctx, const std::filesystem::path& written);

// The listed model and image and the ground alone (no drape or glTF settings: `common` holds only
// the image), for formats of their own (QUANTIZED_MESH). `fmt` names the output in messages;
// `leafBound` gives the leaf bound from the terrain recipe (the ground under roads is lowered by it).
TiledInput prepareGround(const OutputContext& ctx, const std::string& fmt, const std::function<double(const TerrainInfo&)>& leafBound);

}  // namespace tg
