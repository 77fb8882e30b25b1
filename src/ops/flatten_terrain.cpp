// flattenTerrain: flattens the ground under the buildings of a terrain, through lineage.
// Paper section 4.1 step "d": "we only use as input for these process the data created with the
// precedent processes ... The process can use the feature list of id LoadedBuildings referenced
// by TerrainWithBuildings to flatten the ground without damaging the buildings."
//
// The input is only the mesh carrying the buildings. The model it is carries the rest (its
// history, Model::steps, and its terrain recipe, Model::terrain; ops/rederive.hpp):
//   the nearest buildings step: data B, made by addBuildingsToMesh (features, pointcloud, surface,
//   height args), right after the step that meshed the terrain T (HeightMapToMesh);
//   the recipe: T's settings (mode, max_error, max_triangles) and the elevation raster E it meshed.
// E is flattened (src/terrain/flatten.hpp), re-meshed with T's settings (adaptive: the pads are
// cut out of the adaptive TIN and filled with full-resolution triangles, so they stay exactly
// flat), and B's buildings are added again with B's settings (same footprints, heights, ids and
// attributes; each base lands on its pad).
#include <cmath>
#include <numbers>

#include "geo/crs.hpp"
#include "ops/buildings.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "terrain/flatten.hpp"

namespace tg {

namespace {

const char* kNeeds = "flattenTerrain needs a mesh made by addBuildingsToMesh from a HeightMapToMesh terrain";

struct Lineage {
  const DataNode* buildings = nullptr;  // the node that added the buildings (addBuildingsToMesh)
  std::size_t buildingsStep = 0;        // its place in the input model's steps
  std::string terrain;                  // the data id of the terrain they were added on (HeightMapToMesh)
  std::string elevation;                // the raster it was meshed from
  std::vector<ModelStep> skipped;       // steps after the buildings, nearest first
};

// From the input model's history: the buildings step, and the terrain step right before it.
Lineage findLineage(const OpContext& ctx, const Model& input) {
  const std::string start = ctx.node.inputs.empty() ? std::string() : ctx.node.inputs[0];
  Lineage l;
  const auto b = lastStep(input, ModelStep::Kind::Buildings);
  if (!b)
    ctx.fail(std::string(kNeeds) + "; " + inputOrigin(ctx) + ", with no addBuildingsToMesh in its lineage",
             "give flattenTerrain the output of addBuildingsToMesh (e.g. \"input\": \"TerrainMeshWithBuildings\")");
  l.buildings = &nodeOf(ctx, input.steps[*b], kNeeds);
  l.buildingsStep = *b;
  l.skipped = stepsAfter(input, *b);
  const bool meshed = *b > 0 && input.steps[*b - 1].kind == ModelStep::Kind::Meshed && !input.terrain.source.empty();
  if (!meshed) {
    const std::string tid = l.buildings->inputs.empty() ? std::string() : l.buildings->inputs[0];
    const DataNode* t = ctx.graph().find(tid);
    ctx.fail(std::string(kNeeds) + "; '" + start + "' comes from '" + l.buildings->id + "' (addBuildingsToMesh) whose terrain '" +
                 tid + "' was made by " + (t ? madeBy(*t) : std::string("nothing declared")),
             "add the buildings to a HeightMapToMesh terrain, and apply other mesh operations after flattenTerrain");
  }
  l.terrain = input.steps[*b - 1].id;
  l.elevation = input.terrain.source;
  return l;
}

// Outer rings of the polygon features, in the raster's CRS.
std::vector<Footprint> footprintsOf(const FeatureSet& fs, const Crs& rasterCrs) {
  std::unique_ptr<Transformer> tr;
  if (!fs.crs.empty() && !rasterCrs.empty() && !fs.crs.equivalentTo(rasterCrs)) tr = std::make_unique<Transformer>(fs.crs, rasterCrs);
  std::vector<Footprint> out;
  for (const Feature& f : fs.features) {
    Footprint fp;
    for (const Polygon& pg : f.geometry.polygons) {
      if (pg.rings.empty() || pg.rings[0].size() < 3) continue;
      Ring ring = pg.rings[0];
      if (tr)
        for (Point3& p : ring) {
          const auto q = tr->transform(p.x, p.y);
          p.x = q[0];
          p.y = q[1];
        }
      fp.outlines.push_back(std::move(ring));
    }
    if (!fp.outlines.empty()) out.push_back(std::move(fp));
  }
  return out;
}

}  // namespace

OperationDef flattenTerrainOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "flattenTerrain";
  s.aliases = {"FlattenTerrain", "flattenUnderBuildings", "flattenGround"};
  s.description =
      "Flattens the ground under the buildings of a mesh made by addBuildingsToMesh, found through its lineage: the "
      "elevation raster gets a flat pad per footprint blended smoothly into the terrain, is re-meshed with the "
      "HeightMapToMesh settings (pads exactly flat) and the same buildings are added again, grounded on their pads.";
  s.reference = "paper 4.1 step d";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("features", OptionType::DataRef, "footprints to flatten under (default: the features of the nearest addBuildingsToMesh in the lineage)").kind("features"),
      option("transition", OptionType::Number, "distance beyond the pad over which the ground blends back into the terrain (smoothstep; 0 = a step)").def(5.0).range(0.0, 1000.0).unit("m"),
      enumOption("pad_height", {"median", "min", "mean"}, "pad height from the original ground inside the footprint").def("median"),
      option("margin", OptionType::Number, "the pad extends this far beyond the footprint (at least one cell diagonal, so the mesh is flat over the whole footprint)").def(1.0).range(0.0, 100.0).unit("m"),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto input = ctx.input<Model>(0);
    const Lineage l = findLineage(ctx, *input);
    warnNotReapplied(ctx, l.skipped, l.buildings->id);
    const auto raster = ctx.data<ElevationRaster>(l.elevation, "the elevation of '" + l.terrain + "'", DataKind::Elevation);
    const BuildingInputs bin = buildingInputsOf(ctx, *l.buildings);
    const auto& buildings = bin.features;
    std::shared_ptr<const FeatureSet> flattenUnder = buildings;
    if (ctx.args.has("features") && !ctx.args.string("features").empty())
      flattenUnder = ctx.data<FeatureSet>(ctx.args.string("features"), "argument 'features'", DataKind::Features);

    FlattenOptions fo;
    fo.margin = ctx.args.number("margin");
    fo.transition = ctx.args.number("transition");
    const std::string ph = ctx.args.string("pad_height");
    fo.padHeight = ph == "min" ? PadHeight::Min : ph == "mean" ? PadHeight::Mean : PadHeight::Median;
    if (raster->crs.isGeographic()) {
      const Extent e = raster->grid.extent();
      fo.metresPerUnitX = 111320.0 * std::cos(e.cy() * std::numbers::pi / 180.0);
      fo.metresPerUnitY = 110574.0;
    } else if (!raster->crs.empty()) {
      const double u = raster->crs.linearUnitToMetre();
      fo.metresPerUnitX = fo.metresPerUnitY = std::isfinite(u) && u > 0 ? u : 1.0;
    }
    const std::vector<Footprint> fps = footprintsOf(*flattenUnder, raster->crs);
    if (fps.empty())
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "no polygon footprint to flatten under: the terrain is re-meshed unchanged",
                        "give features with polygons");
    FlattenResult fr = flattenUnderFootprints(*raster, fps, fo);
    if (fr.skipped > 0)
      ctx.diags.warning(ctx.node.pointer, ctx.node.id,
                        std::to_string(fr.skipped) + " footprint(s) have no valid ground cell on the raster and are not flattened", {});

    const TerrainMeshSettings ts = meshSettingsOf(ctx, *input);
    const auto terrain = meshFlattened(fr.raster, fr.owner, ts);
    if (ts.mode == "adaptive" && ts.maxTriangles > 0 && terrain->triangleCount() > ts.maxTriangles)
      ctx.diags.warning(ctx.node.pointer, ctx.node.id,
                        "the flattened terrain has " + std::to_string(terrain->triangleCount()) + " triangles, over the max_triangles " +
                            std::to_string(ts.maxTriangles) + " of '" + l.terrain + "': the pads are meshed at full resolution",
                        "raise max_triangles, or use a coarser raster");
    auto model = addBuildingsAgain(*terrain, bin, *l.buildings);
    model->terrain.source = l.elevation;
    model->terrain.raster = std::make_shared<const ElevationRaster>(std::move(fr.raster));  // tiles re-mesh this one
    rederivedSteps(*model, *input, l.buildingsStep, ctx, ModelStep::Kind::Flattened);
    return std::shared_ptr<const Model>(model);
  };
  return def;
}

}  // namespace tg
