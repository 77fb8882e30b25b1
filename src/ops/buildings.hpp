#pragma once
// LoD1 buildings on a terrain (paper section 4.1 step "b", addBuildingsToMesh).
// Declared here so other operations (flattening, step "d") can re-add buildings to a re-derived
// terrain with the same settings.
#include <memory>
#include <string>

#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "data/features.hpp"
#include "data/mesh.hpp"
#include "data/point_cloud.hpp"
#include "data/raster.hpp"

namespace tg {

struct BuildingOptions {
  std::string heightAttribute;   // empty = automatic: height, HAUTEUR, building:height, then levels x storeyHeight
  std::string levelsAttribute;   // empty = automatic: building:levels, levels, NB_ETAGES
  double storeyHeight = 3.0;     // metres per storey
  double defaultHeight = 10.0;   // metres when nothing else is known
  std::string heightSource = "auto";  // "attribute", "pointcloud", "surface" or "auto" (first that knows)
  double percentile = 90.0;      // of building-class points inside the footprint, pointcloud source
};

// Reads BuildingOptions from validated addBuildingsToMesh arguments.
BuildingOptions buildingOptionsFromArgs(const Args& args);

// A copy of `terrain` with one more mesh (role Buildings): each valid footprint becomes walls
// plus a roof triangulated with its holes, outward-facing, its base at the lowest terrain height
// under the footprint, one feature id per source feature and a PropertyTable of the source
// attributes. `cloud` / `surface` may be null. Invalid footprints are repaired or skipped with a
// warning in `diags` naming the feature (at `pointer`, `id`); `*repaired` (when not null) is set
// to the number of footprints repaired (GEOS MakeValid).
std::shared_ptr<Model> addBuildings(const Model& terrain, const FeatureSet& footprints, const BuildingOptions& options,
                                    const PointCloud* cloud, const ElevationRaster* surface, Diagnostics& diags,
                                    const std::string& pointer, const std::string& id, std::size_t* repaired = nullptr);

}  // namespace tg
