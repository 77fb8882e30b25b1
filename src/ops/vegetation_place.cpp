// Poisson-disk placement of stems (vegetation_place.hpp; R. Bridson, SIGGRAPH 2007 sketches).
#include "ops/vegetation_place.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace tg::veg {

std::uint64_t featureSeed(std::uint64_t seed, std::int64_t fid, std::size_t index) {
  Rng r(seed ^ (static_cast<std::uint64_t>(fid) * 0xD6E8FEB86659FD93ull) ^ (static_cast<std::uint64_t>(index) << 32));
  return r.next();
}

PolygonIndex::PolygonIndex(const geom::Poly2& polygon) {
  xmin = ymin = 1e300;
  xmax = ymax = -1e300;
  for (const auto& ring : polygon.rings)
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const auto& a = ring[i];
      const auto& b = ring[(i + 1) % ring.size()];
      edges_.push_back({a[0], a[1], b[0], b[1]});
      xmin = std::min(xmin, a[0]), xmax = std::max(xmax, a[0]);
      ymin = std::min(ymin, a[1]), ymax = std::max(ymax, a[1]);
    }
  if (edges_.empty()) return;
  const std::size_t nrows = std::clamp<std::size_t>(edges_.size() / 4, 1, 4096);
  rowHeight_ = std::max((ymax - ymin) / static_cast<double>(nrows), 1e-9);
  rows_.resize(nrows);
  for (std::size_t k = 0; k < edges_.size(); ++k) {
    const Edge& e = edges_[k];
    const auto r0 = static_cast<std::size_t>(std::clamp((std::min(e.y0, e.y1) - ymin) / rowHeight_, 0.0, double(nrows - 1)));
    const auto r1 = static_cast<std::size_t>(std::clamp((std::max(e.y0, e.y1) - ymin) / rowHeight_, 0.0, double(nrows - 1)));
    for (std::size_t r = r0; r <= r1; ++r) rows_[r].push_back(static_cast<std::uint32_t>(k));
  }
}

bool PolygonIndex::contains(double x, double y) const {
  if (edges_.empty() || x < xmin || x > xmax || y < ymin || y > ymax) return false;
  const auto r = static_cast<std::size_t>(std::clamp((y - ymin) / rowHeight_, 0.0, double(rows_.size() - 1)));
  bool inside = false;
  for (std::uint32_t k : rows_[r]) {  // the crossing rule of geom::contains
    const Edge& e = edges_[k];
    if ((e.y0 > y) != (e.y1 > y) && x < (e.x1 - e.x0) * (y - e.y0) / (e.y1 - e.y0) + e.x0) inside = !inside;
  }
  return inside;
}

double maxDensity(double minSpacing) { return 5000.0 / (minSpacing * minSpacing); }

namespace {

// Bridson's sampling of radius r inside `in` (restarting from random darts while some land in
// free space: disjoint parts and parts cut off by holes are reached too).
std::vector<geom::Pt> poissonDisk(const PolygonIndex& in, double r, Rng& rng) {
  const double cell = r / std::numbers::sqrt2;
  const auto cols = static_cast<long>((in.xmax - in.xmin) / cell) + 1;
  const auto rows = static_cast<long>((in.ymax - in.ymin) / cell) + 1;
  std::vector<std::int32_t> grid(static_cast<std::size_t>(cols * rows), -1);
  std::vector<geom::Pt> pts;
  std::vector<std::size_t> active;
  auto cellOf = [&](double x, double y) {
    return std::pair<long, long>{std::clamp(static_cast<long>((x - in.xmin) / cell), 0L, cols - 1),
                                 std::clamp(static_cast<long>((y - in.ymin) / cell), 0L, rows - 1)};
  };
  auto fits = [&](double x, double y) {
    if (!in.contains(x, y)) return false;
    const auto [c, rr] = cellOf(x, y);
    for (long j = std::max(0L, rr - 2); j <= std::min(rows - 1, rr + 2); ++j)
      for (long i = std::max(0L, c - 2); i <= std::min(cols - 1, c + 2); ++i) {
        const std::int32_t k = grid[static_cast<std::size_t>(j * cols + i)];
        if (k >= 0 && std::hypot(pts[static_cast<std::size_t>(k)][0] - x, pts[static_cast<std::size_t>(k)][1] - y) < r) return false;
      }
    return true;
  };
  auto add = [&](double x, double y) {
    const auto [c, rr] = cellOf(x, y);
    grid[static_cast<std::size_t>(rr * cols + c)] = static_cast<std::int32_t>(pts.size());
    active.push_back(pts.size());
    pts.push_back({x, y});
  };
  constexpr int kTries = 30;  // Bridson's k
  const int darts = 64;       // random darts per restart
  for (;;) {
    bool started = false;
    for (int d = 0; d < darts && !started; ++d) {
      const double x = in.xmin + rng.uniform() * (in.xmax - in.xmin), y = in.ymin + rng.uniform() * (in.ymax - in.ymin);
      if (fits(x, y)) add(x, y), started = true;
    }
    if (!started) break;
    while (!active.empty()) {
      const std::size_t a = static_cast<std::size_t>(rng.uniform() * static_cast<double>(active.size()));
      const geom::Pt p = pts[active[a]];
      bool found = false;
      for (int t = 0; t < kTries; ++t) {
        const double ang = 2 * std::numbers::pi * rng.uniform(), rad = r * (1 + rng.uniform());
        const double x = p[0] + rad * std::cos(ang), y = p[1] + rad * std::sin(ang);
        if (fits(x, y)) { add(x, y); found = true; break; }
      }
      if (!found) { active[a] = active.back(); active.pop_back(); }
    }
  }
  return pts;
}

}  // namespace

Placement placeStems(const std::vector<geom::Poly2>& polygons, double area, double density, double minSpacing, std::uint64_t seed) {
  Placement out;
  out.wanted = static_cast<std::size_t>(std::llround(std::max(0.0, density) * area / 10000.0));
  if (out.wanted == 0 || polygons.empty()) return out;
  std::vector<PolygonIndex> parts;
  for (const auto& p : polygons) parts.emplace_back(p);
  double r = std::max(minSpacing, std::sqrt(0.5 * area / static_cast<double>(out.wanted)));
  std::vector<geom::Pt> pts;
  for (;;) {
    Rng rng(seed);
    pts.clear();
    for (const auto& part : parts) {
      const auto more = poissonDisk(part, r, rng);
      pts.insert(pts.end(), more.begin(), more.end());
    }
    if (pts.size() >= out.wanted || r <= minSpacing) break;
    r = std::max(minSpacing, 0.9 * r);
  }
  out.radius = r;
  Rng pick(seed ^ 0xA5A5A5A5A5A5A5A5ull);
  const std::size_t n = std::min(out.wanted, pts.size());
  for (std::size_t i = 0; i < n; ++i) {  // a partial Fisher-Yates shuffle: the first n are a seeded random subset
    const std::size_t j = i + static_cast<std::size_t>(pick.uniform() * static_cast<double>(pts.size() - i));
    std::swap(pts[i], pts[j]);
  }
  pts.resize(n);
  out.points = std::move(pts);
  return out;
}

}  // namespace tg::veg
