// The road meshes of addRoadsToMesh (see road_surface.hpp): thesis 5.2 road generation, with
// the junctions of its fig. 6.13 as one surface. The road corridors are unioned with GEOS, so
// junctions are one area (no overlapping or z-fighting triangles); the union's edges are split
// every `spacing` metres and it is triangulated (constrained Delaunay, GEOS) tile by tile; each
// vertex takes the height of the road covering it (highest priority); a vertical skirt below the
// outline closes any gap with the terrain.
#include "ops/road_surface.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "geom/polygon.hpp"

namespace tg {
namespace {

constexpr double kMinArea = 0.05;  // m²
constexpr double kTile = 250.0;    // metres: the road area is triangulated per tile

// The union of the road corridors (buffers of half the width), edges split every `spacing` metres.
std::vector<geom::Poly2> corridorUnion(const std::vector<RoadGeometry>& geo, double spacing) {
  std::vector<geom::Ring2> lines;
  std::vector<double> hws;
  for (const auto& g : geo) {
    lines.push_back(g.pts);
    hws.push_back(g.halfWidth);
  }
  return geom::bufferedLinesUnion(lines, hws, spacing, kMinArea);
}

// The vertices of the road surface mesh: one per distinct plan point, at the height of the road
// covering it (else the terrain's), with that road's feature id.
class SurfaceVertices {
 public:
  SurfaceVertices(const RoadNetwork& network, const TerrainSampler& sampler, double radius, Mesh& surf)
      : network_(network), sampler_(sampler), radius_(radius), surf_(surf) {}
  // The vertex at `q`, added to the mesh the first time.
  std::uint32_t at(const geom::Pt& q) {
    auto [it, fresh] = index_.try_emplace({q[0], q[1]}, 0);
    if (fresh) {
      const RoadProjection pr = network_.locate(q[0], q[1], radius_);
      const double z = pr.road >= 0 ? pr.surface : sampler_.heightAt(q[0], q[1]);
      it->second = static_cast<std::uint32_t>(surf_.vertexCount());
      surf_.positions.insert(surf_.positions.end(), {static_cast<float>(q[0]), static_cast<float>(q[1]), static_cast<float>(std::isfinite(z) ? z : 0.0)});
      fids_.push_back(pr.road >= 0 ? network_.roads[static_cast<std::size_t>(pr.road)].row : 0);
    }
    return it->second;
  }
  // The vertex at `q` if there is one already, else as at().
  std::uint32_t existingOrAt(const geom::Pt& q) {
    const auto i = index_.find({q[0], q[1]});
    return i != index_.end() ? i->second : at(q);
  }
  [[nodiscard]] const Mesh& mesh() const { return surf_; }
  [[nodiscard]] const std::vector<std::uint32_t>& fids() const { return fids_; }

 private:
  const RoadNetwork& network_;
  const TerrainSampler& sampler_;
  const double radius_;
  Mesh& surf_;
  std::map<std::pair<double, double>, std::uint32_t> index_;
  std::vector<std::uint32_t> fids_;
};

// The road area triangulated into the surface mesh, polygons larger than a tile cut into kTile
// squares first.
void triangulateArea(const std::vector<geom::Poly2>& area, SurfaceVertices& vertices, Mesh& surf) {
  for (const geom::Poly2& poly : area) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& q : poly.rings[0]) {
      x0 = std::min(x0, q[0]); x1 = std::max(x1, q[0]);
      y0 = std::min(y0, q[1]); y1 = std::max(y1, q[1]);
    }
    const bool small = x1 - x0 <= kTile && y1 - y0 <= kTile;
    std::vector<geom::Poly2> pieces;
    if (small) {
      pieces.push_back(poly);
    } else {
      for (double ty = std::floor(y0 / kTile) * kTile; ty < y1; ty += kTile)
        for (double tx = std::floor(x0 / kTile) * kTile; tx < x1; tx += kTile)
          for (auto& piece : geom::clipToRect(poly, tx, ty, tx + kTile, ty + kTile, 1e-6)) pieces.push_back(std::move(piece));
    }
    for (const auto& piece : pieces)
      for (const auto& t : geom::triangulate(piece)) {
        const std::uint32_t a = vertices.at(t[0]), b = vertices.at(t[1]), c = vertices.at(t[2]);
        surf.indices.insert(surf.indices.end(), {a, b, c});
      }
  }
}

// The skirt added to `mesh`: one vertical quad `skirt` metres deep below every outline edge of
// the area, with its own vertices (outward normals, the edge ends' feature ids).
void addSkirt(const std::vector<geom::Poly2>& area, double skirt, SurfaceVertices& vertices, Mesh& mesh) {
  for (const geom::Poly2& poly : area)
    for (const auto& ring : poly.rings)
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const geom::Pt& a = ring[i];
        const geom::Pt& b = ring[(i + 1) % ring.size()];
        const double de = b[0] - a[0], dn = b[1] - a[1], len = std::hypot(de, dn);
        if (!(len > 0)) continue;
        // Outline edges cut at tile borders have their own vertices there; the ring's
        // corners are always vertices. Heights from the road surface as for the top.
        const std::uint32_t va = vertices.existingOrAt(a);
        const std::uint32_t vb = vertices.existingOrAt(b);
        const std::vector<float>& top = vertices.mesh().positions;
        const float za = top.size() > 3 * std::size_t(va) ? top[3 * std::size_t(va) + 2] : 0.f;
        const float zb = top.size() > 3 * std::size_t(vb) ? top[3 * std::size_t(vb) + 2] : 0.f;
        const auto nx = static_cast<float>(dn / len), ny = static_cast<float>(-de / len);
        const auto base = static_cast<std::uint32_t>(mesh.vertexCount());
        const auto fa = vertices.fids()[va], fb = vertices.fids()[vb];
        const float sk = static_cast<float>(skirt);
        const float P[4][3] = {{float(a[0]), float(a[1]), za - sk}, {float(b[0]), float(b[1]), zb - sk}, {float(b[0]), float(b[1]), zb}, {float(a[0]), float(a[1]), za}};
        const std::uint32_t F[4] = {fa, fb, fb, fa};
        for (int v = 0; v < 4; ++v) {
          mesh.positions.insert(mesh.positions.end(), P[v], P[v] + 3);
          mesh.normals.insert(mesh.normals.end(), {nx, ny, 0.f});
          mesh.featureIds.push_back(F[v]);
        }
        mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
      }
}

}  // namespace

void meshRoadArea(RoadBuild& out, const TerrainSampler& sampler, const RoadOptions& options, const std::string& id) {
  // Area: the union of the corridors, densified, triangulated per tile.
  out.network.area = corridorUnion(out.network.roads, options.spacing);
  Mesh& surf = out.surface;
  surf.name = id;
  surf.role = MeshRole::Roads;
  SurfaceVertices vertices(out.network, sampler, out.network.maxHalfWidth + options.spacing + 1.0, surf);
  triangulateArea(out.network.area, vertices, surf);
  surf.featureIds = vertices.fids();
  computeNormals(surf);

  // Output mesh: surface + skirt (one quad per outline edge of the union, own vertices).
  out.mesh = surf;
  if (options.skirt > 0) addSkirt(out.network.area, options.skirt, vertices, out.mesh);
  // vertices.at may have added vertices to `surf` after the copy (outline points not on any
  // triangle: not expected, the triangulation uses every ring vertex); keep them consistent.
  surf.featureIds = vertices.fids();
}

}  // namespace tg
