#pragma once
// A built theater as `theatergen query DIR` and `serve DIR` read it (issue 13: "over a built
// theater: a GLB or a 3D Tiles output folder, with the full-resolution terrain it was meshed from
// (the node cache or the recipe the model carries)"; docs/queries.md "A built output folder").
// What the output says about itself is its georeference extras: a GLB's asset.extras, a
// tileset.json's extras, both with "theatergen": {"description": the description's path (relative
// to the output's folder), "data": {id: {"lineage": [id, ancestors...], "source_files"}}}.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/mesh.hpp"

namespace tg {

struct BuiltTheater {
  std::filesystem::path file;      // the GLB / glTF or tileset.json read
  std::filesystem::path folder;    // the output folder (the file's)
  std::filesystem::path cacheDir;  // the .theatergen-cache of `folder` or of its parent, else folder/.theatergen-cache (may not exist)
  std::vector<std::string> data;   // the data ids the file was made of, then their ancestors (nearest first)
  std::filesystem::path description;  // the description the file records, resolved against `folder` (may not exist)
  // From the node cache (its ids.json, docs/incremental.md), when it holds them: the model the
  // file was made of and its id (null: none of `data` is a model in the cache).
  std::shared_ptr<const Model> model;
  std::string modelId;
};

// Whether `arg` names a built theater rather than a description: a folder, a .glb / .gltf or a
// tileset.json (anything else is read as a description).
bool isBuiltTheater(const std::string& arg);

// Reads the built theater `arg` names. A folder: its tileset.json, else its first .glb / .gltf (in
// name order; the files of a split GLB output carry the same extras). Throws tg::Error naming the
// file when there is none, or when it carries no theatergen extras (not written by theatergen build).
BuiltTheater readBuiltTheater(const std::filesystem::path& arg);

// The JSON of a .glb (chunk 0) or a .gltf file. Throws tg::Error when it is neither.
Json gltfJson(const std::filesystem::path& file);

}  // namespace tg
