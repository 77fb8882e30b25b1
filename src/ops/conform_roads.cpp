// conformTerrainToRoads: the terrain cut and filled to the roads of a mesh, found through its
// lineage (as flattenTerrain finds the buildings, paper 4.1 step d; the thesis 5.2 left the road
// and terrain meshes "intercepting each other").
//
// The input is only the mesh carrying the roads. The model carries the rest (its history,
// Model::steps, and its terrain recipe; ops/rederive.hpp):
//   the nearest roads step: data R, made by addRoadsToMesh (features and road settings);
//   before it, any buildings (B, the nearest one) and flattening (F) steps, then the step that
//   meshed the terrain T (HeightMapToMesh); the recipe gives T's settings and its raster E.
// The roads are rebuilt on R's input with R's settings (the same surface as R's output). The
// ground they are cut and filled into (conformRaster) is E, or F's flattened raster when the
// roads were added to a flattened terrain (TerrainInfo::raster), so pads and roads compose. It is
// re-meshed with T's settings (road cells, and cells F changed, at full resolution), B's
// buildings (if any) are added again, then the roads.
#include <cmath>
#include <numbers>

#include "ops/buildings.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "ops/roads.hpp"
#include "terrain/terrain_mesh.hpp"
#include "terrain/sampler.hpp"

namespace tg {

ConformResult conformRaster(const ElevationRaster& raster, const LocalFrame& frame, const RoadBuild& roads,
                            const ConformOptions& options) {
  ConformResult out;
  out.raster = raster;
  const int W = raster.grid.width, H = raster.grid.height;
  out.owner.assign(raster.grid.cells(), -1);
  if (W <= 0 || H <= 0 || roads.network.roads.empty()) return out;
  const double vu = raster.verticalUnit > 0 ? raster.verticalUnit : 1.0;
  const double zUp = frame.origin[2] * frame.vunit;
  // Cell centres in local metres.
  std::vector<double> E(raster.grid.cells()), N(raster.grid.cells());
  std::optional<Transformer> tr;
  if (!raster.crs.empty() && !frame.crs.empty() && !raster.crs.equivalentTo(frame.crs)) tr.emplace(raster.crs, frame.crs);
  for (int r = 0; r < H; ++r) {
    std::vector<double> xs(static_cast<std::size_t>(W)), ys(static_cast<std::size_t>(W));
    for (int c = 0; c < W; ++c) {
      xs[static_cast<std::size_t>(c)] = raster.grid.cellX(c);
      ys[static_cast<std::size_t>(c)] = raster.grid.cellY(r);
    }
    if (tr) tr->transform(xs.data(), ys.data(), nullptr, xs.size());
    for (int c = 0; c < W; ++c) {
      const auto l = frame.toLocal(xs[static_cast<std::size_t>(c)], ys[static_cast<std::size_t>(c)], 0.0);
      E[static_cast<std::size_t>(r) * W + c] = l[0];
      N[static_cast<std::size_t>(r) * W + c] = l[1];
    }
  }
  std::vector<const Mesh*> surf{&roads.surface};
  const TerrainSampler sampler(surf);
  const double reach = roads.network.maxHalfWidth;
  const double beyond = options.shoulder + options.ditchWidth + options.maxCorridor;
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * W + c;
      if (std::isnan(raster.z[i])) continue;
      // The 2x2-cell neighbourhood: the bbox of the neighbours' centres.
      double e0 = E[i], e1 = E[i], n0 = N[i], n1 = N[i];
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int cc = std::clamp(c + dc, 0, W - 1), rr = std::clamp(r + dr, 0, H - 1);
          const std::size_t j = static_cast<std::size_t>(rr) * W + cc;
          e0 = std::min(e0, E[j]); e1 = std::max(e1, E[j]);
          n0 = std::min(n0, N[j]); n1 = std::max(n1, N[j]);
        }
      const double diag = std::hypot(e1 - e0, n1 - n0) / 2;
      // Near roads first (cheap); the whole corridor only when nothing is near.
      RoadProjection pr = roads.network.locate(E[i], N[i], reach + diag + options.shoulder + options.ditchWidth + 2.0);
      if (pr.road < 0) pr = roads.network.locate(E[i], N[i], reach + diag + beyond);
      if (pr.road < 0) continue;
      const RoadGeometry& g = roads.network.roads[static_cast<std::size_t>(pr.road)];
      const double z0 = raster.z[i] * vu - zUp;  // local metres
      double z = z0;
      bool road = false;
      if (pr.dist <= g.halfWidth + diag + 0.1) {
        TerrainSampler::Range m;
        m.add(sampler.rangeAlong(e0, n0, e1, n0));
        m.add(sampler.rangeAlong(e1, n0, e1, n1));
        m.add(sampler.rangeAlong(e1, n1, e0, n1));
        m.add(sampler.rangeAlong(e0, n1, e0, n0));
        sampler.forEachVertexIn(e0, n0, e1, n1, [&](double, double, double u) { m.add(u); });
        const double here = sampler.heightAt(E[i], N[i]);
        if (std::isfinite(here)) m.add(here);
        if (!m.empty) {
          z = m.min - options.clearance;
          road = true;
        }
      }
      if (!road) {
        const double d = pr.dist - g.halfWidth;  // metres beyond the edge
        const double edge = pr.surface - options.clearance;
        double target = edge;
        double slopeFrom = options.shoulder;
        if (d > options.shoulder && options.ditchWidth > 0 && options.ditchDepth > 0) {
          slopeFrom = options.shoulder + options.ditchWidth;
          if (d < slopeFrom) {
            const double u = (d - options.shoulder) / options.ditchWidth;
            target = edge - options.ditchDepth * (1.0 - std::fabs(2.0 * u - 1.0));
          }
        }
        if (d <= slopeFrom) {
          z = target;
        } else {
          const double dd = d - slopeFrom;
          if (dd > options.maxCorridor) continue;
          z = edge + std::clamp(z0 - edge, -options.sideSlope * dd, options.sideSlope * dd);
        }
      }
      if (road) {
        out.owner[i] = static_cast<int>(g.row);
        ++out.roadCells;
      } else if (z != z0) {
        ++out.corridorCells;
      }
      out.raster.z[i] = static_cast<float>((z + zUp) / vu);
    }
  // Float rounding of the raster must not lift a road cell above the road.
  for (std::size_t i = 0; i < out.owner.size(); ++i)
    if (out.owner[i] >= 0) {
      const double want = out.raster.z[i];
      float f = out.raster.z[i];
      while (static_cast<double>(f) > want) f = std::nextafter(f, -INFINITY);
      out.raster.z[i] = f;
    }
  return out;
}

namespace {

const char* kNeeds = "conformTerrainToRoads needs a mesh made by addRoadsToMesh from a HeightMapToMesh terrain";

struct Lineage {
  const DataNode* roads = nullptr;      // the node that added the roads (addRoadsToMesh)
  std::size_t roadsStep = 0;            // its place in the input model's steps
  const DataNode* buildings = nullptr;  // the nearest buildings added between the terrain and the roads (optional)
  std::string terrain;                  // the data id of the meshed terrain (HeightMapToMesh)
  std::string elevation;                // the raster it was meshed from
  std::vector<ModelStep> skipped;       // steps after the roads, nearest first
};

// From the input model's history: the roads step, then back through buildings and flattening
// steps to the step that meshed the terrain.
Lineage findLineage(const OpContext& ctx, const Model& input) {
  Lineage l;
  const auto r = lastStep(input, ModelStep::Kind::Roads);
  if (!r)
    ctx.fail(std::string(kNeeds) + "; " + inputOrigin(ctx) + ", with no addRoadsToMesh in its lineage",
             "give conformTerrainToRoads the output of addRoadsToMesh (e.g. \"input\": \"TerrainWithRoads\")");
  l.roads = &nodeOf(ctx, input.steps[*r], kNeeds);
  l.roadsStep = *r;
  l.skipped = stepsAfter(input, *r);
  std::size_t k = *r;
  while (k > 0 && (input.steps[k - 1].kind == ModelStep::Kind::Buildings || input.steps[k - 1].kind == ModelStep::Kind::Flattened)) {
    --k;
    if (!l.buildings && input.steps[k].kind == ModelStep::Kind::Buildings) l.buildings = &nodeOf(ctx, input.steps[k], kNeeds);
  }
  if (k == 0 || input.steps[k - 1].kind != ModelStep::Kind::Meshed || input.terrain.source.empty()) {
    const std::string tid = k > 0 ? input.steps[k - 1].id : (l.roads->inputs.empty() ? std::string() : l.roads->inputs[0]);
    ctx.fail(std::string(kNeeds) + "; the terrain '" + tid + "' of '" + l.roads->id + "' is not made by HeightMapToMesh",
             "add the roads to a HeightMapToMesh terrain (optionally with addBuildingsToMesh and flattenTerrain in between)");
  }
  l.terrain = input.steps[k - 1].id;
  l.elevation = input.terrain.source;
  return l;
}

}  // namespace

OperationDef conformTerrainToRoadsOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "conformTerrainToRoads";
  s.aliases = {"ConformTerrainToRoads", "cutAndFillRoads"};
  s.description =
      "Cuts and fills the terrain to the roads of a mesh made by addRoadsToMesh, found through its lineage: under the road the "
      "ground is just below the road surface (the road never floats, the terrain never pokes through), beside it a shoulder, "
      "an optional ditch and side slopes back to the original ground; re-meshed with the HeightMapToMesh settings (road cells "
      "at full resolution), buildings in the lineage added again, then the same roads. Roads added to a flattened terrain "
      "(flattenTerrain) are cut into the flattened ground, so the pads are kept.";
  s.reference = "thesis 5.2, 7; paper 4.1 step d";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("clearance", OptionType::Number, "the terrain stays this far below the road surface under it").def(0.02).range(0.0, 1.0).unit("m"),
      option("side_slope", OptionType::Number, "rise/run of the cut and fill slopes (0.5 = 1:2)").def(0.5).range(0.05, 5.0),
      option("shoulder", OptionType::Number, "flat ground at road level beyond each edge").def(0.5).range(0.0, 20.0).unit("m"),
      option("ditch_width", OptionType::Number, "width of the ditch beyond the shoulder (0 = no ditch)").def(2.0).range(0.0, 20.0).unit("m"),
      option("ditch_depth", OptionType::Number, "depth of the ditch below the road edge (0 = no ditch)").def(0.5).range(0.0, 5.0).unit("m"),
      option("max_corridor", OptionType::Number, "the terrain changes at most this far beyond the ditch").def(60.0).range(0.0, 1000.0).unit("m"),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto input = ctx.input<Model>(0);
    const Lineage l = findLineage(ctx, *input);
    warnNotReapplied(ctx, l.skipped, l.roads->id);
    const auto elevation = ctx.data<ElevationRaster>(l.elevation, "the elevation of '" + l.terrain + "'", DataKind::Elevation);
    // R's input: the surface its roads were built on, and the ground (flattened or not) they lie on
    const auto terrain0 = ctx.data<Model>(l.roads->inputs[0], "the terrain of '" + l.roads->id + "'", DataKind::Model);
    const bool flattened = terrain0->terrain.raster && terrain0->terrain.raster->grid.cells() == elevation->grid.cells();
    const auto raster = flattened ? terrain0->terrain.raster : elevation;
    const Args rargs(l.roads->args);
    if (!rargs.has("features")) ctx.fail("'" + l.roads->id + "' (addRoadsToMesh) names no features", "give it \"features\"");
    const auto roads = ctx.data<FeatureSet>(rargs.string("features"), "features of '" + l.roads->id + "'", DataKind::Features);
    Diagnostics again;  // reported when the roads were made
    const RoadBuild build = buildRoads(*terrain0, *roads, roadOptionsFromArgs(rargs), again, l.roads->pointer, l.roads->id);

    ConformOptions co;
    co.clearance = ctx.args.number("clearance");
    co.sideSlope = ctx.args.number("side_slope");
    co.shoulder = ctx.args.number("shoulder");
    co.ditchWidth = ctx.args.number("ditch_width");
    co.ditchDepth = ctx.args.number("ditch_depth");
    co.maxCorridor = ctx.args.number("max_corridor");
    ConformResult cr = conformRaster(*raster, terrain0->frame, build, co);
    if (cr.roadCells == 0)
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "no raster cell is under a road: the terrain is re-meshed unchanged",
                        "check that the roads are over the elevation raster");

    const TerrainMeshSettings ts = meshSettingsOf(ctx, *input);
    std::vector<std::uint8_t> underRoad(cr.owner.size());
    for (std::size_t i = 0; i < cr.owner.size(); ++i) underRoad[i] = cr.owner[i] >= 0 ? 1 : 0;
    if (flattened)  // the pads (every cell the flattening changed) stay at full resolution too
      for (std::size_t i = 0; i < cr.owner.size(); ++i)
        if (cr.owner[i] < 0 && !(raster->z[i] == elevation->z[i]) && !std::isnan(raster->z[i])) cr.owner[i] = 0;
    std::shared_ptr<Model> model = meshFlattened(cr.raster, cr.owner, ts);
    if (l.buildings) model = addBuildingsAgain(*model, buildingInputsOf(ctx, *l.buildings), *l.buildings);
    model->meshes.push_back(build.mesh);
    // what tiled outputs re-mesh: the conformed raster, the cells under the road kept below it
    model->terrain.keepBelow = std::move(underRoad);
    model->terrain.source = l.elevation;
    model->terrain.raster = std::make_shared<const ElevationRaster>(std::move(cr.raster));
    rederivedSteps(*model, *input, l.roadsStep, ctx, ModelStep::Kind::Conformed);
    return std::shared_ptr<const Model>(model);
  };
  return def;
}

}  // namespace tg
