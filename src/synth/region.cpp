// Deterministic synthetic region: DEM, orthophoto, buildings, roads, LAS point cloud.
//
// Terrain: fractal gradient noise (Musgrave's fBm and ridged multifractal, in Ebert et al.,
// "Texturing & Modeling: A Procedural Approach", ch. 16) for hills and ridges, valleys carved
// along the zero lines of a low-frequency noise field, plains where a mask noise flattens the
// relief; then a flat lake (constant water level), a flat square town pad, and roads whose beds
// follow a smoothed profile of the terrain with 0.5 m ditches either side. All of it is a pure
// function of (options, x, y): regionHeight() is the DEM's analytic truth.
// Every random choice comes from splitmix64 / hashed noise (synth/noise.hpp): same options,
// same bytes.
#include "synth/region.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>

#include "core/diagnostics.hpp"
#include "data/features.hpp"
#include "data/point_cloud.hpp"
#include "data/raster.hpp"
#include "io/writers.hpp"
#include "synth/grid_index.hpp"
#include "synth/noise.hpp"

namespace tg {
namespace {
using namespace synth;

enum RoadClass { Track = 0, Residential = 1, Secondary = 2, Primary = 3 };
const char* className(int c) {
  static const char* names[] = {"track", "residential", "secondary", "primary"};
  return names[c];
}

struct Road {
  int cls = Track;
  std::string name;
  double width = 3;
  std::vector<std::array<double, 2>> pts;  // local metres
  std::vector<double> bed;                 // road bed height at each vertex
};

struct Building {
  std::vector<std::vector<std::array<double, 2>>> rings;  // [0] outer (CCW), then holes (CW)
  double height = 0;
  int levels = 1;
  std::int64_t id = 0;
  std::string name;
  double bx0 = 0, by0 = 0, bx1 = 0, by1 = 0;  // bbox
};

constexpr double kShoulder = 0.5, kDitch = 2.0, kDitchDepth = 0.5, kMaxBlend = 40.0;

bool pointInRing(const std::vector<std::array<double, 2>>& r, double x, double y) {
  bool in = false;
  for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
    if ((r[i][1] > y) != (r[j][1] > y) && x < (r[j][0] - r[i][0]) * (y - r[i][1]) / (r[j][1] - r[i][1]) + r[i][0])
      in = !in;
  }
  return in;
}

struct RoadHit {
  int road = -1;
  double dist = 1e300;
  double bed = 0;
};

class Region {
 public:
  explicit Region(const RegionOptions& o);
  [[nodiscard]] double natural(double u, double v) const;
  [[nodiscard]] double flats(double u, double v) const;  // natural + lake + pad
  [[nodiscard]] double height(double u, double v) const;  // + roads
  [[nodiscard]] bool inLake(double u, double v) const;
  [[nodiscard]] bool onPad(double u, double v) const {
    return std::max(std::fabs(u - tx_), std::fabs(v - ty_)) <= ts_;
  }
  // Nearest road whose surface (|d| <= width/2) contains the point; -1 when none.
  [[nodiscard]] int roadAt(double u, double v) const;
  [[nodiscard]] int buildingAt(double u, double v) const;

  RegionOptions opt;
  double W = 0, H = 0;  // extent actually covered by the DEM grid (metres)
  int cols = 0, rows = 0;
  std::vector<Road> roads;
  std::vector<Building> buildings;
  double lx_ = 0, ly_ = 0, lr_ = 0, water_ = 0;
  double tx_ = 0, ty_ = 0, ts_ = 0, pad_ = 0;

 private:
  [[nodiscard]] double lakeRadius(double du, double dv, double d) const;
  void nearestRoads(double u, double v, std::vector<RoadHit>& hits) const;
  void makeRoads();
  void makeBuildings();
  std::uint64_t seed_ = 0;
  std::vector<std::array<std::uint32_t, 2>> segs_;  // (road, first vertex)
  GridIndex segIndex_, bldIndex_;
};

Region::Region(const RegionOptions& o) : opt(o) {
  auto bad = [](const std::string& what, const std::string& hint) { throw Error("synthetic region: " + what, hint); };
  if (!(o.width > 0) || !(o.height > 0) || !std::isfinite(o.width) || !std::isfinite(o.height))
    bad("width and height must be positive", "give the region size in metres, e.g. 2000");
  if (!(o.resolution > 0) || !(o.orthoResolution > 0)) bad("resolutions must be positive", "e.g. 1 m and 0.5 m");
  if (o.width / o.resolution > 2.0e6 || o.height / o.resolution > 2.0e6) bad("the DEM would exceed 2,000,000 cells a side", "use a coarser resolution");
  if (o.ortho && (o.width / o.orthoResolution > 2.0e6 || o.height / o.orthoResolution > 2.0e6))
    bad("the orthophoto would exceed 2,000,000 pixels a side", "use a coarser orthoResolution");
  if (!(o.lasDensity >= 0)) bad("lasDensity must be >= 0", "points per square metre; 0 disables the LAS");
  cols = static_cast<int>(std::ceil(o.width / o.resolution - 1e-9));
  rows = static_cast<int>(std::ceil(o.height / o.resolution - 1e-9));
  W = cols * o.resolution;
  H = rows * o.resolution;
  seed_ = mix64(o.seed ^ 0x7468656174657267ull);  // "theaterg"
  SplitMix64 rng(seed_);
  const double m = std::min(W, H);
  // Lake (south-east) and town (west of centre), jittered by the seed.
  lx_ = W * (0.74 + rng.range(-0.03, 0.03));
  ly_ = H * (0.27 + rng.range(-0.03, 0.03));
  lr_ = std::min(0.085 * m, 1500.0);
  tx_ = W * (0.36 + rng.range(-0.03, 0.03));
  ty_ = H * (0.58 + rng.range(-0.03, 0.03));
  ts_ = std::clamp(0.11 * m, 15.0, 400.0);
  water_ = natural(lx_, ly_) - 3.0;
  pad_ = natural(tx_, ty_);
  makeRoads();
  makeBuildings();
}

double Region::natural(double u, double v) const {
  const double px = u + 7919.0 * static_cast<double>(seed_ & 0xFF), py = v + 6007.0 * static_cast<double>((seed_ >> 8) & 0xFF);
  double h = 190.0 + 70.0 * fbm(px / 1600.0, py / 1600.0, seed_ + 1, 5);
  const double mountains = smoothstep(-0.15, 0.45, gnoise(px / 3200.0 + 0.5, py / 3200.0 + 0.5, seed_ + 2));
  if (mountains > 0) h += 120.0 * mountains * ridged(px / 1100.0, py / 1100.0, seed_ + 3, 4);
  const double valley = std::fabs(gnoise(px / 2300.0 + 0.25, py / 2300.0 + 0.75, seed_ + 4));
  h -= 40.0 * (1.0 - smoothstep(0.0, 0.2, valley));
  h += 2.5 * fbm(px / 70.0, py / 70.0, seed_ + 5, 3);
  const double plains = smoothstep(0.05, 0.45, gnoise(px / 2700.0 + 0.6, py / 2700.0 + 0.1, seed_ + 6));
  const double plainLevel = 175.0;
  return plainLevel + (h - plainLevel) * (1.0 - 0.85 * plains);
}

double Region::lakeRadius(double du, double dv, double d) const {
  if (d <= 0) return lr_;
  return lr_ * (1.0 + 0.18 * gnoise(1.7 * du / d + 3.1, 1.7 * dv / d + 5.3, seed_ + 7));
}

bool Region::inLake(double u, double v) const {
  const double du = u - lx_, dv = v - ly_;
  const double d2 = du * du + dv * dv;
  const double rmax = lr_ * 1.26;
  if (d2 > rmax * rmax) return false;
  const double d = std::sqrt(d2);
  return d < lakeRadius(du, dv, d);
}

double Region::flats(double u, double v) const {
  const double nat = natural(u, v);
  // Lake: water surface inside, a 0.3 m bank, a smooth shore up to the terrain, and where the
  // terrain is lower than the water an embankment falling 10 % outwards (no cliff, no spill).
  const double du = u - lx_, dv = v - ly_;
  const double band = std::max(20.0, 0.6 * lr_);
  const double rmax = lr_ * 1.26;
  const double d2 = du * du + dv * dv;
  if (d2 < (rmax + band) * (rmax + band) || water_ + 0.3 - 0.1 * (std::sqrt(d2) - rmax - band) > nat) {
    const double d = std::sqrt(d2);
    const double r = lakeRadius(du, dv, d);
    if (d < r) return water_;
    const double dam = water_ + 0.3 - 0.1 * std::max(0.0, d - r - band);
    const double target = std::max(nat, dam);
    if (d < r + band) return lerp(water_ + 0.3 + 0.05 * (d - r), target, smoothstep(0.0, 1.0, (d - r) / band));
    if (dam > nat) return dam;
  }
  // Town pad: flat square, blended into the terrain around it.
  const double dp = std::max(std::fabs(u - tx_), std::fabs(v - ty_)) - ts_;
  if (dp <= 0) return pad_;
  const double bw = std::max(30.0, 0.4 * ts_);
  if (dp < bw) return lerp(pad_, nat, smoothstep(0.0, 1.0, dp / bw));
  return nat;
}

void Region::nearestRoads(double u, double v, std::vector<RoadHit>& hits) const {
  hits.clear();
  auto [b, e] = segIndex_.at(u, v);
  for (const std::uint32_t* it = b; it != e; ++it) {
    const auto [ri, i] = segs_[*it];
    const Road& r = roads[ri];
    const auto& p = r.pts[i];
    const auto& q = r.pts[i + 1];
    const double ex = q[0] - p[0], ey = q[1] - p[1];
    const double len2 = ex * ex + ey * ey;
    double t = len2 > 0 ? ((u - p[0]) * ex + (v - p[1]) * ey) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    const double cx = p[0] + t * ex - u, cy = p[1] + t * ey - v;
    const double d = std::sqrt(cx * cx + cy * cy);
    auto found = std::find_if(hits.begin(), hits.end(), [&](const RoadHit& h) { return h.road == static_cast<int>(ri); });
    const double bed = lerp(r.bed[i], r.bed[i + 1], t);
    if (found == hits.end()) hits.push_back({static_cast<int>(ri), d, bed});
    else if (d < found->dist) { found->dist = d; found->bed = bed; }
  }
  std::sort(hits.begin(), hits.end(), [&](const RoadHit& a, const RoadHit& c) {
    return roads[static_cast<std::size_t>(a.road)].cls != roads[static_cast<std::size_t>(c.road)].cls
               ? roads[static_cast<std::size_t>(a.road)].cls < roads[static_cast<std::size_t>(c.road)].cls
               : a.road < c.road;
  });
}

double Region::height(double u, double v) const {
  double h = flats(u, v);
  thread_local std::vector<RoadHit> hits;
  nearestRoads(u, v, hits);
  if (hits.empty()) return h;
  // Apply roads from the lowest class up: blend to the bed, ditch, flat shoulder and surface.
  for (const auto& hit : hits) {
    const double hw = roads[static_cast<std::size_t>(hit.road)].width / 2;
    const double d = hit.dist;
    if (d <= hw + kShoulder) {
      h = hit.bed;
    } else if (d <= hw + kShoulder + kDitch) {
      const double t = (d - hw - kShoulder) / kDitch;  // 0..1 across the ditch, deepest in the middle
      h = hit.bed - kDitchDepth * (1.0 - std::fabs(2.0 * t - 1.0));
    } else {
      const double bw = std::min(kMaxBlend, 6.0 + 1.5 * std::fabs(h - hit.bed));
      const double s = smoothstep(0.0, 1.0, (d - hw - kShoulder - kDitch) / bw);
      h = lerp(hit.bed, h, s);
    }
  }
  // A road surface wins over other roads' ditches (junctions stay flat).
  for (auto it = hits.rbegin(); it != hits.rend(); ++it)
    if (it->dist <= roads[static_cast<std::size_t>(it->road)].width / 2 + kShoulder) return it->bed;
  return h;
}

int Region::roadAt(double u, double v) const {
  thread_local std::vector<RoadHit> hits;
  nearestRoads(u, v, hits);
  for (auto it = hits.rbegin(); it != hits.rend(); ++it)
    if (it->dist <= roads[static_cast<std::size_t>(it->road)].width / 2) return it->road;
  return -1;
}

int Region::buildingAt(double u, double v) const {
  auto [b, e] = bldIndex_.at(u, v);
  for (const std::uint32_t* it = b; it != e; ++it) {
    const Building& bd = buildings[*it];
    if (u < bd.bx0 || u > bd.bx1 || v < bd.by0 || v > bd.by1) continue;
    if (!pointInRing(bd.rings[0], u, v)) continue;
    bool hole = false;
    for (std::size_t k = 1; k < bd.rings.size() && !hole; ++k) hole = pointInRing(bd.rings[k], u, v);
    if (!hole) return static_cast<int>(*it);
  }
  return -1;
}

void Region::makeRoads() {
  SplitMix64 rng(seed_ ^ 0x726F616473ull);
  const double step = 10.0;
  // A polyline through control points; the free (non-town) legs wiggle sideways with noise.
  auto path = [&](const std::vector<std::array<double, 2>>& ctrl, const std::vector<bool>& wiggle, double amp,
                  std::uint64_t s) {
    std::vector<std::array<double, 2>> pts;
    for (std::size_t k = 0; k + 1 < ctrl.size(); ++k) {
      const auto a = ctrl[k], b = ctrl[k + 1];
      const double dx = b[0] - a[0], dy = b[1] - a[1];
      const double len = std::sqrt(dx * dx + dy * dy);
      const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
      const double nx = len > 0 ? -dy / len : 0, ny = len > 0 ? dx / len : 0;
      for (int i = (k == 0 ? 0 : 1); i <= n; ++i) {
        const double t = static_cast<double>(i) / n;
        double off = 0;
        if (wiggle[k]) off = amp * 4.0 * t * (1.0 - t) * fbm(t * len / 400.0, static_cast<double>(k) * 7.7, s, 3);
        pts.push_back({a[0] + t * dx + off * nx, a[1] + t * dy + off * ny});
      }
    }
    return pts;
  };
  const double amp = std::min(0.05 * std::min(W, H), 150.0);
  const double gap = std::min(30.0, 0.2 * ts_);
  auto add = [&](int cls, std::string name, double width, std::vector<std::array<double, 2>> pts) {
    Road r;
    r.cls = cls;
    r.name = std::move(name);
    r.width = width;
    r.pts = std::move(pts);
    roads.push_back(std::move(r));
  };
  add(Primary, "D 306", 7.0,
      path({{0.0, ty_ + H * rng.range(-0.06, 0.06)}, {tx_ - ts_ - gap, ty_}, {tx_ + ts_ + gap, ty_},
            {W, ty_ + H * rng.range(-0.06, 0.06)}},
           {true, false, true}, amp, seed_ + 11));
  add(Secondary, "D 42", 6.0,
      path({{tx_ + W * rng.range(-0.06, 0.06), 0.0}, {tx_, ty_ - ts_ - gap}, {tx_, ty_ + ts_ + gap},
            {tx_ + W * rng.range(-0.06, 0.06), H}},
           {true, false, true}, amp, seed_ + 12));
  static const char* streets[] = {"Rue des Tilleuls", "Rue du Lavoir", "Rue de l'Eglise", "Rue des Vignes"};
  add(Residential, streets[0], 5.0, path({{tx_ - ts_, ty_ + ts_ / 2}, {tx_ + ts_, ty_ + ts_ / 2}}, {false}, 0, 0));
  add(Residential, streets[1], 5.0, path({{tx_ - ts_, ty_ - ts_ / 2}, {tx_ + ts_, ty_ - ts_ / 2}}, {false}, 0, 0));
  add(Residential, streets[2], 5.0, path({{tx_ - ts_ / 2, ty_ - ts_}, {tx_ - ts_ / 2, ty_ + ts_}}, {false}, 0, 0));
  add(Residential, streets[3], 5.0, path({{tx_ + ts_ / 2, ty_ - ts_}, {tx_ + ts_ / 2, ty_ + ts_}}, {false}, 0, 0));
  // Track from the east end of a street to the lake's north shore.
  const double shore = lr_ * 1.26 + std::max(20.0, 0.6 * lr_) * 0.5 + 5.0;
  add(Track, "Chemin du Lac", 3.0,
      path({{tx_ + ts_, ty_ - ts_ / 2}, {lx_, ly_ + shore}}, {true}, 0.5 * amp, seed_ + 13));

  // Bed profiles: terrain (with lake and pad) along the centreline, smoothed over +-80 m,
  // exactly the pad level on the pad and never below the lake bank.
  for (auto& r : roads) {
    const std::size_t n = r.pts.size();
    std::vector<double> raw(n);
    for (std::size_t i = 0; i < n; ++i) raw[i] = onPad(r.pts[i][0], r.pts[i][1]) ? pad_ : flats(r.pts[i][0], r.pts[i][1]);
    r.bed.resize(n);
    const std::ptrdiff_t k = 8;
    for (std::size_t i = 0; i < n; ++i) {
      double s = 0;
      int c = 0;
      for (std::ptrdiff_t j = -k; j <= k; ++j) {
        const auto q = static_cast<std::ptrdiff_t>(i) + j;
        if (q < 0 || q >= static_cast<std::ptrdiff_t>(n)) continue;
        s += raw[static_cast<std::size_t>(q)];
        ++c;
      }
      r.bed[i] = s / c;
      if (onPad(r.pts[i][0], r.pts[i][1])) r.bed[i] = pad_;
      r.bed[i] = std::max(r.bed[i], water_ + 0.5);
    }
  }
  // Segment index; boxes grown by the widest reach of a road's influence.
  std::vector<std::array<double, 4>> boxes;
  for (std::uint32_t ri = 0; ri < roads.size(); ++ri) {
    const Road& r = roads[ri];
    const double reach = r.width / 2 + kShoulder + kDitch + kMaxBlend + 1.0;
    for (std::uint32_t i = 0; i + 1 < r.pts.size(); ++i) {
      segs_.push_back({ri, i});
      boxes.push_back({std::min(r.pts[i][0], r.pts[i + 1][0]) - reach, std::min(r.pts[i][1], r.pts[i + 1][1]) - reach,
                       std::max(r.pts[i][0], r.pts[i + 1][0]) + reach, std::max(r.pts[i][1], r.pts[i + 1][1]) + reach});
    }
  }
  segIndex_.build(W, H, std::max(32.0, std::max(W, H) / 1024.0), boxes);
}

void Region::makeBuildings() {
  SplitMix64 rng(seed_ ^ 0x6275696C64ull);
  // Block edges: pad edges and the streets (at -ts, -ts/2, 0, ts/2, ts from the centre).
  const double lines[5] = {-ts_, -ts_ / 2, 0.0, ts_ / 2, ts_};
  auto setback = [&](int k) {  // k: index into lines; 0/4 = pad edge
    const double reach = kShoulder + kDitch + 2.0;
    if (k == 0 || k == 4) return 6.0;
    return (k == 2 ? 3.5 : 2.5) + reach;  // primary/secondary through the centre, streets elsewhere
  };
  std::int64_t id = 1;
  for (int by = 0; by < 4; ++by)
    for (int bx = 0; bx < 4; ++bx) {
      const double x0 = tx_ + lines[bx] + setback(bx), x1 = tx_ + lines[bx + 1] - setback(bx + 1);
      const double y0 = ty_ + lines[by] + setback(by), y1 = ty_ + lines[by + 1] - setback(by + 1);
      if (x1 - x0 < 10 || y1 - y0 < 10) continue;
      const double lot = rng.range(20.0, 30.0);
      const int nx = std::max(1, static_cast<int>((x1 - x0) / lot)), ny = std::max(1, static_cast<int>((y1 - y0) / lot));
      const double lw = (x1 - x0) / nx, lh = (y1 - y0) / ny;
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          if (rng.uniform() > 0.85) continue;
          const double mw = lw - 4.0, mh = lh - 4.0;  // 2 m margin inside the lot
          if (mw < 5 || mh < 5) continue;
          const double kind = rng.uniform();
          const bool courtyard = kind < 0.2 && mw >= 16 && mh >= 16;  // big lots: a block round a yard
          const double lo = courtyard ? std::max(0.8, 16.0 / std::min(mw, mh)) : 0.6;
          const double w = mw * rng.range(lo, 1.0), h = mh * rng.range(lo, 1.0);
          const double ax = x0 + i * lw + 2.0 + rng.range(0.0, mw - w), ay = y0 + j * lh + 2.0 + rng.range(0.0, mh - h);
          Building b;
          if (courtyard) {
            const double wall = std::max(5.0, 0.25 * std::min(w, h));
            b.rings.push_back({{ax, ay}, {ax + w, ay}, {ax + w, ay + h}, {ax, ay + h}});
            b.rings.push_back({{ax + wall, ay + wall}, {ax + wall, ay + h - wall}, {ax + w - wall, ay + h - wall},
                               {ax + w - wall, ay + wall}});  // hole, clockwise
          } else if (kind < 0.40 && w >= 9 && h >= 9) {  // L-shape: a corner notch removed
            const double cw = w * rng.range(0.35, 0.6), ch = h * rng.range(0.35, 0.6);
            b.rings.push_back({{ax, ay}, {ax + w, ay}, {ax + w, ay + h - ch}, {ax + w - cw, ay + h - ch},
                               {ax + w - cw, ay + h}, {ax, ay + h}});
          } else {
            b.rings.push_back({{ax, ay}, {ax + w, ay}, {ax + w, ay + h}, {ax, ay + h}});
          }
          const double r = rng.uniform();
          b.height = std::round((4.0 + 18.0 * r * r) * 10.0) / 10.0;
          b.levels = std::max(1, static_cast<int>(std::floor(b.height / 3.0)));
          b.id = id++;
          b.name = "Building " + std::to_string(b.id);
          b.bx0 = ax; b.by0 = ay; b.bx1 = ax + w; b.by1 = ay + h;
          buildings.push_back(std::move(b));
        }
    }
  std::vector<std::array<double, 4>> boxes;
  for (const auto& b : buildings) boxes.push_back({b.bx0, b.by0, b.bx1, b.by1});
  bldIndex_.build(W, H, 32.0 * std::max(1.0, std::max(W, H) / 32768.0), boxes);
}

// ------------------------------------------------------------------------------------------

std::shared_ptr<const Region> regionFor(const RegionOptions& o) {
  static std::mutex mu;
  static std::shared_ptr<const Region> last;
  static RegionOptions lastOpt;
  std::lock_guard<std::mutex> lock(mu);
  auto same = [&](const RegionOptions& a, const RegionOptions& b) {
    return a.width == b.width && a.height == b.height && a.resolution == b.resolution && a.x0 == b.x0 &&
           a.y0 == b.y0 && a.seed == b.seed && a.orthoResolution == b.orthoResolution && a.ortho == b.ortho &&
           a.lasDensity == b.lasDensity && a.vectors == b.vectors && a.crs == b.crs;
  };
  if (!last || !same(o, lastOpt)) {
    last = std::make_shared<const Region>(o);
    lastOpt = o;
  }
  return last;
}

// DEM rows [first, first + count) (the strip plus one halo row each side, clamped) with the
// low-frequency land-cover fields at the same cell centres, for bilinear sampling.
struct Strip {
  int first = 0, count = 0, cols = 0;
  double res = 1, H = 0;
  std::vector<float> z, forest, wu, wv;
  [[nodiscard]] double rowAt(int r) const { return H - (r + 0.5) * res; }
};

// Bilinear weights of one position along an axis of cell centres [lo, hi].
struct Axis {
  int i0 = 0, i1 = 0;
  double t = 0;
};
Axis axis(double f, int lo, int hi) {
  Axis a;
  f = std::clamp(f, static_cast<double>(lo), static_cast<double>(hi));
  a.i0 = std::min(static_cast<int>(std::floor(f)), std::max(lo, hi - 1));
  a.i1 = std::min(a.i0 + 1, hi);
  a.t = f - a.i0;
  return a;
}

struct Sample {
  double h = 0, gu = 0, gv = 0;
  const Strip* strip = nullptr;
  std::size_t k00 = 0, k01 = 0, k10 = 0, k11 = 0;
  double tc = 0, tr = 0;
  // Bilinear value of one of the strip's land-cover fields (computed only where needed).
  [[nodiscard]] double field(const std::vector<float>& f) const {
    return lerp(lerp(f[k00], f[k01], tc), lerp(f[k10], f[k11], tc), tr);
  }
};

Sample sample(const Strip& s, const Axis& ac, const Axis& ar) {
  const std::size_t cols = static_cast<std::size_t>(s.cols);
  const std::size_t k00 = static_cast<std::size_t>(ar.i0 - s.first) * cols + static_cast<std::size_t>(ac.i0);
  const std::size_t k01 = static_cast<std::size_t>(ar.i0 - s.first) * cols + static_cast<std::size_t>(ac.i1);
  const std::size_t k10 = static_cast<std::size_t>(ar.i1 - s.first) * cols + static_cast<std::size_t>(ac.i0);
  const std::size_t k11 = static_cast<std::size_t>(ar.i1 - s.first) * cols + static_cast<std::size_t>(ac.i1);
  Sample out;
  out.strip = &s;
  out.k00 = k00; out.k01 = k01; out.k10 = k10; out.k11 = k11;
  out.tc = ac.t; out.tr = ar.t;
  const double a = s.z[k00], b = s.z[k01], c = s.z[k10], d = s.z[k11];
  out.h = lerp(lerp(a, b, ac.t), lerp(c, d, ac.t), ar.t);
  out.gu = ac.i1 > ac.i0 ? lerp(b - a, d - c, ar.t) / s.res : 0.0;
  out.gv = ar.i1 > ar.i0 ? -lerp(c - a, d - b, ac.t) / s.res : 0.0;  // rows go south
  return out;
}

Sample sampleAt(const Strip& s, double u, double v) {
  return sample(s, axis(u / s.res - 0.5, 0, s.cols - 1), axis((s.H - v) / s.res - 0.5, s.first, s.first + s.count - 1));
}

// LAS class of the surface at a point: 6 roof, 11 road, 9 water, 2 ground.
int surfaceClass(const Region& R, double u, double v, int* building) {
  if (const int b = R.buildingAt(u, v); b >= 0) {
    if (building) *building = b;
    return 6;
  }
  if (R.roadAt(u, v) >= 0) return 11;
  if (R.inLake(u, v)) return 9;
  return 2;
}

struct Rgb { double r, g, b; };

Rgb landColour(const Region& R, double u, double v, const Sample& sm, std::uint64_t seed) {
  Rgb c{};
  const double jitter = hash01(static_cast<std::int64_t>(std::floor(u * 4.0)), static_cast<std::int64_t>(std::floor(v * 4.0)), seed) - 0.5;
  if (const int b = R.buildingAt(u, v); b >= 0) {
    static const Rgb roofs[4] = {{178, 88, 62}, {120, 116, 112}, {196, 190, 178}, {150, 70, 55}};
    c = roofs[hash2(R.buildings[static_cast<std::size_t>(b)].id, 0, seed) & 3];
  } else if (const int rd = R.roadAt(u, v); rd >= 0) {
    const int k = R.roads[static_cast<std::size_t>(rd)].cls;
    c = k == Track ? Rgb{158, 136, 104} : k == Primary ? Rgb{72, 72, 75} : Rgb{96, 96, 98};
  } else if (R.inLake(u, v)) {
    c = {38, 72, 104};
  } else if (R.onPad(u, v)) {
    const bool lawn = gnoise(u / 25.0, v / 25.0, seed + 31) > 0.1;
    c = lawn ? Rgb{104, 140, 76} : Rgb{168, 164, 150};
  } else {
    const double slope = std::sqrt(sm.gu * sm.gu + sm.gv * sm.gv);
    const double forest = sm.field(sm.strip->forest) + 0.25 * smoothstep(0.2, 0.6, slope);
    if (slope > 0.8) {
      c = {132, 126, 116};
    } else if (forest > 0.22) {
      c = {44, 74, 38};
      const double crown = gnoise(u / 4.0, v / 4.0, seed + 33);
      c.r += 14 * crown; c.g += 20 * crown; c.b += 10 * crown;
    } else {
      // Fields: a patchwork of 160 x 130 m parcels with edges warped by the noise fields.
      const auto fu = static_cast<std::int64_t>(std::floor((u + sm.field(sm.strip->wu)) / 160.0));
      const auto fv = static_cast<std::int64_t>(std::floor((v + sm.field(sm.strip->wv)) / 130.0));
      static const Rgb crops[5] = {{204, 184, 112}, {112, 152, 72}, {142, 112, 82}, {152, 172, 100}, {176, 168, 96}};
      c = crops[hash2(fu, fv, seed + 36) % 5];
    }
  }
  // Hill shading (light from the north-west, 45 degrees up) and a little grain.
  const double nx = -sm.gu, ny = -sm.gv, nz = 1.0;
  const double shade = (nx * -0.5 + ny * 0.5 + nz * 0.7071) / std::sqrt(nx * nx + ny * ny + nz * nz) / 0.7071;
  const double f = std::clamp(0.55 + 0.45 * shade, 0.4, 1.15);
  c.r = c.r * f + 10 * jitter; c.g = c.g * f + 10 * jitter; c.b = c.b * f + 8 * jitter;
  return c;
}

std::uint8_t byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::round(v), 0.0, 255.0)); }

// The buildings as polygon features (id, name, height, levels) at the region's origin.
FeatureSet buildingFeatures(const Region& R, const RegionOptions& o, const Crs& crs) {
  FeatureSet b;
  b.layer = "buildings";
  b.crs = crs;
  b.fields = {{Field::Type::Integer, "id"}, {Field::Type::String, "name"}, {Field::Type::Real, "height"},
              {Field::Type::Integer, "levels"}};
  for (const auto& bd : R.buildings) {
    Feature f;
    f.fid = bd.id;
    f.geometry.type = Geometry::Type::Polygon;
    Polygon pg;
    for (const auto& ring : bd.rings) {
      Ring rg;
      for (const auto& p : ring) rg.push_back({o.x0 + p[0], o.y0 + p[1]});
      pg.rings.push_back(std::move(rg));
    }
    f.geometry.polygons.push_back(std::move(pg));
    f.attributes = {bd.id, bd.name, bd.height, static_cast<std::int64_t>(bd.levels)};
    b.extent.expand(o.x0 + bd.bx0, o.y0 + bd.by0);
    b.extent.expand(o.x0 + bd.bx1, o.y0 + bd.by1);
    b.features.push_back(std::move(f));
  }
  return b;
}

// The road centrelines as line features (id, name, class, width) at the region's origin.
FeatureSet roadFeatures(const Region& R, const RegionOptions& o, const Crs& crs) {
  FeatureSet r;
  r.layer = "roads";
  r.crs = crs;
  r.fields = {{Field::Type::Integer, "id"}, {Field::Type::String, "name"}, {Field::Type::String, "class"},
              {Field::Type::Real, "width"}};
  std::int64_t id = 1;
  for (const auto& rd : R.roads) {
    Feature f;
    f.fid = id;
    f.geometry.type = Geometry::Type::Line;
    std::vector<Point3> line;
    for (const auto& p : rd.pts) {
      line.push_back({o.x0 + p[0], o.y0 + p[1]});
      r.extent.expand(o.x0 + p[0], o.y0 + p[1]);
    }
    f.geometry.lines.push_back(std::move(line));
    f.attributes = {id, rd.name, std::string(className(rd.cls)), rd.width};
    r.features.push_back(std::move(f));
    ++id;
  }
  return r;
}

// DEM rows [r0, r1) into `s` with a halo row each side (clamped), and the land-cover fields
// (seeded by `pix`) when `landCover`.
void fillStrip(const Region& R, const RegionOptions& o, int r0, int r1, bool landCover, std::uint64_t pix, Strip& s) {
  s.first = std::max(0, r0 - 1);
  const int last = std::min(R.rows - 1, r1);
  s.count = last - s.first + 1;
  const std::size_t cells = static_cast<std::size_t>(s.count) * static_cast<std::size_t>(s.cols);
  s.z.resize(cells);
  s.forest.resize(cells);
  s.wu.resize(cells);
  s.wv.resize(cells);
  for (int r = s.first; r <= last; ++r) {
    const double v = s.rowAt(r);
    const std::size_t base = static_cast<std::size_t>(r - s.first) * static_cast<std::size_t>(s.cols);
    for (int c = 0; c < s.cols; ++c) {
      const double u = (c + 0.5) * o.resolution;
      const std::size_t k = base + static_cast<std::size_t>(c);
      s.z[k] = static_cast<float>(R.height(u, v));
      if (landCover) {
        s.forest[k] = static_cast<float>(fbm(u / 500.0, v / 500.0, pix + 32, 2));
        s.wu[k] = static_cast<float>(30.0 * gnoise(u / 300.0, v / 300.0, pix + 34));
        s.wv[k] = static_cast<float>(30.0 * gnoise(u / 300.0 + 5.0, v / 300.0, pix + 35));
      }
    }
  }
}

// The orthophoto made strip by strip: `rgb` holds its rows [first, next) of the latest strip.
struct OrthoRows {
  GridGeometry grid;
  std::vector<Axis> cols;  // DEM column weights of each pixel column
  std::vector<std::uint8_t> rgb;
  int first = 0, next = 0;
};

// The orthophoto rows whose centres fall in strip `s` (down to vBottom; the last strip takes the rest).
void orthoRows(const Region& R, const RegionOptions& o, const Strip& s, bool lastStrip, double vBottom, std::uint64_t pix,
               OrthoRows& out) {
  const GridGeometry& og = out.grid;
  int k1 = lastStrip ? og.height : std::min(og.height, static_cast<int>(std::ceil((R.H - vBottom) / -og.dy - 0.5)));
  k1 = std::max(k1, out.next);
  out.first = out.next;
  out.rgb.resize(static_cast<std::size_t>(k1 - out.first) * static_cast<std::size_t>(og.width) * 3);
  for (int k = out.first; k < k1; ++k) {
    const double v = R.H + (k + 0.5) * og.dy;
    const Axis ar = axis((R.H - v) / o.resolution - 0.5, s.first, s.first + s.count - 1);
    std::uint8_t* px = out.rgb.data() + static_cast<std::size_t>(k - out.first) * static_cast<std::size_t>(og.width) * 3;
    for (int i = 0; i < og.width; ++i) {
      const double u = (i + 0.5) * og.dx;
      const Rgb c = landColour(R, u, v, sample(s, out.cols[static_cast<std::size_t>(i)], ar), pix);
      px[3 * i] = byte(c.r); px[3 * i + 1] = byte(c.g); px[3 * i + 2] = byte(c.b);
    }
  }
  out.next = k1;
}

// The LAS points of strip `s` (starting at DEM row r0, from vBottom to vTop): density lasDensity,
// class and height of the surface there, intensity by class, colour from the strip's orthophoto
// rows (`ortho`, may be null) or computed.
PointCloud lasPoints(const Region& R, const RegionOptions& o, const Strip& s, int r0, double vTop, double vBottom,
                     std::uint64_t pix, const OrthoRows* ortho) {
  SplitMix64 rng(mix64(o.seed ^ 0x6C6173ull) + static_cast<std::uint64_t>(r0));
  const double area = R.W * (vTop - vBottom);
  const auto n = static_cast<std::size_t>(std::llround(area * o.lasDensity));
  PointCloud pts;
  pts.x.reserve(n); pts.y.reserve(n); pts.z.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double u = rng.uniform() * R.W, v = vBottom + rng.uniform() * (vTop - vBottom);
    const Sample sm = sampleAt(s, u, v);
    int b = -1;
    const int cls = surfaceClass(R, u, v, &b);
    double z = sm.h + 0.03 * (rng.uniform() + rng.uniform() + rng.uniform() - 1.5);
    std::uint16_t inten = 140;
    if (cls == 6) {
      z = R.pad_ + R.buildings[static_cast<std::size_t>(b)].height + 0.02 * (rng.uniform() - 0.5);
      inten = 180;
    } else if (cls == 9) {
      z = R.water_ + 0.01 * (rng.uniform() - 0.5);
      inten = 20;
    } else if (cls == 11) {
      inten = 90;
    }
    inten = static_cast<std::uint16_t>(inten * 256 + rng.below(2048));
    // Colour: the orthophoto pixel under the point (this strip's rows), else computed.
    std::array<std::uint8_t, 3> rgb{};
    if (ortho && ortho->next > ortho->first) {
      const GridGeometry& og = ortho->grid;
      const int k = std::clamp(static_cast<int>(std::floor((R.H - v) / -og.dy)), ortho->first, ortho->next - 1);
      const int col = std::clamp(static_cast<int>(std::floor(u / og.dx)), 0, og.width - 1);
      const std::uint8_t* px = ortho->rgb.data() + (static_cast<std::size_t>(k - ortho->first) * static_cast<std::size_t>(og.width) + static_cast<std::size_t>(col)) * 3;
      rgb = {px[0], px[1], px[2]};
    } else {
      const Rgb c = landColour(R, u, v, sm, pix);
      rgb = {byte(c.r), byte(c.g), byte(c.b)};
    }
    pts.x.push_back(o.x0 + u);
    pts.y.push_back(o.y0 + v);
    pts.z.push_back(z);
    pts.classification.push_back(static_cast<std::uint8_t>(cls));
    pts.intensity.push_back(inten);
    pts.r.push_back(static_cast<std::uint16_t>(rgb[0] * 257));
    pts.g.push_back(static_cast<std::uint16_t>(rgb[1] * 257));
    pts.b.push_back(static_cast<std::uint16_t>(rgb[2] * 257));
  }
  return pts;
}

}  // namespace

double regionHeight(const RegionOptions& options, double x, double y) {
  return regionFor(options)->height(x - options.x0, y - options.y0);
}

RegionLayout regionLayout(const RegionOptions& options) {
  const auto R = regionFor(options);
  RegionLayout l;
  l.lakeX = options.x0 + R->lx_;
  l.lakeY = options.y0 + R->ly_;
  l.lakeMinRadius = R->lr_ * 0.74;
  l.lakeMaxRadius = R->lr_ * 1.26;
  l.waterLevel = R->water_;
  l.townX = options.x0 + R->tx_;
  l.townY = options.y0 + R->ty_;
  l.padHalfSize = R->ts_;
  l.padLevel = R->pad_;
  l.buildings = static_cast<int>(R->buildings.size());
  l.roads = static_cast<int>(R->roads.size());
  return l;
}

RegionFiles generateRegion(const RegionOptions& o, const std::filesystem::path& folder) {
  const auto Rp = regionFor(o);
  const Region& R = *Rp;
  const Crs crs = Crs::fromUser(o.crs);
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) throw Error("cannot create folder '" + folder.string() + "': " + ec.message());
  RegionFiles files;
  if (o.vectors) {
    files.buildings = folder / "buildings.gpkg";
    writeFeatures(buildingFeatures(R, o, crs), files.buildings);
    files.roads = folder / "roads.gpkg";
    writeFeatures(roadFeatures(R, o, crs), files.roads);
  }

  // Writers: the DEM, the orthophoto (same extent) and the LAS when asked for.
  GridGeometry dg;
  dg.width = R.cols;
  dg.height = R.rows;
  dg.x0 = o.x0;
  dg.y0 = o.y0 + R.H;
  dg.dx = o.resolution;
  dg.dy = -o.resolution;
  files.dem = folder / "dem.tif";
  auto dem = GeoTiffStreamWriter::elevation(dg, crs, files.dem);
  OrthoRows orows;
  GridGeometry& og = orows.grid;
  std::optional<GeoTiffStreamWriter> ortho;
  if (o.ortho) {
    og.width = std::max(1, static_cast<int>(std::lround(R.W / o.orthoResolution)));
    og.height = std::max(1, static_cast<int>(std::lround(R.H / o.orthoResolution)));
    og.x0 = dg.x0;
    og.y0 = dg.y0;
    og.dx = R.W / og.width;
    og.dy = -R.H / og.height;
    files.ortho = folder / "ortho.tif";
    ortho.emplace(GeoTiffStreamWriter::image(og, crs, 3, files.ortho));
    orows.cols.resize(static_cast<std::size_t>(og.width));
    for (int i = 0; i < og.width; ++i) orows.cols[static_cast<std::size_t>(i)] = axis(((i + 0.5) * og.dx) / o.resolution - 0.5, 0, R.cols - 1);
  }
  std::optional<LasStreamWriter> las;
  if (o.lasDensity > 0) {
    files.las = folder / "points.las";
    Extent e;
    e.expand(o.x0, o.y0);
    e.expand(o.x0 + R.W, o.y0 + R.H);
    las.emplace(files.las, crs, e);
  }

  // Strip by strip: DEM rows, then the orthophoto rows and LAS points over them.
  const std::uint64_t pix = mix64(o.seed ^ 0x6F7274686Full);
  const int stripRows = 256;
  Strip s;
  s.cols = R.cols;
  s.res = o.resolution;
  s.H = R.H;
  for (int r0 = 0; r0 < R.rows; r0 += stripRows) {
    const int r1 = std::min(R.rows, r0 + stripRows);
    fillStrip(R, o, r0, r1, ortho || las, pix, s);
    dem.writeRows(r0, r1 - r0, s.z.data() + static_cast<std::size_t>(r0 - s.first) * static_cast<std::size_t>(s.cols));
    const double vTop = R.H - r0 * o.resolution, vBottom = R.H - r1 * o.resolution;
    if (ortho) {
      orthoRows(R, o, s, r1 == R.rows, vBottom, pix, orows);
      ortho->writeRows(orows.first, orows.next - orows.first, orows.rgb.data());
    }
    if (las) las->append(lasPoints(R, o, s, r0, vTop, vBottom, pix, ortho ? &orows : nullptr));
  }
  dem.commit();
  if (ortho) ortho->commit();
  if (las) las->commit();
  return files;
}

}  // namespace tg
