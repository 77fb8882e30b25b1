#pragma once
// Roads from centrelines (thesis sections 5.2, 6.3 and 7): road meshes on a terrain
// (addRoadsToMesh), the terrain conformed to them through the lineage (conformTerrainToRoads),
// and centrelines refined with LiDAR (extractRoadsFromLidar). Declared here so the operations,
// the tests and bench/roads_eval share one implementation.
#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "data/features.hpp"
#include "data/mesh.hpp"
#include "data/point_cloud.hpp"
#include "geom/polygon.hpp"

namespace tg {

// Points every length / round(length / step) metres along the polyline `l` (metres), both ends
// kept exactly (thesis 6.3: equal spacing). `l` unchanged when it has < 2 points, no length or
// step <= 0.
std::vector<geom::Pt> resampleLine(const std::vector<geom::Pt>& l, double step);
// Shortest distance (metres) from (x, y) to the polyline `l`; 1e300 when `l` has < 2 points.
double distanceToLine(const std::vector<geom::Pt>& l, double x, double y);

// How centrelines become roads.
struct RoadOptions {
  std::string classAttribute;  // empty = automatic: highway, class, fclass, type (first present)
  std::vector<std::string> classes;  // classes kept; empty = kDefaultRoadClasses; {"*"} = every feature
  std::string widthAttribute;  // empty = automatic: width (also OSM other_tags "width"); metres, "7 m" strings
  std::string lanesAttribute;  // empty = automatic: lanes (also OSM other_tags "lanes")
  double laneWidth = 3.0;      // metres per lane (width = lanes x laneWidth when no width is given)
  double defaultWidth = 4.0;   // metres, for a class missing from the width table
  std::map<std::string, double> widths;  // metres per class, overriding defaultRoadWidths()
  double spacing = 2.0;        // metres: the smoothed centreline is resampled at this spacing, and
                               // the road outline edges are at most this long (> 0)
  double controlSpacing = 10.0;  // metres: equal spacing of the Catmull-Rom control points (thesis
                                 // 6.3: unequal input spacing made jagged splines); 0 = the
                                 // input vertices are the control points
  double profileWindow = 40.0;   // metres: length of the moving average smoothing the heights
                                 // along the road (0 = raw terrain heights)
  double maxCrossSlope = 0.03;   // rise/run: the road surface tilts across with the terrain, at most this
  double skirt = 0.5;            // metres: vertical curb walls below every road outline edge (0 = none)
  double junctionBlend = 20.0;   // metres over which a minor road's profile blends into a major road's
};

// The classes kept by default: roads a car drives on (OSM highway=*; "_link" suffixes match their
// class). Footways, paths, cycleways, steps and bridleways are left out, as in the thesis (5.2).
extern const std::vector<std::string> kDefaultRoadClasses;
// Default road widths in metres per class (OSM highway values, also used for other sources'
// class names): motorway 11, trunk 9, primary 7, secondary 6.5, tertiary 6, unclassified 5,
// residential 5, living_street 4.5, service 3.5, track 3, pedestrian 4, footway/path/cycleway/
// bridleway/steps 2.
const std::map<std::string, double>& defaultRoadWidths();

RoadOptions roadOptionsFromArgs(const Args& args);

// One road (or the part of a road over the terrain) in the terrain's local frame.
struct RoadGeometry {
  std::uint32_t row = 0;     // row in the road PropertyTable (one per source feature)
  double halfWidth = 2.0;    // metres
  int priority = 0;          // higher = wins at junctions (class rank, then width)
  std::vector<geom::Pt> pts; // smoothed centreline, equally spaced (east, north metres)
  std::vector<double> s;     // arc length at each point, metres
  std::vector<double> z;     // smoothed road height at each point (local up, metres)
  std::vector<double> tilt;  // cross slope: height change per metre to the left, |tilt| <= maxCrossSlope
};

struct RoadProjection {
  int road = -1;          // index in RoadNetwork::roads; -1 = none within the search radius
  double dist = 0;        // metres from the centreline
  double offset = 0;      // signed: > 0 to the left of the direction of travel
  double s = 0;           // arc length of the foot point
  double surface = 0;     // road height at the point (offset clamped to the half width)
};

struct RoadNetwork {
  std::vector<RoadGeometry> roads;
  double maxHalfWidth = 0;        // metres, over the roads
  std::vector<geom::Poly2> area;  // union of the road corridors (junctions merged), local metres
  // Built by buildRoads: a bucket grid of the centreline segments.
  struct Index;
  std::shared_ptr<const Index> index;
  // The road whose surface covers (e, n) (|offset| <= halfWidth + tolerance), preferring the
  // highest priority, else the nearest road within `radius` metres; road = -1 when none.
  [[nodiscard]] RoadProjection locate(double e, double n, double radius, double tolerance = 0.05) const;
  // Projection of (e, n) on road `r`.
  [[nodiscard]] RoadProjection project(int r, double e, double n) const;
};

struct RoadBuild {
  RoadNetwork network;
  Mesh surface;  // top surface only (role Roads, no skirt): one piecewise-linear sheet, no overlaps
  Mesh mesh;     // surface + skirt, with feature ids and the property table (the output mesh)
  // Both meshes' roadNetwork: network.roads as data (data/road_network.hpp), with names and classes.
};

// Builds road meshes for `roads` on the terrain meshes of `terrain`: centrelines to the frame,
// class filter, width, equal-spacing resampling, centripetal Catmull-Rom spline, heights from
// the terrain smoothed along the road, cross slope limited, junction profiles blended, corridors
// unioned (GEOS) and triangulated once per 250 m tile. Features that are not lines, or of other
// classes, are skipped with a warning in `diags`. Throws tg::Error when the terrain has no mesh.
RoadBuild buildRoads(const Model& terrain, const FeatureSet& roads, const RoadOptions& options, Diagnostics& diags,
                     const std::string& pointer, const std::string& id);

// A copy of `terrain` with the road mesh (role Roads) added.
std::shared_ptr<Model> addRoads(const Model& terrain, const FeatureSet& roads, const RoadOptions& options, Diagnostics& diags,
                                const std::string& pointer, const std::string& id);

// The terrain corridor of conformTerrainToRoads.
struct ConformOptions {
  double clearance = 0.02;   // metres the terrain stays below the road surface under it (>= 0)
  double sideSlope = 0.5;    // rise/run of the cut and fill slopes beyond the road (> 0); 0.5 = 1:2
  double shoulder = 0.5;     // metres of flat ground at road level beyond each edge
  double ditchWidth = 2.0;   // metres, beyond the shoulder (0 = no ditch)
  double ditchDepth = 0.5;   // metres below the road edge at the ditch's middle (0 = no ditch)
  double maxCorridor = 60.0; // metres beyond the road edge where the terrain may change
};

// Cells changed by conformRaster, and which are under the road (to be meshed at full resolution).
struct ConformResult {
  ElevationRaster raster;
  std::vector<int> owner;      // per cell: >= 0 under (or next to) a road surface, -1 elsewhere
  std::size_t roadCells = 0, corridorCells = 0;
};

// Cut and fill: every cell whose 2x2-cell neighbourhood touches the road surface is set to the
// lowest road height over that neighbourhood minus `clearance` (so the linear terrain between
// cell centres is below the road everywhere, within float rounding); beyond, the ground is at the
// nearest road edge height, then the ditch, then joins the original ground with the side slope.
// `frame` maps raster cell centres (raster CRS = frame CRS, or reprojected) to the road's local
// metres. NoData cells stay NoData.
ConformResult conformRaster(const ElevationRaster& raster, const LocalFrame& frame, const RoadBuild& roads,
                            const ConformOptions& options);

// LiDAR refinement of centrelines (thesis 5.2 with the extensions measured in docs/roads.md).
struct ExtractOptions {
  double scanSpacing = 2.0;     // metres between scan lines along the centreline (> 0)
  double searchHalfWidth = 15.0;  // metres the scan line reaches either side of the centreline
  double band = 1.0;            // metres: points within band/2 of the scan line are projected on it
  double sectionWidth = 0.5;    // metres per resampled cross-section section (the thesis's n = length / this)
  double minWidth = 2.5;        // metres: narrower flat runs are not roads
  double maxWidth = 14.0;       // metres: wider flat runs are fields, not roads (thesis fig. 6.10)
  double minEdgeDrop = 0.08;    // metres: a road candidate needs a kerb or ditch this deep on one side
                                // at least (flat-field false positives); 0 = thesis behaviour
  int edgeSides = 2;            // sides of a candidate that need the minEdgeDrop (1 or 2)
  double elevationWeight = 2.0; // candidate score = length + weight x (its height - cross-section median)
  double proximityWeight = 1.0; // score penalty per metre between the candidate's middle and the centreline
  double maxShift = 2.0;        // metres a midpoint may be from the median of its +-5 neighbours
  double maxRoughness = 0.05;   // metres: RMS of the candidate's points about their least-squares
                                // line (a road is planar across); 0 = not checked
  bool useIntensity = true;     // narrow runs to the darker intensity class, reject lighter runs (when there is contrast)
  bool skipJunctions = true;    // scan lines crossing another road's corridor are not used (fig. 6.9)
  double minAccepted = 0.3;     // share of accepted scan lines below which the road is left as it was
  std::vector<int> classes = {2, 11};  // LAS classes read as ground
};

struct ScanLine {
  geom::Pt station;          // on the input centreline
  bool accepted = false;
  std::string rejected;      // why not: "few points", "no candidate", "too narrow", "too wide", "flat field", "rough", "junction", "outlier"
  geom::Pt mid{};            // midpoint of the chosen candidate (accepted, and before filtering)
  double width = 0;
};

struct ExtractedRoad {
  std::size_t feature = 0;          // index in the input FeatureSet
  std::vector<ScanLine> scans;
  std::vector<geom::Pt> centreline; // refined, smoothed (+-3 window, listing 5.2), CRS of the features
  double width = 0;                 // metres: mean of the middle half of the accepted scan lines' widths (0 when not refined)
  bool refined = false;
};

// Runs the extraction for every line feature (in the features' CRS, which must be metric and
// match the cloud's after reprojection). Returns one entry per line feature.
std::vector<ExtractedRoad> extractRoads(const FeatureSet& roads, const PointCloud& cloud, const ExtractOptions& options,
                                        Diagnostics& diags, const std::string& pointer, const std::string& id);

// The refined features: the input's fields plus width (set, or added), tg_scan_accepted (share),
// tg_refined (1/0); the geometry replaced by the refined centreline when refined.
FeatureSet refinedFeatures(const FeatureSet& roads, const std::vector<ExtractedRoad>& extracted);

}  // namespace tg
