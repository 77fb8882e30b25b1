#pragma once
// One property table per glTF file for its features (internal to src/export; docs/landscape.md
// "Picking in CesiumJS"). CesiumJS picks every primitive of a model into a single property table
// (Model.js selectFeatureTableId: the instances' table, else the first primitive's), so in a file
// holding buildings and roads, or trees beside either, a click on one kind showed the row of
// another kind with the same feature id. EXT_mesh_features lets each primitive name its own
// table, and an engine following the specification reads the right one; to look right in
// CesiumJS too, a file whose meshes and instance sets use two or more feature tables gets them
// merged into one.
#include <optional>

#include "data/mesh.hpp"

namespace tg::gltfmeta {

// `model` with its feature tables merged, or nothing when its meshes (with feature ids) and
// instance sets use at most one table (or when the tables hold 2^24 rows or more, more than a
// FLOAT feature id holds exactly: they stay apart). The merged table, class "feature", has a first column
// "feature_kind" (the source table's name: "building", "road", "tree"), then every source
// column once by name in first-seen order: integers
// and reals merged become reals, a name given a string anywhere becomes strings; a row lacks
// (noData) the columns its table does not have. The rows are the tables' rows one table after
// the other, in the order the meshes and then the instance sets first use them; each mesh's
// feature ids and each instance's row move by its table's first row (the meshes and instance
// sets that change are copied).
std::optional<Model> withOneFeatureTable(const Model& model);

}  // namespace tg::gltfmeta
