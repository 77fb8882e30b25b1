// ASAM OpenDRIVE 1.6 writer (export/opendrive.hpp): paramPoly3 reference lines, cubic elevation,
// superelevation and lane width records fitted to the centrelines of addRoadsToMesh with error
// control; elements in the order of the OpenDRIVE 1.6 XML schema (opendrive_16_core.xsd /
// opendrive_16_road.xsd / opendrive_16_lane.xsd: header, road; within a road link, type,
// planView, elevationProfile, lateralProfile, lanes, userData).
#include "export/opendrive.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <ctime>
#include <optional>

#include "core/diagnostics.hpp"

namespace tg {
namespace {

using P2 = std::array<double, 2>;

// Appends the shortest decimal that reads back as exactly `v`.
void put(std::string& s, double v) {
  if (v == 0.0 || !std::isfinite(v)) v = 0.0;  // no "-0"
  std::array<char, 40> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  s.append(buf.data(), r.ptr);
}

void attr(std::string& s, const char* name, double v) {
  s += ' ';
  s += name;
  s += "=\"";
  put(s, v);
  s += '"';
}

std::string escaped(const std::string& t) {
  std::string o;
  for (char ch : t) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        // XML 1.0 has no control characters but tab, newline, return
        if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t' && ch != '\n' && ch != '\r') o += ' ';
        else o += ch;
    }
  }
  return o;
}

void sattr(std::string& s, const char* name, const std::string& v) {
  s += ' ';
  s += name;
  s += "=\"";
  s += escaped(v);
  s += '"';
}

// ---- cubic Hermite pieces ------------------------------------------------------------------

// Unit tangents of a polyline: central differences inside, second-order one-sided at the ends.
std::vector<P2> tangents(const std::vector<P2>& p) {
  const std::size_t n = p.size();
  std::vector<P2> t(n, P2{1, 0});
  for (std::size_t k = 0; k < n; ++k) {
    P2 d;
    if (n == 2) {
      d = {p[1][0] - p[0][0], p[1][1] - p[0][1]};
    } else if (k == 0) {
      d = {-3 * p[0][0] + 4 * p[1][0] - p[2][0], -3 * p[0][1] + 4 * p[1][1] - p[2][1]};
    } else if (k + 1 == n) {
      d = {3 * p[k][0] - 4 * p[k - 1][0] + p[k - 2][0], 3 * p[k][1] - 4 * p[k - 1][1] + p[k - 2][1]};
    } else {
      d = {p[k + 1][0] - p[k - 1][0], p[k + 1][1] - p[k - 1][1]};
    }
    const double L = std::hypot(d[0], d[1]);
    if (L > 0) t[k] = {d[0] / L, d[1] / L};
    else if (k > 0) t[k] = t[k - 1];
  }
  return t;
}

// The plane cubic P(p) = P0 + B p + C p^2 + D p^3, p in [0, 1], from P0 to P1 with tangents
// L T0 and L T1.
struct Cubic2 {
  P2 p0, b, c, d;
  [[nodiscard]] P2 at(double p) const {
    return {p0[0] + p * (b[0] + p * (c[0] + p * d[0])), p0[1] + p * (b[1] + p * (c[1] + p * d[1]))};
  }
  [[nodiscard]] double speed(double p) const {
    const double dx = b[0] + p * (2 * c[0] + 3 * p * d[0]), dy = b[1] + p * (2 * c[1] + 3 * p * d[1]);
    return std::hypot(dx, dy);
  }
  // Arc length from pa to pb (5-point Gauss-Legendre: exact to rounding over centreline spacings).
  [[nodiscard]] double length(double pa, double pb) const {
    static constexpr double x[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640, 0.9061798459386640};
    static constexpr double w[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665, 0.2369268850561891, 0.2369268850561891};
    const double h = (pb - pa) / 2, m = (pa + pb) / 2;
    double sum = 0;
    for (int i = 0; i < 5; ++i) sum += w[i] * speed(m + h * x[i]);
    return sum * h;
  }
};

Cubic2 hermite(const P2& p0, const P2& t0, const P2& p1, const P2& t1, double L) {
  Cubic2 c;
  c.p0 = p0;
  for (int k = 0; k < 2; ++k) {
    c.b[k] = L * t0[k];
    c.c[k] = 3 * (p1[k] - p0[k]) - 2 * L * t0[k] - L * t1[k];
    c.d[k] = 2 * (p0[k] - p1[k]) + L * t0[k] + L * t1[k];
  }
  return c;
}

struct PlanPiece {
  std::size_t i = 0, j = 0;  // centreline points it spans
  Cubic2 curve;
  double s = 0, length = 0;
};

// The reference line: greedy spans, each as long as its Hermite curve stays within `tol` of the
// centreline points between its ends. Fills `sRef` (each point's s on the reference line) and
// `maxErr`.
std::vector<PlanPiece> fitPlan(const RoadCentreline& r, double tol, double maxLen, std::vector<double>& sRef, double& maxErr) {
  const auto& p = r.pts;
  const std::size_t n = p.size();
  const std::vector<P2> t = tangents(p);
  // Distance of the points between i and j from the curve at their parameter; +inf when p is
  // farther than alongTol from arc length there (readers that take p = ds / length, and those
  // that integrate the arc length, then agree).
  const double alongTol = 5 * tol;
  auto spanError = [&](std::size_t i, std::size_t j, const Cubic2& c) {
    double e = 0;
    const double L = r.s[j] - r.s[i];
    std::vector<double> arc(j - i + 1, 0.0);
    for (std::size_t m = i + 1; m <= j; ++m) {
      const double pm = (r.s[m] - r.s[i]) / L;
      arc[m - i] = arc[m - i - 1] + c.length((r.s[m - 1] - r.s[i]) / L, pm);
      if (m < j) {
        const P2 q = c.at(pm);
        e = std::max(e, std::hypot(q[0] - p[m][0], q[1] - p[m][1]));
      }
    }
    const double total = arc.back();
    for (std::size_t m = i + 1; m < j; ++m)
      if (std::fabs(arc[m - i] - total * (r.s[m] - r.s[i]) / L) > alongTol) return 1e300;
    return e;
  };
  std::vector<PlanPiece> out;
  sRef.assign(n, 0.0);
  double S = 0;
  std::size_t i = 0;
  while (i + 1 < n) {
    std::size_t j = i + 1;
    double err = 0;
    for (std::size_t k = i + 2; k < n && r.s[k] - r.s[i] <= maxLen; ++k) {
      const double e = spanError(i, k, hermite(p[i], t[i], p[k], t[k], r.s[k] - r.s[i]));
      if (e > tol) break;
      j = k;
      err = e;
    }
    PlanPiece pc;
    pc.i = i;
    pc.j = j;
    pc.curve = hermite(p[i], t[i], p[j], t[j], r.s[j] - r.s[i]);
    pc.s = S;
    const double L = r.s[j] - r.s[i];
    double pPrev = 0, acc = 0;
    for (std::size_t m = i + 1; m <= j; ++m) {
      const double pm = m == j ? 1.0 : (r.s[m] - r.s[i]) / L;
      acc += pc.curve.length(pPrev, pm);
      pPrev = pm;
      sRef[m] = S + acc;
    }
    pc.length = acc;
    S += acc;
    maxErr = std::max(maxErr, err);
    out.push_back(pc);
    i = j;
  }
  return out;
}

// A scalar cubic a + b ds + c ds^2 + d ds^3 from s on.
struct Piece {
  double s = 0, a = 0, b = 0, c = 0, d = 0;
  [[nodiscard]] double at(double x) const {
    const double u = x - s;
    return a + u * (b + u * (c + u * d));
  }
};

// Greedy cubic Hermite pieces through (xs[k], v[k]) (xs increasing), each within `tol` of the
// values between its ends; `maxErr` grows by the largest error.
std::vector<Piece> fitScalar(const std::vector<double>& xs, const std::vector<double>& v, double tol, double& maxErr) {
  const std::size_t n = xs.size();
  std::vector<double> m(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = k > 0 ? k - 1 : 0, b = k + 1 < n ? k + 1 : k;
    if (xs[b] > xs[a]) m[k] = (v[b] - v[a]) / (xs[b] - xs[a]);
  }
  auto piece = [&](std::size_t i, std::size_t j) {
    Piece p;
    p.s = xs[i];
    const double h = xs[j] - xs[i];
    p.a = v[i];
    p.b = m[i];
    if (h > 0) {
      const double delta = (v[j] - v[i]) / h;
      p.c = (3 * delta - 2 * m[i] - m[j]) / h;
      p.d = (m[i] + m[j] - 2 * delta) / (h * h);
    }
    return p;
  };
  auto spanError = [&](std::size_t i, std::size_t j, const Piece& p) {
    double e = 0;
    for (std::size_t k = i + 1; k < j; ++k) e = std::max(e, std::fabs(p.at(xs[k]) - v[k]));
    return e;
  };
  std::vector<Piece> out;
  if (n == 0) return out;
  if (n == 1) {
    Piece p;
    p.s = xs[0];
    p.a = v[0];
    out.push_back(p);
    return out;
  }
  std::size_t i = 0;
  while (i + 1 < n) {
    std::size_t j = i + 1;
    double err = 0;
    for (std::size_t k = i + 2; k < n; ++k) {
      const double e = spanError(i, k, piece(i, k));
      if (e > tol) break;
      j = k;
      err = e;
    }
    out.push_back(piece(i, j));
    maxErr = std::max(maxErr, err);
    i = j;
  }
  return out;
}

void pieces(std::string& s, const char* indent, const char* tag, const char* sName, const std::vector<Piece>& ps) {
  for (const Piece& p : ps) {
    s += indent;
    s += '<';
    s += tag;
    attr(s, sName, p.s);
    attr(s, "a", p.a);
    attr(s, "b", p.b);
    attr(s, "c", p.c);
    attr(s, "d", p.d);
    s += "/>\n";
  }
}

// ---- road ends: links ------------------------------------------------------------------------

struct End {
  std::size_t road = 0;
  bool atEnd = false;  // false: the road's start
  P2 at{}, out{};      // position; unit direction pointing out of the road
};

struct Link {
  std::optional<std::size_t> road;  // the other road
  bool contactEnd = false;          // its contact point: end (true) or start
};

struct RoadLinks {
  Link predecessor, successor;
};

double distToPolyline(const std::vector<P2>& l, const P2& q, double& sAt) {
  double best = 1e300, acc = 0;
  sAt = 0;
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    const double de = l[i + 1][0] - l[i][0], dn = l[i + 1][1] - l[i][1], L2 = de * de + dn * dn;
    const double u = L2 > 0 ? std::clamp(((q[0] - l[i][0]) * de + (q[1] - l[i][1]) * dn) / L2, 0.0, 1.0) : 0.0;
    const double d = std::hypot(q[0] - l[i][0] - u * de, q[1] - l[i][1] - u * dn);
    if (d < best) {
      best = d;
      sAt = acc + u * std::sqrt(L2);
    }
    acc += std::sqrt(L2);
  }
  return best;
}

// Road links: pairs of road ends that meet (exactly two within `linkDistance`, facing each
// other); the places that would need a <junction> are counted in rep.unlinkedMeetings.
std::vector<RoadLinks> findLinks(const std::vector<const RoadCentreline*>& roads, double linkDistance, OpenDriveReport& rep) {
  std::vector<End> ends;
  for (std::size_t k = 0; k < roads.size(); ++k) {
    const auto& p = roads[k]->pts;
    const std::vector<P2> t = tangents(p);
    ends.push_back({k, false, p.front(), {-t.front()[0], -t.front()[1]}});
    ends.push_back({k, true, p.back(), t.back()});
  }
  std::vector<RoadLinks> links(roads.size());
  std::vector<std::vector<std::size_t>> near(ends.size());
  for (std::size_t a = 0; a < ends.size(); ++a)
    for (std::size_t b = a + 1; b < ends.size(); ++b)
      if (ends[a].road != ends[b].road &&
          std::hypot(ends[a].at[0] - ends[b].at[0], ends[a].at[1] - ends[b].at[1]) <= linkDistance) {
        near[a].push_back(b);
        near[b].push_back(a);
      }
  for (std::size_t a = 0; a < ends.size(); ++a) {
    if (near[a].size() >= 2) {
      bool first = true;  // count each crowded place once: at its lowest end index
      for (std::size_t b : near[a]) first = first && b > a;
      if (first) ++rep.unlinkedMeetings;
      continue;
    }
    if (near[a].size() != 1) continue;
    const std::size_t b = near[a][0];
    if (b < a || near[b].size() != 1) continue;
    const End& A = ends[a];
    const End& B = ends[b];
    if (A.out[0] * B.out[0] + A.out[1] * B.out[1] > -std::cos(30.0 * 3.14159265358979323846 / 180.0)) {
      ++rep.unlinkedMeetings;  // they meet at an angle: a junction
      continue;
    }
    (A.atEnd ? links[A.road].successor : links[A.road].predecessor) = {B.road, B.atEnd};
    (B.atEnd ? links[B.road].successor : links[B.road].predecessor) = {A.road, A.atEnd};
    ++rep.links;
  }
  // Ends on another road's side (T junctions).
  std::vector<std::array<double, 4>> boxes;  // per road: plan bbox grown by its half width
  for (const RoadCentreline* r : roads) {
    std::array<double, 4> bb{1e300, 1e300, -1e300, -1e300};
    for (const P2& q : r->pts) bb = {std::min(bb[0], q[0]), std::min(bb[1], q[1]), std::max(bb[2], q[0]), std::max(bb[3], q[1])};
    boxes.push_back({bb[0] - r->halfWidth, bb[1] - r->halfWidth, bb[2] + r->halfWidth, bb[3] + r->halfWidth});
  }
  for (std::size_t a = 0; a < ends.size(); ++a) {
    if (!near[a].empty()) continue;
    const End& A = ends[a];
    const double reach = roads[A.road]->halfWidth;
    for (std::size_t k = 0; k < roads.size(); ++k) {
      if (k == A.road) continue;
      if (A.at[0] < boxes[k][0] - reach || A.at[0] > boxes[k][2] + reach || A.at[1] < boxes[k][1] - reach || A.at[1] > boxes[k][3] + reach) continue;
      double sAt = 0;
      const double d = distToPolyline(roads[k]->pts, A.at, sAt);
      if (d <= roads[k]->halfWidth + roads[ends[a].road]->halfWidth) {
        ++rep.unlinkedMeetings;
        break;
      }
    }
  }

  // Crossings: centrelines of two roads that cut each other (X junctions), once per crossing.
  auto cross = [](const P2& a, const P2& b, const P2& c, const P2& d) {
    auto orient = [](const P2& p, const P2& q, const P2& r) { return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]); };
    const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
    return ((o1 > 0) != (o2 > 0)) && ((o3 > 0) != (o4 > 0)) && o1 != 0 && o2 != 0 && o3 != 0 && o4 != 0;
  };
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
          if (cross(a[u], a[u + 1], b[v], b[v + 1])) ++rep.unlinkedMeetings;
        }
      }
    }

  return links;
}

// The XML declaration, the root and the header: extent, date, geoReference, offset.
void writeHeader(std::string& x, const std::vector<const RoadCentreline*>& roads, const LocalFrame& frame, const OpenDriveOptions& options) {
  // Extent (the file's x / y).
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  for (const RoadCentreline* r : roads)
    for (const P2& q : r->pts) {
      xmin = std::min(xmin, q[0] - r->halfWidth), xmax = std::max(xmax, q[0] + r->halfWidth);
      ymin = std::min(ymin, q[1] - r->halfWidth), ymax = std::max(ymax, q[1] + r->halfWidth);
    }

  std::string date = options.date;
  if (date.empty()) {
    const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm utc{};
    gmtime_r(&now, &utc);
    std::array<char, 32> buf{};
    std::strftime(buf.data(), buf.size(), "%Y-%m-%dT%H:%M:%SZ", &utc);
    date = buf.data();
  }

  x += "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"yes\"?>\n<OpenDRIVE>\n";
  x += "  <header revMajor=\"1\" revMinor=\"6\"";
  sattr(x, "name", options.name);
  sattr(x, "version", "1");
  sattr(x, "date", date);
  attr(x, "north", ymax);
  attr(x, "south", ymin);
  attr(x, "east", xmax);
  attr(x, "west", xmin);
  sattr(x, "vendor", "theatergen");
  x += ">\n";
  std::string proj = frame.crs.projString();
  if (!proj.empty()) {
    // Local coordinates are metres: a CRS in other units gets its metre form (PROJ strings take
    // x_0 / y_0 in metres whatever +units says).
    for (const char* key : {" +units=", " +to_meter="}) {
      const auto at = proj.find(key);
      if (at == std::string::npos) continue;
      const auto end = proj.find(' ', at + 1);
      proj.erase(at, end == std::string::npos ? std::string::npos : end - at);
    }
    if (proj.find(" +units=m") == std::string::npos) {
      const auto nd = proj.find(" +no_defs");
      proj.insert(nd == std::string::npos ? proj.size() : nd, " +units=m");
    }
    std::string cdata;
    for (std::size_t i = 0; i < proj.size(); ++i) {  // "]]>" cannot occur in a PROJ string; split it anyway
      cdata += proj[i];
      if (proj[i] == ']' && i + 2 < proj.size() && proj[i + 1] == ']' && proj[i + 2] == '>') cdata += "]]><![CDATA[";
    }
    x += "    <geoReference><![CDATA[" + cdata + "]]></geoReference>\n";
  }
  x += "    <offset";
  attr(x, "x", frame.origin[0] * frame.unit);
  attr(x, "y", frame.origin[1] * frame.unit);
  attr(x, "z", frame.origin[2] * frame.vunit);
  x += " hdg=\"0\"/>\n  </header>\n";

}

// One <road> (id k + 1) with its links `L`.
void writeRoad(std::string& x, const RoadCentreline& r, std::size_t k, const RoadLinks& L, double tol, double htol, double maxGeometry,
               OpenDriveReport& rep) {
  std::vector<double> sRef;
  const std::vector<PlanPiece> plan = fitPlan(r, tol, maxGeometry > 0 ? maxGeometry : 200.0, sRef, rep.maxPlanError);
  const double length = plan.back().s + plan.back().length;
  std::vector<double> sup(r.pts.size()), width(r.pts.size());
  for (std::size_t i = 0; i < r.pts.size(); ++i) {
    sup[i] = std::atan(r.tilt[i]);
    width[i] = r.halfWidth * std::sqrt(1 + r.tilt[i] * r.tilt[i]);
  }
  const std::vector<Piece> elev = fitScalar(sRef, r.z, htol, rep.maxHeightError);
  double ignored = 0;
  const std::vector<Piece> superel = fitScalar(sRef, sup, htol / std::max(r.halfWidth, 0.5), ignored);
  const std::vector<Piece> widths = fitScalar(sRef, width, htol, ignored);
  rep.geometries += plan.size();
  rep.elevations += elev.size();
  rep.superelevations += superel.size();
  rep.widths += 2 * widths.size();
  rep.length += length;

  x += "  <road";
  sattr(x, "name", r.name);
  attr(x, "length", length);
  sattr(x, "id", std::to_string(k + 1));
  x += " junction=\"-1\">\n";
  auto linkElem = [&](const char* tag, const Link& l) {
    if (!l.road) return;
    x += "      <";
    x += tag;
    x += " elementType=\"road\"";
    sattr(x, "elementId", std::to_string(*l.road + 1));
    sattr(x, "contactPoint", l.contactEnd ? "end" : "start");
    x += "/>\n";
  };
  if (L.predecessor.road || L.successor.road) {
    x += "    <link>\n";
    linkElem("predecessor", L.predecessor);
    linkElem("successor", L.successor);
    x += "    </link>\n";
  }
  x += "    <type s=\"0\"";
  sattr(x, "type", roadType(r.roadClass));
  x += "/>\n    <planView>\n";
  for (const PlanPiece& pc : plan) {
    const double hdg = std::atan2(pc.curve.b[1], pc.curve.b[0]);
    const double ch = std::cos(hdg), sh = std::sin(hdg);
    auto u = [&](const P2& v) { return v[0] * ch + v[1] * sh; };
    auto w = [&](const P2& v) { return -v[0] * sh + v[1] * ch; };
    x += "      <geometry";
    attr(x, "s", pc.s);
    attr(x, "x", pc.curve.p0[0]);
    attr(x, "y", pc.curve.p0[1]);
    attr(x, "hdg", hdg);
    attr(x, "length", pc.length);
    x += ">\n        <paramPoly3 aU=\"0\"";
    attr(x, "bU", u(pc.curve.b));
    attr(x, "cU", u(pc.curve.c));
    attr(x, "dU", u(pc.curve.d));
    x += " aV=\"0\" bV=\"0\"";  // the curve starts along hdg
    attr(x, "cV", w(pc.curve.c));
    attr(x, "dV", w(pc.curve.d));
    x += " pRange=\"normalized\"/>\n      </geometry>\n";
  }
  x += "    </planView>\n    <elevationProfile>\n";
  pieces(x, "      ", "elevation", "s", elev);
  x += "    </elevationProfile>\n    <lateralProfile>\n";
  pieces(x, "      ", "superelevation", "s", superel);
  x += "    </lateralProfile>\n    <lanes>\n      <laneSection s=\"0\">\n";
  // Lane links follow the road links: the same side when the other road continues in this
  // road's direction (its contact point is its start after this road's end, or its end before
  // this road's start), the other side when it runs the other way.
  auto lane = [&](int id) {
    x += "          <lane";
    sattr(x, "id", std::to_string(id));
    x += " type=\"driving\" level=\"false\">\n";
    const bool pred = L.predecessor.road.has_value(), succ = L.successor.road.has_value();
    if (pred || succ) {
      x += "            <link>\n";
      if (pred) x += "              <predecessor id=\"" + std::to_string(L.predecessor.contactEnd ? id : -id) + "\"/>\n";
      if (succ) x += "              <successor id=\"" + std::to_string(L.successor.contactEnd ? -id : id) + "\"/>\n";
      x += "            </link>\n";
    }
    pieces(x, "            ", "width", "sOffset", widths);
    x += "            <roadMark sOffset=\"0\" type=\"solid\" weight=\"standard\" color=\"standard\" width=\"0.12\" laneChange=\"none\"/>\n";
    x += "          </lane>\n";
  };
  x += "        <left>\n";
  lane(1);
  x += "        </left>\n        <center>\n          <lane id=\"0\" type=\"none\" level=\"false\">\n";
  const bool twoWay = 2 * r.halfWidth >= 5.0;
  x += std::string("            <roadMark sOffset=\"0\" type=\"") + (twoWay ? "broken" : "none") +
       "\" weight=\"standard\" color=\"standard\" width=\"0.12\" laneChange=\"both\"/>\n";
  x += "          </lane>\n        </center>\n        <right>\n";
  lane(-1);
  x += "        </right>\n      </laneSection>\n    </lanes>\n";
  if (!r.roadClass.empty()) {
    x += "    <userData code=\"theatergen:class\"";
    sattr(x, "value", r.roadClass);
    x += "/>\n";
  }
  x += "    <userData code=\"theatergen:feature\"";
  sattr(x, "value", std::to_string(r.feature));
  x += "/>\n  </road>\n";
  ++rep.roads;
}

}  // namespace

std::string roadType(const std::string& c) {
  if (c == "motorway") return "motorway";
  if (c == "trunk" || c == "primary" || c == "secondary" || c == "tertiary" || c == "unclassified" || c == "road" || c == "track") return "rural";
  if (c == "residential") return "townLocal";
  if (c == "living_street") return "townPlayStreet";
  if (c == "service") return "townPrivate";
  if (c == "pedestrian" || c == "footway" || c == "path" || c == "steps" || c == "bridleway") return "pedestrian";
  if (c == "cycleway") return "bicycle";
  return "unknown";
}

OpenDriveReport writeOpenDrive(const RoadNetworkData& network, const LocalFrame& frame, const std::filesystem::path& path,
                               const OpenDriveOptions& options) {
  OpenDriveReport rep;
  rep.file = path;
  std::vector<const RoadCentreline*> roads;
  for (const RoadCentreline& r : network.roads)
    if (r.pts.size() >= 2 && r.s.size() == r.pts.size() && r.z.size() == r.pts.size() && r.tilt.size() == r.pts.size() &&
        r.s.back() > 1e-3 && r.halfWidth > 0)
      roads.push_back(&r);
  if (roads.empty())
    throw Error(Diagnostic{Severity::Error, {}, {}, path.filename().string(), "the road network has no road to write",
                           "list a model made by addRoadsToMesh"});
  const double tol = options.planTolerance > 0 ? options.planTolerance : 0.01;
  const double htol = options.heightTolerance > 0 ? options.heightTolerance : 0.01;

  const std::vector<RoadLinks> links = findLinks(roads, options.linkDistance, rep);
  std::string x;
  x.reserve(1 << 16);
  writeHeader(x, roads, frame, options);
  for (std::size_t k = 0; k < roads.size(); ++k) writeRoad(x, *roads[k], k, links[k], tol, htol, options.maxGeometry, rep);
  x += "</OpenDRIVE>\n";

  AtomicFile out(path, options.publish);
  out.stream() << x;
  out.commit();
  return rep;
}

}  // namespace tg
