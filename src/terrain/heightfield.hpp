#pragma once
// Terrain meshing of elevation rasters (thesis 5.1; adaptive TIN beyond it).
//
// Both meshers put one potential vertex at every cell centre of the raster, (col + 0.5,
// row + 0.5) in grid coordinates, and place it in the local metric frame with a GridPlacement.
// NoData cells (NaN) never become vertices and no triangle covers them.
#include <array>
#include <cstdint>
#include <functional>

#include "data/mesh.hpp"
#include "data/raster.hpp"

namespace tg {

// Maps cell (col, row) centres to local metres (east, north, up).
//   affine (default): east = e0 + col * de, north = n0 + row * dn, up = z * zScale + zOffset
//   general: when `general` is set it gives (east, north) for (col, row) instead (used for
//   geographic rasters whose cell centres are projected with PROJ).
struct GridPlacement {
  double e0 = 0, de = 1, n0 = 0, dn = -1;
  double zScale = 1, zOffset = 0;
  std::function<std::array<double, 2>(int col, int row)> general;
};

// One vertex per valid cell, two triangles per 2x2 block of valid cells, split along the
// flattest diagonal (the diagonal whose end heights differ least: thesis 5.1, figs 5.1-5.2).
// A block with exactly three valid cells gives the one triangle they make. Normals computed.
Mesh triangulateGrid(const ElevationRaster& raster, const GridPlacement& placement);

struct AdaptiveOptions {
  double maxError = 0.0;          // metres (in raster height units * zScale); 0 = no error bound
  std::size_t maxTriangles = 0;   // 0 = no triangle budget
  int blockSize = 0;              // cells per side of the independent blocks; 0 = automatic (256,
                                  // split down to 64 where the terrain is busy, see below)
  int threads = 0;                // worker threads; 0 = std::thread::hardware_concurrency()
  bool dataFlips = true;          // data-dependent edge flips (fewer triangles, slower)
  // Sides of the raster whose every valid point stays a vertex (no Douglas-Peucker there): bit 0
  // = row 0, 1 = the last column, 2 = the last row, 3 = column 0. Tiled outputs keep the sides a
  // tile shares with a neighbour when either holds NoData (tiles/tiler.cpp), so that both keep
  // the same border vertices whatever their NoData blocks.
  unsigned keepSides = 0;
};

struct AdaptiveStats {
  double measuredMaxError = 0.0;  // metres, over every valid cell centre, by measureMaxError
                                  // (`general` placements: measured in grid space)
  std::size_t triangles = 0;
  std::size_t vertices = 0;
  double seconds = 0.0;           // meshing wall time (the measurement is not included)
};

// Error-bounded TIN (Garland & Heckbert 1995 greedy insertion, run per block):
//  1. The raster is cut into blocks of `blockSize` cells (automatic, maxError alone: 256-cell
//     blocks not on the raster's sides split in four, down to 64 cells, while the
//     Douglas-Peucker simplification of their two mid-lines at the bound keeps >= 16 points:
//     smaller blocks cost less greedy insertion and, where the mesh is that dense, no
//     triangles; the raster's sides keep only the 256-cell corners forced, so adjacent rasters
//     meshed apart, e.g. tiles, still share their sides' vertices); blocks holding NoData are split in
//     four (quadtree) until they are NoData-free or 8 cells wide. NoData-free blocks are
//     meshed adaptively; the small ones left with NoData are meshed like triangulateGrid
//     (flattest diagonal, 3-valid-cell triangles), so no triangle has a NoData vertex or covers
//     a NoData cell, and every valid cell triangulateGrid covers is covered (valid cells in no
//     valid 2x2 block stay uncovered in both modes).
//  2. Block borders are simplified first as 1D polylines (Douglas-Peucker to the same bound,
//     shared by both neighbours; borders touching a grid-meshed block keep every vertex), so the
//     blocks are crack-free and mesh independently on `threads` threads. Output is
//     deterministic (independent of thread count and scheduling).
//  3. Inside a block: greedy insertion of the worst interior cell of the worst triangle
//     (priority queue), Delaunay legalisation, then data-dependent flips around the new point
//     (an edge is flipped when that lowers the larger error of its two triangles), exact
//     integer scanline coverage of every cell.
// maxError alone: every valid covered cell centre (border rows and columns included) ends
// within maxError + 1e-9 m of the raster, as measureMaxError measures the float output (the
// float rounding of the output heights is budgeted; the 1 nm tolerance lets exact ties, e.g.
// 0.5 m between integer-metre terraces, pass instead of being refined).
// maxTriangles: the bound is bisected (log scale, each step a full run) for the finest mesh
// with <= maxTriangles triangles; with both limits the coarser of the two results wins. The
// budget can only be exceeded when even the coarsest mesh (2 triangles per block plus the
// grid-meshed NoData edges) does not fit. At least one of the two limits must be non-zero
// (tg::Error otherwise). Normals are computed (area-weighted).
Mesh triangulateAdaptive(const ElevationRaster& raster, const GridPlacement& placement,
                         const AdaptiveOptions& options, AdaptiveStats* stats = nullptr);

// Maximum vertical error (metres) between `mesh` and the raster at every valid cell centre
// covered by the mesh, for affine placements (throws tg::Error for `general` ones). Valid cells
// not covered by any triangle are counted in `uncovered`; NoData cells that some triangle covers
// (edges included) are counted in `noDataCovered` (each time they are covered). This is the
// independent referee for both meshers: it shares no code with their own error tracking.
double measureMaxError(const ElevationRaster& raster, const GridPlacement& placement, const Mesh& mesh,
                       std::size_t* uncovered = nullptr, std::size_t* noDataCovered = nullptr);

}  // namespace tg
