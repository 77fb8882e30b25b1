// Instanced models drawn as plain geometry (data/instances.hpp expandInstances), for the writers
// that have no instancing.
#include "data/instances.hpp"

#include <cmath>
#include <limits>

#include "core/diagnostics.hpp"

namespace tg {

std::vector<Mesh> expandInstances(const InstanceSet& set, InstanceDetail detail) {
  std::vector<Mesh> out(set.prototypes.size());
  std::vector<std::size_t> verticesPer(set.prototypes.size(), 0);
  for (const Instance& in : set.instances) {
    if (in.prototype >= set.prototypes.size()) throw Error("instance set '" + set.name + "': an instance names prototype " + std::to_string(in.prototype) + " of " + std::to_string(set.prototypes.size()));
    for (const InstancePart& part : partsAt(set.prototypes[in.prototype], detail)) verticesPer[in.prototype] += part.mesh.vertexCount();
  }
  for (std::size_t p = 0; p < out.size(); ++p) {
    if (verticesPer[p] > std::numeric_limits<std::uint32_t>::max())
      throw Error("instance set '" + set.name + "': the copies of prototype '" + set.prototypes[p].name + "' would have " + std::to_string(verticesPer[p]) +
                      " vertices, more than one mesh can index (2^32)",
                  "draw the coarse prototypes, or fewer instances");
    out[p].name = set.name + "_" + set.prototypes[p].name;
    out[p].role = MeshRole::Vegetation;
    out[p].table = set.table;
    out[p].positions.reserve(3 * verticesPer[p]);
    out[p].normals.reserve(3 * verticesPer[p]);
  }
  for (const Instance& in : set.instances) {
    Mesh& m = out[in.prototype];
    const double c = std::cos(in.yaw), s = std::sin(in.yaw);
    const auto [sx, sy, sz] = in.scale;
    for (const InstancePart& part : partsAt(set.prototypes[in.prototype], detail)) {
      const Mesh& pm = part.mesh;
      const auto base = static_cast<std::uint32_t>(m.vertexCount());
      for (std::size_t v = 0; v < pm.vertexCount(); ++v) {
        const double x = pm.positions[3 * v] * sx, y = pm.positions[3 * v + 1] * sy, z = pm.positions[3 * v + 2] * sz;
        m.positions.push_back(static_cast<float>(in.position[0] + c * x - s * y));
        m.positions.push_back(static_cast<float>(in.position[1] + s * x + c * y));
        m.positions.push_back(static_cast<float>(in.position[2] + z));
        if (pm.normals.size() == pm.positions.size()) {  // a normal under a scale goes by its inverse
          const double nx = pm.normals[3 * v] / sx, ny = pm.normals[3 * v + 1] / sy, nz = pm.normals[3 * v + 2] / sz;
          const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
          const double k = len > 0 ? 1.0 / len : 0.0;
          m.normals.push_back(static_cast<float>((c * nx - s * ny) * k));
          m.normals.push_back(static_cast<float>((s * nx + c * ny) * k));
          m.normals.push_back(static_cast<float>(nz * k));
        } else {
          m.normals.insert(m.normals.end(), {0.0f, 0.0f, 1.0f});
        }
        if (set.table) m.featureIds.push_back(in.row);
      }
      for (std::uint32_t i : pm.indices) m.indices.push_back(base + i);
    }
  }
  std::vector<Mesh> used;
  for (Mesh& m : out)
    if (!m.indices.empty()) used.push_back(std::move(m));
  return used;
}

}  // namespace tg
