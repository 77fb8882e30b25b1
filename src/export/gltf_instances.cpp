// Instances as EXT_mesh_gpu_instancing attributes (Khronos glTF extension EXT_mesh_gpu_instancing:
// TRANSLATION / ROTATION / SCALE accessors of the node; EXT_instance_features: feature ids as an
// instancing attribute _FEATURE_ID_n).
#include "export/gltf_instances.hpp"

#include <cmath>

#include "core/diagnostics.hpp"

namespace tg::gltfi {

std::vector<PrototypeInstances> groupInstances(const InstanceSet& set, InstanceDetail detail) {
  std::vector<PrototypeInstances> out;
  for (std::size_t pi = 0; pi < set.prototypes.size(); ++pi) {
    const InstancePrototype& proto = set.prototypes[pi];
    PrototypeInstances g;
    g.name = proto.name.empty() ? "prototype_" + std::to_string(pi) : proto.name;
    for (const InstancePart& part : partsAt(proto, detail)) g.parts.push_back(&part);
    g.attributes = {{"TRANSLATION", "VEC3", {}}, {"ROTATION", "VEC4", {}}, {"SCALE", "VEC3", {}}, {"_FEATURE_ID_0", "SCALAR", {}}};
    for (const Instance& in : set.instances) {
      if (in.prototype != pi) continue;
      ++g.count;
      auto& t = g.attributes[0].values;
      t.insert(t.end(), {static_cast<float>(in.position[0]), static_cast<float>(in.position[2]), static_cast<float>(-in.position[1])});
      auto& r = g.attributes[1].values;
      r.insert(r.end(), {0.0f, static_cast<float>(std::sin(in.yaw / 2)), 0.0f, static_cast<float>(std::cos(in.yaw / 2))});
      auto& s = g.attributes[2].values;
      s.insert(s.end(), {static_cast<float>(in.scale[0]), static_cast<float>(in.scale[2]), static_cast<float>(in.scale[1])});
      g.attributes[3].values.push_back(static_cast<float>(in.row));
    }
    if (g.count > 0) out.push_back(std::move(g));
  }
  return out;
}

const InstanceSet* checkedInstances(const InstanceSet& set, const std::filesystem::path& path) {
  const std::string where = "cannot write glTF '" + path.string() + "': instance set '" + set.name + "' ";
  for (const InstancePrototype& p : set.prototypes) {
    if (p.fine.empty()) throw Error(where + "has prototype '" + p.name + "' without parts");
    for (const auto* parts : {&p.fine, &p.coarse})
      for (const InstancePart& part : *parts) {
        const Mesh& m = part.mesh;
        if (m.indices.empty() || m.normals.size() != m.positions.size())
          throw Error(where + "has a part of prototype '" + p.name + "' without triangles or normals");
        for (std::uint32_t i : m.indices)
          if (i >= m.vertexCount()) throw Error(where + "has a part of prototype '" + p.name + "' with an index out of range");
        for (float v : m.positions)
          if (!std::isfinite(v)) throw Error(where + "has a part of prototype '" + p.name + "' with a non-finite position");
      }
  }
  const std::size_t rows = set.table ? set.table->rows.size() : (1u << 24);
  for (std::size_t k = 0; k < set.instances.size(); ++k) {
    const Instance& in = set.instances[k];
    const std::string which = where + "has instance " + std::to_string(k);
    if (in.prototype >= set.prototypes.size()) throw Error(which + " of prototype " + std::to_string(in.prototype) + ", not in the set");
    if (in.row >= rows) throw Error(which + " of row " + std::to_string(in.row) + ", beyond its property table");
    for (double v : in.position)
      if (!std::isfinite(v)) throw Error(which + " at a non-finite position");
    for (double v : in.scale)
      if (!std::isfinite(v) || v == 0) throw Error(which + " of a zero or non-finite scale");
    if (!std::isfinite(in.yaw)) throw Error(which + " of a non-finite rotation");
  }
  return &set;
}

}  // namespace tg::gltfi
