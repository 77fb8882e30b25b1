#pragma once
// Draping a land cover class raster on a terrain mesh (paper section 1.2 "surface elements" that
// cover large parts of the terrain, 1.3 metadata such as soil quality and vegetation density;
// docs/landscape.md "Land cover"). The raster is in the local metres of the mesh's frame
// (data/mesh.hpp LandCoverRaster), so the texture coordinates are the vertices' own ground
// positions through the raster's grid: no CRS transformation, as for an orthophoto draped in
// the frame's CRS (terrain/drape.hpp). The mesh's crop is its footprint plus one texel on each
// side, clamped to the raster; ground outside the raster samples its edge texels (class 0 there
// unless a polygon reaches the edge).
#include <cstddef>
#include <cstdint>
#include <memory>

#include "data/mesh.hpp"

namespace tg {

// Sets mesh.landCover to the crop of `source` under the mesh's vertices and mesh.landCoverUvs to
// their texture coordinates in it (u = 0..1 west to east, v = 0..1 north to south). `source` may
// itself be a crop (re-draping a mesh cut from a draped one). A mesh without vertices, or whose
// footprint misses the raster entirely, gets neither.
void drapeLandCover(Mesh& mesh, const std::shared_ptr<const LandCoverRaster>& source);

// The raster at `factor` times its texel size (factor >= 1; 1 gives `source` itself) for coarser
// levels of detail: each texel takes the most frequent class of the factor x factor texels it
// covers (ties: the smallest class value that is not 0, "none" only where nothing else is as
// frequent), the grid's origin kept, the last row and column covering what is left.
std::shared_ptr<const LandCoverRaster> downsampleLandCover(const std::shared_ptr<const LandCoverRaster>& source, int factor);

// The class index of layer `layer`'s texel under local (east, north), 0 outside the raster (or
// for a layer it does not have).
std::uint8_t landCoverClassAt(const LandCoverRaster& raster, std::size_t layer, double east, double north);

// `source`'s layers on `grid` (same frame): each texel takes the class of the source texel under
// its centre (nearest; exact when the source's texel size is a whole multiple of the grid's and
// both lattices are anchored at multiples of their texel size, as addLandCover's are), 0 off the
// source.
std::shared_ptr<const LandCoverRaster> resampleLandCover(const LandCoverRaster& source, const GridGeometry& grid);

}  // namespace tg
