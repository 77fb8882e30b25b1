#pragma once
// Simulation queries over the full-resolution terrain (issue 13; the paper's §1.3 "inter-visibility
// check or ground distance computations"): height at a point, line of sight between two points,
// viewshed from an observer. Terrain only for now (buildings and roads come with the feature
// queries).
//
// The surface is the one the grid mesher draws (terrain/grid.cpp, thesis §5.1): the raster's
// cell centres joined into two triangles per 2x2 block of centres, along the diagonal whose end
// heights differ least; a block with three valid centres is one triangle, with fewer none
// (NoData). Never a coarse level of detail: every query is exact against these triangles.
//
// Coordinates are the raster's own CRS, which must be projected with metres (or a vertical unit
// given by `ElevationRaster::verticalUnit`, applied to heights); x east, y north, z up.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "data/raster.hpp"

namespace tg::query {

struct Point3 {
  double x = 0, y = 0, z = 0;
};

// The plane of one surface triangle in its block's own space: z = z0 + gu (fu - u0) + gv (fv - v0)
// metres at (fu, fv) in 0..1 across the block of centres (c, r) .. (c + 1, r + 1), (u0, v0) one of
// the triangle's corners (so that its corners give the raster's values exactly).
struct Plane {
  double z0 = 0, u0 = 0, v0 = 0, gu = 0, gv = 0;
  [[nodiscard]] double at(double fu, double fv) const { return z0 + gu * (fu - u0) + gv * (fv - v0); }
};

struct SightOptions {
  // Earth curvature and atmospheric refraction: heights at a horizontal distance d from the
  // first point drop by (1 - refraction) d^2 / (2 R), R = 6,371,000 m. Off: a flat Earth (the
  // error is 7.8 cm at 1 km, 7.8 m at 10 km).
  bool curvature = false;
  double refraction = 0.13;  // coefficient k, 0..1 (0.13: standard atmosphere, visible light)
};

struct Sight {
  bool visible = true;
  // When not visible: the first point where the line goes below the surface (its z the
  // surface's), its horizontal distance from `from` (metres) and the fraction of the line (0..1).
  Point3 obstruction;
  double distance = 0;
  double fraction = 0;
  double length = 0;  // 3D length of the line, metres
};

class TerrainSurface {
 public:
  // Takes the raster (at least 2 x 2 cells). Builds a max pyramid over its blocks (about a third
  // of the raster's size again).
  explicit TerrainSurface(ElevationRaster raster);

  // The surface height at (x, y) in metres; nullopt outside the cell centres' span or over NoData.
  [[nodiscard]] std::optional<double> height(double x, double y) const;

  // The plane of the triangle of block (c, r) (0 <= c < width - 1, 0 <= r < height - 1) under the
  // block-space point (fu, fv); nullopt over NoData.
  [[nodiscard]] std::optional<Plane> plane(int c, int r, double fu, double fv) const;

  // Whether the straight line from `from` to `to` stays on or above the surface (a point of the
  // line more than 1e-6 m below the surface blocks it; the end points themselves never do).
  // Parts of the line over NoData or outside the raster block nothing. Thread-safe.
  [[nodiscard]] Sight lineOfSight(const Point3& from, const Point3& to, const SightOptions& options = {}) const;

  // Many lines at once on `threads` workers (0 = every core): out[i] for the pair (from[i], to[i]).
  void lineOfSight(std::span<const Point3> from, std::span<const Point3> to, std::span<Sight> out, const SightOptions& options,
                   int threads) const;

  // The same answer as lineOfSight by testing every block whose box the line's map projection
  // touches, without the pyramid: the reference the tests compare with. Slow.
  [[nodiscard]] Sight lineOfSightBruteForce(const Point3& from, const Point3& to, const SightOptions& options = {}) const;

  // Whether the part of the line from `from` to `to` after the fraction t0 (0..1) is blocked,
  // as lineOfSight would find it there (the viewshed's check of a line's last metres; a point
  // before t0 in a block that part crosses may also be found: the whole line is then blocked).
  [[nodiscard]] bool blockedAfter(const Point3& from, const Point3& to, double t0, const SightOptions& options = {}) const;

  [[nodiscard]] const ElevationRaster& raster() const { return raster_; }

 private:
  struct Line;
  bool blockHit(const Line& line, int c, int r, double t0, double& tHit, double& zHit) const;
  bool clipNode(const Line& line, int level, int bx, int by, double& lo, double& hi) const;
  void descend(const Line& line, int level, int bx, int by, double lo, double hi, double& tHit, double& zHit) const;
  Sight answer(const Line& line, bool hit, double t, double z) const;

  ElevationRaster raster_;
  double scale_ = 1.0;                    // metres per height unit
  std::vector<std::vector<float>> max_;   // level k: max height of each 2^k x 2^k group of blocks
  std::vector<int> levelW_, levelH_;      // groups per level
};

struct ViewshedOptions {
  double observerHeight = 1.8;  // metres above the surface at the observer
  // The height the observer height is above (e.g. a roof: query/features.hpp); unset: the
  // terrain's at the observer.
  std::optional<double> eyeBase;
  double targetHeight = 0.0;    // metres above the surface at each cell
  double radius = 0;            // metres; 0 = the whole raster
  SightOptions sight;
  int threads = 0;              // 0 = every core
};

// Visible cells from an observer at (x, y): 255 where the point `targetHeight` above the
// surface at the cell centre is in sight, 0 where not, and 0 outside the radius, at NoData
// cells and outside the cell centres' span. Same grid as the terrain's raster. Exact: every
// cell's answer is that of its own sight line (lineOfSight), found by sharing horizons along rays
// with a proven error bound; only the cells the bound cannot decide (near their horizon, after
// NoData, at the raster's edge) trace their own line (query/viewshed.cpp). Throws tg::Error when
// the observer is off the surface.
struct Viewshed {
  GridGeometry grid;
  std::vector<std::uint8_t> visible;
  std::size_t visibleCells = 0, testedCells = 0;
  std::size_t exactCells = 0;  // of the tested cells, those whose own line was traced
  std::size_t endCells = 0;    // and those whose line was cleared by the bound but for its last metres, traced
  // With features (query/features.hpp): the cells whose target is on a roof or road (their own
  // line traced against terrain and features), and the terrain-visible lines cast against the features.
  std::size_t roofCells = 0, featureRays = 0;
};
Viewshed viewshed(const TerrainSurface& surface, double x, double y, const ViewshedOptions& options);

}  // namespace tg::query
