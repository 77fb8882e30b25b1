#pragma once
// One property table per glTF file for its features, beside the per-kind ones (internal to
// src/export; docs/landscape.md "Picking in CesiumJS"). CesiumJS picks every primitive of a model
// into a single property table (Model.js selectFeatureTableId: the instances' table, else the
// first primitive's), so in a file holding buildings and roads, or trees beside either, a click
// on one kind showed the row of another kind with the same feature id. EXT_mesh_features lets
// each primitive name its own table, and an engine following the specification reads the right
// one; to look right in CesiumJS too, a file whose meshes and instance sets use two or more
// feature tables also gets one table of all their rows, read through a second feature id
// attribute (`_FEATURE_ID_1`) listed first in each primitive's and instance node's featureIds
// (CesiumJS reads the set listed first). `_FEATURE_ID_0` and the per-kind tables stay as they are.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>

#include "data/mesh.hpp"

namespace tg::gltfmeta {

struct FeatureMerge {
  // Class "feature": a first column "feature_kind" (the source table's name: "building", "road",
  // "tree", "water"), then every source column once by name in first-seen order: integers and
  // reals merged become reals, a name given a string anywhere becomes strings; a row lacks
  // (noData) the columns its table does not have. The rows are the tables' rows one table after
  // the other, in the order the meshes and then the instance sets first use them.
  std::shared_ptr<const PropertyTable> table;
  std::map<const PropertyTable*, std::uint32_t> first;  // a source table -> the row of its row 0
  // The row of `t`'s row 0 in `table`, or -1 when `t` is not one of the merged tables.
  [[nodiscard]] std::int64_t baseOf(const PropertyTable* t) const {
    const auto it = first.find(t);
    return it == first.end() ? -1 : std::int64_t(it->second);
  }
};

// The merge of `model`'s feature tables, or nothing when its meshes (with feature ids) and
// instance sets use at most one table (or when the tables hold 2^24 rows or more, more than a
// FLOAT feature id holds exactly).
std::optional<FeatureMerge> featureMerge(const Model& model);

}  // namespace tg::gltfmeta
