#pragma once
// Terrain meshing of an elevation raster into a georeferenced Model (used by HeightMapToMesh,
// by the operations that change the ground and re-mesh it, and by output constraints that
// re-mesh a terrain to meet a triangle budget or error bound).
#include <memory>
#include <vector>

#include "data/mesh.hpp"
#include "data/raster.hpp"

namespace tg {

// The settings with their defaults applied, once for every caller: an adaptive terrain with
// neither a bound nor a budget gets the bound kDefaultTerrainMaxError (0.5 m).
TerrainMeshSettings resolveMeshSettings(const TerrainMeshSettings& settings);

// Places the raster in a local metric frame and meshes it:
// - projected CRS: frame CRS = raster CRS, origin = centre of the raster extent rounded to whole
//   CRS units, z origin 0 (heights stay absolute), unit = the CRS's metres per unit;
// - geographic CRS (degrees): cell centres are projected with PROJ to the UTM zone of the
//   raster centre, which becomes the frame CRS;
// - unknown CRS: coordinates are taken as metres (a warning is the caller's business).
// Heights are converted to metres with raster.verticalUnit. The model's terrain recipe records
// the mode, the measured error and the resolved settings (the caller sets `source`). Throws
// tg::Error when the raster has no valid cell.
std::shared_ptr<Model> meshTerrain(const ElevationRaster& raster, const TerrainMeshSettings& settings);

// Meshes a modified raster (flattenTerrain, conformTerrainToRoads): in adaptive mode the cells
// with owner >= 0 are meshed at full resolution (every one a vertex), the rest adaptively; grid
// mode: meshTerrain.
std::shared_ptr<Model> meshFlattened(const ElevationRaster& flat, const std::vector<int>& owner, const TerrainMeshSettings& settings);

}  // namespace tg
