// The pieces of tiled outputs (tiles/tile_parts.hpp).
#include "tiles/tile_parts.hpp"

#include "data/instances.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <unordered_map>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "terrain/heightfield.hpp"

namespace tg::tiling {
namespace fs = std::filesystem;

LocalFrame areaFrame(const HeightSampler& dem) {
  const Crs& crs = dem.crs();
  if (crs.empty()) throw Error("the elevation raster has no CRS, so its tiles cannot be placed", "declare \"crs\" on the source");
  if (!crs.isProjected() && !crs.isGeographic())
    throw Error("tiled outputs need a projected or geographic CRS, the elevation raster is in " + crs.name(),
                "acquire it in a projected CRS (\"crs\": \"EPSG:...\" on the Populate block), e.g. its UTM zone");
  LocalFrame f;
  const Extent e = dem.grid().extent();
  if (crs.isGeographic()) {
    // as the GLTF output does (terrain/terrain_mesh.cpp): the UTM zone of the centre, every sample projected to it
    f.crs = utmCrsFor(e.cx(), e.cy());
    f.extent = Transformer(crs, f.crs).transformExtent(e);
    f.origin = {std::round(f.extent.cx()), std::round(f.extent.cy()), 0.0};
    f.unit = 1.0;
    f.vunit = dem.verticalUnit();
    return f;
  }
  f.crs = crs;
  f.origin = {std::round(e.cx()), std::round(e.cy()), 0.0};
  f.unit = crs.linearUnitToMetre();
  if (!std::isfinite(f.unit) || f.unit <= 0) f.unit = 1.0;
  f.vunit = dem.verticalUnit();
  f.extent = e;
  return f;
}

double cellMetres(const HeightSampler& dem, const LocalFrame& frame) {
  const GridGeometry& g = dem.grid();
  if (!dem.crs().isGeographic()) return std::fabs(g.dx) * frame.unit;
  return std::fabs(g.dy) * kMetresPerDegree;  // north-south: east-west cells are cos(latitude) narrower
}

Extent inFrame(const Crs& gridCrs, const Extent& e, const LocalFrame& frame) {
  return gridCrs.isGeographic() ? Transformer(gridCrs, frame.crs).transformExtent(e) : e;
}

GridGeometry sampleGrid(const GridGeometry& g, const Window& w) {
  GridGeometry r;
  r.width = w.nx;
  r.height = w.ny;
  r.dx = g.dx * w.stride;
  r.dy = g.dy * w.stride;
  r.x0 = g.x0 + (w.col0 + 0.5 - 0.5 * w.stride) * g.dx;
  r.y0 = g.y0 + (w.row0 + 0.5 - 0.5 * w.stride) * g.dy;
  return r;
}

namespace {

// The projection of a geographic DEM's samples to the frame's UTM zone: one operation for the
// area (Transformer::best over the whole grid), one per thread, so that a sample shared by two
// tiles gets the same floats in both.
const Transformer& sampleProjection(const Crs& gridCrs, const GridGeometry& full, const LocalFrame& f) {
  thread_local std::string key;
  thread_local std::unique_ptr<Transformer> t;
  const Extent e = full.extent();
  std::string k = gridCrs.wkt() + "|" + f.crs.wkt() + "|" + e.str();
  if (!t || k != key) {
    t = std::make_unique<Transformer>(Transformer::best(gridCrs, f.crs, false, e));
    key = std::move(k);
  }
  return *t;
}

// `geographic`: the whole grid of a geographic DEM, whose samples are placed for meshing only
// (meshWindow then projects them): degrees scaled to about metres, the same scale for every tile.
GridPlacement placementOf(const GridGeometry& g, const LocalFrame& f, const GridGeometry* geographic) {
  GridPlacement p;
  if (geographic) {
    const double lat = geographic->extent().cy() * std::numbers::pi / 180.0;
    const double kx = kMetresPerDegree * std::cos(lat), ky = kMetresPerDegree;
    p.e0 = 0.5 * g.dx * kx;
    p.de = g.dx * kx;
    p.n0 = 0.5 * g.dy * ky;
    p.dn = g.dy * ky;
    p.zScale = f.vunit;
    p.zOffset = -f.origin[2] * f.vunit;
    return p;
  }
  p.e0 = (g.x0 + 0.5 * g.dx - f.origin[0]) * f.unit;
  p.de = g.dx * f.unit;
  p.n0 = (g.y0 + 0.5 * g.dy - f.origin[1]) * f.unit;
  p.dn = g.dy * f.unit;
  p.zScale = f.vunit;
  p.zOffset = -f.origin[2] * f.vunit;
  return p;
}

}  // namespace

std::function<long long(double x, double y)> keyInGrid(const HeightSampler& dem, const LocalFrame& frame,
                                                       std::function<long long(double x, double y)> key) {
  if (!dem.crs().isGeographic()) return key;
  auto toGrid = std::make_shared<Transformer>(frame.crs, dem.crs());
  return [toGrid, key = std::move(key)](double x, double y) {
    double gx = x, gy = y;
    if (!toGrid->transform(&gx, &gy, nullptr, 1)) return -1ll;
    return key(gx, gy);
  };
}

std::shared_ptr<const Model> overlayInFrame(const Model* overlay, const LocalFrame& frame) {
  if (!overlay) return nullptr;
  const LocalFrame& from = overlay->frame;
  if (from.crs.empty())
    throw Error("the buildings and roads of the model have no CRS, so they cannot be placed in the tiles",
                "declare \"crs\" on the sources they come from");
  const bool same = from.crs.equivalentTo(frame.crs);
  if (same && from.origin == frame.origin && from.unit == frame.unit && from.vunit == frame.vunit)
    return std::shared_ptr<const Model>(overlay, [](const Model*) {});  // not owned
  auto out = std::make_shared<Model>(*overlay);
  std::unique_ptr<Transformer> t;
  if (!same) t = std::make_unique<Transformer>(from.crs, frame.crs);
  std::size_t failed = 0;
  for (Mesh& m : out->meshes) {
    if (m.role == MeshRole::Terrain) continue;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      auto p = from.toMap(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
      if (t && !t->transform(&p[0], &p[1], nullptr, 1)) {
        ++failed;
        continue;
      }
      const auto q = frame.toLocal(p[0], p[1], p[2]);
      for (int c = 0; c < 3; ++c) m.positions[3 * v + std::size_t(c)] = static_cast<float>(q[std::size_t(c)]);
    }
  }
  for (auto& set : out->instances) {  // instanced trees: their positions as the vertices
    auto moved = std::make_shared<InstanceSet>(*set);
    for (Instance& in : moved->instances) {
      auto p = from.toMap(in.position[0], in.position[1], in.position[2]);
      if (t && !t->transform(&p[0], &p[1], nullptr, 1)) {
        ++failed;
        continue;
      }
      in.position = frame.toLocal(p[0], p[1], p[2]);
    }
    set = std::move(moved);
  }
  if (failed)
    throw Error(std::to_string(failed) + " vertices of the buildings and roads cannot be taken from " + from.crs.name() + " to the tiles' " +
                    frame.crs.name(),
                "acquire the features and the DEM in one CRS");
  out->frame = frame;
  return out;
}

bool anyValid(const std::vector<float>& z) {
  return std::any_of(z.begin(), z.end(), [](float v) { return !std::isnan(v); });
}

TerrainPiece meshWindow(const ElevationRaster& r, const Window& w, const GridGeometry& full, const LocalFrame& frame, double maxError,
                        double skirtDepth, unsigned keepSides) {
  TerrainPiece out;
  const bool geographic = r.crs.isGeographic();
  const GridPlacement pl = placementOf(r.grid, frame, geographic ? &full : nullptr);
  const Transformer* project = geographic ? &sampleProjection(r.crs, full, frame) : nullptr;
  AdaptiveStats stats;
  if (maxError > 0) {
    AdaptiveOptions ao;
    ao.maxError = maxError;
    ao.threads = 1;
    ao.blockSize = 0;  // 256-cell blocks from the window's corner: windows start on multiples of 256 or share their rows/columns
    ao.keepSides = keepSides;
    out.terrain = triangulateAdaptive(r, pl, ao, &stats);
    out.measured = stats.measuredMaxError;
  } else {
    out.terrain = triangulateGrid(r, pl);
  }
  out.terrain.role = MeshRole::Terrain;
  out.terrain.name = "terrain";
  Mesh& m = out.terrain;
  const std::size_t nv = m.vertexCount();
  std::vector<int> gi(nv), gj(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    const int i = static_cast<int>(std::lround((m.positions[3 * v] - pl.e0) / pl.de));
    const int j = static_cast<int>(std::lround((m.positions[3 * v + 1] - pl.n0) / pl.dn));
    gi[v] = i;
    gj[v] = j;
    const long long gc = w.col0 + static_cast<long long>(i) * w.stride, gr = w.row0 + static_cast<long long>(j) * w.stride;
    double x = full.x0 + (static_cast<double>(gc) + 0.5) * full.dx, y = full.y0 + (static_cast<double>(gr) + 0.5) * full.dy;
    if (project) project->transform(&x, &y, nullptr, 1);
    m.positions[3 * v] = static_cast<float>((x - frame.origin[0]) * frame.unit);
    m.positions[3 * v + 1] = static_cast<float>((y - frame.origin[1]) * frame.unit);
    m.positions[3 * v + 2] = static_cast<float>((static_cast<double>(r.at(i, j)) - frame.origin[2]) * frame.vunit);
  }
  // boundary edges (used by one triangle) lying on a side of the window
  std::unordered_map<std::uint64_t, int> edges;
  const auto key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b); };
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) ++edges[key(m.indices[t + std::size_t(k)], m.indices[t + std::size_t((k + 1) % 3)])];
  const auto side = [&](std::uint32_t a, std::uint32_t b) {
    return (gi[a] == 0 && gi[b] == 0) || (gi[a] == w.nx - 1 && gi[b] == w.nx - 1) || (gj[a] == 0 && gj[b] == 0) ||
           (gj[a] == w.ny - 1 && gj[b] == w.ny - 1);
  };
  Mesh& s = out.skirt;
  s.name = "skirt";
  s.role = MeshRole::Other;
  std::unordered_map<std::uint32_t, std::uint32_t> top, bottom;
  const auto vertex = [&](std::uint32_t v, bool low) {
    auto& map = low ? bottom : top;
    auto it = map.find(v);
    if (it != map.end()) return it->second;
    const auto id = static_cast<std::uint32_t>(s.vertexCount());
    s.positions.push_back(m.positions[3 * v]);
    s.positions.push_back(m.positions[3 * v + 1]);
    s.positions.push_back(low ? static_cast<float>(double(m.positions[3 * v + 2]) - skirtDepth) : m.positions[3 * v + 2]);
    map.emplace(v, id);
    return id;
  };
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = m.indices[t + std::size_t(k)], b = m.indices[t + std::size_t((k + 1) % 3)];
      if (edges[key(a, b)] != 1 || !side(a, b)) continue;
      // a -> b runs counter-clockwise around the tile (interior on its left): the wall faces out
      const std::uint32_t ta = vertex(a, false), tb = vertex(b, false), ba = vertex(a, true), bb = vertex(b, true);
      s.indices.insert(s.indices.end(), {ba, bb, tb, ba, tb, ta});
    }
  return out;
}

OverlayParts distribute(const Model& overlay, const std::function<long long(double x, double y)>& keyOf, double maxWhole,
                        const std::function<bool(const Mesh&)>& take) {
  OverlayParts parts;
  for (std::size_t mi = 0; mi < overlay.meshes.size(); ++mi) {
    const Mesh& m = overlay.meshes[mi];
    if (m.role == MeshRole::Terrain || m.indices.empty() || (take && !take(m))) continue;
    std::vector<long long> featureKey;
    const bool byFeature = !m.featureIds.empty() && m.featureIds.size() == m.vertexCount();
    if (byFeature) {
      std::uint32_t nf = 0;
      for (auto f : m.featureIds) nf = std::max(nf, f + 1);
      constexpr double inf = std::numeric_limits<double>::infinity();
      std::vector<double> sx(nf, 0), sy(nf, 0), n(nf, 0), lox(nf, inf), loy(nf, inf), hix(nf, -inf), hiy(nf, -inf);
      for (std::size_t v = 0; v < m.vertexCount(); ++v) {
        const std::uint32_t f = m.featureIds[v];
        const double x = m.positions[3 * v], y = m.positions[3 * v + 1];
        sx[f] += x, sy[f] += y, n[f] += 1;
        lox[f] = std::min(lox[f], x), loy[f] = std::min(loy[f], y), hix[f] = std::max(hix[f], x), hiy[f] = std::max(hiy[f], y);
      }
      featureKey.assign(nf, kByTriangle);
      for (std::uint32_t f = 0; f < nf; ++f)
        if (n[f] > 0 && std::max(hix[f] - lox[f], hiy[f] - loy[f]) <= maxWhole) {
          const auto p = overlay.frame.toMap(sx[f] / n[f], sy[f] / n[f], 0);
          featureKey[f] = keyOf(p[0], p[1]);
        }
    }
    std::map<long long, std::size_t> where;  // key -> index in parts[key]
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      long long k = kByTriangle;
      if (byFeature) k = featureKey[m.featureIds[m.indices[t]]];
      if (k == kByTriangle) {
        double cx = 0, cy = 0;
        for (int c = 0; c < 3; ++c) {
          cx += m.positions[3 * m.indices[t + std::size_t(c)]] / 3.0;
          cy += m.positions[3 * m.indices[t + std::size_t(c)] + 1] / 3.0;
        }
        const auto p = overlay.frame.toMap(cx, cy, 0);
        k = keyOf(p[0], p[1]);
      }
      if (k < 0) continue;
      auto& list = parts[k];
      auto it = where.find(k);
      if (it == where.end()) {
        list.push_back(OverlayPart{mi, {}});
        it = where.emplace(k, list.size() - 1).first;
      }
      list[it->second].tris.push_back(static_cast<std::uint32_t>(t / 3));
    }
  }
  return parts;
}

bool isLevelledFeatureMesh(const Mesh& m) {
  return m.role == MeshRole::Buildings && !m.indices.empty() && !m.featureIds.empty() && m.featureIds.size() == m.vertexCount();
}

bool isLevelledRoadMesh(const Mesh& m) {
  return m.role == MeshRole::Roads && !m.indices.empty() && !m.featureIds.empty() && m.featureIds.size() == m.vertexCount();
}

namespace {

// The width of every road of a road mesh, metres: its "width_m" property (the roads operation's),
// else 2 x area / perimeter of its triangles (x, y) (a strip of length L and width w: 2Lw / (2L +
// 2w), about w; less when the strip is not one welded surface).
std::vector<double> roadWidths(const Mesh& m) {
  std::uint32_t nf = 0;
  for (auto f : m.featureIds) nf = std::max(nf, f + 1);
  std::vector<double> area(nf, 0.0), perimeter(nf, 0.0);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;  // undirected edge -> uses
  const auto xy = [&m](std::uint32_t v, int k) { return double(m.positions[3 * std::size_t(v) + std::size_t(k)]); };
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const std::uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    area[m.featureIds[a]] += 0.5 * std::fabs((xy(b, 0) - xy(a, 0)) * (xy(c, 1) - xy(a, 1)) - (xy(c, 0) - xy(a, 0)) * (xy(b, 1) - xy(a, 1)));
    for (auto [p, q] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) ++edges[{std::min(p, q), std::max(p, q)}];
  }
  for (const auto& [e, uses] : edges)
    if (uses == 1) perimeter[m.featureIds[e.first]] += std::hypot(xy(e.second, 0) - xy(e.first, 0), xy(e.second, 1) - xy(e.first, 1));
  std::vector<double> w(nf, 0.0);
  for (std::size_t f = 0; f < nf; ++f) w[f] = perimeter[f] > 0 ? 2.0 * area[f] / perimeter[f] : 0.0;
  // the roads operation's own width (its "width_m" property) when the mesh carries it
  if (m.table) {
    std::size_t col = m.table->fields.size();
    for (std::size_t c = 0; c < m.table->fields.size(); ++c)
      if (m.table->fields[c].name == "width_m") col = c;
    for (std::size_t f = 0; f < nf && f < m.table->rows.size() && col < m.table->fields.size(); ++f)
      if (col < m.table->rows[f].size())
        if (const auto* v = std::get_if<double>(&m.table->rows[f][col]); v && *v > 0) w[f] = *v;
  }
  return w;
}

// The box of every feature of a mesh (local metres of the mesh's model).
struct FeatureBoxes {
  std::vector<double> lo, hi;  // x, y, z triplets per feature
  std::vector<double> cx, cy;  // centroid of the feature's vertices
  std::vector<double> n;

  explicit FeatureBoxes(const Mesh& m) {
    std::uint32_t nf = 0;
    for (auto f : m.featureIds) nf = std::max(nf, f + 1);
    constexpr double inf = std::numeric_limits<double>::infinity();
    lo.assign(3 * std::size_t(nf), inf);
    hi.assign(3 * std::size_t(nf), -inf);
    cx.assign(nf, 0);
    cy.assign(nf, 0);
    n.assign(nf, 0);
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const std::size_t f = m.featureIds[v];
      for (std::size_t k = 0; k < 3; ++k) {
        lo[3 * f + k] = std::min(lo[3 * f + k], double(m.positions[3 * v + k]));
        hi[3 * f + k] = std::max(hi[3 * f + k], double(m.positions[3 * v + k]));
      }
      cx[f] += m.positions[3 * v];
      cy[f] += m.positions[3 * v + 1];
      n[f] += 1;
    }
  }
  [[nodiscard]] std::size_t size() const { return n.size(); }
  [[nodiscard]] double sizeOf(std::size_t f) const {
    return std::max({hi[3 * f] - lo[3 * f], hi[3 * f + 1] - lo[3 * f + 1], hi[3 * f + 2] - lo[3 * f + 2]});
  }
  // How far above feature f's lowest vertex its base may lie in an ENU frame (origin 0, 0): a base
  // flat in the map drops by d^2 / 2R at a distance d from the origin, so across the feature's box
  // by up to (dmax^2 - dmin^2) / 2R (R = 6300 km, below the ellipsoid's smallest radius of
  // curvature); plus 1 mm. 2 mm for a 28 m building 450 m away, 0.4 m for a 100 m one 25 km away.
  [[nodiscard]] double baseSlack(std::size_t f) const {
    double near2 = 0, far2 = 0;
    for (std::size_t k = 0; k < 2; ++k) {
      const double a = lo[3 * f + k], b = hi[3 * f + k];
      const double nearest = a > 0 ? a : b < 0 ? b : 0.0;
      near2 += nearest * nearest;
      far2 += std::max(a * a, b * b);
    }
    return 1e-3 + (far2 - near2) / (2 * 6.3e6);
  }
};

}  // namespace

namespace {

// The shallowest level (0..D) whose tile side is at most kFeatureTileRatio times `size` metres.
int featureLevel(double size, int D, const std::function<double(int level)>& sideOf) {
  int l = 0;
  while (l < D && sideOf(l) > kFeatureTileRatio * size) ++l;
  return l;
}

// Triangles of one overlay mesh added to the parts of the levels' tiles, one part per tile.
class LevelParts {
 public:
  LevelParts(LevelledFeatures& out, std::size_t mesh, int D) : out_(out), mesh_(mesh), where_(std::size_t(D) + 1) {}
  void add(int level, long long key, std::size_t triangle) {
    auto& list = out_.parts[std::size_t(level)][key];
    auto it = where_[std::size_t(level)].find(key);
    if (it == where_[std::size_t(level)].end()) {
      list.push_back(OverlayPart{mesh_, {}});
      it = where_[std::size_t(level)].emplace(key, list.size() - 1).first;
    }
    list[it->second].tris.push_back(static_cast<std::uint32_t>(triangle));
  }

 private:
  LevelledFeatures& out_;
  std::size_t mesh_;
  std::vector<std::map<long long, std::size_t>> where_;  // per level: tile key -> index in parts[level][key]
};

// The roads of a road mesh over the levels: each triangle to the tile holding its centroid at
// every level from its road's own down; the tiles above that omit it.
void distributeRoads(const Model& overlay, std::size_t mi, int D, const std::function<long long(int level, double x, double y)>& keyOf,
                     const std::function<double(int level)>& sideOf, LevelledFeatures& out) {
  const Mesh& m = overlay.meshes[mi];
  const std::vector<double> width = roadWidths(m);
  std::vector<int> level(width.size(), D);
  for (std::size_t f = 0; f < width.size(); ++f) level[f] = featureLevel(width[f], D, sideOf);
  LevelParts parts(out, mi, D);
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const std::size_t f = m.featureIds[m.indices[t]];
    double cx = 0, cy = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      cx += m.positions[3 * std::size_t(m.indices[t + k])] / 3.0;
      cy += m.positions[3 * std::size_t(m.indices[t + k]) + 1] / 3.0;
    }
    const auto p = overlay.frame.toMap(cx, cy, 0);
    for (int k = 0; k <= D; ++k) {
      const long long key = keyOf(k, p[0], p[1]);
      if (key < 0) continue;
      if (k < level[f]) {
        double& o = out.omitted[std::size_t(k)][key];
        o = std::max(o, width[f]);
        continue;
      }
      parts.add(k, key, t / 3);
    }
  }
}

}  // namespace

LevelledFeatures distributeByLevel(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf,
                                   const std::function<double(int level)>& sideOf) {
  LevelledFeatures out;
  out.parts.resize(std::size_t(D) + 1);
  out.omitted.resize(std::size_t(D) + 1);
  for (std::size_t mi = 0; mi < overlay.meshes.size(); ++mi) {
    const Mesh& m = overlay.meshes[mi];
    if (isLevelledRoadMesh(m)) distributeRoads(overlay, mi, D, keyOf, sideOf, out);
    if (!isLevelledFeatureMesh(m)) continue;
    const FeatureBoxes boxes(m);
    // per feature: its level and its tile key at every level (< 0: off the area)
    std::vector<int> level(boxes.size(), D + 1);
    std::vector<long long> keys(boxes.size() * (std::size_t(D) + 1), -1);
    for (std::size_t f = 0; f < boxes.size(); ++f) {
      if (boxes.n[f] <= 0) continue;
      const double size = boxes.sizeOf(f);
      const int l = featureLevel(size, D, sideOf);
      level[f] = l;
      const auto p = overlay.frame.toMap(boxes.cx[f] / boxes.n[f], boxes.cy[f] / boxes.n[f], 0);
      for (int k = 0; k <= D; ++k) {
        const long long key = keyOf(k, p[0], p[1]);
        keys[f * (std::size_t(D) + 1) + std::size_t(k)] = key;
        if (k < l && key >= 0) {
          double& o = out.omitted[std::size_t(k)][key];
          o = std::max(o, size);
        }
      }
    }
    // every triangle to its feature's tile at each level from the feature's own down
    LevelParts parts(out, mi, D);
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      const std::size_t f = m.featureIds[m.indices[t]];
      for (int k = level[f]; k <= D; ++k) {
        const long long key = keys[f * (std::size_t(D) + 1) + std::size_t(k)];
        if (key < 0) continue;
        parts.add(k, key, t / 3);
      }
    }
  }
  return out;
}

TerrainHeights::TerrainHeights(const Mesh& terrain) : m_(terrain) {
  const std::size_t nt = terrain.triangleCount();
  if (nt == 0) return;
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()}, hi[2] = {-lo[0], -lo[1]};
  for (std::size_t v = 0; v < terrain.vertexCount(); ++v)
    for (std::size_t k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], double(terrain.positions[3 * v + k]));
      hi[k] = std::max(hi[k], double(terrain.positions[3 * v + k]));
    }
  x0_ = lo[0];
  y0_ = lo[1];
  cell_ = std::max(std::sqrt((hi[0] - lo[0]) * (hi[1] - lo[1]) / double(nt)) * 2.0, 1e-3);
  nx_ = std::max(1, static_cast<int>(std::ceil((hi[0] - lo[0]) / cell_)) + 1);
  ny_ = std::max(1, static_cast<int>(std::ceil((hi[1] - lo[1]) / cell_)) + 1);
  buckets_.resize(std::size_t(nx_) * std::size_t(ny_));
  for (std::size_t t = 0; t < nt; ++t) {
    double tlo[2] = {1e300, 1e300}, thi[2] = {-1e300, -1e300};
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t v = terrain.indices[3 * t + c];
      for (std::size_t k = 0; k < 2; ++k) {
        tlo[k] = std::min(tlo[k], double(terrain.positions[3 * v + k]));
        thi[k] = std::max(thi[k], double(terrain.positions[3 * v + k]));
      }
    }
    const int i0 = static_cast<int>((tlo[0] - x0_) / cell_), i1 = static_cast<int>((thi[0] - x0_) / cell_);
    const int j0 = static_cast<int>((tlo[1] - y0_) / cell_), j1 = static_cast<int>((thi[1] - y0_) / cell_);
    for (int j = std::max(j0, 0); j <= std::min(j1, ny_ - 1); ++j)
      for (int i = std::max(i0, 0); i <= std::min(i1, nx_ - 1); ++i)
        buckets_[std::size_t(j) * std::size_t(nx_) + std::size_t(i)].push_back(static_cast<std::uint32_t>(t));
  }
}

double TerrainHeights::at(double x, double y) const {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (buckets_.empty()) return nan;
  const int i = static_cast<int>(std::floor((x - x0_) / cell_)), j = static_cast<int>(std::floor((y - y0_) / cell_));
  if (i < 0 || j < 0 || i >= nx_ || j >= ny_) return nan;
  for (const std::uint32_t t : buckets_[std::size_t(j) * std::size_t(nx_) + std::size_t(i)]) {
    const float* a = &m_.positions[3 * std::size_t(m_.indices[3 * std::size_t(t)])];
    const float* b = &m_.positions[3 * std::size_t(m_.indices[3 * std::size_t(t) + 1])];
    const float* c = &m_.positions[3 * std::size_t(m_.indices[3 * std::size_t(t) + 2])];
    const double det = (double(b[1]) - c[1]) * (double(a[0]) - c[0]) + (double(c[0]) - b[0]) * (double(a[1]) - c[1]);
    if (det == 0) continue;
    const double wa = ((double(b[1]) - c[1]) * (x - c[0]) + (double(c[0]) - b[0]) * (y - c[1])) / det;
    const double wb = ((double(c[1]) - a[1]) * (x - c[0]) + (double(a[0]) - c[0]) * (y - c[1])) / det;
    const double wc = 1 - wa - wb;
    constexpr double eps = -1e-9;
    if (wa >= eps && wb >= eps && wc >= eps) return wa * a[2] + wb * b[2] + wc * c[2];
  }
  return nan;
}

double TerrainHeights::maxAbove(const float* a, const float* b, const float* c) const {
  double worst = -std::numeric_limits<double>::infinity();
  if (buckets_.empty()) return worst;
  const double det = (double(b[1]) - c[1]) * (double(a[0]) - c[0]) + (double(c[0]) - b[0]) * (double(a[1]) - c[1]);
  if (std::fabs(det) < 1e-12) return worst;  // vertical: no plane over the ground
  // the road plane at (x, y), and whether (x, y) lies in the triangle
  const auto plane = [&](double x, double y, bool& inside) {
    const double wa = ((double(b[1]) - c[1]) * (x - c[0]) + (double(c[0]) - b[0]) * (y - c[1])) / det;
    const double wb = ((double(c[1]) - a[1]) * (x - c[0]) + (double(a[0]) - c[0]) * (y - c[1])) / det;
    const double wc = 1 - wa - wb;
    inside = wa >= -1e-9 && wb >= -1e-9 && wc >= -1e-9;
    return wa * a[2] + wb * b[2] + wc * c[2];
  };
  const double x0 = std::min({a[0], b[0], c[0]}), x1 = std::max({a[0], b[0], c[0]});
  const double y0 = std::min({a[1], b[1], c[1]}), y1 = std::max({a[1], b[1], c[1]});
  const int i0 = std::max(0, static_cast<int>(std::floor((x0 - x0_) / cell_))), i1 = std::min(nx_ - 1, static_cast<int>(std::floor((x1 - x0_) / cell_)));
  const int j0 = std::max(0, static_cast<int>(std::floor((y0 - y0_) / cell_))), j1 = std::min(ny_ - 1, static_cast<int>(std::floor((y1 - y0_) / cell_)));
  const float* road[3] = {a, b, c};
  std::vector<std::uint32_t> seen;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      for (const std::uint32_t t : buckets_[std::size_t(j) * std::size_t(nx_) + std::size_t(i)]) {
        if (std::find(seen.begin(), seen.end(), t) != seen.end()) continue;
        seen.push_back(t);
        const float* p[3];
        for (int k = 0; k < 3; ++k) p[k] = &m_.positions[3 * std::size_t(m_.indices[3 * std::size_t(t) + std::size_t(k)])];
        for (int k = 0; k < 3; ++k) {
          bool inside = false;
          const double z = plane(p[k][0], p[k][1], inside);
          if (inside) worst = std::max(worst, double(p[k][2]) - z);
        }
        // terrain edge p[k] p[k+1] against road edge road[e] road[e+1]
        for (int k = 0; k < 3; ++k)
          for (int e = 0; e < 3; ++e) {
            const float *s0 = p[k], *s1 = p[(k + 1) % 3], *r0 = road[e], *r1 = road[(e + 1) % 3];
            const double dx = double(s1[0]) - s0[0], dy = double(s1[1]) - s0[1], ex = double(r1[0]) - r0[0], ey = double(r1[1]) - r0[1];
            const double den = dx * ey - dy * ex;
            if (std::fabs(den) < 1e-12) continue;
            const double qx = double(r0[0]) - s0[0], qy = double(r0[1]) - s0[1];
            const double u = (qx * ey - qy * ex) / den, v = (qx * dy - qy * dx) / den;
            if (u < 0 || u > 1 || v < 0 || v > 1) continue;
            const double terrainZ = s0[2] + u * (double(s1[2]) - s0[2]), roadZ = r0[2] + v * (double(r1[2]) - r0[2]);
            worst = std::max(worst, terrainZ - roadZ);
          }
      }
  return worst;
}

std::size_t groundFeatures(std::vector<Mesh>& meshes, const GroundAt& ground, double foundation) {
  std::size_t lowered = 0;
  for (Mesh& m : meshes) {
    if (!isLevelledFeatureMesh(m)) continue;
    const FeatureBoxes boxes(m);
    std::vector<double> drop(boxes.size(), 0.0);
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const std::size_t f = m.featureIds[v];
      const double z = m.positions[3 * v + 2];
      if (z > boxes.lo[3 * f + 2] + boxes.baseSlack(f)) continue;  // not on the base
      const double g = ground(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
      if (std::isfinite(g)) drop[f] = std::max(drop[f], z - (g - foundation));
    }
    for (std::size_t f = 0; f < boxes.size(); ++f) lowered += drop[f] > 0 ? 1 : 0;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const std::size_t f = m.featureIds[v];
      if (drop[f] > 0 && m.positions[3 * v + 2] <= boxes.lo[3 * f + 2] + boxes.baseSlack(f))
        m.positions[3 * v + 2] = static_cast<float>(double(m.positions[3 * v + 2]) - drop[f]);
    }
  }
  return lowered;
}

std::size_t liftRoads(std::vector<Mesh>& meshes, const GroundAt& ground, double clearance, const TerrainHeights* own) {
  std::size_t lifted = 0;
  for (Mesh& m : meshes) {
    if (!isLevelledRoadMesh(m)) continue;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const double g = ground(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
      if (std::isfinite(g) && double(m.positions[3 * v + 2]) < g + clearance) {
        m.positions[3 * v + 2] = static_cast<float>(g + clearance);
        ++lifted;
      }
    }
    if (!own) continue;
    // a triangle raised as a whole (its three vertices) by what the terrain lacks under it;
    // raising a vertex only raises the triangles around it, so one pass keeps every triangle clear
    std::vector<double> raise(m.vertexCount(), 0.0);
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      const float* p[3];
      for (std::size_t k = 0; k < 3; ++k) p[k] = &m.positions[3 * std::size_t(m.indices[t + k])];
      const double need = own->maxAbove(p[0], p[1], p[2]) + clearance;
      if (need <= 0) continue;
      for (std::size_t k = 0; k < 3; ++k) raise[m.indices[t + k]] = std::max(raise[m.indices[t + k]], need);
    }
    for (std::size_t v = 0; v < m.vertexCount(); ++v)
      if (raise[v] > 0) {
        m.positions[3 * v + 2] = static_cast<float>(double(m.positions[3 * v + 2]) + raise[v]);
        ++lifted;
      }
  }
  return lifted;
}

std::vector<Mesh> extractOverlay(const Model& overlay, const std::vector<OverlayPart>& parts,
                                 const std::function<void(double*)>& place) {
  std::vector<Mesh> out;
  for (const auto& part : parts) {
    const Mesh& src = overlay.meshes[part.mesh];
    Mesh m;
    m.name = src.name;
    m.role = src.role;
    m.texture = src.texture;
    std::unordered_map<std::uint32_t, std::uint32_t> remap, fremap;
    std::shared_ptr<PropertyTable> table;
    if (src.table) {
      table = std::make_shared<PropertyTable>();
      table->name = src.table->name;
      table->fields = src.table->fields;
    }
    for (auto t : part.tris)
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t v = src.indices[3 * std::size_t(t) + std::size_t(c)];
        auto it = remap.find(v);
        if (it == remap.end()) {
          const auto id = static_cast<std::uint32_t>(m.vertexCount());
          const auto p = overlay.frame.toMap(src.positions[3 * v], src.positions[3 * v + 1], src.positions[3 * v + 2]);
          double q[3] = {p[0], p[1], p[2]};
          place(q);
          for (double x : q) m.positions.push_back(static_cast<float>(x));
          if (src.uvs.size() == 2 * src.vertexCount()) {
            m.uvs.push_back(src.uvs[2 * v]);
            m.uvs.push_back(src.uvs[2 * v + 1]);
          }
          if (!src.featureIds.empty()) {
            const std::uint32_t f = src.featureIds[v];
            auto fit = fremap.find(f);
            if (fit == fremap.end()) {
              fit = fremap.emplace(f, static_cast<std::uint32_t>(fremap.size())).first;
              if (table && f < src.table->rows.size()) table->rows.push_back(src.table->rows[f]);
            }
            m.featureIds.push_back(fit->second);
          }
          it = remap.emplace(v, id).first;
        }
        m.indices.push_back(it->second);
      }
    if (table && table->rows.size() == fremap.size()) m.table = table;
    computeNormals(m);
    out.push_back(std::move(m));
  }
  return out;
}

void writeJsonAtomic(const fs::path& path, const Json& j, int indent, Publish publish) {
  AtomicFile f(path, publish);
  f.stream() << j.dump(indent) << "\n";
  f.commit();
}

void toEnu(std::vector<Mesh>& meshes, const LocalFrame& frame, const EnuFrame& enu) {
  std::vector<double> buf;
  for (Mesh& m : meshes) {
    buf.resize(m.positions.size());
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const auto p = frame.toMap(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
      buf[3 * v] = p[0];
      buf[3 * v + 1] = p[1];
      buf[3 * v + 2] = p[2];
    }
    if (!enu.toEnu(buf.data(), m.vertexCount())) throw Error("PROJ could not place every vertex of a tile on the globe (ECEF)");
    for (std::size_t i = 0; i < buf.size(); ++i) m.positions[i] = static_cast<float>(buf[i]);
  }
}

std::uintmax_t fileSize(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

}  // namespace tg::tiling
