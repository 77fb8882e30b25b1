#pragma once
// Degree (geographic) terrains for the simulation queries (issue 13; docs/queries.md "Degree
// terrains"). The queries measure in metres on a regular grid (query/terrain_query.hpp), so a
// raster in longitude/latitude is answered in the frame the mesher draws it in
// (terrain/terrain_mesh.cpp): the UTM zone of its centre. It is resampled once onto a regular
// grid of that zone, each cell centre's height being the drawn surface's there (the geographic
// raster's triangles, whose corners the mesher projects to UTM), at the finer of the cell's
// east-west and north-south sizes in metres, so no detail is lost.
#include "data/raster.hpp"

namespace tg::query {

// The geographic raster `raster` resampled onto the UTM zone of its centre (its CRS utmCrsFor of
// the centre; cells outside the raster's coverage NoData; heights in its vertical unit). Throws
// tg::Error when PROJ cannot project it (e.g. beyond UTM's latitudes).
ElevationRaster projectedTerrain(const ElevationRaster& raster);

}  // namespace tg::query
