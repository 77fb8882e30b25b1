#pragma once
// The draped overlay of a viewshed (issue 13: "a draped overlay the view page can show"): the
// terrain surface of the cells within the radius as one mesh, lifted a little, with a texture of
// one texel per cell, green translucent where the cell is visible, red translucent where it is
// hidden, transparent outside the radius and over NoData. It is a Model in the frame the caller
// draws its theater in (the CRS and origin of the theater's GLB or tileset), so a viewer places
// it with the theater's own model matrix, over a GLB as over 3D Tiles (docs/queries.md).
//
// The mesh follows the surface of query/terrain_query.hpp (the grid mesher's): vertices at the
// cell centres, two triangles per block of four along the diagonal whose end heights differ
// least, one for three valid centres, none for fewer. A box wider than kOverlayMaxVertices
// centres takes every k-th centre (k the smallest that fits) at the highest height of the k x k
// centres around it, so the coarser mesh stays over the surface; the texture keeps one texel per
// cell up to kOverlayMaxTexture a side (the glTF writer averages a larger one down).
#include <array>
#include <cstddef>

#include "data/mesh.hpp"
#include "geo/crs.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

inline constexpr int kOverlayMaxVertices = 257;   // mesh vertices a side
inline constexpr int kOverlayMaxTexture = 2048;   // texels a side
// Colours (RGBA) of the texture: visible, hidden; outside the radius (0, 0, 0, 0).
inline constexpr std::array<std::uint8_t, 4> kOverlayVisible{0, 255, 0, 128}, kOverlayHidden{255, 0, 0, 128};

struct OverlayFrame {
  Crs crs;                               // the frame's CRS (projected)
  std::array<double, 3> origin{0, 0, 0}; // in its units
  const Transformer* xy = nullptr;       // terrain CRS -> crs (X,Y); null: the same CRS
  const Transformer* z = nullptr;        // terrain heights -> crs's (Transformer::heights); null: kept
  double lift = 0.5;                     // metres above the surface
};

struct Overlay {
  Model model;  // one Terrain mesh named "viewshed", textured (RGBA, no georeference)
  int stride = 1;                    // centres per mesh step
  int cellsX = 0, cellsY = 0;        // the texture's cells (the box of the centres within the radius)
  int firstColumn = 0, firstRow = 0; // the box's first cell in the terrain raster
  std::size_t visibleCells = 0, hiddenCells = 0;
};

// `visible`: the viewshed's one-band image over the terrain raster's grid (255 visible, else 0),
// (x, y) the observer and `radius` the viewshed's, in the terrain's CRS. Throws tg::Error when a
// centre does not transform to the frame's CRS or the frame's CRS is not projected.
Overlay viewshedOverlay(const TerrainSurface& surface, const Image& visible, double x, double y, double radius, const OverlayFrame& frame);

}  // namespace tg::query
