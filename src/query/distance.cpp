// Ground distance: the draped straight path and the shortest path under a maximum slope
// (query/distance.hpp). Issue 13.
#include "query/distance.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <queue>

#include "core/diagnostics.hpp"

namespace tg::query {

namespace {

// One piece of a path: the parameters t0..t1 of the segment, the surface's heights at both ends
// (valid false over NoData) and the cell whose footprint holds it.
struct Piece {
  double t0, t1, z0, z1;
  bool valid;
  int col, row;
};

// Cuts the segment a -> b (map coordinates) at every centre row and column, every half-way line
// and every block diagonal; calls f(piece) in order. Pieces of zero length are skipped.
template <class F>
void walk(const TerrainSurface& s, double ax, double ay, double bx, double by, F&& f) {
  const GridGeometry& g = s.raster().grid;
  const double u0 = (ax - g.x0) / g.dx - 0.5, v0 = (ay - g.y0) / g.dy - 0.5;
  const double du = (bx - ax) / g.dx, dv = (by - ay) / g.dy;
  thread_local std::vector<double> cuts;  // reused: a search walks millions of short moves (f never walks again)
  cuts.assign({0.0, 1.0});
  const auto lines = [&](double p, double d) {  // t where p + t d crosses a multiple of 1/2
    if (d == 0) return;
    const double lo = std::min(p, p + d), hi = std::max(p, p + d);
    for (double k = std::ceil(2 * lo) / 2; k <= hi; k += 0.5) cuts.push_back((k - p) / d);
  };
  lines(u0, du);
  lines(v0, dv);
  std::sort(cuts.begin(), cuts.end());
  const auto cell = [&](double t, double& fu, double& fv, int& c, int& r) {
    const double u = u0 + t * du, v = v0 + t * dv;
    c = std::clamp(int(std::floor(u)), 0, g.width - 2);
    r = std::clamp(int(std::floor(v)), 0, g.height - 2);
    fu = u - c;
    fv = v - r;
  };
  const auto piece = [&](double t0, double t1) {
    if (!(t1 - t0 > 1e-12)) return;
    const double tm = 0.5 * (t0 + t1), um = u0 + tm * du, vm = v0 + tm * dv;
    double fu, fv;
    int c, r;
    cell(tm, fu, fv, c, r);
    const bool inside = um >= 0 && vm >= 0 && um <= g.width - 1 && vm <= g.height - 1;
    const auto p = inside ? s.plane(c, r, fu, fv) : std::nullopt;
    Piece out{t0, t1, 0, 0, bool(p), int(std::lround(um)), int(std::lround(vm))};
    if (p) {
      out.z0 = p->at(u0 + t0 * du - c, v0 + t0 * dv - r);
      out.z1 = p->at(u0 + t1 * du - c, v0 + t1 * dv - r);
    }
    f(out);
  };
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double t0 = cuts[i], t1 = cuts[i + 1];
    if (!(t1 - t0 > 1e-12)) continue;
    // within one block here: cut where the piece crosses its diagonals fu = fv and fu + fv = 1
    double fu, fv;
    int c, r;
    cell(0.5 * (t0 + t1), fu, fv, c, r);
    const double pu = u0 - c, pv = v0 - r;  // fu(t) = pu + t du, fv(t) = pv + t dv
    double inner[2];
    int n = 0;
    if (du != dv) inner[n++] = (pv - pu) / (du - dv);
    if (du != -dv) inner[n++] = (1 - pu - pv) / (du + dv);
    if (n == 2 && inner[1] < inner[0]) std::swap(inner[0], inner[1]);
    double at = t0;
    for (int k = 0; k < n; ++k)
      if (inner[k] > at && inner[k] < t1) {
        piece(at, inner[k]);
        at = inner[k];
      }
    piece(at, t1);
  }
}

std::string degrees(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g degrees", v);
  return buf;
}

void add(PathLengths& l, double h, double dz) {
  l.length += std::hypot(h, dz);
  l.horizontal += h;
  (dz > 0 ? l.climb : l.descent) += std::fabs(dz);
}

// A move a -> b allowed by the options: its lengths (and its pieces' ends appended to `out`).
std::optional<PathLengths> move(const TerrainSurface& s, double ax, double ay, double bx, double by, double maxRise,
                                std::span<const std::uint8_t> blocked, std::vector<Point3>* out) {
  const double length = std::hypot(bx - ax, by - ay);
  const int w = s.raster().grid.width;
  PathLengths l;
  bool ok = true;
  walk(s, ax, ay, bx, by, [&](const Piece& p) {
    if (!ok) return;
    const double h = (p.t1 - p.t0) * length, dz = p.z1 - p.z0;
    if (!p.valid || std::fabs(dz) > maxRise * h + 1e-9 ||
        (!blocked.empty() && blocked[std::size_t(p.row) * std::size_t(w) + std::size_t(p.col)] != 0)) {
      ok = false;
      return;
    }
    add(l, h, dz);
    if (out) out->push_back({ax + p.t1 * (bx - ax), ay + p.t1 * (by - ay), p.z1});
  });
  if (!ok) return std::nullopt;
  return l;
}

}  // namespace

Drape drape(const TerrainSurface& s, double ax, double ay, double bx, double by) {
  const double length = std::hypot(bx - ax, by - ay);
  Drape d;
  bool inGap = false;
  walk(s, ax, ay, bx, by, [&](const Piece& p) {
    const double h = (p.t1 - p.t0) * length;
    if (!p.valid) {
      d.gaps += inGap ? 0 : 1;
      d.gapLength += h;
      inGap = true;
      return;
    }
    inGap = false;
    add(d, h, p.z1 - p.z0);
    d.steepest = std::max(d.steepest, std::atan2(std::fabs(p.z1 - p.z0), h) * 180 / std::numbers::pi);
  });
  return d;
}

GroundPath shortestPath(const TerrainSurface& s, double ax, double ay, double bx, double by, const PathOptions& o) {
  if (!(o.maxSlopeDegrees > 0 && o.maxSlopeDegrees < 90))
    throw Error("the maximum slope " + degrees(o.maxSlopeDegrees) + " is not between 0 and 90", "e.g. 30");
  const ElevationRaster& raster = s.raster();
  const GridGeometry& g = raster.grid;
  if (!o.blocked.empty() && o.blocked.size() != g.cells())
    throw Error("the obstacle mask has " + std::to_string(o.blocked.size()) + " cells, the terrain " + std::to_string(g.cells()), "one flag per raster cell");
  const double maxRise = std::tan(o.maxSlopeDegrees * std::numbers::pi / 180);
  const double cell = std::min(std::fabs(g.dx), std::fabs(g.dy));
  const double margin = o.margin >= 0 ? o.margin : 0.25 * std::hypot(bx - ax, by - ay) + 16 * cell;
  // the box of centres, in columns and rows
  const auto colOf = [&](double x) { return (x - g.x0) / g.dx - 0.5; };
  const auto rowOf = [&](double y) { return (y - g.y0) / g.dy - 0.5; };
  const double mc = margin / std::fabs(g.dx), mr = margin / std::fabs(g.dy);
  const int c0 = std::max(0, int(std::floor(std::min(colOf(ax), colOf(bx)) - mc)));
  const int c1 = std::min(g.width - 1, int(std::ceil(std::max(colOf(ax), colOf(bx)) + mc)));
  const int r0 = std::max(0, int(std::floor(std::min(rowOf(ay), rowOf(by)) - mr)));
  const int r1 = std::min(g.height - 1, int(std::ceil(std::max(rowOf(ay), rowOf(by)) + mr)));
  const int bw = c1 - c0 + 1, bh = r1 - r0 + 1;
  GroundPath out;
  out.boxCells = std::size_t(bw) * std::size_t(bh);
  if (out.boxCells > o.maxCells)
    throw Error("the shortest path's search box holds " + std::to_string(out.boxCells) + " cells, more than the cap of " + std::to_string(o.maxCells),
                "bring the points closer (the box is their extent grown by a quarter of their distance)");
  if (!o.blocked.empty())
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const std::uint8_t f = o.blocked[std::size_t(r) * std::size_t(g.width) + std::size_t(c)];
        out.buildingCells += (f & 1) != 0;
        out.waterCells += (f & 2) != 0;
      }
  const auto ha = s.height(ax, ay), hb = s.height(bx, by);
  if (!ha || !hb) {
    out.why = std::string("the ") + (!ha ? "from" : "to") + " point is over NoData";
    return out;
  }
  // nodes: the box's centres, then the start and the target
  const std::size_t n = out.boxCells, start = n, target = n + 1;
  const double scale = raster.verticalUnit > 0 ? raster.verticalUnit : 1.0;
  const auto xy = [&](std::size_t i, double& x, double& y, double& z) {
    if (i == start) x = ax, y = ay, z = *ha;
    else if (i == target) x = bx, y = by, z = *hb;
    else {
      const int c = c0 + int(i % std::size_t(bw)), r = r0 + int(i / std::size_t(bw));
      x = g.cellX(c), y = g.cellY(r), z = double(raster.at(c, r)) * scale;
    }
  };
  // the centres of the block holding a point (the start's moves, the target's)
  const auto corners = [&](double x, double y, std::size_t ids[4]) {
    const int c = std::clamp(int(std::floor(colOf(x))), 0, g.width - 2), r = std::clamp(int(std::floor(rowOf(y))), 0, g.height - 2);
    for (int k = 0; k < 4; ++k) {
      const int cc = c + (k & 1), rr = r + (k >> 1);
      ids[k] = cc >= c0 && cc <= c1 && rr >= r0 && rr <= r1 ? std::size_t(rr - r0) * std::size_t(bw) + std::size_t(cc - c0) : target + 1;
    }
  };
  std::size_t startCorners[4], targetCorners[4];
  corners(ax, ay, startCorners);
  corners(bx, by, targetCorners);
  std::vector<double> cost(n + 2, std::numeric_limits<double>::infinity());
  std::vector<std::uint32_t> parent(n + 2, std::uint32_t(-1));
  std::vector<std::uint8_t> closed(n + 2, 0);
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  const auto heuristic = [&](std::size_t i) {
    double x, y, z;
    xy(i, x, y, z);
    return std::sqrt((x - bx) * (x - bx) + (y - by) * (y - by) + (z - *hb) * (z - *hb));
  };
  cost[start] = 0;
  open.push({heuristic(start), start});
  static constexpr int kMoves[16][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1},
                                        {2, 1}, {2, -1}, {-2, 1}, {-2, -1}, {1, 2}, {1, -2}, {-1, 2}, {-1, -2}};
  const auto relax = [&](std::size_t from, std::size_t to) {
    if (closed[to]) return;
    double x0, y0, z0, x1, y1, z1;
    xy(from, x0, y0, z0);
    xy(to, x1, y1, z1);
    const auto l = move(s, x0, y0, x1, y1, maxRise, o.blocked, nullptr);
    if (!l || cost[from] + l->length >= cost[to]) return;
    cost[to] = cost[from] + l->length;
    parent[to] = std::uint32_t(from);
    open.push({cost[to] + heuristic(to), to});
  };
  while (!open.empty()) {
    const std::size_t i = open.top().second;
    open.pop();
    if (closed[i]) continue;
    closed[i] = 1;
    ++out.searchedCells;
    if (i == target) break;
    if (i == start) {
      for (std::size_t k : startCorners)
        if (k < n) relax(i, k);
    } else {
      const int c = int(i % std::size_t(bw)), r = int(i / std::size_t(bw));
      for (const auto& m : kMoves) {
        const int cc = c + m[0], rr = r + m[1];
        if (cc < 0 || rr < 0 || cc >= bw || rr >= bh || std::isnan(raster.at(c0 + cc, r0 + rr))) continue;
        relax(i, std::size_t(rr) * std::size_t(bw) + std::size_t(cc));
      }
    }
    if (i == start || std::find(targetCorners, targetCorners + 4, i) != targetCorners + 4) relax(i, target);
  }
  if (!closed[target]) {
    const std::string obstacles = " and the obstacles (" + std::to_string(out.buildingCells) + " cells of buildings, " + std::to_string(out.waterCells) +
                                  " of water)";
    out.why = "no path within the maximum slope of " + degrees(o.maxSlopeDegrees) + " avoiding NoData" + (o.blocked.empty() ? "" : obstacles) +
              " in the search box (" + std::to_string(out.searchedCells) + " cells searched)";
    return out;
  }
  std::vector<std::size_t> nodes;
  for (std::size_t i = target; i != start; i = parent[i]) nodes.push_back(i);
  nodes.push_back(start);
  std::reverse(nodes.begin(), nodes.end());
  out.reachable = true;
  out.vertices.push_back({ax, ay, *ha});
  for (std::size_t k = 0; k + 1 < nodes.size(); ++k) {
    double x0, y0, z0, x1, y1, z1;
    xy(nodes[k], x0, y0, z0);
    xy(nodes[k + 1], x1, y1, z1);
    const PathLengths l = *move(s, x0, y0, x1, y1, maxRise, o.blocked, &out.vertices);
    out.length += l.length;
    out.horizontal += l.horizontal;
    out.climb += l.climb;
    out.descent += l.descent;
  }
  return out;
}

}  // namespace tg::query
