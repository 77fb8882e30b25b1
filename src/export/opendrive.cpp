// ASAM OpenDRIVE 1.6 writer (export/opendrive.hpp): paramPoly3 reference lines, cubic elevation,
// superelevation and lane width records fitted to the centrelines of addRoadsToMesh with error
// control, the roads cut at junctions and joined by connecting roads (planned in
// export/opendrive_junctions.cpp; 1.6.0 section 10); elements in the order of the OpenDRIVE 1.6
// XML schema (opendrive_16_core.xsd / opendrive_16_road.xsd / opendrive_16_lane.xsd /
// opendrive_16_junction.xsd: header, road, junction; within a road link, type, planView,
// elevationProfile, lateralProfile, lanes, userData; within a junction connection, laneLink).
#include "export/opendrive.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <optional>

#include "core/diagnostics.hpp"
#include "export/opendrive_parts.hpp"

namespace tg {

// ---- shared curves and profile pieces (export/opendrive_parts.hpp) ---------------------------

namespace odr {

double Cubic2::length(double pa, double pb) const {
  static constexpr double x[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640, 0.9061798459386640};
  static constexpr double w[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665, 0.2369268850561891, 0.2369268850561891};
  const double h = (pb - pa) / 2, m = (pa + pb) / 2;
  double sum = 0;
  for (int i = 0; i < 5; ++i) sum += w[i] * speed(m + h * x[i]);
  return sum * h;
}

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

Cubic2 hermite(const P2& p0, const P2& t0, const P2& p1, const P2& t1, double L) {
  Cubic2 c;
  c.p0 = p0;
  for (std::size_t k = 0; k < 2; ++k) {
    c.b[k] = L * t0[k];
    c.c[k] = 3 * (p1[k] - p0[k]) - 2 * L * t0[k] - L * t1[k];
    c.d[k] = 2 * (p0[k] - p1[k]) + L * t0[k] + L * t1[k];
  }
  return c;
}

std::vector<Piece> fitScalar(const std::vector<double>& xs, const std::vector<double>& v, double tol, double& maxErr, const double* slope0,
                             const double* slope1) {
  const std::size_t n = xs.size();
  std::vector<double> m(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = k > 0 ? k - 1 : 0, b = k + 1 < n ? k + 1 : k;
    if (xs[b] > xs[a]) m[k] = (v[b] - v[a]) / (xs[b] - xs[a]);
  }
  if (n > 0 && slope0) m.front() = *slope0;
  if (n > 0 && slope1) m.back() = *slope1;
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

NearestPoint nearestOnPolyline(const std::vector<P2>& l, const P2& q) {
  NearestPoint best;
  double acc = 0;
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    const double de = l[i + 1][0] - l[i][0], dn = l[i + 1][1] - l[i][1], L2 = de * de + dn * dn;
    const double u = L2 > 0 ? std::clamp(((q[0] - l[i][0]) * de + (q[1] - l[i][1]) * dn) / L2, 0.0, 1.0) : 0.0;
    const double d = std::hypot(q[0] - l[i][0] - u * de, q[1] - l[i][1] - u * dn);
    if (d < best.dist) best = {d, u, acc + u * std::sqrt(L2), i};
    acc += std::sqrt(L2);
  }
  return best;
}

double distToPolyline(const std::vector<P2>& l, const P2& q, double& sAt) {
  const NearestPoint n = nearestOnPolyline(l, q);
  sAt = n.s;
  return n.dist;
}

}  // namespace odr

namespace {

using namespace odr;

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

// The XML declaration, the root and the header: extent, date, geoReference, offset.
// `more`: further points (x, y, half width) of connecting roads.
void writeHeader(std::string& x, const std::vector<const RoadCentreline*>& roads, const std::vector<std::array<double, 3>>& more,
                 const LocalFrame& frame, const OpenDriveOptions& options) {
  // Extent (the file's x / y).
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  auto grow = [&](double qx, double qy, double hw) {
    xmin = std::min(xmin, qx - hw), xmax = std::max(xmax, qx + hw);
    ymin = std::min(ymin, qy - hw), ymax = std::max(ymax, qy + hw);
  };
  for (const RoadCentreline* r : roads)
    for (const P2& q : r->pts) grow(q[0], q[1], r->halfWidth);
  for (const auto& q : more) grow(q[0], q[1], q[2]);

  std::string date = options.date;
  if (date.empty()) {
    // SOURCE_DATE_EPOCH (reproducible-builds.org): a fixed time makes rebuilds byte-identical.
    std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) {
      char* end = nullptr;
      const long long v = std::strtoll(epoch, &end, 10);
      if (end != epoch && *end == '\0' && v >= 0) now = static_cast<std::time_t>(v);
    }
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

// A road's reference line and profiles as written.
struct Fitted {
  std::vector<PlanPiece> plan;
  double length = 0;
  std::vector<Piece> elev, superel, widths;
};

// Fits `r` (a piece of a centreline): reference line, elevation, superelevation, lane width.
Fitted fitRoad(const RoadCentreline& r, double tol, double htol, double maxGeometry, OpenDriveReport& rep) {
  Fitted f;
  std::vector<double> sRef;
  f.plan = fitPlan(r, tol, maxGeometry > 0 ? maxGeometry : 200.0, sRef, rep.maxPlanError);
  f.length = f.plan.back().s + f.plan.back().length;
  std::vector<double> sup(r.pts.size()), width(r.pts.size());
  for (std::size_t i = 0; i < r.pts.size(); ++i) {
    sup[i] = std::atan(r.tilt[i]);
    width[i] = r.halfWidth * std::sqrt(1 + r.tilt[i] * r.tilt[i]);
  }
  f.elev = fitScalar(sRef, r.z, htol, rep.maxHeightError);
  double ignored = 0;
  f.superel = fitScalar(sRef, sup, htol / std::max(r.halfWidth, 0.5), ignored);
  f.widths = fitScalar(sRef, width, htol, ignored);
  return f;
}

// The profile pieces `ps` at s (the piece whose s is the largest not beyond it).
const Piece& pieceAt(const std::vector<Piece>& ps, double s) {
  const Piece* k = &ps.front();
  for (const Piece& p : ps)
    if (p.s <= s) k = &p;
  return *k;
}

// The end of a fitted road at a junction, heading into it.
ArmEnd armEnd(const Fitted& f, bool atEnd) {
  ArmEnd a;
  if (atEnd) {
    const PlanPiece& pc = f.plan.back();
    a.at = pc.curve.at(1.0);
    const P2 d = pc.curve.derivative(1.0);
    a.hdg = std::atan2(d[1], d[0]);
    a.z = pieceAt(f.elev, f.length).at(f.length);
    a.dz = pieceAt(f.elev, f.length).slope(f.length);
    a.superelevation = pieceAt(f.superel, f.length).at(f.length);
    a.width = pieceAt(f.widths, f.length).at(f.length);
  } else {
    // driving into the junction runs against s: the heading turns round, slope and
    // superelevation change sign
    const PlanPiece& pc = f.plan.front();
    a.at = pc.curve.p0;
    a.hdg = std::atan2(pc.curve.b[1], pc.curve.b[0]) + 3.14159265358979323846;
    a.z = f.elev.front().a;
    a.dz = -f.elev.front().b;
    a.superelevation = -f.superel.front().a;
    a.width = f.widths.front().a;
  }
  return a;
}

// What one end of a road links to, as written: a road (its id and contact point) or a junction.
struct LinkOut {
  bool junction = false;
  std::size_t id = 0;
  bool contactEnd = false;
};

struct RoadOut {
  std::string name, roadClass, type;
  std::optional<std::uint32_t> feature;
  std::size_t id = 0;
  std::optional<std::size_t> junction;  // a connecting road's junction id
  std::optional<LinkOut> predecessor, successor;
  bool twoWay = false, marks = true;
};

// One <road>.
void writeRoad(std::string& x, const RoadOut& r, const Fitted& f, OpenDriveReport& rep) {
  rep.geometries += f.plan.size();
  rep.elevations += f.elev.size();
  rep.superelevations += f.superel.size();
  rep.widths += 2 * f.widths.size();
  rep.length += f.length;

  x += "  <road";
  sattr(x, "name", r.name);
  attr(x, "length", f.length);
  sattr(x, "id", std::to_string(r.id));
  sattr(x, "junction", r.junction ? std::to_string(*r.junction) : "-1");
  x += ">\n";
  auto linkElem = [&](const char* tag, const std::optional<LinkOut>& l) {
    if (!l) return;
    x += "      <";
    x += tag;
    x += l->junction ? " elementType=\"junction\"" : " elementType=\"road\"";
    sattr(x, "elementId", std::to_string(l->id));
    if (!l->junction) sattr(x, "contactPoint", l->contactEnd ? "end" : "start");
    x += "/>\n";
  };
  if (r.predecessor || r.successor) {
    x += "    <link>\n";
    linkElem("predecessor", r.predecessor);
    linkElem("successor", r.successor);
    x += "    </link>\n";
  }
  x += "    <type s=\"0\"";
  sattr(x, "type", r.type);
  x += "/>\n    <planView>\n";
  for (const PlanPiece& pc : f.plan) {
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
  pieces(x, "      ", "elevation", "s", f.elev);
  x += "    </elevationProfile>\n    <lateralProfile>\n";
  pieces(x, "      ", "superelevation", "s", f.superel);
  x += "    </lateralProfile>\n    <lanes>\n      <laneSection s=\"0\">\n";
  // Lane links follow the road links: the same side when the other road continues in this
  // road's direction (its contact point is its start after this road's end, or its end before
  // this road's start), the other side when it runs the other way. Roads ending at a junction
  // have none (the junction's laneLinks hold them).
  const std::string mark = r.marks ? "solid" : "none";
  auto lane = [&](int id) {
    x += "          <lane";
    sattr(x, "id", std::to_string(id));
    x += " type=\"driving\" level=\"false\">\n";
    const bool pred = r.predecessor.has_value(), succ = r.successor.has_value();
    if (pred || succ) {
      x += "            <link>\n";
      if (pred) x += "              <predecessor id=\"" + std::to_string(r.predecessor->contactEnd ? id : -id) + "\"/>\n";
      if (succ) x += "              <successor id=\"" + std::to_string(r.successor->contactEnd ? -id : id) + "\"/>\n";
      x += "            </link>\n";
    }
    pieces(x, "            ", "width", "sOffset", f.widths);
    x += "            <roadMark sOffset=\"0\" type=\"" + mark + "\" weight=\"standard\" color=\"standard\" width=\"0.12\" laneChange=\"none\"/>\n";
    x += "          </lane>\n";
  };
  x += "        <left>\n";
  lane(1);
  x += "        </left>\n        <center>\n          <lane id=\"0\" type=\"none\" level=\"false\">\n";
  x += std::string("            <roadMark sOffset=\"0\" type=\"") + (r.twoWay && r.marks ? "broken" : "none") +
       "\" weight=\"standard\" color=\"standard\" width=\"0.12\" laneChange=\"both\"/>\n";
  x += "          </lane>\n        </center>\n        <right>\n";
  lane(-1);
  x += "        </right>\n      </laneSection>\n    </lanes>\n";
  if (!r.roadClass.empty()) {
    x += "    <userData code=\"theatergen:class\"";
    sattr(x, "value", r.roadClass);
    x += "/>\n";
  }
  if (r.feature) {
    x += "    <userData code=\"theatergen:feature\"";
    sattr(x, "value", std::to_string(*r.feature));
    x += "/>\n";
  }
  x += "  </road>\n";
  ++rep.roads;
}

// The <junction>s (10.1-10.4): per connecting road a <connection> from each of its two incoming
// roads; the incoming lane is the one driving into the junction (right-hand traffic: lane -1
// towards a road's end, lane 1 towards its start), the connecting lane the one leaving that end
// of the connecting road (-1 from its start, 1 from its end).
void writeJunctions(std::string& x, const NetworkPlan& plan, const std::vector<ConnectingRoad>& connecting, std::size_t firstConnecting,
                    std::size_t firstJunction, OpenDriveReport& rep) {
  for (std::size_t j = 0; j < plan.junctions.size(); ++j) {
    x += "  <junction";
    sattr(x, "id", std::to_string(firstJunction + j));
    sattr(x, "name", "junction " + std::to_string(j + 1));
    x += ">\n";
    std::size_t n = 0;
    for (std::size_t k = 0; k < connecting.size(); ++k) {
      const ConnectingRoad& c = connecting[k];
      if (c.junction != j) continue;
      for (const auto& [arm, start] : {std::pair{c.from, true}, std::pair{c.to, false}}) {
        x += "    <connection";
        sattr(x, "id", std::to_string(n++));
        sattr(x, "incomingRoad", std::to_string(arm.piece + 1));
        sattr(x, "connectingRoad", std::to_string(firstConnecting + k));
        sattr(x, "contactPoint", start ? "start" : "end");
        x += ">\n      <laneLink";
        sattr(x, "from", arm.atEnd ? "-1" : "1");
        sattr(x, "to", start ? "-1" : "1");
        x += "/>\n    </connection>\n";
        ++rep.connections;
      }
    }
    x += "  </junction>\n";
  }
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

  // Where roads meet: links, junctions, and the pieces of the roads between them.
  const NetworkPlan plan = planNetwork(roads, options.linkDistance);
  rep.links = plan.links;
  rep.meetings = plan.meetings;
  rep.unlinkedMeetings = plan.unresolved;
  rep.junctions = plan.junctions.size();
  std::vector<Fitted> fitted;
  for (const RoadPiece& p : plan.pieces) {
    const RoadCentreline& r = *roads[p.road];
    RoadCentreline c = r;
    const auto i0 = static_cast<std::ptrdiff_t>(p.i0), i1 = static_cast<std::ptrdiff_t>(p.i1) + 1;
    c.pts.assign(r.pts.begin() + i0, r.pts.begin() + i1);
    c.z.assign(r.z.begin() + i0, r.z.begin() + i1);
    c.tilt.assign(r.tilt.begin() + i0, r.tilt.begin() + i1);
    c.s.assign(r.s.begin() + i0, r.s.begin() + i1);
    for (double& s : c.s) s -= r.s[p.i0];
    fitted.push_back(fitRoad(c, tol, htol, options.maxGeometry, rep));
  }

  // Connecting roads: per junction one for each pair of its incoming roads (both lanes; one
  // <connection> from either end).
  const auto surface = [&](const P2& q) { return roadSurfaceHeight(roads, q); };
  std::vector<ConnectingRoad> connecting;
  for (std::size_t j = 0; j < plan.junctions.size(); ++j) {
    const auto& arms = plan.junctions[j].arms;
    for (std::size_t a = 0; a < arms.size(); ++a)
      for (std::size_t b = a + 1; b < arms.size(); ++b) {
        ConnectingRoad c = connect(armEnd(fitted[arms[a].piece], arms[a].atEnd), armEnd(fitted[arms[b].piece], arms[b].atEnd), surface, htol,
                                   rep.maxHeightError);
        c.junction = j;
        c.from = arms[a];
        c.to = arms[b];
        connecting.push_back(std::move(c));
      }
  }
  std::vector<std::array<double, 3>> more;
  for (const ConnectingRoad& c : connecting)
    for (int k = 0; k <= 16; ++k) {
      const P2 q = c.curve.at(k / 16.0);
      more.push_back({q[0], q[1], std::max(c.width.front().a, c.width.back().at(c.length))});
    }

  // Ids: road pieces 1.., then connecting roads, then junctions (unique across both).
  const std::size_t firstConnecting = plan.pieces.size() + 1, firstJunction = firstConnecting + connecting.size();
  std::string x;
  x.reserve(1 << 16);
  writeHeader(x, roads, more, frame, options);
  auto linkOut = [&](const EndLink& l) -> std::optional<LinkOut> {
    if (l.kind == EndLink::Kind::Road) return LinkOut{false, l.id + 1, l.contactEnd};
    if (l.kind == EndLink::Kind::Junction) return LinkOut{true, firstJunction + l.id, false};
    return std::nullopt;
  };
  for (std::size_t k = 0; k < plan.pieces.size(); ++k) {
    const RoadPiece& p = plan.pieces[k];
    const RoadCentreline& r = *roads[p.road];
    RoadOut o;
    o.name = r.name;
    o.roadClass = r.roadClass;
    o.type = roadType(r.roadClass);
    o.feature = r.feature;
    o.id = k + 1;
    o.predecessor = linkOut(p.predecessor);
    o.successor = linkOut(p.successor);
    o.twoWay = 2 * r.halfWidth >= 5.0;
    writeRoad(x, o, fitted[k], rep);
  }
  for (std::size_t k = 0; k < connecting.size(); ++k) {
    const ConnectingRoad& c = connecting[k];
    const RoadCentreline& from = *roads[plan.pieces[c.from.piece].road];
    const RoadCentreline& to = *roads[plan.pieces[c.to.piece].road];
    RoadOut o;
    o.name = from.name == to.name ? from.name : (from.name.empty() || to.name.empty() ? from.name + to.name : from.name + " - " + to.name);
    o.type = roadType(from.priority >= to.priority ? from.roadClass : to.roadClass);
    o.id = firstConnecting + k;
    o.junction = firstJunction + c.junction;
    o.predecessor = LinkOut{false, c.from.piece + 1, c.from.atEnd};
    o.successor = LinkOut{false, c.to.piece + 1, c.to.atEnd};
    o.marks = false;
    Fitted f;
    PlanPiece pc;
    pc.curve = c.curve;
    pc.length = c.length;
    f.plan = {pc};
    f.length = c.length;
    f.elev = c.elevation;
    f.superel = c.superelevation;
    f.widths = c.width;
    writeRoad(x, o, f, rep);
    ++rep.connectingRoads;
  }
  writeJunctions(x, plan, connecting, firstConnecting, firstJunction, rep);
  x += "</OpenDRIVE>\n";

  AtomicFile out(path, options.publish);
  out.stream() << x;
  out.commit();
  return rep;
}

}  // namespace tg
