// Terrain meshing of an elevation raster into a georeferenced Model: the frame placement, the
// grid (thesis 5.1) and adaptive meshers of src/terrain behind one entry point, and the re-meshing
// of a changed ground with its changed cells kept at full resolution (paper 4.1 step "d").
#include "terrain/terrain_mesh.hpp"

#include <bit>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "terrain/heightfield.hpp"

namespace tg {

namespace {

std::uint64_t posKey(const float* p) {
  return (std::uint64_t(std::bit_cast<std::uint32_t>(p[0])) << 32) | std::bit_cast<std::uint32_t>(p[1]);
}

double signedArea(const Mesh& m, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  const float* pa = &m.positions[3 * std::size_t(a)];
  const float* pb = &m.positions[3 * std::size_t(b)];
  const float* pc = &m.positions[3 * std::size_t(c)];
  return (double(pb[0]) - pa[0]) * (double(pc[1]) - pa[1]) - (double(pc[0]) - pa[0]) * (double(pb[1]) - pa[1]);
}

}  // namespace

TerrainMeshSettings resolveMeshSettings(const TerrainMeshSettings& settings) {
  TerrainMeshSettings s = settings;
  if (s.mode == "adaptive" && s.maxError <= 0 && s.maxTriangles == 0) s.maxError = kDefaultTerrainMaxError;
  return s;
}

std::shared_ptr<Model> meshTerrain(const ElevationRaster& raster, const TerrainMeshSettings& asked) {
  const TerrainMeshSettings settings = resolveMeshSettings(asked);
  auto model = std::make_shared<Model>();
  LocalFrame& f = model->frame;
  const GridGeometry& g = raster.grid;
  const Extent ext = g.extent();
  GridPlacement placement;
  std::vector<double> px, py;  // projected cell centres (geographic rasters only)
  if (raster.crs.isGeographic()) {
    f.crs = utmCrsFor(ext.cx(), ext.cy());
    f.unit = 1.0;
    Transformer tr(raster.crs, f.crs);
    px.resize(g.cells());
    py.resize(g.cells());
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(g.width) + static_cast<std::size_t>(c);
        px[i] = g.cellX(c);
        py[i] = g.cellY(r);
      }
    tr.transform(px.data(), py.data(), nullptr, px.size());
    f.extent = tr.transformExtent(ext);
    f.origin = {std::round(f.extent.cx()), std::round(f.extent.cy()), 0.0};
    const double ox = f.origin[0], oy = f.origin[1];
    const int w = g.width;
    placement.general = [&px, &py, ox, oy, w](int col, int row) -> std::array<double, 2> {
      const std::size_t i = static_cast<std::size_t>(row) * static_cast<std::size_t>(w) + static_cast<std::size_t>(col);
      return {px[i] - ox, py[i] - oy};
    };
  } else {
    f.crs = raster.crs;
    const double u = raster.crs.empty() ? 1.0 : raster.crs.linearUnitToMetre();
    f.unit = std::isfinite(u) && u > 0 ? u : 1.0;
    f.extent = ext;
    f.origin = {std::round(ext.cx()), std::round(ext.cy()), 0.0};
    placement.e0 = (g.x0 + 0.5 * g.dx - f.origin[0]) * f.unit;
    placement.de = g.dx * f.unit;
    placement.n0 = (g.y0 + 0.5 * g.dy - f.origin[1]) * f.unit;
    placement.dn = g.dy * f.unit;
  }
  f.vunit = raster.verticalUnit > 0 ? raster.verticalUnit : 1.0;
  placement.zScale = f.vunit;
  placement.zOffset = -f.origin[2] * f.vunit;

  Mesh mesh;
  if (settings.mode == "adaptive") {
    AdaptiveOptions opt;
    opt.maxError = settings.maxError;
    opt.maxTriangles = settings.maxTriangles;
    AdaptiveStats stats;
    mesh = triangulateAdaptive(raster, placement, opt, &stats);
    model->terrain.mode = "adaptive";
    model->terrain.maxError = stats.measuredMaxError;
  } else {
    mesh = triangulateGrid(raster, placement);
    model->terrain.mode = "grid";
    model->terrain.maxError = 0.0;
  }
  if (mesh.triangleCount() == 0)
    throw Error("the elevation raster has no area to mesh (all cells NoData, or fewer than 2x2 valid cells)",
                "check the acquisition bbox and the source's NoData value");
  mesh.name = settings.name;
  mesh.role = MeshRole::Terrain;
  model->meshes.push_back(std::move(mesh));
  model->terrain.settings = settings;
  return model;
}

// Adaptive mode: the TIN of `flat` with every pad cell (owner >= 0) cut out (the adaptive mesher
// grid-meshes the blocks around NoData and keeps every vertex on their borders), then each
// 2x2 cell square touching a pad filled with grid triangles (the part the holed TIN leaves
// out), so pad cells are all vertices and the pads are exactly flat. Grid mode: meshTerrain.
std::shared_ptr<Model> meshFlattened(const ElevationRaster& flat, const std::vector<int>& owner,
                                     const TerrainMeshSettings& settings) {
  if (settings.mode != "adaptive") return meshTerrain(flat, settings);
  const int W = flat.grid.width, H = flat.grid.height;
  auto at = [W](int c, int r) { return std::size_t(r) * std::size_t(W) + std::size_t(c); };
  auto isPad = [&](int c, int r) { return owner[at(c, r)] >= 0 && !std::isnan(flat.z[at(c, r)]); };
  ElevationRaster holes = flat, patch = flat;
  std::size_t pads = 0;
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      if (isPad(c, r)) {
        holes.z[at(c, r)] = std::numeric_limits<float>::quiet_NaN();
        ++pads;
        continue;
      }
      bool near = false;
      for (int dr = -1; dr <= 1 && !near; ++dr)
        for (int dc = -1; dc <= 1 && !near; ++dc) {
          const int cc = c + dc, rr = r + dr;
          near = cc >= 0 && rr >= 0 && cc < W && rr < H && isPad(cc, rr);
        }
      if (!near) patch.z[at(c, r)] = std::numeric_limits<float>::quiet_NaN();
    }
  if (pads == 0) return meshTerrain(flat, settings);
  std::shared_ptr<Model> model;
  try {
    model = meshTerrain(holes, settings);
  } catch (const Error&) {  // everything is pad: the full grid is the answer
    TerrainMeshSettings g = settings;
    g.mode = "grid";
    return meshTerrain(flat, g);
  }
  TerrainMeshSettings gs = settings;
  gs.mode = "grid";
  const auto pm = meshTerrain(patch, gs);  // same frame and placement as `model`
  const Mesh& pmesh = pm->meshes.front();
  // triangulateGrid numbers vertices by valid cell, row-major.
  std::vector<std::uint32_t> patchVertex(flat.grid.cells(), UINT32_MAX);
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < patch.z.size(); ++i)
    if (!std::isnan(patch.z[i])) patchVertex[i] = next++;
  if (next != pmesh.vertexCount()) throw Error("flattenTerrain: internal error: unexpected patch vertex numbering");

  Mesh& mesh = model->meshes.front();
  std::unordered_map<std::uint64_t, std::uint32_t> byPos;
  byPos.reserve(mesh.vertexCount());
  for (std::uint32_t v = 0; v < mesh.vertexCount(); ++v) byPos.emplace(posKey(&mesh.positions[3 * std::size_t(v)]), v);
  std::vector<std::uint32_t> vert(flat.grid.cells(), UINT32_MAX);  // cell -> vertex of `mesh`
  auto vertexOf = [&](int c, int r) -> std::uint32_t {
    const std::size_t i = at(c, r);
    if (vert[i] != UINT32_MAX) return vert[i];
    const float* p = &pmesh.positions[3 * std::size_t(patchVertex[i])];
    if (!isPad(c, r))
      if (auto it = byPos.find(posKey(p)); it != byPos.end()) return vert[i] = it->second;
    const auto v = std::uint32_t(mesh.vertexCount());
    mesh.positions.insert(mesh.positions.end(), p, p + 3);
    return vert[i] = v;
  };
  auto tri = [&](int c0, int r0, int c1, int r1, int c2, int r2) {
    std::uint32_t a = vertexOf(c0, r0), b = vertexOf(c1, r1), c = vertexOf(c2, r2);
    if (signedArea(mesh, a, b, c) < 0) std::swap(b, c);
    mesh.indices.insert(mesh.indices.end(), {a, b, c});
  };
  for (int r = 0; r + 1 < H; ++r)
    for (int c = 0; c + 1 < W; ++c) {
      // corners: 0 (c, r), 1 (c+1, r), 2 (c, r+1), 3 (c+1, r+1)
      const int cc[4] = {c, c + 1, c, c + 1}, rr[4] = {r, r, r + 1, r + 1};
      int nPad = 0, nValid = 0, padCorner = -1, invalid = -1;
      for (int k = 0; k < 4; ++k) {
        const bool valid = !std::isnan(flat.z[at(cc[k], rr[k])]);
        nValid += valid;
        if (!valid) invalid = k;
        if (valid && isPad(cc[k], rr[k])) { ++nPad; padCorner = k; }
      }
      if (nPad == 0 || nValid < 3) continue;
      if (nValid == 3) {  // the triangle of the three valid corners (the holed TIN has <= 2 of them)
        int k3[3], n = 0;
        for (int k = 0; k < 4; ++k)
          if (k != invalid) k3[n++] = k;
        tri(cc[k3[0]], rr[k3[0]], cc[k3[1]], rr[k3[1]], cc[k3[2]], rr[k3[2]]);
      } else if (nPad == 1) {  // the holed TIN has the triangle of the three other corners
        const int a = padCorner, b = padCorner ^ 1, d = padCorner ^ 2;  // its two square neighbours
        tri(cc[a], rr[a], cc[b], rr[b], cc[d], rr[d]);
      } else {  // nothing of this square is in the holed TIN: two triangles, flattest diagonal
        const double z0 = flat.z[at(c, r)], z1 = flat.z[at(c + 1, r)], z2 = flat.z[at(c, r + 1)], z3 = flat.z[at(c + 1, r + 1)];
        if (std::fabs(z0 - z3) <= std::fabs(z1 - z2)) {
          tri(c, r, c + 1, r, c + 1, r + 1);
          tri(c, r, c + 1, r + 1, c, r + 1);
        } else {
          tri(c + 1, r, c, r + 1, c, r);
          tri(c + 1, r, c + 1, r + 1, c, r + 1);
        }
      }
    }
  computeNormals(mesh);
  return model;
}

}  // namespace tg
