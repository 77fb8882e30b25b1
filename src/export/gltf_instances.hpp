#pragma once
// The instances of an InstanceSet (data/instances.hpp) grouped by prototype, as the per-instance
// attributes of glTF's EXT_mesh_gpu_instancing. Internal to src/export (used by gltf.cpp).
#include <filesystem>
#include <string>
#include <vector>

#include "data/instances.hpp"

namespace tg::gltfi {

struct InstanceAttribute {
  const char* semantic;       // TRANSLATION, ROTATION, SCALE, _FEATURE_ID_0
  const char* type;           // VEC3, VEC4, SCALAR
  std::vector<float> values;  // count x components, FLOAT
};

struct PrototypeInstances {
  std::string name;                          // the prototype's name (or "prototype_<i>")
  std::vector<const InstancePart*> parts;    // at the detail asked, into the set
  std::size_t count = 0;                     // instances of this prototype
  std::vector<InstanceAttribute> attributes;
};

// One entry per prototype that has instances, in prototype order; instances in set order.
// TRANSLATION = (east, up, -north) of the position; ROTATION = the yaw about +y (counter-clockwise
// seen from above: (0, sin(yaw/2), 0, cos(yaw/2)), x, y, z, w); SCALE = (scale east, scale up,
// scale north); _FEATURE_ID_0 = the row.
std::vector<PrototypeInstances> groupInstances(const InstanceSet& set, InstanceDetail detail);

// `set` when it can be written; throws tg::Error naming the file and the set for a prototype
// without parts, a part without triangles or normals, an instance of a missing prototype,
// non-finite or zero scales or positions, or rows beyond the table (or over 2^24).
const InstanceSet* checkedInstances(const InstanceSet& set, const std::filesystem::path& path);

}  // namespace tg::gltfi
