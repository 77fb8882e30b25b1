#pragma once
// Vector features draped on a terrain as lines (paper section 4.2, figure 5: contour lines made
// by an external gdal_contour, shown on the terrain).
//
// Every line of the features, and every ring of their polygons (closed), becomes line segments
// (Mesh::lines, glTF LINES) on the model's Terrain-role meshes: map coordinates are transformed
// into the model's CRS when both are known and differ, then into its local frame; segments are
// split so no piece is longer than `step` (so a long straight edge follows the ground instead of
// cutting through hills), and each vertex takes the terrain height there (TerrainSampler,
// linear in the triangle) plus `lift`. A vertex outside the terrain's plan bounds by at most
// `step` is clamped onto them (gdal_contour polygons reach the raster's pixel edges, half a cell
// beyond a terrain meshed on the pixel centres); vertices further off, or in holes, are dropped,
// splitting the line there. Points are ignored (counted in the stats).
#include <cstddef>
#include <string>

#include "data/features.hpp"
#include "data/mesh.hpp"

namespace tg {

struct LineDrapeOptions {
  double lift = 0.5;  // metres above the terrain, so lines are not hidden in the surface
  double step = 0;    // longest piece, metres; 0 = the terrain's mean triangle size (sqrt(2 area / triangles))
};

struct LineDrapeStats {
  std::size_t lines = 0;       // lines and rings draped
  std::size_t segments = 0;    // segments written
  std::size_t points = 0;      // point features ignored
  std::size_t offTerrain = 0;  // vertices dropped (no terrain under them)
};

// The draped lines as one mesh named `name` (role Other, positions and `lines` only), in the
// model's frame. Throws tg::Error (message only; the caller adds where) when the model has no
// Terrain mesh, a CRS transformation fails, or no line lies on the terrain.
Mesh drapeFeatureLines(const Model& model, const FeatureSet& features, const std::string& name, const LineDrapeOptions& options,
                       LineDrapeStats* stats = nullptr);

}  // namespace tg
