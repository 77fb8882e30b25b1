#pragma once
// The instances of an overlay model (Model::instances: trees...) over the tiles of a tileset.
// Internal to src/tiles (used by tiler.cpp).
//
// The rule: an instance is drawn by the tile that holds its position at the leaf level (its fine
// model) and at the level above (its coarse model: parents are seen from farther away, where a
// tree is a few pixels); levels above those draw no instances (a level-(D-2) tile is seen from
// several times its side, where single trees are below a pixel or two; the forests stay visible
// through the terrain's texture and land cover). Each copy stands on the terrain of the tile that
// draws it (a coarse level's terrain may lie up to its error bound from the leaves'), and turns
// with the meridian convergence between the map grid and the tileset's ENU frame.
#include <functional>
#include <map>
#include <memory>
#include <vector>

#include "data/instances.hpp"
#include "data/mesh.hpp"

namespace tg::tiling {

// Levels above the leaves that draw instances (coarse models).
constexpr int kInstanceParentLevels = 1;

class TileInstances {
 public:
  TileInstances() = default;
  // `keyOf(level, x, y)`: the tile key of map point (x, y) at a level, < 0 off the area. D: the leaf level.
  TileInstances(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf);
  [[nodiscard]] bool has(int level, long long key) const;
  // The sets of the tile, positions taken by `place` (map coordinates -> the tiles' ENU frame,
  // in place on a double triplet) and set on `ground` (ENU x, y, z -> the tile's terrain height,
  // NaN: the copy is left out).
  [[nodiscard]] std::vector<std::shared_ptr<const InstanceSet>> extract(int level, long long key, const std::function<void(double*)>& place,
                                                                        const std::function<double(double, double, double)>& ground) const;

 private:
  const Model* overlay_ = nullptr;
  int D_ = 0;
  // per level above-or-at the leaves: tile key -> (set, instance) pairs
  std::vector<std::map<long long, std::vector<std::pair<std::size_t, std::size_t>>>> byLevel_;
};

}  // namespace tg::tiling
