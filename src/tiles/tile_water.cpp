// Water at coarse tile levels (tiles/tile_water.hpp). Simplification: meshoptimizer 0.18
// meshopt_simplify (quadric error metrics, Garland & Heckbert 1997, "Surface simplification using
// quadric error metrics", SIGGRAPH; border vertices collapse only along the border).
#include "tiles/tile_water.hpp"

#include <meshoptimizer.h>

#include <algorithm>
#include <map>
#include <unordered_map>

namespace tg::tiling {

namespace {

bool isWaterMesh(const Mesh& m) {
  return m.role == MeshRole::Water && !m.indices.empty() && m.featureIds.size() == m.vertexCount();
}

// The body of a triangle: the feature id two of its vertices share, else its first vertex's.
std::uint32_t bodyOf(const Mesh& m, std::size_t t) {
  const std::uint32_t a = m.featureIds[m.indices[t]], b = m.featureIds[m.indices[t + 1]], c = m.featureIds[m.indices[t + 2]];
  return (b == c && a != b) ? b : a;
}

}  // namespace

Mesh simplifyWater(const Mesh& water, double bound, double* error) {
  Mesh out;
  out.name = water.name;
  out.role = water.role;
  out.table = water.table;
  out.texture = water.texture;
  std::map<std::uint32_t, std::vector<std::size_t>> bodies;  // body -> its triangles (first index)
  for (std::size_t t = 0; t + 2 < water.indices.size(); t += 3) bodies[bodyOf(water, t)].push_back(t);
  for (const auto& [body, tris] : bodies) {
    // the body's own vertices, compacted
    std::unordered_map<std::uint32_t, std::uint32_t> local;
    std::vector<std::uint32_t> from, idx;
    std::vector<float> pos;
    for (std::size_t t : tris)
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint32_t v = water.indices[t + k];
        auto [it, fresh] = local.emplace(v, static_cast<std::uint32_t>(from.size()));
        if (fresh) {
          from.push_back(v);
          pos.insert(pos.end(), {water.positions[3 * std::size_t(v)], water.positions[3 * std::size_t(v) + 1], water.positions[3 * std::size_t(v) + 2]});
        }
        idx.push_back(it->second);
      }
    const float scale = meshopt_simplifyScale(pos.data(), from.size(), 3 * sizeof(float));
    std::vector<std::uint32_t> kept(idx.size());
    float relative = 0;
    if (scale > 0 && bound > 0)
      kept.resize(meshopt_simplify(kept.data(), idx.data(), idx.size(), pos.data(), from.size(), 3 * sizeof(float), 0,
                                   static_cast<float>(bound / scale), 0, &relative));
    else
      kept = idx;
    if (error) *error = std::max(*error, static_cast<double>(relative) * scale);
    // the kept vertices, in order of use
    std::unordered_map<std::uint32_t, std::uint32_t> outIndex;
    for (std::uint32_t i : kept) {
      auto [it, fresh] = outIndex.emplace(i, static_cast<std::uint32_t>(out.vertexCount()));
      if (fresh) {
        const std::uint32_t v = from[i];
        out.positions.insert(out.positions.end(), {pos[3 * std::size_t(i)], pos[3 * std::size_t(i) + 1], pos[3 * std::size_t(i) + 2]});
        out.normals.insert(out.normals.end(), {0.f, 0.f, 1.f});
        out.featureIds.push_back(water.featureIds[v]);
        if (water.uvs.size() == 2 * water.vertexCount()) out.uvs.insert(out.uvs.end(), {water.uvs[2 * std::size_t(v)], water.uvs[2 * std::size_t(v) + 1]});
      }
      out.indices.push_back(it->second);
    }
  }
  return out;
}

WaterLevels waterByLevel(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf,
                         const std::function<double(int level)>& sideOf, const std::function<double(int level)>& boundOf) {
  WaterLevels out;
  if (std::none_of(overlay.meshes.begin(), overlay.meshes.end(), isWaterMesh)) return out;
  for (int l = 0; l < D; ++l) {
    Model m;
    m.frame = overlay.frame;
    double error = 0;
    for (const Mesh& w : overlay.meshes)
      if (isWaterMesh(w)) m.meshes.push_back(simplifyWater(w, boundOf(l), &error));
    out.error.push_back(error);
    out.parts.push_back(distribute(m, [&keyOf, l](double x, double y) { return keyOf(l, x, y); }, sideOf(l)));
    out.models.push_back(std::move(m));
  }
  return out;
}

}  // namespace tg::tiling
