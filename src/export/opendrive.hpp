#pragma once
// ASAM OpenDRIVE 1.6 (.xodr) road networks from the centrelines addRoadsToMesh built
// (data/road_network.hpp; thesis 5.2 and 6.3), for driving simulators (CARLA, esmini, VTD) and
// road tools (RoadRunner). What the file holds (ASAM OpenDRIVE 1.6.0 sections):
//   - header (6.2): revMajor 1, revMinor 6, name, date, north/south/east/west (the file's x / y
//     extent), vendor; <geoReference> the frame's CRS as a PROJ string (CDATA) and <offset> the
//     frame origin in metres: map coordinates = file coordinates + offset (hdg 0);
//   - one <road> per piece of a centreline between junctions (8), junction="-1", with
//       link (8.3): predecessor / successor where exactly two road ends meet in line (a way
//         split in two), elementType "junction" where the road enters a junction;
//       type (8.4): the class mapped to an OpenDRIVE road type (roadType below), the class and
//         name also in <userData>;
//       planView (7.3, 7.8): paramPoly3 geometries, pRange "normalized", each a cubic Hermite
//         curve between two centreline points with the centreline's tangents there (so the
//         reference line is C1), as long as it stays within planTolerance of every centreline
//         point between (the points lie on the Catmull-Rom spline the road was built from) and
//         its parameter within 5 x planTolerance of arc length (readers that take p = ds /
//         length and readers that integrate the arc length agree);
//         s along the reference line is its true arc length (numerically integrated);
//       elevationProfile (8.4.1): cubic Hermite pieces in s through the road heights, within
//         heightTolerance of each point's height;
//       lateralProfile (8.4.2): superelevation = atan(cross slope), positive when the road
//         falls to the right, cubic pieces within heightTolerance / half width (radians);
//       lanes (9): one laneSection, lane 0 (center, its road mark broken, none under 5 m),
//         lane 1 (left) and -1 (right), type driving, each as wide as half the road measured
//         along the tilted t axis (half width x sqrt(1 + tilt^2), cubic pieces), a solid edge
//         mark; lane links where roads are linked;
//   - junctions (10, export/opendrive_parts.hpp planNetwork): where three or more road ends
//     meet, two meet at an angle, an end is on another road's side (T) or two centrelines cross
//     (X), the roads are cut at the junction's radius (1.2 x the two largest half widths + 1 m
//     from the meeting point, at a centreline point) and one road per pair of incoming roads
//     connects them (junction="<id>", U-turns left out): a normalized paramPoly3 from the one
//     road's end to the other's with both headings, elevation from the road surface as meshed
//     between the two roads' heights and slopes, superelevation and lane width blended, lanes
//     1 / -1 without marks; <junction> holds a <connection> with a <laneLink> from either end.
//     Road ids are 1.. (pieces in centreline order, then connecting roads), junction ids follow.
// Written to a temporary file and renamed when complete (core/atomic_file.hpp).
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/atomic_file.hpp"
#include "data/road_network.hpp"
#include "geo/local_frame.hpp"

namespace tg {

struct OpenDriveOptions {
  std::string name;                // <header name>
  std::string date;                // <header date>, ISO 8601; empty = SOURCE_DATE_EPOCH if set, else now (UTC)
  double planTolerance = 0.01;     // metres: reference line vs the centreline points (> 0)
  double heightTolerance = 0.01;   // metres: elevation, superelevation x half width, lane width (> 0)
  double maxGeometry = 200.0;      // metres: longest paramPoly3 (its p is only close to arc length)
  double linkDistance = 0.5;       // metres: road ends closer than this meet
  Publish publish = Publish::Now;
};

struct OpenDriveReport {
  std::filesystem::path file;
  std::size_t roads = 0, geometries = 0, elevations = 0, superelevations = 0, widths = 0;
  std::size_t links = 0;           // road-to-road predecessor / successor pairs written
  std::size_t meetings = 0;        // places where roads meet other than a link (before merging close ones)
  std::size_t junctions = 0, connectingRoads = 0, connections = 0;  // written (roads counts connecting roads too)
  // Meeting places where no junction could be written (fewer than two roads left there).
  std::size_t unlinkedMeetings = 0;
  double length = 0;               // metres, sum of the roads' lengths (connecting roads included)
  double maxPlanError = 0;         // metres: largest distance of a centreline point from the reference line at its s
  double maxHeightError = 0;       // metres: largest elevation error at a centreline point or junction station
};

// The OpenDRIVE road type (e_roadType) of an OSM highway class: motorway -> motorway; trunk,
// primary, secondary, tertiary, unclassified, road, track -> rural; residential -> townLocal;
// living_street -> townPlayStreet; service -> townPrivate; pedestrian, footway, path, steps,
// bridleway -> pedestrian; cycleway -> bicycle; anything else -> unknown.
std::string roadType(const std::string& roadClass);

// Writes `network` (in `frame`: east, north, up metres around its origin) to `path`. Roads with
// fewer than 2 points are left out. Throws tg::Error when nothing can be written or on I/O errors.
OpenDriveReport writeOpenDrive(const RoadNetworkData& network, const LocalFrame& frame, const std::filesystem::path& path,
                               const OpenDriveOptions& options);

}  // namespace tg
