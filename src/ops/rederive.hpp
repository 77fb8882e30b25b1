#pragma once
// What the operations that re-derive a terrain share (paper 4.1 step "d": "the process can use
// the feature list of id LoadedBuildings referenced by TerrainWithBuildings"): flattenTerrain and
// conformTerrainToRoads read their input model's terrain recipe (Model::terrain: the elevation id
// and the mesh settings) and its history (Model::steps: which data added the buildings or the
// roads), change the raster, re-mesh it with those settings and add the buildings again. Nothing
// here searches the graph by operation name: a step names the data id it made, and that node
// gives the arguments to re-apply.
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "graph/graph.hpp"
#include "ops/buildings.hpp"
#include "terrain/terrain_mesh.hpp"

namespace tg {

// `model` with the running operation's step appended to its history, as an operation result.
DataValue recordStep(std::shared_ptr<Model> model, const OpContext& ctx, ModelStep::Kind kind);

// Where the nearest step of `kind` is in `model`'s history (nullopt when it has none).
std::optional<std::size_t> lastStep(const Model& model, ModelStep::Kind kind);

// The steps after `index`, nearest first: what re-deriving from step `index` does not re-apply.
std::vector<ModelStep> stepsAfter(const Model& model, std::size_t index);

// The node that made `step` (every step names a declared data id), or a failure prefixed by `needs`.
const DataNode& nodeOf(const OpContext& ctx, const ModelStep& step, const std::string& needs);

// How the running operation's first input was made, for messages: "'X' was made by OP" and, when
// its chain of first inputs ends elsewhere, ", from 'Y', made by ...".
std::string inputOrigin(const OpContext& ctx);

// Warns, per step in `skipped`, that the op re-derives the terrain from `from` so that step is
// not re-applied.
void warnNotReapplied(const OpContext& ctx, const std::vector<ModelStep>& skipped, const std::string& from);

// The mesh settings `model`'s terrain was meshed with (its recipe), naming the new mesh after the
// running op's node.
TerrainMeshSettings meshSettingsOf(const OpContext& ctx, const Model& model);

// `out`'s history: `in`'s steps up to `last` (those re-applied), then the running operation's.
void rederivedSteps(Model& out, const Model& in, std::size_t last, const OpContext& ctx, ModelStep::Kind kind);

// The inputs of addBuildingsToMesh node `b`: its footprints and height sources, evaluated, and its
// options. Fails naming `b` when it has no features or one of them is of the wrong kind.
struct BuildingInputs {
  std::shared_ptr<const FeatureSet> features;
  std::shared_ptr<const PointCloud> cloud;       // null when `b` has no "pointcloud"
  std::shared_ptr<const ElevationRaster> surface;  // null when `b` has no "surface"
  BuildingOptions options;
};
BuildingInputs buildingInputsOf(const OpContext& ctx, const DataNode& b);

// The same buildings added again on `terrain` (their warnings were given when `b` was made).
std::shared_ptr<Model> addBuildingsAgain(const Model& terrain, const BuildingInputs& in, const DataNode& b);

}  // namespace tg
