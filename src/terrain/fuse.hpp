#pragma once
// Elevation fusion: the NoData cells of one elevation raster filled from others in priority
// order, on the first raster's grid, with a source-id raster and feathered seams.
// Paper section 5 (perspectives: "the difficulty of sources selection", combining sources);
// issue 15 item 4.
//
// Every source is resampled onto the grid of the first (the "base"): each base cell centre is
// carried into the source's CRS through PROJ (geo/crs.hpp Transformer::best over the base's
// extent; exactly on a lattice of control points every 16 cells, bilinear between them, which
// over 16 cells of any conformal projection is within micrometres), then read there bilinearly
// between the four surrounding cell centres when all four hold data, else from the cell under it
// (so holes keep their outline), heights converted to the base's vertical unit. A cell takes its
// value from the first source, in priority order, that has data there; its source id is that
// source's position (0 = the base).
//
// Seams: where the region a source s gave borders a region filled from a lower-priority source
// j, the cells of s within `blendMetres` of that region take the feathered mix
//   w * v_s + (1 - w) * v_j,   w = d / blendMetres,
// d the distance (metres, cell centre to the nearest cell filled from a lower-priority source;
// exact Euclidean distance transform, Felzenszwalb & Huttenlocher 2012, with the cells' own
// width and height in metres), j the source of that nearest cell, when j has data at the cell.
// The mix is a convex combination: a blended height always lies between the two sources'
// heights there, reaches v_j at the seam and v_s at blendMetres. Filled cells keep their
// source's value unchanged; their source id stays that of the source whose height is used (s in
// the blend band). blendMetres = 0: no blending (a step at the seam).
//
// Vertical datums are not converted: sources must share one (EGM96 vs ellipsoidal heights differ
// by tens of metres); the report's per-source counts help notice a mistaken source.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "data/raster.hpp"

namespace tg {

enum class FuseResampling { Nearest, Bilinear };

struct FuseOptions {
  double blendMetres = 0.0;  // >= 0; 0 = no blending
  FuseResampling resampling = FuseResampling::Bilinear;
};

struct FuseResult {
  ElevationRaster heights;  // the base's grid, CRS and vertical unit; NaN where no source has data
  ElevationRaster sources;  // same grid: the source id (0 = base, k = k-th fill source) or NaN
  std::size_t cells = 0;                    // cells of the grid
  std::vector<std::size_t> cellsPerSource;  // cells whose value comes from each source (base first)
  std::size_t blendedCells = 0;             // cells mixed with a lower-priority source at a seam
  std::size_t noDataCells = 0;              // cells no source has data for
  std::vector<std::string> transforms;      // per fill source: the PROJ operation used ("" = same CRS)
  std::vector<double> transformAccuracy;    // per fill source: metres, < 0 unknown (0 for the same CRS)
  std::vector<bool> transformBallpark;      // per fill source: PROJ's operation is a ballpark one
  // Share of the grid's cells that were NoData in the base and now hold a filled height.
  [[nodiscard]] double filledShare() const {
    std::size_t f = 0;
    for (std::size_t i = 1; i < cellsPerSource.size(); ++i) f += cellsPerSource[i];
    return cells ? static_cast<double>(f) / static_cast<double>(cells) : 0.0;
  }
};

// The base's cells centres' heights in `source` (resampled as above; NaN where it has no data,
// where PROJ cannot carry a point, and outside it). Throws tg::Error when PROJ has no operation
// between the two CRSs. *operation / *accuracy / *ballpark (when given) receive the PROJ
// operation's name ("" for the same CRS), accuracy in metres (0 for conversions such as a UTM
// projection, which are exact; < 0 unknown) and whether it is a ballpark one.
std::vector<float> resampleOnto(const ElevationRaster& base, const ElevationRaster& source, FuseResampling resampling,
                                std::string* operation = nullptr, double* accuracy = nullptr, bool* ballpark = nullptr);

// Fills `base` from `fill` (highest priority first); distances in metres through cellSizeMetres.
// Throws tg::Error (resampleOnto).
FuseResult fuseElevation(const ElevationRaster& base, const std::vector<const ElevationRaster*>& fill,
                         const FuseOptions& options);

// The width and height of one cell of `r`, metres: through the CRS unit when projected, metres
// per degree of longitude / latitude at the grid's centre latitude when geographic (WGS 84
// series), the CRS's units taken as metres when it is unknown.
std::array<double, 2> cellSizeMetres(const ElevationRaster& r);

// Squared Euclidean distance transform with nearest-site indices: for each cell of a
// width x height grid, the squared distance (cells of hx by hy metres) to the nearest cell where
// `site` is true, and that cell's index (row-major); +inf and SIZE_MAX when there is none.
void distanceTransform(int width, int height, double hx, double hy, const std::vector<bool>& site,
                       std::vector<double>& d2, std::vector<std::size_t>& nearest);

}  // namespace tg
