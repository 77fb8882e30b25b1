// fuseElevation: the NoData of one elevation raster filled from others in priority order, with
// the source of every cell and feathered seams. Paper section 5 (perspectives: combining and
// choosing sources); issue 15 item 4. The algorithm is terrain/fuse.hpp.
//
// One operation gives one data id, so the source-id raster is the same operation with
// "result": "sources" (a second data id declared with the same arguments): the same cells, the
// same choice, the source's position in the priority list as the value. Both are ordinary
// elevation rasters (quality measures, caching and the outputs treat them like any other).
#include <cstdio>
#include <string>

#include "ops/registry.hpp"
#include "terrain/fuse.hpp"

namespace tg {

namespace {

std::string percent(double share) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f %%", 100.0 * share);
  return b;
}

std::string metres(double m) {
  char b[32];
  std::snprintf(b, sizeof b, "%g m", m);
  return b;
}

}  // namespace

OperationDef fuseElevationOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "fuseElevation";
  s.aliases = {"FuseElevation", "fillNoData", "fillElevation"};
  s.description =
      "Fills the NoData cells of an elevation raster from other elevation rasters in priority order, on the input's grid "
      "(each resampled through PROJ from any CRS, bilinear, heights in the input's vertical unit); seams feathered over "
      "`blend` metres; \"result\": \"sources\" gives the source-id raster instead (0 = the input, k = the k-th of "
      "fill_from, NoData where no source has data). The filled share is reported.";
  s.reference = "paper 5 (combining sources); issue 15 item 4";
  s.inputs = {DataKind::Elevation};
  s.output = DataKind::Elevation;
  s.options = {
      option("fill_from", OptionType::DataRefList,
             "elevation rasters filling the input's NoData, highest priority first (any CRS and resolution; heights in the "
             "same vertical datum)")
          .req().kind("elevation"),
      option("blend", OptionType::Number,
             "width of the seams: cells of a source within this distance of a region filled from a lower-priority source "
             "mix the two, weight distance / blend (0 = no blending: a step at the seam)")
          .def(0.0).range(0.0, std::nullopt).unit("m"),
      enumOption("resampling", {"bilinear", "nearest"},
                 "how the fill rasters are read at the input's cell centres: bilinear between the four surrounding cells "
                 "when all hold data (else the cell under the point), or the cell under the point")
          .def("bilinear"),
      enumOption("result", {"heights", "sources"},
                 "heights: the filled elevation raster; sources: the source-id raster of the same fusion (declare it as a "
                 "second data with the same arguments)")
          .def("heights"),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto base = ctx.input<ElevationRaster>(0);
    const std::vector<std::string> ids = ctx.args.strings("fill_from");
    std::vector<std::shared_ptr<const ElevationRaster>> held;
    std::vector<const ElevationRaster*> fill;
    for (const auto& id : ids) {
      held.push_back(ctx.data<ElevationRaster>(id, "fill_from data", DataKind::Elevation));
      fill.push_back(held.back().get());
    }
    if (ids.empty())
      ctx.diags.warning(ctx.node.pointer + "/args/fill_from", ctx.node.id, "fill_from is empty: the input is given unchanged",
                        "list the elevation data to fill its NoData from");
    FuseOptions o;
    o.blendMetres = ctx.args.number("blend");
    o.resampling = ctx.args.string("resampling") == "nearest" ? FuseResampling::Nearest : FuseResampling::Bilinear;
    FuseResult r;
    try {
      r = fuseElevation(*base, fill, o);
    } catch (const Error& e) {
      ctx.fail(std::string("cannot resample the fill rasters onto '") + ctx.node.inputs.front() + "': " +
                   (e.diagnostics().items().empty() ? e.what() : e.diagnostics().items()[0].message),
               "give the fill rasters a CRS PROJ can transform to the input's");
    }
    for (std::size_t k = 0; k < ids.size(); ++k) {
      // Conversions (a projection alone) are exact: accuracy 0, no warning; unknown (< 0) is not called coarse.
      const bool coarse = r.transformAccuracy[k] >= 0 && r.transformAccuracy[k] > cellSizeMetres(*base)[0];
      if (r.transforms[k].empty() || !(r.transformBallpark[k] || coarse)) continue;
      ctx.diags.warning(ctx.node.pointer + "/args/fill_from/" + std::to_string(k), ctx.node.id,
                        "'" + ids[k] + "' is carried onto the input's grid by '" + r.transforms[k] + "', accuracy " +
                            (r.transformBallpark[k] ? std::string("ballpark (datum shift ignored)") : metres(r.transformAccuracy[k])) +
                            ": coarser than a cell of the input",
                        "check that the two rasters' CRSs are what they should be, or install the PROJ grids they need");
    }
    std::string bySource;
    for (std::size_t k = 0; k < ids.size(); ++k)
      bySource += (k ? ", " : "") + ids[k] + " " + std::to_string(r.cellsPerSource[k + 1]);
    const double baseNoData = r.cells ? static_cast<double>(r.cells - r.cellsPerSource[0]) / static_cast<double>(r.cells) : 0.0;
    ctx.diags.add(Diagnostic{Severity::Note, {}, ctx.node.pointer, ctx.node.id,
                             "fuseElevation filled " + percent(r.filledShare()) + " of " + std::to_string(r.cells) +
                                 " cells ('" + ctx.node.inputs.front() + "' was " + percent(baseNoData) + " NoData; cells by source: " +
                                 ctx.node.inputs.front() + " " + std::to_string(r.cellsPerSource[0]) +
                                 (bySource.empty() ? std::string() : ", " + bySource) + "); " +
                                 std::to_string(r.blendedCells) + " cells blended at seams; " +
                                 std::to_string(r.noDataCells) + " cells left NoData (no source has data there)",
                             {}});
    if (ctx.args.string("result") == "sources") return std::make_shared<const ElevationRaster>(std::move(r.sources));
    return std::make_shared<const ElevationRaster>(std::move(r.heights));
  };
  return def;
}

}  // namespace tg
