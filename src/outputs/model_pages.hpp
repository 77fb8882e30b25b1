#pragma once
// A model cut into a grid of pages, and the coarser levels over them, for the model formats
// written as a paged database (OPENFLIGHT with "tiles": a master file of LOD nodes, each page its
// own file; issue 16 item 1).
//
// Pages cover the bounding box of the model's terrain meshes (of every mesh when it has none),
// `cols` columns west to east and `rows` rows north to south (row 0 = north, as the GLB split,
// tiles/tiles.hpp). Triangles are kept whole, never clipped: each goes to the page holding its
// centroid, a building (a feature id of a Buildings mesh) whole to the page holding the centre of
// its box, line segments by their midpoint. So every triangle of the model is in exactly one page,
// and the pages together have the model's triangles and bounding box. A page's copy of a textured
// mesh has its texture cropped to the pixels its uvs reach (one pixel of margin) and its uvs
// moved with them. Pages without a triangle or line are left out.
//
// Coarser levels (coarsePages) form a quadtree over those pages: a page of the level `shift`
// steps up covers 2^shift x 2^shift of them (fewer on the east and south borders) and is made
// of exactly the terrain triangles they hold, simplified, so that it covers the same ground, no
// more, no less, as its descendants together.
#include <string>
#include <vector>

#include "data/mesh.hpp"

namespace tg {

struct ModelPage {
  int column = 0, row = 0;  // column 0 = west, row 0 = north (of the page's own level)
  // The page's box in the model's local coordinates (east, north, metres from the origin); its
  // frame's extent is the same box in map coordinates.
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;
  Model model;  // the model's frame (extent: the page's) and the page's share of every mesh
  // Coarser levels: the largest vertical distance (metres) between the page's simplified terrain
  // and the full-resolution terrain triangles it stands for (0 for full pages).
  double error = 0;
  std::size_t buildingsLeftOut = 0;  // coarser levels: buildings too small for the level
};

// Throws tg::Error when cols or rows is below 1 or the model has no vertex.
std::vector<ModelPage> pageModel(const Model& model, int cols, int rows);

// The pages `shift` (>= 1) levels above the cols x rows pages of pageModel: page (c, r) holds
//  - of each terrain mesh, the triangles pages (c * 2^shift .. c * 2^shift + 2^shift - 1,
//    the same for rows) hold, simplified by meshoptimizer's edge-collapse simplifier with the
//    border locked (the boundary of those triangles kept vertex for vertex: a coarse page covers
//    exactly the ground of its finer pages), to within `maxError` metres vertically of the
//    triangles it stands for, everywhere (measured afterwards at their vertices and where their
//    edges cross the simplified ones: both surfaces are linear between those points; the
//    simplifier's own error is a 3D quadric distance, so its target is halved until the measure
//    is within maxError; a mesh that cannot meet it stays unsimplified). Kept vertices keep their
//    normals and uvs.
//  - each building (a feature of a Buildings mesh) whose footprint diagonal (of its box, metres)
//    is at least `minBuilding`, whole, as pageModel places it;
//  - nothing of the other meshes (roads, lines: the finest pages draw them).
// Textures are cropped as pageModel does, then scaled down by 2^shift per side, so a level's
// textures together hold at most the pixels of the finer level's. Pages left empty are left out.
// Throws tg::Error as pageModel, or when shift < 1.
std::vector<ModelPage> coarsePages(const Model& model, int cols, int rows, int shift, double maxError, double minBuilding);

}  // namespace tg
