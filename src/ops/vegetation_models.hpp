#pragma once
// The generated tree models of addVegetation (data/instances.hpp prototypes): surfaces of
// revolution of unit height (the base at 0, the top at 1; an instance's scale is its height in
// metres), a brown trunk that reaches 0.05 below the base (no gap on a slope) and a green crown.
//   conifer:   two stacked cones (fine: 12 sides, trunk 8 sides; coarse: one 4-sided pyramid);
//   broadleaf: an ellipsoid crown from 0.28 to 1 on a trunk to 0.45 (fine: 10 x 7; coarse: an
//              octahedron);
//   shrub:     an ellipsoid from -0.1 to 1, no trunk (fine: 10 x 6; coarse: an octahedron).
// Crown radii (units of the height): conifer 0.25, broadleaf 0.32, shrub 0.5.
#include <string>
#include <vector>

#include "data/instances.hpp"

namespace tg::veg {

// The model classes, in prototype order.
inline const std::vector<std::string>& modelClasses() {
  static const std::vector<std::string> names = {"conifer", "broadleaf", "shrub"};
  return names;
}

// The crown radius of class `c` (index in modelClasses) in units of the height.
double crownRadius(std::size_t c);

// The three prototypes, in modelClasses order.
std::vector<InstancePrototype> treePrototypes();

}  // namespace tg::veg
