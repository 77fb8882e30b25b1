#pragma once
// Ground distance over the full-resolution terrain (issue 13; the paper's §1.3 "ground distance
// computations"): the straight path draped on the surface, and the shortest path over it under
// a maximum slope. Both exact on the grid mesher's triangles (query/terrain_query.hpp): a path is
// cut at every cell-centre row and column, every half-way line between them (the cells' own
// footprints, for the obstacle mask) and every block diagonal it crosses, so each piece lies in
// one triangle and one cell, where the surface is linear.
//
// The shortest path takes an optional obstacle mask (one flag per raster cell): the buildings'
// footprints and the water (query/features.hpp FeatureScene::obstacleMask).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "query/terrain_query.hpp"

namespace tg::query {

// Lengths of a path on the surface, metres.
struct PathLengths {
  double length = 0;      // 3D, along the surface
  double horizontal = 0;  // its map projection
  double climb = 0, descent = 0;
};

// The straight path from (ax, ay) to (bx, by) draped on the surface. Parts over NoData (or
// outside the cell centres' span) are gaps: not in the lengths, counted and measured apart.
struct Drape : PathLengths {
  int gaps = 0;
  double gapLength = 0;  // horizontal metres over NoData
  double steepest = 0;   // degrees: the steepest piece (the straight path is a shortest-path move under a larger limit)
};
Drape drape(const TerrainSurface& surface, double ax, double ay, double bx, double by);

struct PathOptions {
  double maxSlopeDegrees = 30;  // no piece of a move may be steeper, 0 < s < 90
  // The search stays in the box around the two points grown by margin metres on every side
  // (< 0: a quarter of their distance plus 16 cells), clipped to the raster.
  double margin = -1;
  std::size_t maxCells = 4'000'000;  // cap on the box's cells: more is a tg::Error naming it
  // Obstacles: nonzero = no path may cross the cell's footprint. Empty, or one per raster cell
  // (row-major, the raster's grid).
  std::span<const std::uint8_t> blocked;
};

struct GroundPath : PathLengths {
  bool reachable = false;
  std::string why;              // when not reachable
  std::vector<Point3> vertices;  // from, every piece's end, to: on the surface
  std::size_t searchedCells = 0, boxCells = 0;
  // The box's cells the obstacle mask blocks: flag bit 1 a building's, bit 2 water's
  // (query/features.hpp FeatureScene::obstacleMask; any other nonzero flag counts in neither).
  std::size_t buildingCells = 0, waterCells = 0;
};

// The shortest path over the surface from (ax, ay) to (bx, by): A* over the cell-centre lattice
// with 16-connected moves (the 8 neighbours and the 8 knight moves), each move the straight path
// between two centres draped on the surface, its cost the draped 3D length; the straight path
// between the points themselves is a move too (taken when it is allowed and shorter). A move is
// forbidden when a piece of it is steeper than the limit, over NoData or over a blocked cell.
// The heuristic, the straight 3D distance to the target, never overestimates: the path is the
// shortest in that graph. Throws tg::Error when the box exceeds options.maxCells or the options
// are invalid; a target that cannot be reached is an answer (reachable false, with why).
GroundPath shortestPath(const TerrainSurface& surface, double ax, double ay, double bx, double by, const PathOptions& options = {});

}  // namespace tg::query
