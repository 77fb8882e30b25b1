#pragma once
// The road network a road mesh was built from (addRoadsToMesh, ops/roads.hpp buildRoads; thesis
// 5.2 and 6.3): per road the smoothed centreline (centripetal Catmull-Rom through equally spaced
// control points, resampled every `spacing` metres), the road surface's height and cross slope
// along it, its width, class and name. The road mesh is the union of the corridors of these
// centrelines (half the width either side of the polyline through `pts`), each surface vertex at
// z + tilt x offset of the road covering it. Kept with the mesh (Mesh::roadNetwork) so that
// writers of road networks (OpenDRIVE) take the roads as they were meshed; nothing here knows any
// file format.
//
// Coordinates are the mesh's: (east, north, up) metres around the frame origin of the model
// holding the mesh.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tg {

struct RoadCentreline {
  std::uint32_t feature = 0;  // the road mesh's feature id of this road (row of Mesh::table)
  std::string name;           // the source's name attribute (name, naam, nom); empty when none
  std::string roadClass;      // lower case, "_link" removed (OSM highway values, e.g. "primary"); empty when none
  double halfWidth = 2.0;     // metres, > 0
  int priority = 0;           // higher = wins at junctions (class rank x 1000 + width in decimetres)
  // Equally spaced points of the smoothed centreline (east, north metres), >= 2, and per point:
  std::vector<std::array<double, 2>> pts;
  std::vector<double> s;     // arc length along the polyline through pts, metres (s[0] = 0)
  std::vector<double> z;     // road height on the centreline (local up, metres)
  std::vector<double> tilt;  // cross slope: height change per metre to the left (rise/run)
};

struct RoadNetworkData {
  std::vector<RoadCentreline> roads;
  double spacing = 2.0;  // metres between the points of a centreline (as built)
};

}  // namespace tg
