// HeightMapToMesh: terrain mesh from an elevation raster.
// Paper section 4.1 step "a" (operation name as written there); thesis 5.1 for the grid mode's
// flattest-diagonal triangulation; adaptive mode is an error-bounded TIN (src/terrain).
#include <cmath>

#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "terrain/terrain_mesh.hpp"

namespace tg {

OperationDef heightMapToMeshOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "HeightMapToMesh";
  s.aliases = {"heightMapToMesh", "HeightmapToMesh"};
  s.description = "Terrain mesh from an elevation raster: a full grid (flattest diagonals) or an error-bounded adaptive TIN.";
  s.reference = "paper 4.1 step a; thesis 5.1";
  s.inputs = {DataKind::Elevation};
  s.output = DataKind::Model;
  s.options = {
      enumOption("mode", {"grid", "adaptive"}, "grid: one vertex per cell, two triangles per cell; adaptive: fewest triangles within max_error").def("grid"),
      option("max_error", OptionType::Number, "adaptive: largest vertical error allowed at any cell (0 = none; with no max_triangles either, 0.5 m is used)").def(0.0).range(0.0, std::nullopt).unit("m"),
      option("max_triangles", OptionType::Integer, "adaptive: triangle budget (0 = unlimited)").def(0).range(0.0, 4.0e9),
  };
  // The recipe its model carries, known from the declaration before anything is read (tiled
  // outputs read the elevation window by window from it instead of meshing the whole area).
  def.plannedTerrain = [](const DataNode& node) {
    const Args a(node.args);
    TerrainInfo t;
    t.settings.mode = a.string("mode");
    t.settings.maxError = a.number("max_error");
    t.settings.maxTriangles = static_cast<std::size_t>(a.integer("max_triangles"));
    t.settings.name = node.id;
    t.settings = resolveMeshSettings(t.settings);
    t.mode = t.settings.mode;
    t.source = node.inputs.empty() ? std::string() : node.inputs.front();
    return t;
  };
  def.run = [plan = def.plannedTerrain](OpContext& ctx) -> DataValue {
    const auto raster = ctx.input<ElevationRaster>(0);
    const TerrainInfo recipe = plan(ctx.node);
    const TerrainMeshSettings& settings = recipe.settings;
    if (settings.mode == "grid" && (settings.maxError > 0 || settings.maxTriangles > 0))
      ctx.diags.warning(ctx.node.pointer + "/args", ctx.node.id, "max_error and max_triangles are ignored in grid mode",
                        "set \"mode\": \"adaptive\" to use them");
    if (raster->crs.empty())
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "the elevation raster has no CRS: coordinates are taken as metres",
                        "declare \"crs\" on the source");
    auto model = meshTerrain(*raster, settings);
    model->terrain.source = recipe.source;
    return recordStep(std::move(model), ctx, ModelStep::Kind::Meshed);
  };
  return def;
}

}  // namespace tg
