// The pieces of tiled outputs (tiles/tile_parts.hpp).
#include "tiles/tile_parts.hpp"

#include <algorithm>
#include <cmath>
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

bool anyValid(const std::vector<float>& z) {
  return std::any_of(z.begin(), z.end(), [](float v) { return !std::isnan(v); });
}

TerrainPiece meshWindow(const ElevationRaster& r, const Window& w, const GridGeometry& full, const LocalFrame& frame, double maxError,
                        double skirtDepth) {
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
    out.skirtFrom.push_back(v);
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

OverlayParts distribute(const Model& overlay, const std::function<long long(double x, double y)>& keyOf, double maxWhole) {
  OverlayParts parts;
  for (std::size_t mi = 0; mi < overlay.meshes.size(); ++mi) {
    const Mesh& m = overlay.meshes[mi];
    if (m.role == MeshRole::Terrain || m.indices.empty()) continue;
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

void writeJsonAtomic(const fs::path& path, const Json& j, int indent) {
  AtomicFile f(path);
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
