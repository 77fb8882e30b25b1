#pragma once
// Polygon rasterisation through GDAL (GDALRasterizeGeometries on an in-memory dataset), for the
// land cover class raster (ops/add_landcover.cpp). GDAL headers stay in src/io.
#include <cstdint>
#include <vector>

#include "data/features.hpp"
#include "data/raster.hpp"

namespace tg::io {

// One byte per cell of `grid` (row-major, row 0 = top, grid in any planar coordinates of the
// polygons): 1 where the cell's centre lies inside one of `polygons` (GDAL's default rule, not
// ALL_TOUCHED; holes excluded; each polygon's rings[0] the outer ring), 0 elsewhere. The
// polygons should be valid (geom::cleanPolygons); z is ignored. Throws tg::Error when GDAL fails.
std::vector<std::uint8_t> rasterizePolygons(const GridGeometry& grid, const std::vector<Polygon>& polygons);

}  // namespace tg::io
