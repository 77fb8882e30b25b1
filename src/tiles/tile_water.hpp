#pragma once
// Water at the coarse levels of a tileset (tiles/tiles.hpp writeTileset): the leaves carry the
// water meshes (MeshRole::Water, addWaterToMesh) as they are; each coarser level carries a copy
// simplified within that level's bound, so lakes and rivers stay visible from far away.
// Simplification (meshoptimizer's edge collapse, Garland & Heckbert 1997 quadrics, with the
// border edges penalised so outlines keep their shape) runs per water body (feature id), so no
// triangle joins two bodies, and only removes vertices: every vertex left is a vertex of the leaf
// water, at its own level (a flat lake stays flat at exactly its level, no water lies above its
// body's level). Internal to src/tiles.
#include <functional>
#include <vector>

#include "data/mesh.hpp"
#include "tiles/tile_parts.hpp"

namespace tg::tiling {

// The water meshes of `overlay` over the levels 0..D-1 of a quadtree: per level, a model (the
// overlay's frame) of the simplified water meshes (boundOf(level) metres) and their triangles cut
// into that level's tiles (keyOf(level, x, y): the tile key of a map point, < 0 off the area;
// bodies no wider than sideOf(level) whole in the tile of their centroid, larger ones triangle by
// triangle). Empty when the overlay has no water mesh with feature ids.
struct WaterLevels {
  std::vector<Model> models;        // per level < D
  std::vector<OverlayParts> parts;  // per level < D
  std::vector<double> error;        // per level < D: the largest distance of the simplified water from the leaves', metres
};
WaterLevels waterByLevel(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf,
                         const std::function<double(int level)>& sideOf, const std::function<double(int level)>& boundOf);

// One water mesh simplified within `bound` metres, body by body (feature id); the vertices kept
// are the mesh's own, with their feature ids. `error`, when given, is raised to the largest
// error meshoptimizer reports (metres).
Mesh simplifyWater(const Mesh& water, double bound, double* error = nullptr);

}  // namespace tg::tiling
