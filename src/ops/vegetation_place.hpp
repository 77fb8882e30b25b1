#pragma once
// Deterministic blue-noise placement of stems in polygons for addVegetation (vegetation.cpp):
// Poisson-disk sampling (R. Bridson, "Fast Poisson disk sampling in arbitrary dimensions",
// SIGGRAPH 2007 sketches: dart throwing around active samples, a background grid of cells of
// r / sqrt(2)), from a seeded generator of our own (splitmix64: std::uniform_real_distribution is
// not the same on every standard library, and the same seed must give the same positions).
#include <cstdint>
#include <vector>

#include "geom/polygon.hpp"

namespace tg::veg {

// splitmix64 (Steele, Lea, Flood 2014): a small generator that is the same everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  std::uint64_t s_;
};

// A seed for one feature: the user's seed mixed with the feature's fid and index.
std::uint64_t featureSeed(std::uint64_t seed, std::int64_t fid, std::size_t index);

// Point-in-polygon for many queries on large rings: the edges bucketed by rows of the polygon's
// bounding box, even-odd over all rings (as geom::contains, exact, but O(edges in one row)).
class PolygonIndex {
 public:
  PolygonIndex() = default;
  explicit PolygonIndex(const geom::Poly2& polygon);
  [[nodiscard]] bool contains(double x, double y) const;
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;

 private:
  struct Edge { double x0, y0, x1, y1; };
  std::vector<Edge> edges_;
  std::vector<std::vector<std::uint32_t>> rows_;
  double rowHeight_ = 1;
};

// The largest density (stems per hectare) placeable with stems at least `minSpacing` metres apart:
// 5000 / minSpacing^2 (placeStems samples at a radius r with 0.5 A / r^2 = the stems wanted, and a
// maximal Poisson-disk set of radius r holds about 0.65 A / r^2 points).
double maxDensity(double minSpacing);

struct Placement {
  std::vector<geom::Pt> points;  // in the order they were drawn
  std::size_t wanted = 0;        // round(density x area)
  double radius = 0;             // the Poisson-disk radius used, metres
};

// round(density x area / 10000) stems in `polygons` (clean, local metres; area their total area in
// m^2), at least max(minSpacing, r) apart: Poisson-disk sampling at r = sqrt(0.5 A / N), retried at
// 0.9 r (never below minSpacing) while it yields fewer than N, then N of them chosen by a seeded
// shuffle (all of them, fewer than N, when even minSpacing does not yield N: the caller warns).
Placement placeStems(const std::vector<geom::Poly2>& polygons, double area, double density, double minSpacing, std::uint64_t seed);

}  // namespace tg::veg
