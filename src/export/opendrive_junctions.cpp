// OpenDRIVE junctions (export/opendrive_parts.hpp; ASAM OpenDRIVE 1.6.0 section 10.1-10.4,
// junctions with incoming, connecting and outgoing roads; 8.3 road linkage): where the
// centrelines of addRoadsToMesh meet, the cut of the roads at each junction's border and the
// connecting roads between its incoming roads (10.2: a connecting road's predecessor and
// successor are incoming roads; its reference line starts where the incoming road ends, with
// its heading, and ends on the outgoing road's start, with its heading).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "export/opendrive_parts.hpp"

namespace tg::odr {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct End {
  std::size_t road = 0;
  bool atEnd = false;  // false: the road's start
  P2 at{}, out{};      // position; unit direction pointing out of the road
};

struct Touch {
  std::size_t road = 0;
  double s = 0;  // metres along the road's centreline
};

// A meeting place: where roads touch, and the junction radius its roads need.
struct Event {
  P2 at{};
  std::vector<Touch> touches;
  double radius = 0;
};

struct RoadLink {
  std::optional<std::size_t> road;  // the other road
  bool contactEnd = false;
};

std::size_t root(std::vector<std::size_t>& uf, std::size_t a) {
  while (uf[a] != a) a = uf[a] = uf[uf[a]];
  return a;
}

// Unit direction of road r at s (its polyline segment there).
P2 directionAt(const RoadCentreline& r, double s) {
  const auto it = std::upper_bound(r.s.begin(), r.s.end(), s);
  const std::size_t i = std::min<std::size_t>(it == r.s.begin() ? 0 : static_cast<std::size_t>(it - r.s.begin()) - 1, r.s.size() - 2);
  const double de = r.pts[i + 1][0] - r.pts[i][0], dn = r.pts[i + 1][1] - r.pts[i][1], L = std::hypot(de, dn);
  return L > 0 ? P2{de / L, dn / L} : P2{1, 0};
}

// 1.2 x the sum of the two largest half widths of the roads touching, + 1 m; more where two
// roads meet at an acute angle, so that each road's corners clear the other road: where road A
// meets road B's side at the angle theta (15 degrees at least) hwB / sin(theta) + hwA / tan(theta)
// + 1 m along A; where both end, at the angle phi between them, max(hwA, hwB) / tan(phi / 2) + 1 m.
double radiusOf(const std::vector<const RoadCentreline*>& roads, const std::vector<Touch>& t) {
  constexpr double minAngle = 15.0 * kPi / 180.0;
  double h1 = 0, h2 = 0, angular = 0;
  auto atEndOf = [&](const Touch& x) { return x.s <= 1e-6 || x.s >= roads[x.road]->s.back() - 1e-6; };
  std::vector<std::size_t> seen;
  for (const Touch& x : t) {
    const RoadCentreline& A = *roads[x.road];
    for (const Touch& y : t) {
      if (y.road == x.road) continue;
      const RoadCentreline& B = *roads[y.road];
      const P2 a = directionAt(A, x.s), b = directionAt(B, y.s);
      if (!atEndOf(y)) {
        const double sn = std::max(std::fabs(a[0] * b[1] - a[1] * b[0]), std::sin(minAngle));
        angular = std::max(angular, B.halfWidth / sn + A.halfWidth * std::sqrt(std::max(0.0, 1 - sn * sn)) / sn + 1.0);
      } else if (atEndOf(x)) {
        // both away from the meeting place
        const double sa = x.s <= 1e-6 ? 1.0 : -1.0, sb = y.s <= 1e-6 ? 1.0 : -1.0;
        const double phi = std::max(std::acos(std::clamp(sa * sb * (a[0] * b[0] + a[1] * b[1]), -1.0, 1.0)), minAngle);
        angular = std::max(angular, std::max(A.halfWidth, B.halfWidth) / std::tan(phi / 2) + 1.0);
      }
    }
    if (std::find(seen.begin(), seen.end(), x.road) != seen.end()) continue;
    seen.push_back(x.road);
    const double h = A.halfWidth;
    if (h > h1) h2 = h1, h1 = h;
    else if (h > h2) h2 = h;
  }
  return std::max(1.2 * (h1 + h2) + 1.0, angular);
}

P2 pointAt(const RoadCentreline& r, double s) {
  const auto it = std::upper_bound(r.s.begin(), r.s.end(), s);
  const std::size_t i = std::min<std::size_t>(it == r.s.begin() ? 0 : static_cast<std::size_t>(it - r.s.begin()) - 1, r.s.size() - 2);
  const double L = r.s[i + 1] - r.s[i], u = L > 0 ? std::clamp((s - r.s[i]) / L, 0.0, 1.0) : 0.0;
  return {r.pts[i][0] + u * (r.pts[i + 1][0] - r.pts[i][0]), r.pts[i][1] + u * (r.pts[i + 1][1] - r.pts[i][1])};
}

// Road ends: links (two ends in line) and meeting places of ends (three or more, or two at an
// angle), T meetings (an end on another road's side).
void endMeetings(const std::vector<const RoadCentreline*>& roads, double linkDistance, std::vector<RoadLink>& starts,
                 std::vector<RoadLink>& endsOut, std::vector<Event>& events, std::size_t& links) {
  std::vector<End> ends;
  for (std::size_t k = 0; k < roads.size(); ++k) {
    const auto& p = roads[k]->pts;
    const std::vector<P2> t = tangents(p);
    ends.push_back({k, false, p.front(), {-t.front()[0], -t.front()[1]}});
    ends.push_back({k, true, p.back(), t.back()});
  }
  auto sOf = [&](const End& e) { return e.atEnd ? roads[e.road]->s.back() : 0.0; };
  std::vector<std::size_t> uf(ends.size());
  std::iota(uf.begin(), uf.end(), 0);
  std::vector<std::size_t> degree(ends.size(), 0);
  for (std::size_t a = 0; a < ends.size(); ++a)
    for (std::size_t b = a + 1; b < ends.size(); ++b)
      if (ends[a].road != ends[b].road && std::hypot(ends[a].at[0] - ends[b].at[0], ends[a].at[1] - ends[b].at[1]) <= linkDistance) {
        uf[root(uf, a)] = root(uf, b);
        ++degree[a], ++degree[b];
      }
  std::vector<std::vector<std::size_t>> groups(ends.size());
  for (std::size_t a = 0; a < ends.size(); ++a) groups[root(uf, a)].push_back(a);
  for (const auto& g : groups) {
    if (g.size() < 2) continue;
    if (g.size() == 2) {
      const End& A = ends[g[0]];
      const End& B = ends[g[1]];
      if (A.out[0] * B.out[0] + A.out[1] * B.out[1] <= -std::cos(30.0 * kPi / 180.0)) {
        (A.atEnd ? endsOut[A.road] : starts[A.road]) = {B.road, B.atEnd};
        (B.atEnd ? endsOut[B.road] : starts[B.road]) = {A.road, A.atEnd};
        ++links;
        continue;
      }
    }
    Event e;
    for (std::size_t a : g) {
      e.at[0] += ends[a].at[0] / static_cast<double>(g.size());
      e.at[1] += ends[a].at[1] / static_cast<double>(g.size());
      e.touches.push_back({ends[a].road, sOf(ends[a])});
    }
    events.push_back(e);
  }
  // Ends on another road's side (T junctions): an end meeting no other end, within both half
  // widths of another centreline (within them of its end: the two ends meet).
  for (std::size_t a = 0; a < ends.size(); ++a) {
    if (degree[a] != 0) continue;
    const End& A = ends[a];
    for (std::size_t k = 0; k < roads.size(); ++k) {
      if (k == A.road) continue;
      double sAt = 0;
      const double d = distToPolyline(roads[k]->pts, A.at, sAt);
      const double reach = roads[k]->halfWidth + roads[A.road]->halfWidth;
      if (d <= reach) {
        // near the other road's end: the two ends meet (a gap, a bend), no T
        const double len = roads[k]->s.back(), sT = sAt <= reach ? 0.0 : sAt >= len - reach ? len : sAt;
        events.push_back({pointAt(*roads[k], sAt), {{A.road, sOf(A)}, {k, sT}}, 0.0});
        break;
      }
    }
  }
}

// Crossings: centrelines of two roads that cut each other (X junctions), once per crossing.
void crossings(const std::vector<const RoadCentreline*>& roads, std::vector<Event>& events) {
  std::vector<std::array<double, 4>> boxes;
  for (const RoadCentreline* r : roads) {
    std::array<double, 4> bb{1e300, 1e300, -1e300, -1e300};
    for (const P2& q : r->pts) bb = {std::min(bb[0], q[0]), std::min(bb[1], q[1]), std::max(bb[2], q[0]), std::max(bb[3], q[1])};
    boxes.push_back(bb);
  }
  auto orient = [](const P2& p, const P2& q, const P2& r) { return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]); };
  for (std::size_t i = 0; i < roads.size(); ++i)
    for (std::size_t j = i + 1; j < roads.size(); ++j) {
      if (boxes[i][0] > boxes[j][2] || boxes[j][0] > boxes[i][2] || boxes[i][1] > boxes[j][3] || boxes[j][1] > boxes[i][3]) continue;
      const auto& a = roads[i]->pts;
      const auto& b = roads[j]->pts;
      for (std::size_t u = 0; u + 1 < a.size(); ++u) {
        const double ax0 = std::min(a[u][0], a[u + 1][0]), ax1 = std::max(a[u][0], a[u + 1][0]);
        const double ay0 = std::min(a[u][1], a[u + 1][1]), ay1 = std::max(a[u][1], a[u + 1][1]);
        if (ax1 < boxes[j][0] || ax0 > boxes[j][2] || ay1 < boxes[j][1] || ay0 > boxes[j][3]) continue;
        for (std::size_t v = 0; v + 1 < b.size(); ++v) {
          if (std::max(b[v][0], b[v + 1][0]) < ax0 || std::min(b[v][0], b[v + 1][0]) > ax1 || std::max(b[v][1], b[v + 1][1]) < ay0 ||
              std::min(b[v][1], b[v + 1][1]) > ay1)
            continue;
          const double o1 = orient(a[u], a[u + 1], b[v]), o2 = orient(a[u], a[u + 1], b[v + 1]);
          const double o3 = orient(b[v], b[v + 1], a[u]), o4 = orient(b[v], b[v + 1], a[u + 1]);
          if (!(((o1 > 0) != (o2 > 0)) && ((o3 > 0) != (o4 > 0)) && o1 != 0 && o2 != 0 && o3 != 0 && o4 != 0)) continue;
          const double ta = o3 / (o3 - o4), tb = o1 / (o1 - o2);
          Event e;
          e.at = {a[u][0] + ta * (a[u + 1][0] - a[u][0]), a[u][1] + ta * (a[u + 1][1] - a[u][1])};
          e.touches = {{i, roads[i]->s[u] + ta * (roads[i]->s[u + 1] - roads[i]->s[u])},
                       {j, roads[j]->s[v] + tb * (roads[j]->s[v + 1] - roads[j]->s[v])}};
          events.push_back(e);
        }
      }
    }
}

struct Interval {
  double lo = 0, hi = 0;
  std::size_t group = 0;
};

// Per road the cut intervals [first touch - radius, last touch + radius] of each group of
// events (uf roots), sorted.
std::vector<std::vector<Interval>> intervals(const std::vector<const RoadCentreline*>& roads, const std::vector<Event>& events,
                                             std::vector<std::size_t>& uf, std::vector<double>& groupRadius) {
  groupRadius.assign(events.size(), 0.0);
  for (std::size_t e = 0; e < events.size(); ++e) {
    const std::size_t g = root(uf, e);
    groupRadius[g] = std::max(groupRadius[g], events[e].radius);
  }
  std::vector<std::vector<Interval>> out(roads.size());
  for (std::size_t e = 0; e < events.size(); ++e) {
    const std::size_t g = root(uf, e);
    for (const Touch& t : events[e].touches) {
      auto& v = out[t.road];
      auto it = std::find_if(v.begin(), v.end(), [&](const Interval& x) { return x.group == g; });
      if (it == v.end()) v.push_back({t.s, t.s, g});
      else it->lo = std::min(it->lo, t.s), it->hi = std::max(it->hi, t.s);
    }
  }
  for (auto& v : out) {
    for (Interval& x : v) x.lo -= groupRadius[x.group], x.hi += groupRadius[x.group];
    std::sort(v.begin(), v.end(), [](const Interval& a, const Interval& b) { return a.lo < b.lo; });
  }
  return out;
}

}  // namespace

NetworkPlan planNetwork(const std::vector<const RoadCentreline*>& roads, double linkDistance, double minPiece) {
  NetworkPlan plan;
  std::vector<RoadLink> starts(roads.size()), endsOut(roads.size());
  std::vector<Event> events;
  endMeetings(roads, linkDistance, starts, endsOut, events, plan.links);
  crossings(roads, events);
  for (Event& e : events) e.radius = radiusOf(roads, e.touches);
  plan.meetings = events.size();

  // One junction for meeting places inside each other's radius, or leaving a piece of road
  // shorter than minPiece between them.
  std::vector<std::size_t> uf(events.size());
  std::iota(uf.begin(), uf.end(), 0);
  for (std::size_t a = 0; a < events.size(); ++a)
    for (std::size_t b = a + 1; b < events.size(); ++b)
      if (std::hypot(events[a].at[0] - events[b].at[0], events[a].at[1] - events[b].at[1]) < std::max(events[a].radius, events[b].radius))
        uf[root(uf, a)] = root(uf, b);
  std::vector<double> groupRadius;
  std::vector<std::vector<Interval>> cuts;
  for (bool changed = true; changed;) {
    changed = false;
    cuts = intervals(roads, events, uf, groupRadius);
    for (const auto& v : cuts)
      for (std::size_t k = 0; k + 1 < v.size(); ++k) {
        double hi = v[k].hi;
        for (std::size_t m = 0; m <= k; ++m) hi = std::max(hi, v[m].hi);
        if (v[k + 1].lo < hi + minPiece && root(uf, v[k + 1].group) != root(uf, v[k].group)) {
          uf[root(uf, v[k + 1].group)] = root(uf, v[k].group);
          changed = true;
        }
      }
  }

  // The pieces between the cuts: from the first centreline point at or after a cut's end to the
  // last at or before the next cut's start.
  constexpr std::size_t none = static_cast<std::size_t>(-1);
  std::vector<std::size_t> first(roads.size(), none), last(roads.size(), none);
  for (std::size_t k = 0; k < roads.size(); ++k) {
    const RoadCentreline& r = *roads[k];
    const auto& s = r.s;
    const std::size_t n = s.size();
    double from = 0;
    std::optional<std::size_t> fromGroup;
    auto piece = [&](double lo, double hi, std::optional<std::size_t> g0, std::optional<std::size_t> g1) {
      std::size_t i0 = 0, i1 = n - 1;
      if (g0) i0 = static_cast<std::size_t>(std::lower_bound(s.begin(), s.end(), lo) - s.begin());
      if (g1) {
        const auto it = std::upper_bound(s.begin(), s.end(), hi);
        if (it == s.begin()) return;
        i1 = static_cast<std::size_t>(it - s.begin()) - 1;
      }
      if (i0 >= n || i1 <= i0 || ((g0 || g1) && s[i1] - s[i0] < 1.0)) return;
      RoadPiece p;
      p.road = k;
      p.i0 = i0;
      p.i1 = i1;
      if (g0) p.predecessor = {EndLink::Kind::Junction, *g0, false};
      if (g1) p.successor = {EndLink::Kind::Junction, *g1, false};
      if (first[k] == none && i0 == 0) first[k] = plan.pieces.size();
      if (i1 == n - 1) last[k] = plan.pieces.size();
      plan.pieces.push_back(p);
    };
    for (const Interval& x : cuts[k]) {
      const std::size_t g = root(uf, x.group);
      if (fromGroup && *fromGroup == g) {  // a road meeting one junction twice: one cut
        from = std::max(from, x.hi);
        continue;
      }
      piece(from, x.lo, fromGroup, g);
      from = std::max(from, x.hi);
      fromGroup = g;
    }
    piece(from, s.back(), fromGroup, std::nullopt);
  }

  // Road-to-road links, where both linked ends survived the cuts.
  for (RoadPiece& p : plan.pieces) {
    auto map = [&](const RoadLink& l, EndLink& out) {
      if (!l.road || out.kind != EndLink::Kind::None) return;
      const std::size_t q = l.contactEnd ? last[*l.road] : first[*l.road];
      if (q == none) return;
      const EndLink& back = l.contactEnd ? plan.pieces[q].successor : plan.pieces[q].predecessor;
      if (back.kind == EndLink::Kind::Junction) return;
      out = {EndLink::Kind::Road, q, l.contactEnd};
    };
    if (p.i0 == 0) map(starts[p.road], p.predecessor);
    if (p.i1 + 1 == roads[p.road]->pts.size()) map(endsOut[p.road], p.successor);
  }
  plan.links = 0;
  for (const RoadPiece& p : plan.pieces) plan.links += (p.predecessor.kind == EndLink::Kind::Road) + (p.successor.kind == EndLink::Kind::Road);
  plan.links /= 2;

  // Junctions: the groups with two or more incoming pieces, numbered in order of appearance.
  std::vector<std::size_t> index(events.size(), none);
  std::vector<std::vector<Arm>> arms(events.size());
  for (std::size_t i = 0; i < plan.pieces.size(); ++i) {
    const RoadPiece& p = plan.pieces[i];
    if (p.predecessor.kind == EndLink::Kind::Junction) arms[p.predecessor.id].push_back({i, false});
    if (p.successor.kind == EndLink::Kind::Junction) arms[p.successor.id].push_back({i, true});
  }
  std::vector<bool> counted(events.size(), false);
  for (std::size_t e = 0; e < events.size(); ++e) {
    const std::size_t g = root(uf, e);
    if (counted[g]) continue;
    counted[g] = true;
    if (arms[g].size() < 2) {
      ++plan.unresolved;
      continue;
    }
    index[g] = plan.junctions.size();
    JunctionPlan j;
    j.radius = groupRadius[g];
    j.arms = arms[g];
    std::size_t n = 0;
    for (std::size_t f = 0; f < events.size(); ++f)
      if (root(uf, f) == g) j.centre = {j.centre[0] + events[f].at[0], j.centre[1] + events[f].at[1]}, ++n;
    j.centre = {j.centre[0] / static_cast<double>(n), j.centre[1] / static_cast<double>(n)};
    plan.junctions.push_back(j);
  }
  for (RoadPiece& p : plan.pieces)
    for (EndLink* l : {&p.predecessor, &p.successor})
      if (l->kind == EndLink::Kind::Junction) {
        if (index[l->id] == none) *l = {};
        else l->id = index[l->id];
      }
  return plan;
}

ConnectingRoad connect(const ArmEnd& a, const ArmEnd& b, const std::function<double(const P2&)>& surface, double heightTolerance,
                       double& maxHeightError) {
  ConnectingRoad c;
  const P2 t0 = {std::cos(a.hdg), std::sin(a.hdg)};
  const P2 t1 = {-std::cos(b.hdg), -std::sin(b.hdg)};  // out of the junction at b
  const double chord = std::hypot(b.at[0] - a.at[0], b.at[1] - a.at[1]);
  c.curve = hermite(a.at, t0, b.at, t1, std::max(chord, 1.0));
  // Stations about every metre of the curve: the heights of the road surface inside, the two
  // roads' own heights at the ends (with their slopes, so the elevation is C1 across both).
  const int n = std::max(8, static_cast<int>(std::ceil(chord)));
  std::vector<double> xs(static_cast<std::size_t>(n) + 1, 0.0), zs(xs.size(), 0.0);
  for (int k = 1; k <= n; ++k) {
    const double p0 = static_cast<double>(k - 1) / n, p1 = static_cast<double>(k) / n;
    xs[static_cast<std::size_t>(k)] = xs[static_cast<std::size_t>(k) - 1] + c.curve.length(p0, p1);
    if (k < n) zs[static_cast<std::size_t>(k)] = surface(c.curve.at(p1));
  }
  zs.front() = a.z;
  zs.back() = b.z;
  c.length = xs.back();
  const double m0 = a.dz, m1 = -b.dz, flat = 0.0;
  c.elevation = fitScalar(xs, zs, heightTolerance, maxHeightError, &m0, &m1);
  double ignored = 0;
  const std::vector<double> ends = {0.0, c.length};
  c.superelevation = fitScalar(ends, {a.superelevation, -b.superelevation}, 1.0, ignored, &flat, &flat);
  c.width = fitScalar(ends, {a.width, b.width}, 1.0, ignored, &flat, &flat);
  return c;
}

double roadSurfaceHeight(const std::vector<const RoadCentreline*>& roads, const P2& q) {
  double coverZ = 0, coverDist = 1e300, nearZ = 0, nearDist = 1e300;
  int coverPriority = 0;
  bool covered = false;
  for (const RoadCentreline* r : roads) {
    const NearestPoint n = nearestOnPolyline(r->pts, q);
    if (n.dist >= 1e300) continue;
    const double best = n.dist, t = n.t;
    const std::size_t i = n.segment;
    const P2& a = r->pts[i];
    const P2& b = r->pts[i + 1];
    const double de = b[0] - a[0], dn = b[1] - a[1], L = std::sqrt(de * de + dn * dn);
    const double offset = L > 0 ? (de * (q[1] - a[1]) - dn * (q[0] - a[0])) / L : 0.0;
    const double tilt = r->tilt[i] + t * (r->tilt[i + 1] - r->tilt[i]);
    const double z = r->z[i] + t * (r->z[i + 1] - r->z[i]) + tilt * std::clamp(offset, -r->halfWidth, r->halfWidth);
    if (best < nearDist) nearDist = best, nearZ = z;
    if (best <= r->halfWidth && (!covered || r->priority > coverPriority || (r->priority == coverPriority && best < coverDist))) {
      covered = true;
      coverPriority = r->priority;
      coverDist = best;
      coverZ = z;
    }
  }
  return covered ? coverZ : nearZ;
}

}  // namespace tg::odr
