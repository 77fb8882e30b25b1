// Water carved into a terrain raster (paper 1.2: surface and continuous elements; the river bed is
// carved the way conformTerrainToRoads cuts roads, thesis 5.2). See terrain/water.hpp.
#include "terrain/water.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <queue>
#include <string>
#include <unordered_map>

#include "core/diagnostics.hpp"

namespace tg {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using P2 = std::array<double, 2>;

bool insideRings(const std::vector<std::vector<P2>>& rings, double x, double y) {
  bool in = false;
  for (const auto& r : rings)
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
      if ((r[i][1] > y) != (r[j][1] > y) && x < (r[j][0] - r[i][0]) * (y - r[i][1]) / (r[j][1] - r[i][1]) + r[i][0]) in = !in;
  return in;
}

// Distance from (x, y) to the polyline and the arc length of the foot point.
struct Foot {
  double dist = kInf, s = 0;
};
Foot project(const std::vector<P2>& l, double x, double y) {
  Foot best;
  double s0 = 0;
  for (std::size_t k = 0; k + 1 < l.size(); ++k) {
    const double ax = l[k][0], ay = l[k][1], dx = l[k + 1][0] - ax, dy = l[k + 1][1] - ay;
    const double len2 = dx * dx + dy * dy, len = std::sqrt(len2);
    const double t = len2 > 0 ? std::clamp(((x - ax) * dx + (y - ay) * dy) / len2, 0.0, 1.0) : 0.0;
    const double d = std::hypot(x - (ax + t * dx), y - (ay + t * dy));
    if (d < best.dist) best = {d, s0 + t * len};
    s0 += len;
  }
  return best;
}

double lineLength(const std::vector<P2>& l) {
  double s = 0;
  for (std::size_t k = 0; k + 1 < l.size(); ++k) s += std::hypot(l[k + 1][0] - l[k][0], l[k + 1][1] - l[k][1]);
  return s;
}

// A river's level w(s): piecewise linear between bin centres, non-increasing.
struct Profile {
  double bin = 1.0;
  std::vector<double> g, w;  // per bin: lowest ground of its cells (inf: none), running minimum
  [[nodiscard]] double at(double s) const {
    if (w.empty()) return kNaN;
    const double u = s / bin - 0.5;
    if (u <= 0) return w.front();
    const auto k = static_cast<std::size_t>(u);
    if (k + 1 >= w.size()) return w.back();
    const double t = u - static_cast<double>(k);
    return w[k] + t * (w[k + 1] - w[k]);
  }
};

// The cells whose centres can be within `pad` metres of the box (all cells when the raster is not
// in the frame's CRS).
struct CellRange {
  int c0 = 0, c1 = -1, r0 = 0, r1 = -1;
};

class Carver {
 public:
  Carver(const ElevationRaster& raster, const LocalFrame& frame, const std::vector<double>& E, const std::vector<double>& N,
         const std::vector<WaterBody>& bodies, const std::vector<std::uint8_t>& blocked)
      : r_(raster), f_(frame), E_(E), N_(N), bodies_(bodies), blocked_(blocked), W_(raster.grid.width), H_(raster.grid.height) {
    const std::size_t n = raster.grid.cells();
    if (E.size() != n || N.size() != n || raster.z.size() != n || (!blocked.empty() && blocked.size() != n))
      throw Error("carveWater: the cell arrays do not match the raster (" + std::to_string(n) + " cells)");
    vu_ = raster.verticalUnit > 0 ? raster.verticalUnit : 1.0;
    zUp_ = frame.origin[2] * frame.vunit;
    sameCrs_ = raster.crs.empty() || frame.crs.empty() || raster.crs.equivalentTo(frame.crs);
    const double ex = W_ > 1 ? std::hypot(E[1] - E[0], N[1] - N[0]) : 1.0;
    const double ey = H_ > 1 ? std::hypot(E[std::size_t(W_)] - E[0], N[std::size_t(W_)] - N[0]) : ex;
    cell_ = std::max(1e-6, std::max(ex, ey));
    out_.raster = raster;
    out_.cellKind.assign(n, 0);
    out_.body.assign(n, -1);
    out_.level.assign(n, kNaN);
    s_.assign(n, 0.0);
    const std::size_t nb = bodies.size();
    out_.bodyLevel.assign(nb, kNaN);
    out_.bodyEndLevel.assign(nb, kNaN);
    out_.rise.assign(nb, kNaN);
    out_.waterCells.assign(nb, 0);
    profiles_.resize(nb);
  }

  WaterCarve run(const WaterOptions& o) {
    markAreas();
    markRivers();
    demote();
    shoreAndLevels();
    carve(o.fordDepth);
    if (o.bank > 0) bank(o.bank);
    return std::move(out_);
  }

 private:
  [[nodiscard]] double ground(std::size_t i) const { return std::isnan(r_.z[i]) ? kNaN : r_.z[i] * vu_ - zUp_; }
  [[nodiscard]] std::uint8_t cover(std::size_t i) const { return blocked_.empty() ? std::uint8_t{kFree} : blocked_[i]; }
  // NoData, or something lies on the cell (no bank blending there)
  [[nodiscard]] bool blockedAt(std::size_t i) const { return std::isnan(r_.z[i]) || cover(i) != kFree; }
  // Whether water of body b may lie on cell i (CellCover).
  [[nodiscard]] bool passable(std::size_t i, std::size_t b) const {
    const std::uint8_t c = cover(i);
    return !std::isnan(r_.z[i]) && (c == kFree || c == kBridge || c == kFord || (c == kRoad && bodies_[b].culvert));
  }

  [[nodiscard]] CellRange range(double e0, double n0, double e1, double n1) const {
    if (!sameCrs_ || r_.grid.dx == 0 || r_.grid.dy == 0) return {0, W_ - 1, 0, H_ - 1};
    const auto col = [&](double e) { return (e / f_.unit + f_.origin[0] - r_.grid.x0) / r_.grid.dx - 0.5; };
    const auto row = [&](double n) { return (n / f_.unit + f_.origin[1] - r_.grid.y0) / r_.grid.dy - 0.5; };
    const double ca = col(e0), cb = col(e1), ra = row(n0), rb = row(n1);
    CellRange c;
    c.c0 = std::max(0, static_cast<int>(std::floor(std::min(ca, cb))) - 2);
    c.c1 = std::min(W_ - 1, static_cast<int>(std::ceil(std::max(ca, cb))) + 2);
    c.r0 = std::max(0, static_cast<int>(std::floor(std::min(ra, rb))) - 2);
    c.r1 = std::min(H_ - 1, static_cast<int>(std::ceil(std::max(ra, rb))) + 2);
    return c;
  }

  template <class F> void forEachNeighbour(std::size_t i, F&& fn) const {
    const int r = static_cast<int>(i / std::size_t(W_)), c = static_cast<int>(i % std::size_t(W_));
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if ((dr == 0 && dc == 0) || r + dr < 0 || r + dr >= H_ || c + dc < 0 || c + dc >= W_) continue;
        fn(std::size_t(r + dr) * std::size_t(W_) + std::size_t(c + dc));
      }
  }

  void markAreas() {
    for (std::size_t b = 0; b < bodies_.size(); ++b) {
      const WaterBody& wb = bodies_[b];
      if (wb.kind != WaterBody::Kind::Area || wb.rings.empty()) continue;
      double e0 = kInf, n0 = kInf, e1 = -kInf, n1 = -kInf;
      for (const auto& ring : wb.rings)
        for (const auto& p : ring) e0 = std::min(e0, p[0]), e1 = std::max(e1, p[0]), n0 = std::min(n0, p[1]), n1 = std::max(n1, p[1]);
      const CellRange cr = range(e0, n0, e1, n1);
      for (int r = cr.r0; r <= cr.r1; ++r)
        for (int c = cr.c0; c <= cr.c1; ++c) {
          const std::size_t i = std::size_t(r) * std::size_t(W_) + std::size_t(c);
          if (out_.cellKind[i] || !passable(i, b) || E_[i] < e0 || E_[i] > e1 || N_[i] < n0 || N_[i] > n1) continue;
          if (!insideRings(wb.rings, E_[i], N_[i])) continue;
          out_.cellKind[i] = 1;
          out_.body[i] = static_cast<std::int32_t>(b);
        }
    }
  }

  void markRivers() {
    std::vector<std::size_t> order;
    for (std::size_t b = 0; b < bodies_.size(); ++b)
      if (bodies_[b].kind == WaterBody::Kind::River && bodies_[b].line.size() >= 2) order.push_back(b);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return bodies_[a].halfWidth > bodies_[b].halfWidth; });
    for (std::size_t b : order) {
      const WaterBody& wb = bodies_[b];
      const double reach = std::max(wb.halfWidth, 0.75 * cell_);
      double e0 = kInf, n0 = kInf, e1 = -kInf, n1 = -kInf;
      for (const auto& p : wb.line) e0 = std::min(e0, p[0]), e1 = std::max(e1, p[0]), n0 = std::min(n0, p[1]), n1 = std::max(n1, p[1]);
      e0 -= reach, n0 -= reach, e1 += reach, n1 += reach;
      Profile& pf = profiles_[b];
      pf.bin = cell_;
      const double len = lineLength(wb.line);
      pf.g.assign(static_cast<std::size_t>(len / pf.bin) + 1, kInf);
      const CellRange cr = range(e0, n0, e1, n1);
      for (int r = cr.r0; r <= cr.r1; ++r)
        for (int c = cr.c0; c <= cr.c1; ++c) {
          const std::size_t i = std::size_t(r) * std::size_t(W_) + std::size_t(c);
          if (out_.cellKind[i] || !passable(i, b) || E_[i] < e0 || E_[i] > e1 || N_[i] < n0 || N_[i] > n1) continue;
          const Foot ft = project(wb.line, E_[i], N_[i]);
          if (ft.dist > reach) continue;
          out_.cellKind[i] = 1;
          out_.body[i] = static_cast<std::int32_t>(b);
          s_[i] = ft.s;
          const std::size_t k = std::min(pf.g.size() - 1, static_cast<std::size_t>(ft.s / pf.bin));
          pf.g[k] = std::min(pf.g[k], ground(i));
        }
      // the running minimum from the start; bins before the first cell take its level
      pf.w.assign(pf.g.size(), kInf);
      double m = kInf;
      for (std::size_t k = 0; k < pf.g.size(); ++k) pf.w[k] = m = std::min(m, pf.g[k]);
      const auto first = std::find_if(pf.w.begin(), pf.w.end(), [](double v) { return std::isfinite(v); });
      if (first == pf.w.end()) {
        pf.w.clear();
        continue;
      }
      std::fill(pf.w.begin(), first, *first);
      out_.bodyLevel[b] = pf.w.front();
      out_.bodyEndLevel[b] = pf.w.back();
      // the ground's rise along the line: the last tenth's mean lowest ground minus the first tenth's
      const std::size_t tenth = std::max<std::size_t>(1, pf.g.size() / 10);
      double a = 0, na = 0, z = 0, nz = 0;
      for (std::size_t k = 0; k < pf.g.size(); ++k) {
        if (!std::isfinite(pf.g[k])) continue;
        if (k < tenth) a += pf.g[k], ++na;
        if (k + tenth >= pf.g.size()) z += pf.g[k], ++nz;
      }
      if (na > 0 && nz > 0) out_.rise[b] = z / nz - a / na;
    }
  }

  // Water cells on the raster's border or next to a cell their water may not enter become shore.
  void demote() {
    for (std::size_t i = 0; i < out_.cellKind.size(); ++i) {
      if (out_.cellKind[i] != 1) continue;
      const int r = static_cast<int>(i / std::size_t(W_)), c = static_cast<int>(i % std::size_t(W_));
      bool edge = r == 0 || c == 0 || r == H_ - 1 || c == W_ - 1;
      const auto b = std::size_t(out_.body[i]);
      if (!edge) forEachNeighbour(i, [&](std::size_t j) { edge = edge || !passable(j, b); });
      if (edge) demoted_.push_back(i);
    }
    for (std::size_t i : demoted_) out_.cellKind[i] = 2;
  }

  // The level body b gives cell i (i is W or S of b).
  [[nodiscard]] double levelOf(std::size_t b, std::size_t i, bool own) const {
    const WaterBody& wb = bodies_[b];
    if (wb.kind == WaterBody::Kind::Area) return out_.bodyLevel[b];
    return profiles_[b].at(own ? s_[i] : project(wb.line, E_[i], N_[i]).s);
  }

  void shoreAndLevels() {
    const std::size_t n = out_.cellKind.size();
    // the shore: demoted cells and the free neighbours of water cells, with the bodies they border
    std::vector<std::size_t> shore = demoted_;
    std::vector<std::uint8_t> isShore(n, 0);
    for (std::size_t i : demoted_) isShore[i] = 1;
    for (std::size_t i = 0; i < n; ++i)
      if (out_.cellKind[i] == 1)
        forEachNeighbour(i, [&](std::size_t j) {
          if (out_.cellKind[j] == 0 && passable(j, std::size_t(out_.body[i])) && !isShore[j]) isShore[j] = 1, shore.push_back(j);
        });
    std::vector<std::vector<std::int32_t>> borders(shore.size());
    std::vector<double> areaMin(bodies_.size(), kInf), areaWaterMin(bodies_.size(), kInf);
    for (std::size_t k = 0; k < shore.size(); ++k) {
      const std::size_t i = shore[k];
      auto& bs = borders[k];
      if (out_.body[i] >= 0) bs.push_back(out_.body[i]);
      forEachNeighbour(i, [&](std::size_t j) {
        if (out_.cellKind[j] == 1 && std::find(bs.begin(), bs.end(), out_.body[j]) == bs.end()) bs.push_back(out_.body[j]);
      });
      for (std::int32_t b : bs) areaMin[std::size_t(b)] = std::min(areaMin[std::size_t(b)], ground(i));
    }
    for (std::size_t i = 0; i < n; ++i)
      if (out_.body[i] >= 0) areaWaterMin[std::size_t(out_.body[i])] = std::min(areaWaterMin[std::size_t(out_.body[i])], ground(i));
    for (std::size_t b = 0; b < bodies_.size(); ++b) {
      if (bodies_[b].kind != WaterBody::Kind::Area) continue;
      if (bodies_[b].level) out_.bodyLevel[b] = *bodies_[b].level;
      else if (std::isfinite(areaMin[b])) out_.bodyLevel[b] = areaMin[b];
      else if (std::isfinite(areaWaterMin[b])) out_.bodyLevel[b] = areaWaterMin[b];
      out_.bodyEndLevel[b] = out_.bodyLevel[b];
    }
    for (std::size_t i = 0; i < n; ++i)
      if (out_.cellKind[i] == 1) {
        const auto b = std::size_t(out_.body[i]);
        out_.level[i] = levelOf(b, i, true);
        ++out_.waterCells[b];
      }
    for (std::size_t k = 0; k < shore.size(); ++k) {
      const std::size_t i = shore[k];
      double best = kInf;
      std::int32_t who = -1;
      for (std::int32_t b : borders[k]) {
        const double l = levelOf(std::size_t(b), i, b == out_.body[i] && out_.cellKind[i] == 2);
        if (std::isfinite(l) && l < best) best = l, who = b;
      }
      if (who < 0) {  // no level (a river without cells): not shore
        out_.cellKind[i] = 0;
        out_.body[i] = -1;
        continue;
      }
      out_.cellKind[i] = 2;
      out_.body[i] = who;
      out_.level[i] = best;
      ++out_.shoreCells;
    }
  }

  [[nodiscard]] float toRaster(double local) const {
    const double want = (local + zUp_) / vu_;
    float f = static_cast<float>(want);
    while (static_cast<double>(f) > want) f = std::nextafter(f, -INFINITY);
    return f;
  }

  void carve(double fordDepth) {
    for (std::size_t i = 0; i < out_.cellKind.size(); ++i) {
      if (out_.cellKind[i] && cover(i) == kFord) {  // the ford road, flooded
        out_.raster.z[i] = toRaster(out_.level[i] - fordDepth);
        ++out_.fordCells;
      } else if (out_.cellKind[i] == 1) {
        const double bed = out_.level[i] - bodies_[std::size_t(out_.body[i])].depth;
        out_.raster.z[i] = std::min(r_.z[i], toRaster(bed));
        if (cover(i) != kFree) ++out_.underRoadCells;
      } else if (out_.cellKind[i] == 2) {
        out_.raster.z[i] = toRaster(out_.level[i]);
      }
    }
  }

  // Ground above the water level within `width` metres of the shore blends down to it.
  void bank(double width) {
    struct Item {
      double d;
      std::size_t cell, seed;
      bool operator<(const Item& o) const { return d > o.d; }
    };
    const std::size_t n = out_.cellKind.size();
    std::vector<double> dist(n, kInf);
    std::vector<std::size_t> seedOf(n, n);
    std::priority_queue<Item> q;
    for (std::size_t i = 0; i < n; ++i)
      if (out_.cellKind[i] == 2) dist[i] = 0, seedOf[i] = i, q.push({0, i, i});
    while (!q.empty()) {
      const Item it = q.top();
      q.pop();
      if (it.d > dist[it.cell]) continue;
      forEachNeighbour(it.cell, [&](std::size_t j) {
        if (out_.cellKind[j] != 0 || blockedAt(j)) return;
        const double d = std::hypot(E_[j] - E_[it.seed], N_[j] - N_[it.seed]);
        if (d <= width && d < dist[j]) dist[j] = d, seedOf[j] = it.seed, q.push({d, j, it.seed});
      });
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (out_.cellKind[i] != 0 || seedOf[i] >= n) continue;
      const double lv = out_.level[seedOf[i]], g = ground(i);
      if (!(g > lv)) continue;
      const double t = std::clamp(dist[i] / width, 0.0, 1.0), sm = t * t * (3 - 2 * t);
      out_.raster.z[i] = std::max(toRaster(lv), static_cast<float>((lv + (g - lv) * sm + zUp_) / vu_));
      ++out_.bankCells;
    }
  }

  const ElevationRaster& r_;
  const LocalFrame& f_;
  const std::vector<double>& E_;
  const std::vector<double>& N_;
  const std::vector<WaterBody>& bodies_;
  const std::vector<std::uint8_t>& blocked_;
  int W_, H_;
  double vu_ = 1, zUp_ = 0, cell_ = 1;
  bool sameCrs_ = true;
  WaterCarve out_;
  std::vector<double> s_;  // per river W cell: arc length of its projection on its centreline
  std::vector<Profile> profiles_;
  std::vector<std::size_t> demoted_;
};

}  // namespace

void cellCentresLocal(const ElevationRaster& raster, const LocalFrame& frame, std::vector<double>& E, std::vector<double>& N) {
  const int W = raster.grid.width, H = raster.grid.height;
  E.assign(raster.grid.cells(), 0.0);
  N.assign(raster.grid.cells(), 0.0);
  std::optional<Transformer> tr;
  if (!raster.crs.empty() && !frame.crs.empty() && !raster.crs.equivalentTo(frame.crs)) tr.emplace(raster.crs, frame.crs);
  std::vector<double> xs(static_cast<std::size_t>(std::max(W, 0))), ys(xs.size());
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      xs[std::size_t(c)] = raster.grid.cellX(c);
      ys[std::size_t(c)] = raster.grid.cellY(r);
    }
    if (tr) tr->transform(xs.data(), ys.data(), nullptr, xs.size());
    for (int c = 0; c < W; ++c) {
      const auto l = frame.toLocal(xs[std::size_t(c)], ys[std::size_t(c)], 0.0);
      E[std::size_t(r) * std::size_t(W) + std::size_t(c)] = l[0];
      N[std::size_t(r) * std::size_t(W) + std::size_t(c)] = l[1];
    }
  }
}

WaterCarve carveWater(const ElevationRaster& raster, const LocalFrame& frame, const std::vector<double>& E,
                      const std::vector<double>& N, const std::vector<WaterBody>& bodies,
                      const std::vector<std::uint8_t>& blocked, const WaterOptions& options) {
  Carver c(raster, frame, E, N, bodies, blocked);
  return c.run(options);
}

Mesh waterSurface(const Mesh& terrain, const WaterCarve& carve, const std::vector<double>& E, const std::vector<double>& N,
                  const std::vector<WaterBody>& bodies) {
  Mesh out;
  out.name = "water";
  out.role = MeshRole::Water;
  const auto key = [](long long a, long long b) { return (static_cast<unsigned long long>(a) << 32) ^ static_cast<unsigned long long>(b & 0xffffffffLL); };
  std::unordered_map<unsigned long long, std::size_t> cellAt;
  for (std::size_t i = 0; i < carve.cellKind.size(); ++i)
    if (carve.cellKind[i]) cellAt.emplace(key(std::llround(E[i] * 100), std::llround(N[i] * 100)), i);
  const std::size_t nv = terrain.vertexCount();
  std::vector<std::int64_t> cellOf(nv, -1);
  for (std::size_t v = 0; v < nv; ++v) {
    const double e = terrain.positions[3 * v], n = terrain.positions[3 * v + 1];
    const long long ke = std::llround(e * 100), kn = std::llround(n * 100);
    for (long long de = -1; de <= 1 && cellOf[v] < 0; ++de)
      for (long long dn = -1; dn <= 1 && cellOf[v] < 0; ++dn) {
        const auto it = cellAt.find(key(ke + de, kn + dn));
        if (it != cellAt.end() && std::hypot(E[it->second] - e, N[it->second] - n) < 0.01) cellOf[v] = static_cast<std::int64_t>(it->second);
      }
  }
  std::vector<std::int64_t> vertexOf(nv, -1);
  const auto vertex = [&](std::uint32_t v) {
    if (vertexOf[v] < 0) {
      const auto i = static_cast<std::size_t>(cellOf[v]);
      vertexOf[v] = static_cast<std::int64_t>(out.vertexCount());
      out.positions.insert(out.positions.end(), {terrain.positions[3 * v], terrain.positions[3 * v + 1], static_cast<float>(carve.level[i])});
      out.normals.insert(out.normals.end(), {0.f, 0.f, 1.f});
      out.featureIds.push_back(bodies[static_cast<std::size_t>(carve.body[i])].row);
    }
    return static_cast<std::uint32_t>(vertexOf[v]);
  };
  for (std::size_t t = 0; t + 2 < terrain.indices.size(); t += 3) {
    const std::uint32_t a = terrain.indices[t], b = terrain.indices[t + 1], c = terrain.indices[t + 2];
    if (cellOf[a] < 0 || cellOf[b] < 0 || cellOf[c] < 0) continue;
    const auto kind = [&](std::uint32_t v) { return carve.cellKind[static_cast<std::size_t>(cellOf[v])]; };
    if (kind(a) != 1 && kind(b) != 1 && kind(c) != 1) continue;
    out.indices.insert(out.indices.end(), {vertex(a), vertex(b), vertex(c)});
  }
  return out;
}

}  // namespace tg
