#pragma once
// Instanced models: a few small prototype models (e.g. tree models) drawn many times, each copy
// (instance) with its own position, rotation about the vertical and scale, and a row of
// attributes (e.g. species and height of a tree). Writers turn a set into their format (glTF:
// EXT_mesh_gpu_instancing + EXT_instance_features + EXT_structural_metadata); nothing here knows
// any file format. Writers that do not know instances ignore them.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/mesh.hpp"

namespace tg {

// One part of a prototype (a trunk, a crown): its geometry in the prototype's own coordinates
// (east, north, up in prototype units: the origin is the base, the instance's scale takes a unit
// to metres) and its colour.
struct InstancePart {
  Mesh mesh;                                       // triangles with normals; no texture, no feature ids
  std::array<float, 4> color{0.5f, 0.5f, 0.5f, 1.0f};  // linear RGBA base colour
};

// One prototype at two levels of detail: `fine` (e.g. 100-200 triangles) for close views and
// `coarse` (e.g. 8-20 triangles) for distant ones; a writer draws one of them.
struct InstancePrototype {
  std::string name;                 // e.g. "conifer"
  std::vector<InstancePart> fine;   // at least one part
  std::vector<InstancePart> coarse; // may be empty: then `fine` is used at every level
};

// One copy of a prototype, in the model's frame (east, north, up metres around the origin).
struct Instance {
  std::array<double, 3> position{};      // of the prototype's origin (a tree's base on the ground)
  double yaw = 0;                        // radians, counter-clockwise about up seen from above
  std::array<double, 3> scale{1, 1, 1};  // along the prototype's east, north, up (metres per unit)
  std::uint32_t prototype = 0;           // index in InstanceSet::prototypes
  std::uint32_t row = 0;                 // row in InstanceSet::table
};

struct InstanceSet {
  std::string name;  // e.g. the data id of the operation that placed them
  std::vector<InstancePrototype> prototypes;
  std::vector<Instance> instances;
  std::shared_ptr<const PropertyTable> table;  // one row per instance (may be null)
};

// Which version of its prototypes a writer draws.
enum class InstanceDetail { Fine, Coarse };

// The parts drawn for `p` at `detail` (coarse falls back to fine when the prototype has none).
inline const std::vector<InstancePart>& partsAt(const InstancePrototype& p, InstanceDetail detail) {
  return detail == InstanceDetail::Coarse && !p.coarse.empty() ? p.coarse : p.fine;
}

// The set drawn as plain geometry, for writers that have no instancing (OBJ, COLLADA,
// OpenFlight): one mesh per prototype (its parts at `detail` merged), named
// "<set name>_<prototype name>", role MeshRole::Vegetation, holding a transformed copy of the
// prototype for every instance of it (yawed, scaled, moved to its position; normals turned with
// it). Per vertex, the feature id is the instance's row in `set.table`, which every mesh shares.
// Prototypes no instance uses give no mesh. Throws tg::Error when the copies would pass 2^32
// vertices in one mesh.
std::vector<Mesh> expandInstances(const InstanceSet& set, InstanceDetail detail);

}  // namespace tg
