#pragma once
// A test-side reader of 3D Tiles 1.1 implicit tilesets, written from the specification
// independently of src/tiles/implicit_writer.cpp: it expands an implicit root (QUADTREE, box
// bounding volume, binary subtree files) into the explicit tile tree it stands for.
#include <filesystem>

#include <nlohmann/json.hpp>

namespace tg::test {

// `tileset` (the parsed tileset.json in folder `dir`) with an implicit root replaced by explicit
// tiles: every available tile with its content URI (template filled in), and its bounding box and
// geometric error from the tile metadata semantics TILE_BOUNDING_BOX / TILE_GEOMETRIC_ERROR when
// the subtree has them, else the implicit ones. Each expanded tile also gets "extras":
// {"level", "x", "y", "implicit_box" (the subdivided root box), "implicit_error" (the root error
// halved per level)}. A tileset without implicitTiling is returned as it is. ADD_FAILURE on a
// malformed subtree.
nlohmann::json explicitTileset(const nlohmann::json& tileset, const std::filesystem::path& dir);

// The JSON chunk of a binary subtree file (empty object when unreadable).
nlohmann::json subtreeJson(const std::filesystem::path& file);

}  // namespace tg::test
