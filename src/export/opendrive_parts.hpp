#pragma once
// Internal to the OpenDRIVE writer (export/opendrive.cpp, export/opendrive_junctions.cpp): the
// curves and profile pieces both build, and the junction plan (ASAM OpenDRIVE 1.6.0 section 10,
// junctions; 8.3 road linkage): where roads meet, how they are cut there, which road pieces enter
// each junction, and the connecting roads between them. No XML here; opendrive.cpp writes it.
//
// Coordinates are the network's: (east, north, up) metres; headings radians counter-clockwise
// from east; s metres along a reference line.
#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <vector>

#include "data/road_network.hpp"

namespace tg::odr {

using P2 = std::array<double, 2>;

// The plane cubic P(p) = P0 + B p + C p^2 + D p^3, p in [0, 1].
struct Cubic2 {
  P2 p0{}, b{}, c{}, d{};
  [[nodiscard]] P2 at(double p) const {
    return {p0[0] + p * (b[0] + p * (c[0] + p * d[0])), p0[1] + p * (b[1] + p * (c[1] + p * d[1]))};
  }
  [[nodiscard]] P2 derivative(double p) const {
    return {b[0] + p * (2 * c[0] + 3 * p * d[0]), b[1] + p * (2 * c[1] + 3 * p * d[1])};
  }
  [[nodiscard]] double speed(double p) const {
    const P2 v = derivative(p);
    return std::hypot(v[0], v[1]);
  }
  // Arc length from pa to pb (5-point Gauss-Legendre).
  [[nodiscard]] double length(double pa, double pb) const;
};

// The cubic Hermite curve from p0 to p1 with tangents L t0 and L t1 (t0, t1 unit vectors).
Cubic2 hermite(const P2& p0, const P2& t0, const P2& p1, const P2& t1, double L);

// Unit tangents of a polyline: central differences inside, second-order one-sided at the ends.
std::vector<P2> tangents(const std::vector<P2>& p);

// A scalar cubic a + b ds + c ds^2 + d ds^3 from s on.
struct Piece {
  double s = 0, a = 0, b = 0, c = 0, d = 0;
  [[nodiscard]] double at(double x) const {
    const double u = x - s;
    return a + u * (b + u * (c + u * d));
  }
  [[nodiscard]] double slope(double x) const {
    const double u = x - s;
    return b + u * (2 * c + 3 * u * d);
  }
};

// Greedy cubic Hermite pieces through (xs[k], v[k]) (xs increasing), each within `tol` of the
// values between its ends; slopes are finite differences, or `slope0` / `slope1` at the first and
// last point when given (non-null). `maxErr` grows by the largest error.
std::vector<Piece> fitScalar(const std::vector<double>& xs, const std::vector<double>& v, double tol, double& maxErr,
                             const double* slope0 = nullptr, const double* slope1 = nullptr);

// The point of the polyline l nearest to q: its distance, the segment it lies on (l[segment] to
// l[segment + 1]), its fraction t of that segment and its arc length s from l's start. An empty
// or one-point polyline: distance 1e300.
struct NearestPoint {
  double dist = 1e300, t = 0, s = 0;
  std::size_t segment = 0;
};
NearestPoint nearestOnPolyline(const std::vector<P2>& l, const P2& q);

// Distance from q to the polyline l, and the arc length sAt of the nearest point.
double distToPolyline(const std::vector<P2>& l, const P2& q, double& sAt);

// ---- the junction plan ---------------------------------------------------------------------

// What one end of a road piece links to.
struct EndLink {
  enum class Kind { None, Road, Junction };
  Kind kind = Kind::None;
  std::size_t id = 0;       // index of the other piece (Road) or of the junction (Junction)
  bool contactEnd = false;  // Road: the other piece's contact point is its end (else its start)
};

// A part of a centreline between junctions (or the road's ends): its points [i0, i1].
struct RoadPiece {
  std::size_t road = 0;  // index into the roads planNetwork took
  std::size_t i0 = 0, i1 = 0;
  EndLink predecessor, successor;
};

// An incoming road of a junction: a piece and which of its ends is at the junction.
struct Arm {
  std::size_t piece = 0;
  bool atEnd = false;  // the piece's end (true) or start
};

struct JunctionPlan {
  P2 centre{};          // mean of the meeting points merged into it
  double radius = 0;    // metres: the incoming roads are cut this far from the meeting points
  std::vector<Arm> arms;  // >= 2
};

struct NetworkPlan {
  std::vector<RoadPiece> pieces;       // in road order, each road's pieces in s order
  std::vector<JunctionPlan> junctions;
  std::size_t links = 0;               // road-to-road links (two ends meeting in line)
  std::size_t meetings = 0;            // meeting places found (before merging close ones)
  std::size_t unresolved = 0;          // meeting places that gave no junction (fewer than 2 roads left there)
};

// Finds where roads meet and plans the cut: two ends within `linkDistance` facing each other
// are linked road to road; three or more ends, two ends at an angle (over 30 degrees), an end
// within both half widths of another road's centreline (T) and two crossing centrelines (X) are
// meeting places. Meeting places within the larger one's radius, or leaving less than
// `minPiece` of road between their cuts, are one junction; a junction's radius is 1.2 x (the two
// largest half widths of its roads) + 1 m, more where two roads meet at an acute angle (so that
// each road's corners clear the other road: opendrive_junctions.cpp radiusOf); each road is cut that far
// either side of its meeting points (at the centreline point at or beyond it). Pieces shorter
// than 1 m next to a junction are dropped.
NetworkPlan planNetwork(const std::vector<const RoadCentreline*>& roads, double linkDistance, double minPiece = 4.0);

// The end of an incoming road at a junction, as written: position, heading into the junction,
// and along that direction the elevation, its slope, the superelevation and the lane width.
struct ArmEnd {
  P2 at{};
  double hdg = 0, z = 0, dz = 0, superelevation = 0, width = 0;
};

// A connecting road from arm `from` (its start) to arm `to` (its end) of a junction: a cubic
// Hermite reference line from `from`'s end (heading into the junction) to `to`'s end (heading out
// of it), tangent lengths the chord; elevation through the road surface (`surface`) between the
// two ends' heights with their slopes; superelevation and lane width from one end's to the other.
struct ConnectingRoad {
  std::size_t junction = 0;
  Arm from, to;
  Cubic2 curve;
  double length = 0;
  std::vector<Piece> elevation, superelevation, width;
};

ConnectingRoad connect(const ArmEnd& a, const ArmEnd& b, const std::function<double(const P2&)>& surface, double heightTolerance,
                       double& maxHeightError);

// The height of the road surface at q as meshed (ops/roads.cpp): z + tilt x offset of the highest
// priority road whose corridor covers q (the nearer of equal priorities), else of the nearest road.
double roadSurfaceHeight(const std::vector<const RoadCentreline*>& roads, const P2& q);

}  // namespace tg::odr
