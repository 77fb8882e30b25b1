#include "ops/rederive.hpp"

#include <algorithm>

namespace tg {

DataValue recordStep(std::shared_ptr<Model> model, const OpContext& ctx, ModelStep::Kind kind) {
  model->steps.push_back({kind, ctx.node.id, ctx.node.operation});
  return std::shared_ptr<const Model>(std::move(model));
}

std::optional<std::size_t> lastStep(const Model& model, ModelStep::Kind kind) {
  for (std::size_t i = model.steps.size(); i-- > 0;)
    if (model.steps[i].kind == kind) return i;
  return std::nullopt;
}

std::vector<ModelStep> stepsAfter(const Model& model, std::size_t index) {
  std::vector<ModelStep> out;
  for (std::size_t i = model.steps.size(); i-- > index + 1;) out.push_back(model.steps[i]);
  return out;
}

const DataNode& nodeOf(const OpContext& ctx, const ModelStep& step, const std::string& needs) {
  const DataNode* n = ctx.graph().find(step.id);
  if (!n) ctx.fail(needs + "; '" + step.id + "' (" + step.operation + ") is not declared");
  return *n;
}

std::string inputOrigin(const OpContext& ctx) {
  const DataGraph& g = ctx.graph();
  const std::string start = ctx.node.inputs.empty() ? std::string() : ctx.node.inputs[0];
  const DataNode* n = g.find(start);
  if (!n) return "'" + start + "' is not declared";
  std::string text = "'" + start + "' was made by " + madeBy(*n);
  // the end of its chain of first inputs (an acquisition, a process, an input-less operation)
  const DataNode* end = n;
  for (std::size_t guard = 0; guard <= g.nodes().size(); ++guard) {
    if (end->origin != DataNode::Origin::Operation || end->inputs.empty()) break;
    const DataNode* next = g.find(end->inputs[0]);
    if (!next) break;
    end = next;
  }
  if (end != n) text += ", from '" + end->id + "', made by " + madeBy(*end);
  return text;
}

void warnNotReapplied(const OpContext& ctx, const std::vector<ModelStep>& skipped, const std::string& from) {
  for (const auto& st : skipped)
    ctx.diags.warning(ctx.node.pointer, ctx.node.id,
                      ctx.node.operation + " re-derives the terrain from '" + from + "'; the step making '" + st.id + "' (" +
                          st.operation + ") is not re-applied",
                      "apply it after " + ctx.node.operation + " instead");
}

TerrainMeshSettings meshSettingsOf(const OpContext& ctx, const Model& model) {
  TerrainMeshSettings ts = model.terrain.settings;
  ts.name = ctx.node.id;
  return ts;
}

void rederivedSteps(Model& out, const Model& in, std::size_t last, const OpContext& ctx, ModelStep::Kind kind) {
  out.steps.assign(in.steps.begin(), in.steps.begin() + static_cast<std::ptrdiff_t>(std::min(last + 1, in.steps.size())));
  out.steps.push_back({kind, ctx.node.id, ctx.node.operation});
}

BuildingInputs buildingInputsOf(const OpContext& ctx, const DataNode& b) {
  const Args a(b.args);
  if (!a.has("features") || a.string("features").empty())
    ctx.fail("'" + b.id + "' (addBuildingsToMesh) names no features", "give it \"features\"");
  BuildingInputs in;
  in.features = ctx.data<FeatureSet>(a.string("features"), "features of '" + b.id + "'", DataKind::Features);
  if (a.has("pointcloud") && !a.string("pointcloud").empty())
    in.cloud = ctx.data<PointCloud>(a.string("pointcloud"), "pointcloud of '" + b.id + "'", DataKind::PointCloud);
  if (a.has("surface") && !a.string("surface").empty())
    in.surface = ctx.data<ElevationRaster>(a.string("surface"), "surface of '" + b.id + "'", DataKind::Elevation);
  in.options = buildingOptionsFromArgs(a);
  return in;
}

std::shared_ptr<Model> addBuildingsAgain(const Model& terrain, const BuildingInputs& in, const DataNode& b) {
  Diagnostics again;  // the same footprints were reported when `b` was made
  return addBuildings(terrain, *in.features, in.options, in.cloud.get(), in.surface.get(), again, b.pointer, b.id);
}

}  // namespace tg
