// Output format OPENDRIVE (issue 16 item 4) against the road mesh of the same build. The test has
// its own XML reader (well-formedness: one root, nested tags matched, quoted attributes, entity
// references) and its own OpenDRIVE evaluator, written from ASAM OpenDRIVE 1.6 (not sharing the
// writer's code): planView geometries line / arc / paramPoly3 (7.3-7.8; s is arc length, so p is
// found by integrating the curve's speed; the linear p = ds / length that some readers use is
// checked too), elevation and superelevation (8.4), laneOffset and lane widths (9.3, 9.5.1), the
// t axis tilted by the superelevation. Every metre of every road its reference line, lane borders
// and heights are compared with the road mesh written to OBJ: the outer lane borders within 5 cm
// of the mesh outline, heights within 5 cm of the mesh surface (away from where another road's
// surface takes over: junctions). Elements are checked against the 1.6 schema's order; the
// georeference against the description's CRS; OPENDRIVE of data without roads is a check error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <fstream>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "cli/app.hpp"
#include "export/opendrive.hpp"
#include "geo/crs.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

// ---- a minimal XML reader -------------------------------------------------------------------

struct Xml {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::vector<Xml> children;
  std::string text;  // character data and CDATA, concatenated
  [[nodiscard]] const Xml* child(const std::string& n) const {
    for (const auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  }
  [[nodiscard]] std::vector<const Xml*> all(const std::string& n) const {
    std::vector<const Xml*> v;
    for (const auto& c : children)
      if (c.name == n) v.push_back(&c);
    return v;
  }
  [[nodiscard]] double num(const std::string& a) const {
    const auto it = attrs.find(a);
    if (it == attrs.end()) throw std::runtime_error("<" + name + "> has no attribute " + a);
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size()) throw std::runtime_error("<" + name + " " + a + "=\"" + it->second + "\"> is not a number");
    return v;
  }
  [[nodiscard]] std::string str(const std::string& a) const {
    const auto it = attrs.find(a);
    return it == attrs.end() ? std::string() : it->second;
  }
};

class XmlReader {
 public:
  explicit XmlReader(std::string s) : s_(std::move(s)) {}
  Xml document() {
    skipProlog();
    Xml root = element();
    skipMisc();
    if (i_ != s_.size()) fail("content after the root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw std::runtime_error("XML at byte " + std::to_string(i_) + ": " + why); }
  bool starts(const char* t) const { return s_.compare(i_, std::strlen(t), t) == 0; }
  void ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void skipMisc() {
    for (;;) {
      ws();
      if (starts("<!--")) {
        const auto e = s_.find("-->", i_);
        if (e == std::string::npos) fail("unterminated comment");
        i_ = e + 3;
      } else if (starts("<?")) {
        const auto e = s_.find("?>", i_);
        if (e == std::string::npos) fail("unterminated processing instruction");
        i_ = e + 2;
      } else {
        return;
      }
    }
  }
  void skipProlog() {
    if (!starts("<?xml ")) fail("no XML declaration");
    skipMisc();
  }
  std::string nameToken() {
    const std::size_t b = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_' || s_[i_] == ':' || s_[i_] == '-' || s_[i_] == '.')) ++i_;
    if (i_ == b) fail("a name expected");
    return s_.substr(b, i_ - b);
  }
  std::string decoded(const std::string& raw) const {
    std::string o;
    for (std::size_t k = 0; k < raw.size(); ++k) {
      if (raw[k] == '<') fail("'<' in character data");
      if (raw[k] != '&') {
        o += raw[k];
        continue;
      }
      const auto e = raw.find(';', k);
      if (e == std::string::npos) fail("unterminated entity");
      const std::string ent = raw.substr(k + 1, e - k - 1);
      if (ent == "amp") o += '&';
      else if (ent == "lt") o += '<';
      else if (ent == "gt") o += '>';
      else if (ent == "quot") o += '"';
      else if (ent == "apos") o += '\'';
      else fail("unknown entity &" + ent + ";");
      k = e;
    }
    return o;
  }
  Xml element() {
    if (i_ >= s_.size() || s_[i_] != '<') fail("'<' expected");
    ++i_;
    Xml x;
    x.name = nameToken();
    for (;;) {
      ws();
      if (starts("/>")) {
        i_ += 2;
        return x;
      }
      if (starts(">")) {
        ++i_;
        break;
      }
      const std::string a = nameToken();
      ws();
      if (i_ >= s_.size() || s_[i_] != '=') fail("'=' expected after attribute " + a);
      ++i_;
      ws();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) fail("attribute " + a + " not quoted");
      const char q = s_[i_++];
      const auto e = s_.find(q, i_);
      if (e == std::string::npos) fail("unterminated attribute");
      if (!x.attrs.emplace(a, decoded(s_.substr(i_, e - i_))).second) fail("attribute " + a + " twice");
      i_ = e + 1;
    }
    for (;;) {
      if (i_ >= s_.size()) fail("unterminated element <" + x.name + ">");
      if (starts("<![CDATA[")) {
        const auto e = s_.find("]]>", i_);
        if (e == std::string::npos) fail("unterminated CDATA");
        x.text += s_.substr(i_ + 9, e - i_ - 9);
        i_ = e + 3;
      } else if (starts("<!--")) {
        const auto e = s_.find("-->", i_);
        if (e == std::string::npos) fail("unterminated comment");
        i_ = e + 3;
      } else if (starts("</")) {
        i_ += 2;
        const std::string n = nameToken();
        if (n != x.name) fail("</" + n + "> closes <" + x.name + ">");
        ws();
        if (i_ >= s_.size() || s_[i_] != '>') fail("'>' expected");
        ++i_;
        return x;
      } else if (s_[i_] == '<') {
        x.children.push_back(element());
      } else {
        const auto e = s_.find('<', i_);
        if (e == std::string::npos) fail("unterminated element <" + x.name + ">");
        x.text += decoded(s_.substr(i_, e - i_));
        i_ = e;
      }
    }
  }
  std::string s_;
  std::size_t i_ = 0;
};

// ---- element order of the OpenDRIVE 1.6 schema ------------------------------------------------

// Children of `x` must appear in the order of `order` (names may repeat, in place); names not in
// it are errors; `required` must be present.
void expectOrder(const Xml& x, const std::vector<std::string>& order, const std::vector<std::string>& required, std::vector<std::string>& errors) {
  int last = -1;
  for (const auto& c : x.children) {
    const auto it = std::find(order.begin(), order.end(), c.name);
    if (it == order.end()) {
      errors.push_back("<" + c.name + "> is not a child of <" + x.name + "> in OpenDRIVE 1.6");
      continue;
    }
    const int rank = static_cast<int>(it - order.begin());
    if (rank < last) errors.push_back("<" + c.name + "> after <" + order[static_cast<std::size_t>(last)] + "> in <" + x.name + ">");
    last = std::max(last, rank);
  }
  for (const auto& r : required)
    if (!x.child(r)) errors.push_back("<" + x.name + "> has no <" + r + ">");
}

std::vector<std::string> schemaOrderErrors(const Xml& doc) {
  std::vector<std::string> e;
  const std::vector<std::string> extra = {"userData", "include", "dataQuality"};
  auto with = [&](std::vector<std::string> v) {
    v.insert(v.end(), extra.begin(), extra.end());
    return v;
  };
  if (doc.name != "OpenDRIVE") e.push_back("root is <" + doc.name + ">");
  expectOrder(doc, with({"header", "road", "controller", "junction", "junctionGroup", "station"}), {"header", "road"}, e);
  if (const Xml* h = doc.child("header")) expectOrder(*h, with({"geoReference", "offset"}), {}, e);
  for (const Xml* r : doc.all("road")) {
    expectOrder(*r, with({"link", "type", "planView", "elevationProfile", "lateralProfile", "lanes", "objects", "signals", "surface", "railroad"}),
                {"planView", "lanes"}, e);
    if (const Xml* l = r->child("link")) {
      expectOrder(*l, with({"predecessor", "successor"}), {}, e);
      for (const auto& q : l->children) {
        const std::string t = q.str("elementType");
        if (t != "road" && t != "junction") e.push_back("road " + r->str("id") + ": <" + q.name + "> elementType \"" + t + "\"");
        if (q.str("elementId").empty()) e.push_back("road " + r->str("id") + ": <" + q.name + "> without elementId");
        // a road link needs its contact point (t_road_link_predecessorSuccessor)
        if (t == "road" && q.str("contactPoint") != "start" && q.str("contactPoint") != "end")
          e.push_back("road " + r->str("id") + ": <" + q.name + "> to a road without contactPoint");
      }
    }
    if (const Xml* pv = r->child("planView")) {
      expectOrder(*pv, with({"geometry"}), {"geometry"}, e);
      for (const Xml* g : pv->all("geometry"))
        if (g->children.size() != 1) e.push_back("a <geometry> without exactly one shape");
    }
    if (const Xml* ep = r->child("elevationProfile")) expectOrder(*ep, with({"elevation"}), {}, e);
    if (const Xml* lp = r->child("lateralProfile")) expectOrder(*lp, with({"superelevation", "shape"}), {}, e);
    if (const Xml* ln = r->child("lanes")) {
      expectOrder(*ln, with({"laneOffset", "laneSection"}), {"laneSection"}, e);
      for (const Xml* sec : ln->all("laneSection")) {
        expectOrder(*sec, with({"left", "center", "right"}), {"center"}, e);
        for (const char* side : {"left", "center", "right"})
          if (const Xml* sd = sec->child(side)) {
            expectOrder(*sd, with({"lane"}), {"lane"}, e);
            for (const Xml* lane : sd->all("lane")) {
              if (std::string(side) == "center")
                expectOrder(*lane, with({"link", "roadMark"}), {}, e);
              else
                expectOrder(*lane, with({"link", "border", "width", "roadMark", "material", "speed", "access", "height", "rule"}), {}, e);
            }
          }
      }
    }
  }
  for (const Xml* j : doc.all("junction")) {
    if (j->str("id").empty()) e.push_back("a <junction> without id");
    expectOrder(*j, with({"connection", "priority", "controller", "surface"}), {"connection"}, e);
    for (const Xml* c : j->all("connection")) {
      for (const char* a : {"id", "incomingRoad", "connectingRoad", "contactPoint"})
        if (c->str(a).empty()) e.push_back("junction " + j->str("id") + ": a <connection> without " + a);
      if (c->str("contactPoint") != "start" && c->str("contactPoint") != "end") e.push_back("junction " + j->str("id") + ": contactPoint");
      expectOrder(*c, with({"predecessor", "successor", "laneLink"}), {"laneLink"}, e);
      for (const Xml* ll : c->all("laneLink"))
        if (ll->str("from").empty() || ll->str("to").empty()) e.push_back("junction " + j->str("id") + ": a <laneLink> without from / to");
    }
  }
  return e;
}

// ---- an OpenDRIVE evaluator from the specification -------------------------------------------

struct Cubic {
  double s = 0, a = 0, b = 0, c = 0, d = 0;
};
double evalCubics(const std::vector<Cubic>& v, double s) {
  if (v.empty()) return 0;
  const Cubic* k = &v.front();
  for (const auto& c : v)
    if (c.s <= s + 1e-9) k = &c;
  const double u = s - k->s;
  return k->a + u * (k->b + u * (k->c + u * k->d));
}
std::vector<Cubic> cubics(const Xml* parent, const char* tag, const char* sName) {
  std::vector<Cubic> v;
  if (!parent) return v;
  for (const Xml* x : parent->all(tag)) v.push_back({x->num(sName), x->num("a"), x->num("b"), x->num("c"), x->num("d")});
  return v;
}

struct OdrGeometry {
  double s = 0, x = 0, y = 0, hdg = 0, length = 0;
  std::string kind;  // line, arc, paramPoly3
  double curvature = 0;
  double aU = 0, bU = 0, cU = 0, dU = 0, aV = 0, bV = 0, cV = 0, dV = 0;
  bool normalized = true;
  std::vector<double> arc;  // paramPoly3: arc length at p = k / (arc.size() - 1) of its p range
};

struct Pose {
  double x, y, hdg;
};

struct OdrLink {
  std::string type, id, contact;  // elementType, elementId, contactPoint (empty when absent)
};

struct OdrRoad {
  std::string id, name, junction;
  std::optional<OdrLink> predecessor, successor;
  double length = 0;
  std::vector<OdrGeometry> plan;
  std::vector<Cubic> elevation, superelevation, laneOffset;
  struct Section {
    double s = 0;
    std::map<int, std::vector<Cubic>> widths;  // lane id -> width records (sOffset in s)
  };
  std::vector<Section> sections;
};

// The paramPoly3 position in its local (u, v) frame at parameter p.
std::array<double, 2> uv(const OdrGeometry& g, double p) {
  return {g.aU + p * (g.bU + p * (g.cU + p * g.dU)), g.aV + p * (g.bV + p * (g.cV + p * g.dV))};
}

void tabulate(OdrGeometry& g) {
  const double range = g.normalized ? 1.0 : g.length;
  const int n = 4000;
  g.arc.assign(n + 1, 0.0);
  for (int k = 1; k <= n; ++k) {
    // Simpson on each step of the speed |d(u,v)/dp|
    auto speed = [&](double p) {
      const double du = g.bU + p * (2 * g.cU + 3 * p * g.dU), dv = g.bV + p * (2 * g.cV + 3 * p * g.dV);
      return std::hypot(du, dv);
    };
    const double p0 = range * (k - 1) / n, p1 = range * k / n;
    g.arc[static_cast<std::size_t>(k)] = g.arc[static_cast<std::size_t>(k - 1)] + (p1 - p0) / 6 * (speed(p0) + 4 * speed((p0 + p1) / 2) + speed(p1));
  }
}

// The reference line `ds` metres into geometry `g`. `linearP`: p = ds / length x range instead of
// the arc length.
Pose poseIn(const OdrGeometry& geometry, double dsIn, bool linearP) {
  const OdrGeometry* g = &geometry;
  const double ds = std::clamp(dsIn, 0.0, g->length);
  if (g->kind == "line") return {g->x + ds * std::cos(g->hdg), g->y + ds * std::sin(g->hdg), g->hdg};
  if (g->kind == "arc") {
    const double k = g->curvature;
    if (std::fabs(k) < 1e-15) return {g->x + ds * std::cos(g->hdg), g->y + ds * std::sin(g->hdg), g->hdg};
    const double h = g->hdg + k * ds;
    return {g->x + (std::sin(h) - std::sin(g->hdg)) / k, g->y - (std::cos(h) - std::cos(g->hdg)) / k, h};
  }
  // paramPoly3
  const double range = g->normalized ? 1.0 : g->length;
  double p = 0;
  if (linearP) {
    p = ds / g->length * range;
  } else {
    const auto it = std::lower_bound(g->arc.begin(), g->arc.end(), ds);
    const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(it - g->arc.begin()), g->arc.size() - 1);
    const std::size_t k0 = k > 0 ? k - 1 : 0;
    const double a0 = g->arc[k0], a1 = g->arc[k];
    const double f = a1 > a0 ? (ds - a0) / (a1 - a0) : 0.0;
    p = range * (static_cast<double>(k0) + f) / static_cast<double>(g->arc.size() - 1);
  }
  const auto q = uv(*g, p);
  const double du = g->bU + p * (2 * g->cU + 3 * p * g->dU), dv = g->bV + p * (2 * g->cV + 3 * p * g->dV);
  const double ch = std::cos(g->hdg), sh = std::sin(g->hdg);
  return {g->x + q[0] * ch - q[1] * sh, g->y + q[0] * sh + q[1] * ch, g->hdg + std::atan2(dv, du)};
}

// The reference line at s (the geometry whose s is the largest not beyond it).
Pose pose(const OdrRoad& r, double s, bool linearP = false) {
  const OdrGeometry* g = &r.plan.front();
  for (const auto& q : r.plan)
    if (q.s <= s) g = &q;
  return poseIn(*g, s - g->s, linearP);
}

// (x, y, z) of the point at (s, t): t along the road's t axis, tilted by the superelevation.
std::array<double, 3> at(const OdrRoad& r, double s, double t, bool linearP = false) {
  const Pose p = pose(r, s, linearP);
  const double phi = evalCubics(r.superelevation, s);
  const double th = t * std::cos(phi);
  return {p.x - th * std::sin(p.hdg), p.y + th * std::cos(p.hdg), evalCubics(r.elevation, s) + t * std::sin(phi)};
}

// t of the outer border of the left (side +1) or right (-1) lanes at s.
double border(const OdrRoad& r, double s, int side) {
  const OdrRoad::Section* sec = &r.sections.front();
  for (const auto& q : r.sections)
    if (q.s <= s + 1e-9) sec = &q;
  double t = evalCubics(r.laneOffset, s);
  for (const auto& [id, w] : sec->widths)
    if ((id > 0) == (side > 0)) t += side * evalCubics(w, s - sec->s);
  return t;
}

std::vector<OdrRoad> roadsOf(const Xml& doc) {
  std::vector<OdrRoad> out;
  for (const Xml* x : doc.all("road")) {
    OdrRoad r;
    r.id = x->str("id");
    r.name = x->str("name");
    r.junction = x->str("junction");
    if (const Xml* l = x->child("link")) {
      if (const Xml* q = l->child("predecessor")) r.predecessor = OdrLink{q->str("elementType"), q->str("elementId"), q->str("contactPoint")};
      if (const Xml* q = l->child("successor")) r.successor = OdrLink{q->str("elementType"), q->str("elementId"), q->str("contactPoint")};
    }
    r.length = x->num("length");
    if (!x->child("planView") || !x->child("lanes")) throw std::runtime_error("road " + r.id + " has no planView or lanes");
    for (const Xml* gx : x->child("planView")->all("geometry")) {
      OdrGeometry g;
      g.s = gx->num("s"), g.x = gx->num("x"), g.y = gx->num("y"), g.hdg = gx->num("hdg"), g.length = gx->num("length");
      g.kind = gx->children.at(0).name;
      const Xml& shape = gx->children.at(0);
      if (g.kind == "arc") g.curvature = shape.num("curvature");
      if (g.kind == "paramPoly3") {
        g.aU = shape.num("aU"), g.bU = shape.num("bU"), g.cU = shape.num("cU"), g.dU = shape.num("dU");
        g.aV = shape.num("aV"), g.bV = shape.num("bV"), g.cV = shape.num("cV"), g.dV = shape.num("dV");
        g.normalized = shape.str("pRange") != "arcLength";
        tabulate(g);
      }
      if (g.kind != "line" && g.kind != "arc" && g.kind != "paramPoly3") throw std::runtime_error("geometry " + g.kind + " not evaluated here");
      r.plan.push_back(g);
    }
    r.elevation = cubics(x->child("elevationProfile"), "elevation", "s");
    r.superelevation = cubics(x->child("lateralProfile"), "superelevation", "s");
    const Xml* lanes = x->child("lanes");
    r.laneOffset = cubics(lanes, "laneOffset", "s");
    for (const Xml* sx : lanes->all("laneSection")) {
      OdrRoad::Section sec;
      sec.s = sx->num("s");
      for (const char* side : {"left", "right"})
        if (const Xml* sd = sx->child(side))
          for (const Xml* lane : sd->all("lane")) sec.widths[std::stoi(lane->str("id"))] = cubics(lane, "width", "sOffset");
      r.sections.push_back(sec);
    }
    out.push_back(std::move(r));
  }
  return out;
}

// ---- the road mesh (OBJ object "roads") ------------------------------------------------------

struct RoadMesh {
  std::vector<std::array<double, 3>> v;       // map coordinates
  std::vector<std::array<std::size_t, 3>> tri;  // top surface (triangles with plan area)
  std::vector<std::array<std::size_t, 2>> outline;
  double cell = 4.0;
  double x0 = 0, y0 = 0;
  std::map<std::pair<long, long>, std::vector<std::size_t>> triCells, edgeCells;
  [[nodiscard]] std::pair<long, long> key(double x, double y) const {
    return {static_cast<long>(std::floor((x - x0) / cell)), static_cast<long>(std::floor((y - y0) / cell))};
  }
  // Distance (plan) from (x, y) to the outline, searching `reach` metres.
  [[nodiscard]] double outlineDistance(double x, double y, double reach = 1.0) const {
    double best = 1e300;
    const auto [c0, r0] = key(x - reach, y - reach);
    const auto [c1, r1] = key(x + reach, y + reach);
    for (long c = c0; c <= c1; ++c)
      for (long r = r0; r <= r1; ++r) {
        const auto it = edgeCells.find({c, r});
        if (it == edgeCells.end()) continue;
        for (std::size_t e : it->second) {
          const auto& a = v[outline[e][0]];
          const auto& b = v[outline[e][1]];
          const double de = b[0] - a[0], dn = b[1] - a[1], L2 = de * de + dn * dn;
          const double u = L2 > 0 ? std::clamp(((x - a[0]) * de + (y - a[1]) * dn) / L2, 0.0, 1.0) : 0.0;
          best = std::min(best, std::hypot(x - a[0] - u * de, y - a[1] - u * dn));
        }
      }
    return best;
  }
  // Height of the surface at (x, y); NaN outside.
  [[nodiscard]] double heightAt(double x, double y) const {
    const auto it = triCells.find(key(x, y));
    if (it == triCells.end()) return NAN;
    for (std::size_t t : it->second) {
      const auto& a = v[tri[t][0]];
      const auto& b = v[tri[t][1]];
      const auto& c = v[tri[t][2]];
      const double det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
      const double l1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det;
      const double l2 = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det;
      const double l0 = 1 - l1 - l2;
      if (l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9) return l0 * a[2] + l1 * b[2] + l2 * c[2];
    }
    return NAN;
  }
};

// The "roads" object of an OBJ written by theatergen (x = east, y = up, z = -north), moved by `origin`.
RoadMesh readRoadMesh(const fs::path& obj, const std::array<double, 3>& origin) {
  RoadMesh m;
  std::ifstream in(obj);
  std::string line, object;
  std::vector<std::array<double, 3>> all;
  std::vector<std::array<std::size_t, 3>> faces;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "o") ls >> object;
    if (tag == "v") {
      double x = 0, y = 0, z = 0;
      ls >> x >> y >> z;
      all.push_back({x + origin[0], -z + origin[1], y + origin[2]});
    }
    if (tag == "f" && object == "roads") {
      std::array<std::size_t, 3> f{};
      for (auto& k : f) {
        std::string tok;
        ls >> tok;
        k = std::stoul(tok.substr(0, tok.find('/'))) - 1;
      }
      faces.push_back(f);
    }
  }
  // Keep the referenced vertices; the top surface = faces with plan area (the skirt is vertical).
  std::map<std::size_t, std::size_t> remap;
  for (const auto& f : faces) {
    const auto& a = all[f[0]];
    const auto& b = all[f[1]];
    const auto& c = all[f[2]];
    const double area = ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])) / 2;
    if (std::fabs(area) < 1e-4) continue;
    std::array<std::size_t, 3> t{};
    for (int k = 0; k < 3; ++k) {
      auto [it, fresh] = remap.try_emplace(f[static_cast<std::size_t>(k)], m.v.size());
      if (fresh) m.v.push_back(all[f[static_cast<std::size_t>(k)]]);
      t[static_cast<std::size_t>(k)] = it->second;
    }
    m.tri.push_back(t);
  }
  if (m.v.empty()) return m;
  m.x0 = m.v[0][0], m.y0 = m.v[0][1];
  // Outline: edges of one top triangle only (vertices are shared by position: one per plan point).
  std::map<std::pair<std::size_t, std::size_t>, int> uses;
  for (const auto& t : m.tri)
    for (int k = 0; k < 3; ++k) {
      const std::size_t a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  for (const auto& [e, n] : uses)
    if (n == 1) m.outline.push_back({e.first, e.second});
  for (std::size_t t = 0; t < m.tri.size(); ++t) {
    double xa = 1e300, ya = 1e300, xb = -1e300, yb = -1e300;
    for (std::size_t k : m.tri[t]) {
      xa = std::min(xa, m.v[k][0]), xb = std::max(xb, m.v[k][0]);
      ya = std::min(ya, m.v[k][1]), yb = std::max(yb, m.v[k][1]);
    }
    const auto [c0, r0] = m.key(xa, ya);
    const auto [c1, r1] = m.key(xb, yb);
    for (long c = c0; c <= c1; ++c)
      for (long r = r0; r <= r1; ++r) m.triCells[{c, r}].push_back(t);
  }
  for (std::size_t e = 0; e < m.outline.size(); ++e) {
    const auto& a = m.v[m.outline[e][0]];
    const auto& b = m.v[m.outline[e][1]];
    const auto [c0, r0] = m.key(std::min(a[0], b[0]), std::min(a[1], b[1]));
    const auto [c1, r1] = m.key(std::max(a[0], b[0]), std::max(a[1], b[1]));
    for (long c = c0; c <= c1; ++c)
      for (long r = r0; r <= r1; ++r) m.edgeCells[{c, r}].push_back(e);
  }
  return m;
}

// ---- the comparison ----------------------------------------------------------------------------

struct Comparison {
  std::size_t roads = 0, samples = 0, borderChecked = 0, borderSkipped = 0, heightChecked = 0, heightSkipped = 0, heightOutside = 0;
  double maxBorder = 0, maxHeight = 0, maxLinearShift = 0, meanBorder = 0;
  std::string worst;
  // connecting roads (inside junctions): their centre's height against the mesh surface
  std::size_t connecting = 0, connectingChecked = 0, connectingOutside = 0;
  double maxConnectingHeight = 0;
  std::string worstConnecting;
};

Comparison compare(const std::vector<OdrRoad>& roads, const std::array<double, 3>& offset, const RoadMesh& mesh) {
  Comparison c;
  // Each road's reference line sampled every metre (map coordinates), and its half widths.
  struct Sampled {
    std::vector<std::array<double, 3>> ref;
    std::vector<double> left, right;
  };
  std::vector<Sampled> sampled(roads.size());
  for (std::size_t k = 0; k < roads.size(); ++k) {
    const OdrRoad& r = roads[k];
    const int n = static_cast<int>(std::floor(r.length));
    for (int i = 0; i <= n + 1; ++i) {
      const double s = std::min(static_cast<double>(i), r.length);
      auto p = at(r, s, 0);
      sampled[k].ref.push_back({p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]});
      sampled[k].left.push_back(border(r, s, 1));
      sampled[k].right.push_back(-border(r, s, -1));
      if (s >= r.length) break;
    }
  }
  // Whether (x, y) lies within `margin` of another road's surface (a junction: its surface there).
  auto inOther = [&](std::size_t self, double x, double y, double margin) {
    for (std::size_t k = 0; k < roads.size(); ++k) {
      if (k == self) continue;
      const auto& q = sampled[k];
      for (std::size_t i = 0; i + 1 < q.ref.size(); ++i) {
        const double de = q.ref[i + 1][0] - q.ref[i][0], dn = q.ref[i + 1][1] - q.ref[i][1], L2 = de * de + dn * dn;
        const double u = L2 > 0 ? std::clamp(((x - q.ref[i][0]) * de + (y - q.ref[i][1]) * dn) / L2, 0.0, 1.0) : 0.0;
        const double w = std::max(q.left[i], q.right[i]);
        if (std::hypot(x - q.ref[i][0] - u * de, y - q.ref[i][1] - u * dn) <= w + margin) return true;
      }
    }
    return false;
  };
  double sumBorder = 0;
  for (std::size_t k = 0; k < roads.size(); ++k) {
    const OdrRoad& r = roads[k];
    const int n = static_cast<int>(std::floor(r.length));
    if (r.junction != "-1") {
      // a connecting road: its centre on the road surface (inside the junction, 1 m from its ends)
      ++c.connecting;
      for (double s = 1.0; s < r.length - 1.0; s += 1.0) {
        auto p = at(r, s, 0);
        const double z = mesh.heightAt(p[0] + offset[0], p[1] + offset[1]);
        if (std::isnan(z)) {
          ++c.connectingOutside;
          continue;
        }
        ++c.connectingChecked;
        if (std::fabs(z - p[2] - offset[2]) > c.maxConnectingHeight) {
          c.maxConnectingHeight = std::fabs(z - p[2] - offset[2]);
          c.worstConnecting = "road " + r.id + " s " + std::to_string(s) + " of " + std::to_string(r.length);
        }
      }
      continue;
    }
    ++c.roads;
    for (int i = 0; i <= n + 1; ++i) {
      const double s = std::min(static_cast<double>(i), r.length);
      ++c.samples;
      const double tl = border(r, s, 1), tr = border(r, s, -1);
      for (double t : {tl, tr}) {
        auto b = at(r, s, t);
        b = {b[0] + offset[0], b[1] + offset[1], b[2] + offset[2]};
        if (inOther(k, b[0], b[1], 0.5)) {
          ++c.borderSkipped;
          continue;
        }
        ++c.borderChecked;
        const double d = mesh.outlineDistance(b[0], b[1]);
        sumBorder += std::min(d, 1.0);
        if (d > c.maxBorder) {
          c.maxBorder = d;
          c.worst = "road " + r.id + " (" + r.name + ") s " + std::to_string(s) + " border t " + std::to_string(t);
        }
        const auto bl = at(r, s, t, true);
        const auto bb = at(r, s, t);
        c.maxLinearShift = std::max(c.maxLinearShift, std::hypot(bl[0] - bb[0], bl[1] - bb[1]));
      }
      // Heights across the road: the centre and 10 cm inside either border, 5 cm inside the
      // road's ends (its end caps are the mesh's outline).
      const double sh = std::clamp(s, 0.05, r.length - 0.05);
      for (double t : {0.0, tl - 0.1, tr + 0.1, tl / 2, tr / 2}) {
        auto p = at(r, sh, t);
        p = {p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]};
        if (inOther(k, p[0], p[1], 3.0)) {
          ++c.heightSkipped;
          continue;
        }
        const double z = mesh.heightAt(p[0], p[1]);
        if (std::isnan(z)) {
          ++c.heightOutside;
          continue;
        }
        ++c.heightChecked;
        c.maxHeight = std::max(c.maxHeight, std::fabs(z - p[2]));
      }
      if (s >= r.length) break;
    }
  }
  c.meanBorder = c.borderChecked ? sumBorder / static_cast<double>(c.borderChecked) : 0;
  return c;
}

// ---- the builds --------------------------------------------------------------------------------

const fs::path& region() {
  static const fs::path dir = [] {
    const fs::path d = test::scratchDir("opendrive_region");
    RegionOptions o;
    o.width = o.height = 600;  // the smallest size with a town and roads (7)
    o.resolution = 2;
    o.orthoResolution = 2;
    o.lasDensity = 0;
    generateRegion(o, d);
    return d;
  }();
  return dir;
}

json description(const json& outputs) {
  return {{"Sources",
           {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (region() / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
            {{"id", "Roads"}, {"type", "localAccess"}, {"path", (region() / "roads.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}}}},
          {"Populate", {{{"source", "Dem"}, {"id", "LoadedHeightMap"}}, {{"source", "Roads"}, {"id", "LoadedRoads"}}}},
          {"Build",
           {{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.25}}}},
            {{"operation", "addRoadsToMesh"}, {"input", "TerrainMesh"}, {"id", "TerrainWithRoads"}, {"args", {{"features", "LoadedRoads"}}}},
            {{"operation", "conformTerrainToRoads"}, {"input", "TerrainWithRoads"}, {"id", "TerrainConformed"}, {"args", json::object()}}}},
          {"Outputs", outputs}};
}

fs::path write(const std::string& name, const json& d) {
  const fs::path dir = test::scratchDir("opendrive_" + name);
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << d.dump(2);
  return p;
}

struct Built {
  fs::path out;
  App::BuildReport report;
  Xml doc;
  std::vector<OdrRoad> roads;
  std::array<double, 3> offset{};
  RoadMesh mesh;
  std::string error;  // why the build or reading its files failed
};

Built buildAndRead(const fs::path& d, const Variables& vars, const std::string& xodr, const std::string& obj) {
  Built b;
  b.out = d.parent_path() / "out";
  Diagnostics diags;
  App app;
  try {
    b.report = app.build(d, b.out, vars, diags);
    b.doc = XmlReader(test::readFile(b.out / xodr)).document();
    b.roads = roadsOf(b.doc);
    const Xml* off = b.doc.child("header")->child("offset");
    if (!off) throw std::runtime_error("no <offset> in the header");
    b.offset = {off->num("x"), off->num("y"), off->num("z")};
    const json geo = json::parse(test::readFile(b.out / (obj + ".geo.json")));
    b.mesh = readRoadMesh(b.out / obj, {geo["origin"][0].get<double>(), geo["origin"][1].get<double>(), geo["origin"][2].get<double>()});
  } catch (const std::exception& e) {
    b.error = e.what();
  }
  return b;
}

const Built& synthetic() {
  static const Built b = buildAndRead(
      write("synthetic", description({{{"format", "OPENDRIVE"}, {"data", {"TerrainConformed"}}, {"file", "roads.xodr"}},
                                      {{"format", "OBJ"}, {"data", {"TerrainConformed"}}, {"file", "roads.obj"}}})),
      {}, "roads.xodr", "roads.obj");
  return b;
}

// ---- junctions ---------------------------------------------------------------------------------

struct JunctionCheck {
  std::size_t junctions = 0, connecting = 0, connections = 0, incoming = 0;
  double maxPosition = 0, maxHeading = 0, maxHeight = 0, maxSlope = 0;  // at the connecting roads' ends
  // metres: the smallest distance of an incoming road's end (its centre and lane borders) from the
  // surface of the other roads (not connecting roads); negative inside one
  double minClearance = 1e300;
};

// The elevation slope at s (of the record whose s is the largest not beyond it).
double slopeAt(const std::vector<Cubic>& v, double s) {
  const Cubic* k = &v.front();
  for (const auto& c : v)
    if (c.s <= s + 1e-9) k = &c;
  const double u = s - k->s;
  return k->b + u * (2 * k->c + 3 * u * k->d);
}

// Every <junction> against the roads it names, with the evaluator: each connection's incoming
// road exists, is no connecting road and links to the junction at one end; its connecting road
// belongs to the junction and links back to the incoming road at that contact point; there the
// two reference lines meet in position (1 mm), heading (1e-3 rad, turned round where one runs
// the other way), elevation (1 mm) and elevation slope; the lane links go from the lane driving
// into the junction to the connecting road's lane leaving that end; every pair of incoming road
// ends of a junction has one connecting road; every road linking to a junction is one of its
// incoming roads.
JunctionCheck checkJunctions(const Xml& doc, const std::vector<OdrRoad>& roads) {
  JunctionCheck out;
  std::map<std::string, const OdrRoad*> byId;
  for (const OdrRoad& r : roads) EXPECT_TRUE(byId.emplace(r.id, &r).second) << "road id " << r.id << " twice";
  std::set<std::string> junctionIds;
  for (const Xml* j : doc.all("junction")) {
    EXPECT_TRUE(junctionIds.insert(j->str("id")).second) << "junction id " << j->str("id") << " twice";
    EXPECT_EQ(byId.count(j->str("id")), 0u) << "junction id " << j->str("id") << " is a road's too";
  }
  auto poseAt = [](const OdrRoad& r, bool atEnd) { return pose(r, atEnd ? r.length : 0.0); };
  std::set<std::pair<std::string, bool>> incomingEnds;  // (road, at its end) named by connections
  for (const Xml* j : doc.all("junction")) {
    ++out.junctions;
    const std::string jid = j->str("id");
    std::map<std::string, std::vector<std::pair<std::string, bool>>> ends;  // connecting road -> incoming ends
    std::set<std::pair<std::string, bool>> arms;
    for (const Xml* c : j->all("connection")) {
      ++out.connections;
      const auto in = byId.find(c->str("incomingRoad"));
      const auto cr = byId.find(c->str("connectingRoad"));
      if (in == byId.end() || cr == byId.end()) {
        ADD_FAILURE() << "junction " << jid << ": connection " << c->str("id") << " names a missing road";
        continue;
      }
      const OdrRoad& inc = *in->second;
      const OdrRoad& con = *cr->second;
      EXPECT_EQ(inc.junction, "-1") << "junction " << jid << ": incoming road " << inc.id << " is a connecting road";
      EXPECT_EQ(con.junction, jid) << "connecting road " << con.id;
      const bool atStart = c->str("contactPoint") == "start";
      const std::optional<OdrLink>& back = atStart ? con.predecessor : con.successor;
      if (!back || back->type != "road" || back->id != inc.id) {
        ADD_FAILURE() << "connecting road " << con.id << " does not link to incoming road " << inc.id << " at its " << c->str("contactPoint");
        continue;
      }
      const bool incAtEnd = back->contact == "end";
      const std::optional<OdrLink>& toJ = incAtEnd ? inc.successor : inc.predecessor;
      EXPECT_TRUE(toJ && toJ->type == "junction" && toJ->id == jid)
          << "road " << inc.id << "'s " << back->contact << " does not link to junction " << jid;
      arms.insert({inc.id, incAtEnd});
      incomingEnds.insert({inc.id, incAtEnd});
      ends[con.id].push_back({inc.id, incAtEnd});
      // Geometry at the contact: the connecting road runs away from the incoming road at its
      // start, towards it at its end; the incoming road runs towards the junction at its end.
      const Pose pi = poseAt(inc, incAtEnd), pc = poseAt(con, !atStart);
      out.maxPosition = std::max(out.maxPosition, std::hypot(pi.x - pc.x, pi.y - pc.y));
      const bool same = atStart == incAtEnd;  // both run the same way through the contact
      const double dh = std::fabs(std::remainder(pi.hdg - pc.hdg + (same ? 0.0 : std::numbers::pi), 2 * std::numbers::pi));
      out.maxHeading = std::max(out.maxHeading, dh);
      const double si = incAtEnd ? inc.length : 0.0, sc = atStart ? 0.0 : con.length;
      out.maxHeight = std::max(out.maxHeight, std::fabs(evalCubics(inc.elevation, si) - evalCubics(con.elevation, sc)));
      out.maxSlope = std::max(out.maxSlope, std::fabs(slopeAt(inc.elevation, si) - (same ? 1.0 : -1.0) * slopeAt(con.elevation, sc)));
      // lanes: from the incoming lane driving into the junction to the connecting lane leaving
      // the contact (right-hand traffic: -1 runs along s, 1 against it)
      const auto links = c->all("laneLink");
      if (links.size() != 1) {
        ADD_FAILURE() << "junction " << jid << ": connection " << c->str("id") << " has " << links.size() << " laneLinks";
        continue;
      }
      EXPECT_EQ(links[0]->str("from"), incAtEnd ? "-1" : "1") << "junction " << jid << " connection " << c->str("id");
      EXPECT_EQ(links[0]->str("to"), atStart ? "-1" : "1") << "junction " << jid << " connection " << c->str("id");
      EXPECT_TRUE(con.sections.at(0).widths.count(std::stoi(links[0]->str("to")))) << "connecting road " << con.id;
    }
    EXPECT_GE(arms.size(), 2u) << "junction " << jid;
    out.incoming += arms.size();
    // one connecting road per pair of incoming ends, entered from both of them
    std::set<std::pair<std::pair<std::string, bool>, std::pair<std::string, bool>>> pairs;
    for (const auto& [id, e] : ends) {
      ++out.connecting;
      EXPECT_EQ(e.size(), 2u) << "connecting road " << id;
      if (e.size() != 2) continue;
      EXPECT_NE(e[0], e[1]) << "connecting road " << id << " is a U-turn";
      EXPECT_TRUE(pairs.insert({std::min(e[0], e[1]), std::max(e[0], e[1])}).second) << "two connecting roads for one pair, junction " << jid;
    }
    EXPECT_EQ(pairs.size(), arms.size() * (arms.size() - 1) / 2) << "junction " << jid;
  }
  // the incoming roads end at the junction's border, outside the other roads' surfaces
  struct Sampled {
    const OdrRoad* road;
    std::vector<std::array<double, 3>> pts;  // x, y, half width
  };
  std::vector<Sampled> others;
  for (const OdrRoad& r : roads) {
    if (r.junction != "-1") continue;
    Sampled q{&r, {}};
    for (double s = 0;; s = std::min(s + 0.5, r.length)) {
      const Pose p = pose(r, s);
      q.pts.push_back({p.x, p.y, std::max(border(r, s, 1), -border(r, s, -1))});
      if (s >= r.length) break;
    }
    others.push_back(std::move(q));
  }
  for (const auto& [id, atEnd] : incomingEnds) {
    const OdrRoad& r = *byId.at(id);
    const double s = atEnd ? r.length : 0.0;
    for (double t : {0.0, border(r, s, 1), border(r, s, -1)}) {
      const auto q = at(r, s, t);
      for (const Sampled& o : others) {
        if (o.road == &r) continue;
        for (std::size_t i = 0; i + 1 < o.pts.size(); ++i) {
          const auto& a = o.pts[i];
          const auto& b = o.pts[i + 1];
          const double de = b[0] - a[0], dn = b[1] - a[1], L2 = de * de + dn * dn;
          const double u = L2 > 0 ? std::clamp(((q[0] - a[0]) * de + (q[1] - a[1]) * dn) / L2, 0.0, 1.0) : 0.0;
          out.minClearance = std::min(out.minClearance, std::hypot(q[0] - a[0] - u * de, q[1] - a[1] - u * dn) - (a[2] + u * (b[2] - a[2])));
        }
      }
    }
  }
  // every road end that links to a junction is one of its incoming roads; connecting roads are
  // all in a junction's connections
  for (const OdrRoad& r : roads) {
    if (r.junction != "-1") {
      EXPECT_TRUE(junctionIds.count(r.junction)) << "connecting road " << r.id << " in a missing junction";
      continue;
    }
    for (const auto& [l, atEnd] : {std::pair{r.predecessor, false}, std::pair{r.successor, true}})
      if (l && l->type == "junction") {
        EXPECT_TRUE(junctionIds.count(l->id)) << "road " << r.id << " links to missing junction " << l->id;
        EXPECT_TRUE(incomingEnds.count({r.id, atEnd})) << "road " << r.id << " links to junction " << l->id << " without a connection";
      } else if (l) {
        EXPECT_TRUE(byId.count(l->id)) << "road " << r.id << " links to missing road " << l->id;
      }
  }
  return out;
}

std::ostream& operator<<(std::ostream& o, const JunctionCheck& j) {
  return o << j.junctions << " junctions, " << j.incoming << " incoming road ends, " << j.connecting << " connecting roads, " << j.connections
           << " connections; at the contacts: position " << j.maxPosition << " m, heading " << j.maxHeading << " rad, elevation "
           << j.maxHeight << " m, slope " << j.maxSlope << "; incoming road ends at least " << j.minClearance << " m off the other roads";
}

void expectJoined(const JunctionCheck& j, const std::string& what) {
  std::cout << what << ": " << j << "\n";
  EXPECT_LE(j.maxPosition, 1e-3) << what;
  EXPECT_LE(j.maxHeading, 1e-3) << what;
  EXPECT_LE(j.maxHeight, 1e-3) << what;
  EXPECT_LE(j.maxSlope, 1e-3) << what;
  EXPECT_GE(j.minClearance, 0.0) << what << ": an incoming road ends inside another road";
  EXPECT_EQ(j.connections, 2 * j.connecting) << what;
}

// ---- an independent reader: SUMO's netconvert (Debian package sumo) ----------------------------

// The .xodr read by netconvert into a SUMO network (empty Xml when netconvert is not installed;
// `error` says why it failed). The Debian package has no type map, so the test gives its own:
// driving lanes, one way each (OpenDRIVE's lanes 1 and -1 are two edges).
Xml sumoNetwork(const fs::path& xodr, std::string& error) {
  if (std::system("command -v netconvert >/dev/null 2>&1") != 0) return {};
  const fs::path dir = xodr.parent_path();
  std::ofstream(dir / "driving.typ.xml") << "<types>\n  <type id=\"driving\" priority=\"1\" speed=\"13.89\" oneway=\"true\"/>\n</types>\n";
  const fs::path net = dir / (xodr.stem().string() + ".net.xml"), log = dir / "netconvert.log";
  const std::string cmd = "netconvert --no-warnings -t '" + (dir / "driving.typ.xml").string() + "' --opendrive-files '" + xodr.string() + "' -o '" +
                          net.string() + "' >'" + log.string() + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    error = "netconvert failed: " + test::readFile(log);
    return {};
  }
  return XmlReader(test::readFile(net)).document();
}

// SUMO builds one node per OpenDRIVE junction (its id), with the incoming roads' lanes, and one
// movement per connecting road lane: n incoming road ends give n x (n - 1) movements (no
// U-turns).
void expectSumoJunctions(const Xml& doc, const Xml& net, const std::string& what) {
  std::map<std::string, std::size_t> incoming;  // OpenDRIVE junction id -> incoming road ends
  // incoming road ends of each junction: the distinct (incoming road, contact) pairs
  for (const Xml* j : doc.all("junction")) {
    std::set<std::string> roadsIn;
    for (const Xml* c : j->all("connection")) roadsIn.insert(c->str("incomingRoad") + ":" + c->child("laneLink")->str("from"));
    incoming[j->str("id")] = roadsIn.size();
  }
  std::map<std::string, const Xml*> nodes;
  for (const Xml* n : net.all("junction")) nodes[n->str("id")] = n;
  std::map<std::string, std::size_t> movements;
  for (const Xml* c : net.all("connection")) {
    const std::string via = c->str("via"), from = c->str("from");
    if (from.empty() || from[0] == ':' || via.size() < 2 || via[0] != ':') continue;
    movements[via.substr(1, via.rfind('_', via.rfind('_') - 1) - 1)]++;
  }
  ASSERT_FALSE(incoming.empty()) << what;
  for (const auto& [id, n] : incoming) {
    const auto it = nodes.find(id);
    if (it == nodes.end()) {
      ADD_FAILURE() << what << ": SUMO has no node for junction " << id;
      continue;
    }
    std::istringstream lanes(it->second->str("incLanes"));
    std::size_t inc = 0;
    for (std::string l; lanes >> l;) ++inc;
    EXPECT_EQ(inc, n) << what << ": junction " << id << " incoming lanes in SUMO";
    EXPECT_EQ(movements[id], n * (n - 1)) << what << ": junction " << id << " movements in SUMO";
  }
  std::cout << what << ": SUMO netconvert read " << incoming.size() << " junctions, " << net.all("edge").size() << " edges\n";
}

void expectMatchesMesh(const Built& b, const std::string& what) {
  ASSERT_TRUE(b.error.empty()) << what << ": " << b.error;
  ASSERT_FALSE(b.roads.empty()) << what;
  ASSERT_FALSE(b.mesh.tri.empty()) << what;
  const Comparison c = compare(b.roads, b.offset, b.mesh);
  std::cout << what << ": " << c.roads << " roads, " << c.samples << " stations; borders checked " << c.borderChecked << " (skipped in junctions "
            << c.borderSkipped << "), max " << c.maxBorder << " m, mean " << c.meanBorder << " m (worst: " << c.worst << "); heights checked "
            << c.heightChecked << " (skipped " << c.heightSkipped << ", outside the mesh " << c.heightOutside << "), max " << c.maxHeight
            << " m; linear-p readers differ by at most " << c.maxLinearShift << " m; " << c.connecting << " connecting roads: centre heights checked "
            << c.connectingChecked << " (outside the mesh " << c.connectingOutside << "), max " << c.maxConnectingHeight << " m ("
            << c.worstConnecting << ")\n";
  EXPECT_LE(c.maxBorder, 0.05) << what << ": " << c.worst;
  EXPECT_LE(c.maxHeight, 0.05) << what;
  EXPECT_LE(c.maxLinearShift, 0.05) << what;
  // Most of each road is compared (junctions are a small part), and every sampled point on the
  // road is on the mesh.
  EXPECT_GE(c.borderChecked, c.samples) << what;
  EXPECT_GE(c.heightChecked, 3 * c.samples) << what;
  EXPECT_EQ(c.heightOutside, 0u) << what;
  // connecting roads follow the surface the roads are meshed on (their height from it)
  EXPECT_LE(c.maxConnectingHeight, 0.1) << what;
  EXPECT_GE(c.connectingChecked, 2 * c.connectingOutside) << what;
}

}  // namespace

TEST(OpenDrive, WellFormedInSchemaOrderAndGeoreferenced) {
  const Built& b = synthetic();
  ASSERT_TRUE(b.error.empty()) << b.error;
  ASSERT_EQ(b.report.outputs.size(), 2u);
  EXPECT_EQ(b.report.outputs[0].format, "OPENDRIVE");
  EXPECT_GT(b.report.outputs[0].bytes, 0u);
  const std::vector<std::string> errors = schemaOrderErrors(b.doc);
  for (const auto& e : errors) ADD_FAILURE() << e;
  const Xml& h = *b.doc.child("header");
  EXPECT_EQ(h.str("revMajor"), "1");
  EXPECT_EQ(h.str("revMinor"), "6");
  EXPECT_EQ(h.str("name"), "roads");
  // the PROJ string is the description's CRS: map points go to the same longitude and latitude
  // through both; the offset is the OBJ's origin
  const Crs crs = Crs::fromUser(h.child("geoReference")->text);
  {
    Transformer viaProj(crs, Crs::fromUser("EPSG:4326")), viaEpsg(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4326"));
    for (const auto& q : std::vector<std::array<double, 2>>{{b.offset[0], b.offset[1]}, {b.offset[0] + 500, b.offset[1] - 400}}) {
      double x1 = q[0], y1 = q[1], x2 = q[0], y2 = q[1];
      viaProj.transform(&x1, &y1, nullptr, 1);
      viaEpsg.transform(&x2, &y2, nullptr, 1);
      EXPECT_NEAR(x1, x2, 1e-8) << h.child("geoReference")->text;  // degrees: about 1 mm
      EXPECT_NEAR(y1, y2, 1e-8) << h.child("geoReference")->text;
    }
  }
  const json geo = json::parse(test::readFile(b.out / "roads.obj.geo.json"));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.offset[static_cast<std::size_t>(k)], geo["origin"][k].get<double>(), 1e-9);
  // north / south / east / west bound every road's reference line
  for (const OdrRoad& r : b.roads)
    for (double s = 0; s <= r.length; s += 5) {
      const Pose p = pose(r, s);
      EXPECT_LE(p.y, h.num("north"));
      EXPECT_GE(p.y, h.num("south"));
      EXPECT_LE(p.x, h.num("east"));
      EXPECT_GE(p.x, h.num("west"));
    }
}

// Every road: ids unique, junction -1, geometries contiguous in s and in position and heading
// (C1 reference lines), lengths summing to the road's, lanes 1 / 0 / -1 driving, a road type.
TEST(OpenDrive, RoadsAreContinuousAndComplete) {
  const Built& b = synthetic();
  ASSERT_TRUE(b.error.empty()) << b.error;
  ASSERT_GE(b.roads.size(), 5u);
  std::set<std::string> ids;
  for (const Xml* rx : b.doc.all("road")) {
    EXPECT_TRUE(ids.insert(rx->str("id")).second) << rx->str("id");
    const std::string j = rx->str("junction");
    EXPECT_TRUE(j == "-1" || !j.empty()) << rx->str("id");
    ASSERT_NE(rx->child("type"), nullptr);
    EXPECT_NE(rx->child("type")->str("type"), "");
  }
  for (const OdrRoad& r : b.roads) {
    double sum = 0;
    for (std::size_t i = 0; i < r.plan.size(); ++i) {
      const OdrGeometry& g = r.plan[i];
      EXPECT_NEAR(g.s, sum, 1e-6) << "road " << r.id << " geometry " << i;
      sum += g.length;
      EXPECT_GT(g.length, 0);
      if (i + 1 < r.plan.size()) {
        const OdrGeometry& n = r.plan[i + 1];
        const Pose e = poseIn(g, g.length, false);
        EXPECT_NEAR(e.x, n.x, 1e-3) << "road " << r.id << " geometry " << i;
        EXPECT_NEAR(e.y, n.y, 1e-3) << "road " << r.id << " geometry " << i;
        EXPECT_NEAR(std::remainder(e.hdg - n.hdg, 2 * std::numbers::pi), 0.0, 1e-3) << "road " << r.id << " geometry " << i;
      }
      // the tabulated arc length of the curve is the geometry's length
      if (g.kind == "paramPoly3") {
        EXPECT_NEAR(g.arc.back(), g.length, 1e-4) << "road " << r.id;
      }
    }
    EXPECT_NEAR(sum, r.length, 1e-6) << "road " << r.id;
    ASSERT_EQ(r.sections.size(), 1u);
    EXPECT_EQ(r.sections[0].widths.size(), 2u);
    EXPECT_GT(border(r, r.length / 2, 1), 1.0);
    EXPECT_LT(border(r, r.length / 2, -1), -1.0);
  }
}

// The junctions of the synthetic region: as many as the output reports, each joined to its
// incoming roads (position, heading, elevation), no meeting place left without one.
TEST(OpenDrive, JunctionsJoinTheirRoads) {
  const Built& b = synthetic();
  ASSERT_TRUE(b.error.empty()) << b.error;
  const JunctionCheck j = checkJunctions(b.doc, b.roads);
  expectJoined(j, "synthetic region");
  const std::string& note = b.report.outputs[0].note;
  EXPECT_NE(note.find(" " + std::to_string(j.junctions) + " junctions ("), std::string::npos) << note;
  EXPECT_NE(note.find(" " + std::to_string(j.connecting) + " connecting roads"), std::string::npos) << note;
  EXPECT_EQ(note.find("without a <junction>"), std::string::npos) << note;
  EXPECT_GE(j.junctions, 3u) << note;  // the town's crossings and T junctions
  // one junction per meeting place (none of the region's are within another's radius)
  EXPECT_NE(note.find(" " + std::to_string(j.junctions) + " junctions (" + std::to_string(j.junctions) + " meeting places"), std::string::npos)
      << note;
}

TEST(OpenDrive, ReferenceLinesBordersAndHeightsOnTheRoadMesh) {
  expectMatchesMesh(synthetic(), "synthetic region");
}

// A real dataset: the Delft example (AHN3 LiDAR DEM, refined centrelines) with OPENDRIVE and OBJ.
TEST(OpenDrive, DelftRoadsOnTheRoadMesh) {
  TG_REQUIRE_SHARED(delft, "delft/ahn3_cropped_1.las");
  json d = json::parse(test::readFile(test::sourceDir() / "examples" / "roads_delft.json"));
  d["Variables"]["centrelines"] = (test::sourceDir() / "examples" / "data" / "delft_centrelines.geojson").string();
  d["Outputs"] = {{{"format", "OPENDRIVE"}, {"data", {"TerrainConformed"}}, {"file", "delft.xodr"}},
                  {{"format", "OBJ"}, {"data", {"TerrainConformed"}}, {"file", "delft.obj"}}};
  const Built b = buildAndRead(write("delft", d), {{"data", delft.parent_path().string()}}, "delft.xodr", "delft.obj");
  ASSERT_TRUE(b.error.empty()) << b.error;
  for (const auto& e : schemaOrderErrors(b.doc)) ADD_FAILURE() << e;
  expectMatchesMesh(b, "Delft");
  const JunctionCheck j = checkJunctions(b.doc, b.roads);
  expectJoined(j, "Delft");
  EXPECT_GE(j.junctions, 1u);
  EXPECT_EQ(b.report.outputs[0].note.find("without a <junction>"), std::string::npos) << b.report.outputs[0].note;
  std::string error;
  const Xml net = sumoNetwork(b.out / "delft.xodr", error);  // empty without netconvert
  ASSERT_TRUE(error.empty()) << error;
  if (!net.name.empty()) expectSumoJunctions(b.doc, net, "Delft");
}

// OPENDRIVE of data without roads: a check error at the output's data, and build writes nothing.
TEST(OpenDrive, WithoutRoadsIsACheckError) {
  const fs::path d = write("noroads", description({{{"format", "OPENDRIVE"}, {"data", {"TerrainMesh"}}, {"file", "roads.xodr"}}}));
  App app;
  Diagnostics diags;
  (void)app.check(d, {}, diags, false);
  ASSERT_TRUE(diags.hasErrors());
  bool found = false;
  for (const auto& e : diags.items())
    if (e.severity == Severity::Error && e.pointer == "/Outputs/0/data") {
      found = true;
      EXPECT_NE(e.message.find("roads"), std::string::npos) << e.message;
      EXPECT_NE(e.message.find("addRoadsToMesh"), std::string::npos) << e.message;
    }
  EXPECT_TRUE(found) << diags.format();
  // an image, or an acquisition, is no road network either
  const fs::path d2 = write("noroads2", description({{{"format", "xodr"}, {"data", {"LoadedRoads"}}, {"file", "roads.xodr"}}}));
  Diagnostics diags2;
  (void)app.check(d2, {}, diags2, false);
  EXPECT_TRUE(diags2.hasErrors());
  // with the roads: no error
  const fs::path ok = write("withroads", description({{{"format", "OPENDRIVE"}, {"data", {"TerrainMesh", "TerrainConformed"}}, {"file", "roads.xodr"}}}));
  Diagnostics diags3;
  (void)app.check(ok, {}, diags3, false);
  EXPECT_FALSE(diags3.hasErrors()) << diags3.format();
  // build refuses it too, and leaves no file
  Diagnostics diags4;
  bool refused = false;
  try {
    (void)app.build(d, d.parent_path() / "out", {}, diags4);
  } catch (const Error& e) {
    refused = e.diagnostics().hasErrors();
    bool at = false;
    for (const auto& x : e.diagnostics().items()) at = at || x.pointer == "/Outputs/0/data";
    EXPECT_TRUE(at) << e.what();
  }
  EXPECT_TRUE(refused);
  EXPECT_FALSE(fs::exists(d.parent_path() / "out" / "roads.xodr"));
}

// A made-up network: a curved road A (a 40 m radius arc, rising, tilted), B straight on from A's
// end, C ending on A's side (a T), D crossing B (an X).
RoadNetworkData madeUpNetwork() {
  RoadNetworkData net;
  auto road = [](std::uint32_t f, const std::string& cls, double hw, auto&& fn, double len) {
    RoadCentreline r;
    r.feature = f;
    r.roadClass = cls;
    r.name = "road & " + std::to_string(f);
    r.halfWidth = hw;
    const int n = static_cast<int>(len / 2);
    for (int i = 0; i <= n; ++i) {
      const auto q = fn(len * i / n);
      r.pts.push_back({q[0], q[1]});
      r.z.push_back(q[2]);
      r.tilt.push_back(q[3]);
      r.s.push_back(i == 0 ? 0.0 : r.s.back() + std::hypot(r.pts[static_cast<std::size_t>(i)][0] - r.pts[static_cast<std::size_t>(i) - 1][0],
                                                          r.pts[static_cast<std::size_t>(i)][1] - r.pts[static_cast<std::size_t>(i) - 1][1]));
    }
    return r;
  };
  // A: a 40 m radius arc, rising, tilted; B: straight on from A's end; C: towards A's side.
  const double R = 40, sweep = 1.2;
  net.roads.push_back(road(0, "primary", 3.5, [&](double u) {
    const double a = u / R;
    return std::array<double, 4>{R * std::sin(a), R - R * std::cos(a), 100 + 0.05 * u + 0.001 * u * u, 0.02 * std::sin(u / 10)};
  }, R * sweep));
  const double ex = R * std::sin(sweep), ey = R - R * std::cos(sweep), zEnd = 100 + 0.05 * R * sweep + 0.001 * R * sweep * R * sweep;
  net.roads.push_back(road(1, "residential", 2.5, [&](double u) {
    return std::array<double, 4>{ex + u * std::cos(sweep), ey + u * std::sin(sweep), zEnd, 0.0};
  }, 30));
  net.roads.push_back(road(2, "service", 1.75, [&](double u) { return std::array<double, 4>{10.0, -30.0 + u, 100.0, 0.0}; }, 29));
  // D: crossing B (an X junction)
  net.roads.push_back(road(3, "track", 1.5, [&](double u) {
    return std::array<double, 4>{ex + 15 * std::cos(sweep) - 10 * std::sin(sweep) + u * std::sin(sweep),
                                 ey + 15 * std::sin(sweep) + 10 * std::cos(sweep) - u * std::cos(sweep), zEnd, 0.0};
  }, 20));
  return net;
}

// The writer alone on a made-up network: a curved road A, B continuing it end to end, C ending on
// A's side, D crossing B. A and B are linked (lanes too); the T (C on A) and the X (D across B)
// are junctions whose connecting roads join their incoming roads; the reference lines of the
// pieces pass within the tolerance of every centreline point left, heights and the cross slope
// are the profile's.
TEST(OpenDrive, WriterFollowsTheCentrelinesAndLinksContinuations) {
  const RoadNetworkData net = madeUpNetwork();
  LocalFrame frame;
  frame.crs = Crs::fromUser("EPSG:3946");
  frame.origin = {1840000, 5170000, 0};
  const fs::path file = test::scratchDir("opendrive_writer") / "net.xodr";
  OpenDriveOptions o;
  o.name = "net";
  const OpenDriveReport rep = writeOpenDrive(net, frame, file, o);
  // A, B, D cut in two at the junctions (C only shortened): 7 pieces; the T (C on A's side: A's
  // two pieces and C, 3 connecting roads) and the X (B's and D's two pieces each, 6)
  EXPECT_EQ(rep.meetings, 2u);
  EXPECT_EQ(rep.junctions, 2u);
  EXPECT_EQ(rep.unlinkedMeetings, 0u);
  EXPECT_EQ(rep.connectingRoads, 9u);
  EXPECT_EQ(rep.roads, 16u);
  EXPECT_EQ(rep.connections, 18u);
  EXPECT_EQ(rep.links, 1u);
  EXPECT_LE(rep.maxPlanError, 0.01);
  const Xml doc = XmlReader(test::readFile(file)).document();
  for (const auto& e : schemaOrderErrors(doc)) ADD_FAILURE() << e;
  const std::vector<OdrRoad> roads = roadsOf(doc);
  ASSERT_EQ(doc.all("junction").size(), 2u);
  expectJoined(checkJunctions(doc, roads), "made-up network");
  // The pieces of each centreline (userData theatergen:feature), in s order.
  std::map<std::uint32_t, std::vector<const Xml*>> pieces;
  std::map<const Xml*, const OdrRoad*> evaluated;
  const auto xroads = doc.all("road");
  ASSERT_EQ(xroads.size(), roads.size());
  for (std::size_t k = 0; k < xroads.size(); ++k) {
    evaluated[xroads[k]] = &roads[k];
    for (const Xml* u : xroads[k]->all("userData"))
      if (u->str("code") == "theatergen:feature") pieces[static_cast<std::uint32_t>(std::stoul(u->str("value")))].push_back(xroads[k]);
  }
  ASSERT_EQ(pieces[0].size(), 2u);
  ASSERT_EQ(pieces[1].size(), 2u);
  ASSERT_EQ(pieces[2].size(), 1u);
  ASSERT_EQ(pieces[3].size(), 2u);
  EXPECT_EQ(pieces[0][0]->str("name"), "road & 0");
  EXPECT_EQ(pieces[0][0]->child("type")->str("type"), "rural");
  EXPECT_EQ(pieces[1][0]->child("type")->str("type"), "townLocal");
  // A continues in B: A's last piece to B's first
  const Xml* aLast = pieces[0][1];
  const Xml* bFirst = pieces[1][0];
  ASSERT_NE(aLast->child("link"), nullptr);
  const Xml* succ = aLast->child("link")->child("successor");
  ASSERT_NE(succ, nullptr);
  EXPECT_EQ(succ->str("elementType"), "road");
  EXPECT_EQ(succ->str("elementId"), bFirst->str("id"));
  EXPECT_EQ(succ->str("contactPoint"), "start");
  const Xml* pred = bFirst->child("link")->child("predecessor");
  ASSERT_NE(pred, nullptr);
  EXPECT_EQ(pred->str("elementId"), aLast->str("id"));
  EXPECT_EQ(pred->str("contactPoint"), "end");
  const Xml* lane1 = aLast->child("lanes")->child("laneSection")->child("left")->child("lane");
  ASSERT_NE(lane1->child("link"), nullptr);
  EXPECT_EQ(lane1->child("link")->child("successor")->str("id"), "1");
  // the T: A's first piece ends, its second starts, C ends at the same junction
  const Xml* cLink = pieces[2][0]->child("link");
  ASSERT_NE(cLink, nullptr);
  ASSERT_NE(cLink->child("successor"), nullptr);
  EXPECT_EQ(cLink->child("successor")->str("elementType"), "junction");
  EXPECT_EQ(cLink->child("predecessor"), nullptr);
  const std::string tJunction = cLink->child("successor")->str("elementId");
  EXPECT_EQ(pieces[0][0]->child("link")->child("successor")->str("elementId"), tJunction);
  EXPECT_EQ(pieces[0][1]->child("link")->child("predecessor")->str("elementId"), tJunction);
  // the X: B's and D's pieces meet at the other junction
  const std::string xJunction = pieces[1][0]->child("link")->child("successor")->str("elementId");
  EXPECT_NE(xJunction, tJunction);
  for (const auto* p : {pieces[1][1], pieces[3][1]}) EXPECT_EQ(p->child("link")->child("predecessor")->str("elementId"), xJunction);
  EXPECT_EQ(pieces[3][0]->child("link")->child("successor")->str("elementId"), xJunction);
  // the junction's border: the incoming roads end outside the other roads' corridors
  const Pose cEnd = pose(*evaluated[pieces[2][0]], evaluated[pieces[2][0]]->length);
  EXPECT_LT(cEnd.y, -1.0 - 3.5) << "C ends inside A's corridor";
  const Xml* offset = doc.child("header")->child("offset");
  EXPECT_EQ(offset->num("x"), 1840000);
  EXPECT_EQ(offset->num("y"), 5170000);

  // Every centreline point that is on a piece (not cut away in a junction): within the tolerance
  // of the reference line, heights and cross slope as given.
  for (std::uint32_t k = 0; k < net.roads.size(); ++k) {
    const RoadCentreline& c = net.roads[k];
    std::size_t onPiece = 0;
    for (std::size_t i = 0; i < c.pts.size(); ++i) {
      double d = 1e300, sBest = 0;
      const OdrRoad* on = nullptr;
      for (const Xml* px : pieces[k]) {
        const OdrRoad& r = *evaluated[px];
        // dense samples of the reference line (every 5 cm, and its end)
        std::vector<std::array<double, 3>> ref;
        std::vector<double> ss;
        for (int j = 0;; ++j) {
          const double s = std::min(0.05 * j, r.length);
          ref.push_back(at(r, s, 0));
          ss.push_back(s);
          if (s >= r.length) break;
        }
        for (std::size_t j = 0; j + 1 < ref.size(); ++j) {
          const double de = ref[j + 1][0] - ref[j][0], dn = ref[j + 1][1] - ref[j][1], L2 = de * de + dn * dn;
          const double u = L2 > 0 ? std::clamp(((c.pts[i][0] - ref[j][0]) * de + (c.pts[i][1] - ref[j][1]) * dn) / L2, 0.0, 1.0) : 0.0;
          const double dj = std::hypot(c.pts[i][0] - ref[j][0] - u * de, c.pts[i][1] - ref[j][1] - u * dn);
          if (dj < d) d = dj, sBest = u < 0.5 ? ss[j] : ss[j + 1], on = &r;
        }
      }
      if (d > 0.05) continue;  // cut away: inside a junction
      ++onPiece;
      EXPECT_LE(d, 0.0101) << "road " << k << " point " << i;  // the writer's tolerance
      const OdrRoad& r = *on;
      const auto mid = at(r, sBest, 0);
      EXPECT_NEAR(mid[2], c.z[i], 0.015) << "road " << k << " point " << i;
      const auto left = at(r, sBest, border(r, sBest, 1));
      const auto right = at(r, sBest, border(r, sBest, -1));
      EXPECT_NEAR(std::hypot(left[0] - right[0], left[1] - right[1]), 2 * c.halfWidth, 0.01) << "road " << k;
      EXPECT_NEAR(left[2] - mid[2], c.tilt[i] * c.halfWidth, 0.012) << "road " << k << " point " << i;
    }
    // each road meets one junction, which takes some of it but at most 2 x its radius (7.3 m
    // here: 1.2 x (3.5 + 1.75) + 1) and the snap to the 2 m centreline points
    EXPECT_LT(onPiece, c.pts.size()) << "road " << k;
    EXPECT_GE(onPiece + 10, c.pts.size()) << "road " << k;
  }
}

// A road ending at 25 degrees on another's side: the junction's radius grows with the angle, so
// the incoming roads still end outside each other (a radius from the widths alone, 8.2 m here,
// would leave the side road's corner about 1.2 m inside the other road).
TEST(OpenDrive, AcuteJunctionClearsTheOtherRoad) {
  auto straight = [](std::uint32_t f, std::array<double, 2> a, std::array<double, 2> b) {
    RoadCentreline r;
    r.feature = f;
    r.roadClass = "primary";
    r.halfWidth = 3.0;
    const double L = std::hypot(b[0] - a[0], b[1] - a[1]);
    const int n = static_cast<int>(L / 2);
    for (int i = 0; i <= n; ++i) {
      const double u = static_cast<double>(i) / n;
      r.pts.push_back({a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])});
      r.s.push_back(u * L);
      r.z.push_back(50 + 0.01 * u * L);
      r.tilt.push_back(0.0);
    }
    return r;
  };
  const double ang = 25 * std::numbers::pi / 180;
  RoadNetworkData net;
  net.roads.push_back(straight(0, {0, 0}, {80, 0}));
  net.roads.push_back(straight(1, {40 - 50 * std::cos(ang), -1 - 50 * std::sin(ang)}, {40, -1}));
  LocalFrame frame;
  const fs::path file = test::scratchDir("opendrive_acute") / "acute.xodr";
  OpenDriveOptions o;
  o.name = "acute";
  const OpenDriveReport rep = writeOpenDrive(net, frame, file, o);
  EXPECT_EQ(rep.junctions, 1u);
  EXPECT_EQ(rep.connectingRoads, 3u);
  const Xml doc = XmlReader(test::readFile(file)).document();
  for (const auto& e : schemaOrderErrors(doc)) ADD_FAILURE() << e;
  expectJoined(checkJunctions(doc, roadsOf(doc)), "acute T");
}

// An independent reader: SUMO's netconvert (Debian package sumo; skipped when it is not
// installed) reads the made-up network and the synthetic region, and builds every junction with
// all its movements.
TEST(OpenDrive, SumoReadsTheJunctions) {
  if (std::system("command -v netconvert >/dev/null 2>&1") != 0) GTEST_SKIP() << "netconvert (Debian package sumo) is not installed";
  LocalFrame frame;
  frame.crs = Crs::fromUser("EPSG:3946");
  frame.origin = {1840000, 5170000, 0};
  const fs::path file = test::scratchDir("opendrive_sumo") / "net.xodr";
  OpenDriveOptions o;
  o.name = "net";
  (void)writeOpenDrive(madeUpNetwork(), frame, file, o);
  std::string error;
  const Xml net = sumoNetwork(file, error);
  ASSERT_TRUE(error.empty()) << error;
  expectSumoJunctions(XmlReader(test::readFile(file)).document(), net, "made-up network");

  const Built& b = synthetic();
  ASSERT_TRUE(b.error.empty()) << b.error;
  const Xml region = sumoNetwork(b.out / "roads.xodr", error);
  ASSERT_TRUE(error.empty()) << error;
  expectSumoJunctions(b.doc, region, "synthetic region");
}

// The shipped example is a valid description (its data is made by `theatergen synth`).
TEST(OpenDrive, ExampleChecks) {
  App app;
  Diagnostics diags;
  (void)app.check(test::sourceDir() / "examples" / "opendrive.json", {}, diags, false);
  EXPECT_FALSE(diags.hasErrors()) << diags.format();
}

// SOURCE_DATE_EPOCH fixes the header date, so two writes of the same network are byte-identical.
TEST(OpenDrive, SourceDateEpochMakesRewritesByteIdentical) {
  LocalFrame frame;
  frame.crs = Crs::fromUser("EPSG:3946");
  frame.origin = {1840000, 5170000, 0};
  const fs::path dir = test::scratchDir("opendrive_epoch");
  OpenDriveOptions o;
  o.name = "net";
  ::setenv("SOURCE_DATE_EPOCH", "1700000000", 1);
  (void)writeOpenDrive(madeUpNetwork(), frame, dir / "a.xodr", o);
  (void)writeOpenDrive(madeUpNetwork(), frame, dir / "b.xodr", o);
  ::unsetenv("SOURCE_DATE_EPOCH");
  const std::string a = test::readFile(dir / "a.xodr");
  EXPECT_NE(a.find("date=\"2023-11-14T22:13:20Z\""), std::string::npos);
  EXPECT_EQ(a, test::readFile(dir / "b.xodr"));
}
