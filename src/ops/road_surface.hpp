#pragma once
// The meshes of addRoadsToMesh (buildRoads, roads.cpp) from its road network: the corridors
// unioned, triangulated tile by tile, and a skirt below the outline (thesis 5.2; the union
// avoids the overlapping junction triangles of its fig. 6.13).
#include <string>

#include "ops/roads.hpp"
#include "terrain/sampler.hpp"

namespace tg {

// Sets out.network.area (the union of the road corridors: buffers of half the width, flat caps,
// round joins, edges split every options.spacing metres), out.surface (that area triangulated
// per 250 m tile, each vertex at the height of the road covering it, else of the terrain, with
// that road's feature id; role Roads, named `id`) and out.mesh (out.surface plus the skirt, no
// table yet). out.network.roads, index and maxHalfWidth must be set.
void meshRoadArea(RoadBuild& out, const TerrainSampler& sampler, const RoadOptions& options, const std::string& id);

}  // namespace tg
