#pragma once
// A model cut into a grid of pages, for the model formats written as a paged database (OPENFLIGHT
// with "tiles": a master file with one LOD node per page, each page its own file; issue 16 item 1).
//
// Pages cover the bounding box of the model's terrain meshes (of every mesh when it has none),
// `cols` columns west to east and `rows` rows north to south (row 0 = north, as the GLB split,
// tiles/tiles.hpp). Triangles are kept whole, never clipped: each goes to the page holding its
// centroid, a building (a feature id of a Buildings mesh) whole to the page holding the centre of
// its box, line segments by their midpoint. So every triangle of the model is in exactly one page,
// and the pages together have the model's triangles and bounding box. A page's copy of a textured
// mesh has its texture cropped to the pixels its uvs reach (one pixel of margin) and its uvs
// moved with them. Pages without a triangle or line are left out.
#include <string>
#include <vector>

#include "data/mesh.hpp"

namespace tg {

struct ModelPage {
  int column = 0, row = 0;  // column 0 = west, row 0 = north
  // The page's box in the model's local coordinates (east, north, metres from the origin); its
  // frame's extent is the same box in map coordinates.
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;
  Model model;  // the model's frame (extent: the page's) and the page's share of every mesh
};

// Throws tg::Error when cols or rows is below 1 or the model has no vertex.
std::vector<ModelPage> pageModel(const Model& model, int cols, int rows);

}  // namespace tg
