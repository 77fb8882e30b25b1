// addRoadsToMesh: road meshes from centrelines on a terrain (thesis 5.2 road generation, with the
// fixes its chapter 6.3 and 7 ask for).
//
// Per road (a line feature of a kept class):
//   - to the terrain's LocalFrame (reprojected when the CRS differs), the parts off the terrain
//     dropped;
//   - resampled at equal spacing (controlSpacing: thesis 6.3 "resampling the road data ... at
//     equal distances" as the fix for jagged splines), then a centripetal Catmull-Rom spline
//     through those points (5.2; centripetal: no cusps or overshoot at sharp turns), resampled
//     again every `spacing` metres;
//   - heights: the terrain along the centreline smoothed with a moving average of profileWindow
//     metres, applied twice (a triangle kernel: no bumps copied from the raster, 6.3); cross slope:
//     the terrain's, smoothed likewise and clamped to maxCrossSlope; where a minor road meets a
//     major one (class rank, then width) its profile blends into the major road's surface over
//     junctionBlend metres, so the junction is one surface;
//   - geometry: the road corridors (buffers of half the width, flat caps, round joins) are
//     unioned with GEOS, so junctions are one area: no overlapping or z-fighting triangles (the
//     thesis's junction weakness, fig. 6.13); the union's edges are split every `spacing` metres
//     and it is triangulated (constrained Delaunay, GEOS) tile by tile; each vertex takes the
//     height of the road covering it (highest priority); a vertical skirt below the outline
//     closes any gap with the terrain; one feature id per road and a PropertyTable (class,
//     width, width source, length and the source attributes) for EXT_structural_metadata.
#include "ops/roads.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>

#include "core/strings.hpp"
#include "ops/feature_util.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "terrain/sampler.hpp"

namespace tg {

using namespace opsupport;

const std::vector<std::string> kDefaultRoadClasses = {"motorway",     "trunk",       "primary", "secondary", "tertiary",
                                                      "unclassified", "residential", "living_street", "service", "track",
                                                      "road"};

const std::map<std::string, double>& defaultRoadWidths() {
  static const std::map<std::string, double> w = {
      {"motorway", 11.0},   {"trunk", 9.0},         {"primary", 7.0},      {"secondary", 6.5},  {"tertiary", 6.0},
      {"unclassified", 5.0}, {"residential", 5.0},  {"living_street", 4.5}, {"service", 3.5},    {"track", 3.0},
      {"road", 5.0},        {"pedestrian", 4.0},    {"footway", 2.0},       {"path", 2.0},       {"cycleway", 2.0},
      {"bridleway", 2.0},   {"steps", 2.0}};
  return w;
}

namespace {

constexpr double kMinArea = 0.05;  // m²
constexpr double kTile = 250.0;    // metres: the road area is triangulated per tile

int classRank(const std::string& c) {
  static const std::map<std::string, int> rank = {{"motorway", 10}, {"trunk", 9},        {"primary", 8},       {"secondary", 7},
                                                  {"tertiary", 6},  {"unclassified", 5}, {"residential", 5},   {"road", 5},
                                                  {"living_street", 4}, {"service", 3},  {"pedestrian", 3},    {"track", 2}};
  const auto it = rank.find(c);
  return it == rank.end() ? 1 : it->second;
}

std::string baseClass(std::string c) {
  c = toLower(c);
  if (c.size() > 5 && c.ends_with("_link")) c.resize(c.size() - 5);
  return c;
}

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

using Line = std::vector<geom::Pt>;

double length(const Line& l) {
  double s = 0;
  for (std::size_t i = 1; i < l.size(); ++i) s += std::hypot(l[i][0] - l[i - 1][0], l[i][1] - l[i - 1][1]);
  return s;
}


// Centripetal Catmull-Rom spline through `c` (Barry-Goldman evaluation), `perSegment` samples per
// span; ends extended by reflection.
Line catmullRom(const Line& c, int perSegment) {
  if (c.size() < 3) return c;
  Line out;
  auto knot = [](const geom::Pt& a, const geom::Pt& b) { return std::sqrt(std::max(1e-9, std::hypot(b[0] - a[0], b[1] - a[1]))); };
  for (std::size_t i = 0; i + 1 < c.size(); ++i) {
    const geom::Pt p1 = c[i], p2 = c[i + 1];
    const geom::Pt p0 = i > 0 ? c[i - 1] : geom::Pt{2 * p1[0] - p2[0], 2 * p1[1] - p2[1]};
    const geom::Pt p3 = i + 2 < c.size() ? c[i + 2] : geom::Pt{2 * p2[0] - p1[0], 2 * p2[1] - p1[1]};
    const double t0 = 0, t1 = t0 + knot(p0, p1), t2 = t1 + knot(p1, p2), t3 = t2 + knot(p2, p3);
    for (int k = 0; k < perSegment; ++k) {
      const double t = t1 + (t2 - t1) * k / perSegment;
      geom::Pt a1, a2, a3, b1, b2, r;
      for (int d = 0; d < 2; ++d) {
        a1[d] = (t1 - t) / (t1 - t0) * p0[d] + (t - t0) / (t1 - t0) * p1[d];
        a2[d] = (t2 - t) / (t2 - t1) * p1[d] + (t - t1) / (t2 - t1) * p2[d];
        a3[d] = (t3 - t) / (t3 - t2) * p2[d] + (t - t2) / (t3 - t2) * p3[d];
        b1[d] = (t2 - t) / (t2 - t0) * a1[d] + (t - t0) / (t2 - t0) * a2[d];
        b2[d] = (t3 - t) / (t3 - t1) * a2[d] + (t - t1) / (t3 - t1) * a3[d];
        r[d] = (t2 - t) / (t2 - t1) * b1[d] + (t - t1) / (t2 - t1) * b2[d];
      }
      out.push_back(r);
    }
  }
  out.push_back(c.back());
  return out;
}

// Moving average of half-width k samples, applied twice (triangle kernel); ends use what exists.
std::vector<double> smooth(const std::vector<double>& v, std::size_t k) {
  if (k == 0 || v.size() < 3) return v;
  std::vector<double> a = v, b(v.size());
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<double> prefix(a.size() + 1, 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) prefix[i + 1] = prefix[i] + a[i];
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::size_t lo = i >= k ? i - k : 0, hi = std::min(a.size() - 1, i + k);
      b[i] = (prefix[hi + 1] - prefix[lo]) / static_cast<double>(hi - lo + 1);
    }
    std::swap(a, b);
  }
  return a;
}

}  // namespace

double distanceToLine(const std::vector<geom::Pt>& l, double x, double y) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    const double de = l[i + 1][0] - l[i][0], dn = l[i + 1][1] - l[i][1], L2 = de * de + dn * dn;
    const double t = L2 > 0 ? std::clamp(((x - l[i][0]) * de + (y - l[i][1]) * dn) / L2, 0.0, 1.0) : 0.0;
    best = std::min(best, std::hypot(x - l[i][0] - t * de, y - l[i][1] - t * dn));
  }
  return best;
}

std::vector<geom::Pt> resampleLine(const std::vector<geom::Pt>& l, double step) {
  using Line = std::vector<geom::Pt>;
  const double L = length(l);
  if (l.size() < 2 || !(L > 0) || !(step > 0)) return l;
  const auto n = static_cast<std::size_t>(std::max(1.0, std::round(L / step)));
  Line out;
  out.reserve(n + 1);
  out.push_back(l.front());
  std::size_t k = 0;
  double s0 = 0;  // arc length at l[k]
  for (std::size_t i = 1; i < n; ++i) {
    const double target = L * static_cast<double>(i) / static_cast<double>(n);
    double seg = std::hypot(l[k + 1][0] - l[k][0], l[k + 1][1] - l[k][1]);
    while (k + 2 < l.size() && s0 + seg < target) {
      s0 += seg;
      ++k;
      seg = std::hypot(l[k + 1][0] - l[k][0], l[k + 1][1] - l[k][1]);
    }
    const double t = seg > 0 ? std::clamp((target - s0) / seg, 0.0, 1.0) : 0.0;
    out.push_back({l[k][0] + t * (l[k + 1][0] - l[k][0]), l[k][1] + t * (l[k + 1][1] - l[k][1])});
  }
  out.push_back(l.back());
  return out;
}

// A bucket grid of centreline segments (road, first point).
struct RoadNetwork::Index {
  double e0 = 0, n0 = 0, cell = 16.0;
  long cols = 1, rows = 1;
  std::vector<std::vector<std::array<std::uint32_t, 2>>> buckets;
  double maxHalfWidth = 0;
  [[nodiscard]] long col(double e) const { return std::clamp(static_cast<long>(std::floor((e - e0) / cell)), 0L, cols - 1); }
  [[nodiscard]] long row(double n) const { return std::clamp(static_cast<long>(std::floor((n - n0) / cell)), 0L, rows - 1); }
};

namespace {

std::shared_ptr<const RoadNetwork::Index> buildIndex(const std::vector<RoadGeometry>& roads) {
  auto ix = std::make_shared<RoadNetwork::Index>();
  double emin = 1e300, nmin = 1e300, emax = -1e300, nmax = -1e300;
  for (const auto& r : roads) {
    ix->maxHalfWidth = std::max(ix->maxHalfWidth, r.halfWidth);
    for (const auto& p : r.pts) {
      emin = std::min(emin, p[0]); emax = std::max(emax, p[0]);
      nmin = std::min(nmin, p[1]); nmax = std::max(nmax, p[1]);
    }
  }
  if (emin > emax) return ix;
  ix->e0 = emin;
  ix->n0 = nmin;
  ix->cols = static_cast<long>((emax - emin) / ix->cell) + 1;
  ix->rows = static_cast<long>((nmax - nmin) / ix->cell) + 1;
  ix->buckets.resize(static_cast<std::size_t>(ix->cols * ix->rows));
  for (std::uint32_t ri = 0; ri < roads.size(); ++ri) {
    const auto& pts = roads[ri].pts;
    for (std::uint32_t i = 0; i + 1 < pts.size(); ++i) {
      const long c0 = ix->col(std::min(pts[i][0], pts[i + 1][0])), c1 = ix->col(std::max(pts[i][0], pts[i + 1][0]));
      const long r0 = ix->row(std::min(pts[i][1], pts[i + 1][1])), r1 = ix->row(std::max(pts[i][1], pts[i + 1][1]));
      for (long r = r0; r <= r1; ++r)
        for (long c = c0; c <= c1; ++c) ix->buckets[static_cast<std::size_t>(r * ix->cols + c)].push_back({ri, i});
    }
  }
  return ix;
}

RoadProjection projectOnSegment(const RoadGeometry& r, std::size_t i, double e, double n) {
  const geom::Pt& a = r.pts[i];
  const geom::Pt& b = r.pts[i + 1];
  const double de = b[0] - a[0], dn = b[1] - a[1], L2 = de * de + dn * dn;
  const double t = L2 > 0 ? std::clamp(((e - a[0]) * de + (n - a[1]) * dn) / L2, 0.0, 1.0) : 0.0;
  const double fe = a[0] + t * de, fn = a[1] + t * dn;
  RoadProjection p;
  p.dist = std::sqrt((e - fe) * (e - fe) + (n - fn) * (n - fn));  // not hypot: this is the hot loop of conformRaster
  const double L = std::sqrt(L2);
  p.offset = L > 0 ? (de * (n - a[1]) - dn * (e - a[0])) / L : 0.0;
  p.s = r.s[i] + t * (r.s[i + 1] - r.s[i]);
  const double z = r.z[i] + t * (r.z[i + 1] - r.z[i]);
  const double tilt = r.tilt[i] + t * (r.tilt[i + 1] - r.tilt[i]);
  p.surface = z + tilt * std::clamp(p.offset, -r.halfWidth, r.halfWidth);
  return p;
}

}  // namespace

RoadProjection RoadNetwork::project(int r, double e, double n) const {
  RoadProjection best;
  const RoadGeometry& g = roads[static_cast<std::size_t>(r)];
  best.dist = 1e300;
  for (std::size_t i = 0; i + 1 < g.pts.size(); ++i) {
    RoadProjection p = projectOnSegment(g, i, e, n);
    if (p.dist < best.dist) {
      best = p;
      best.road = r;
    }
  }
  return best;
}

RoadProjection RoadNetwork::locate(double e, double n, double radius, double tolerance) const {
  RoadProjection cover, nearest;
  cover.road = nearest.road = -1;
  nearest.dist = 1e300;
  if (!index || index->buckets.empty()) return nearest;
  const Index& ix = *index;
  const long c0 = ix.col(e - radius), c1 = ix.col(e + radius), r0 = ix.row(n - radius), r1 = ix.row(n + radius);
  // Per road the nearest segment: the offset of a point near a bend is only meaningful there.
  thread_local std::vector<RoadProjection> perRoad;
  perRoad.clear();
  const double r2 = radius * radius;
  for (long r = r0; r <= r1; ++r)
    for (long c = c0; c <= c1; ++c)
      for (const auto& [ri, i] : ix.buckets[static_cast<std::size_t>(r * ix.cols + c)]) {
        const auto& g = roads[ri];
        // Cheap reject: both ends and the segment's reach farther than the radius.
        const double de = g.pts[i + 1][0] - g.pts[i][0], dn = g.pts[i + 1][1] - g.pts[i][1];
        const double me = (g.pts[i][0] + g.pts[i + 1][0]) / 2 - e, mn = (g.pts[i][1] + g.pts[i + 1][1]) / 2 - n;
        const double half2 = (de * de + dn * dn) / 4;
        if (me * me + mn * mn > r2 + half2 + 2 * radius * std::sqrt(half2)) continue;
        RoadProjection p = projectOnSegment(g, i, e, n);
        p.road = static_cast<int>(ri);
        auto it = std::find_if(perRoad.begin(), perRoad.end(), [&](const RoadProjection& q) { return q.road == p.road; });
        if (it == perRoad.end()) perRoad.push_back(p);
        else if (p.dist < it->dist) *it = p;
      }
  for (const RoadProjection& p : perRoad) {
    const auto ri = static_cast<std::size_t>(p.road);
    if (p.dist > radius) continue;
    if (p.dist < nearest.dist) nearest = p;
    if (p.dist <= roads[ri].halfWidth + tolerance) {
      if (cover.road < 0 || roads[ri].priority > roads[static_cast<std::size_t>(cover.road)].priority ||
          (roads[ri].priority == roads[static_cast<std::size_t>(cover.road)].priority && p.dist < cover.dist))
        cover = p;
    }
  }
  return cover.road >= 0 ? cover : nearest;
}

RoadOptions roadOptionsFromArgs(const Args& args) {
  RoadOptions o;
  if (args.has("class_attribute")) o.classAttribute = args.string("class_attribute");
  if (args.has("classes")) {
    std::string cur;
    for (char ch : args.string("classes") + ",") {
      if (ch == ',') {
        if (!cur.empty()) o.classes.push_back(toLower(cur));
        cur.clear();
      } else if (ch != ' ') {
        cur.push_back(ch);
      }
    }
  }
  if (args.has("width_attribute")) o.widthAttribute = args.string("width_attribute");
  if (args.has("lanes_attribute")) o.lanesAttribute = args.string("lanes_attribute");
  if (args.has("lane_width")) o.laneWidth = args.number("lane_width");
  if (args.has("default_width")) o.defaultWidth = args.number("default_width");
  if (args.has("widths") && args.json().at("widths").is_object())
    for (const auto& [k, v] : args.json().at("widths").items())
      if (v.is_number()) o.widths[toLower(k)] = v.get<double>();
  if (args.has("spacing")) o.spacing = args.number("spacing");
  if (args.has("control_spacing")) o.controlSpacing = args.number("control_spacing");
  if (args.has("profile_window")) o.profileWindow = args.number("profile_window");
  if (args.has("max_cross_slope")) o.maxCrossSlope = args.number("max_cross_slope");
  if (args.has("skirt")) o.skirt = args.number("skirt");
  if (args.has("junction_blend")) o.junctionBlend = args.number("junction_blend");
  return o;
}

RoadBuild buildRoads(const Model& terrain, const FeatureSet& roads, const RoadOptions& options, Diagnostics& diags,
                     const std::string& pointer, const std::string& id) {
  const std::string argPtr = pointer + "/args";
  const LocalFrame& frame = terrain.frame;
  std::vector<const Mesh*> ground;
  for (const auto& m : terrain.meshes)
    if (m.role == MeshRole::Terrain && m.triangleCount() > 0) ground.push_back(&m);
  if (ground.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "the input model has no terrain mesh to put the roads on",
                           "give addRoadsToMesh a terrain, e.g. the result of HeightMapToMesh"});
  if (!(options.spacing > 0))
    throw Error(Diagnostic{Severity::Error, {}, argPtr + "/spacing", id, "spacing must be > 0 metres", "e.g. 2"});

  // Fields.
  int classField = -1, widthField = -1, lanesField = -1;
  auto explicitField = [&](const std::string& name, const char* arg) {
    const int f = roads.fieldIndex(name);
    if (f < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr + "/" + arg, id, "the road features have no field '" + name + "'",
                             didYouMean(name, fieldNames(roads))});
    return f;
  };
  classField = options.classAttribute.empty() ? findField(roads, {"highway", "class", "fclass", "type", "road_class"})
                                              : explicitField(options.classAttribute, "class_attribute");
  widthField = options.widthAttribute.empty() ? findField(roads, {"width", "breedte", "largeur"}) : explicitField(options.widthAttribute, "width_attribute");
  lanesField = options.lanesAttribute.empty() ? findField(roads, {"lanes"}) : explicitField(options.lanesAttribute, "lanes_attribute");
  const int tagsField = findField(roads, {"other_tags"});
  const bool allClasses = options.classes.size() == 1 && options.classes[0] == "*";
  const std::vector<std::string>& keep = options.classes.empty() ? kDefaultRoadClasses : options.classes;
  if (classField < 0 && !allClasses && !options.classes.empty())
    throw Error(Diagnostic{Severity::Error, {}, argPtr + "/classes", id,
                           "classes are given but the road features have no class field (highway, class, fclass, type)",
                           "set class_attribute to the field holding the road class, or \"classes\": \"*\""});

  std::optional<Transformer> toFrame;
  if (!roads.crs.empty() && !frame.crs.empty() && !roads.crs.equivalentTo(frame.crs)) toFrame.emplace(roads.crs, frame.crs);

  WarningSink warn(diags, pointer, id);
  auto table = std::make_shared<PropertyTable>();
  table->name = "road";
  table->fields = roads.fields;
  auto computedName = [&](const std::string& n) { return roads.fieldIndex(n) >= 0 ? "tg_" + n : n; };
  table->fields.push_back({Field::Type::Integer, computedName("fid")});
  table->fields.push_back({Field::Type::String, computedName("road_class")});
  table->fields.push_back({Field::Type::Real, computedName("width_m")});
  table->fields.push_back({Field::Type::String, computedName("width_source")});
  table->fields.push_back({Field::Type::Real, computedName("length_m")});

  // Pass 1: lines in the frame, class, width.
  struct Prepared {
    std::uint32_t row;
    double halfWidth;
    int priority;
    std::vector<Line> lines;
  };
  std::vector<Prepared> prepared;
  std::size_t notLines = 0, otherClass = 0;
  double emin = 1e300, nmin = 1e300, emax = -1e300, nmax = -1e300;
  for (const Feature& f : roads.features) {
    const std::string label = featureLabel(roads, f);
    if (f.geometry.type != Geometry::Type::Line || f.geometry.lines.empty()) {
      ++notLines;
      warn.add("not a line (skipped)", label + " is not a line: skipped", "addRoadsToMesh takes road centrelines (lines)");
      continue;
    }
    std::string cls;
    if (classField >= 0)
      if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(classField)])) cls = baseClass(*s);
    if (!allClasses && classField >= 0 && std::find(keep.begin(), keep.end(), cls) == keep.end()) {
      ++otherClass;
      continue;
    }
    std::optional<std::string> tags;
    if (tagsField >= 0)
      if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(tagsField)])) tags = *s;
    std::optional<double> width;
    std::string source;
    auto attr = [&](int field, const char* tag) -> std::optional<double> {
      if (field >= 0) {
        const auto& v = f.attributes[static_cast<std::size_t>(field)];
        if (!std::holds_alternative<std::monostate>(v)) return numberOf(v);
      }
      if (tags)
        if (auto t = hstoreValue(*tags, tag)) return numberOf(AttributeValue(*t));
      return std::nullopt;
    };
    if (auto w = attr(widthField, "width"); w && *w >= 1.0 && *w <= 60.0) {
      width = *w;
      source = "attribute";
    } else if (auto l = attr(lanesField, "lanes"); l && *l >= 1 && *l <= 12) {
      width = std::round(*l) * options.laneWidth;
      source = "lanes";
    } else if (auto it = options.widths.find(cls); it != options.widths.end()) {
      width = it->second;
      source = "class";
    } else if (auto it2 = defaultRoadWidths().find(cls); it2 != defaultRoadWidths().end()) {
      width = it2->second;
      source = "class";
    } else {
      width = options.defaultWidth;
      source = "default";
    }
    Prepared p;
    p.halfWidth = *width / 2;
    p.priority = classRank(cls) * 1000 + static_cast<int>(std::lround(*width * 10));
    double len = 0;
    for (const auto& line : f.geometry.lines) {
      std::vector<double> xs, ys;
      for (const Point3& q : line) {
        xs.push_back(q.x);
        ys.push_back(q.y);
      }
      if (toFrame) toFrame->transform(xs.data(), ys.data(), nullptr, xs.size());
      Line l;
      for (std::size_t i = 0; i < xs.size(); ++i) {
        if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) continue;
        const auto q = frame.toLocal(xs[i], ys[i], 0.0);
        if (!l.empty() && std::hypot(q[0] - l.back()[0], q[1] - l.back()[1]) < 1e-3) continue;
        l.push_back({q[0], q[1]});
        emin = std::min(emin, q[0]); emax = std::max(emax, q[0]);
        nmin = std::min(nmin, q[1]); nmax = std::max(nmax, q[1]);
      }
      if (l.size() < 2) continue;
      len += length(l);
      p.lines.push_back(std::move(l));
    }
    if (p.lines.empty()) {
      warn.add("degenerate line (skipped)", label + " has fewer than 2 distinct points: skipped", "fix the geometry in the source");
      continue;
    }
    p.row = static_cast<std::uint32_t>(table->rows.size());
    std::vector<AttributeValue> values = f.attributes;
    values.resize(roads.fields.size());
    values.emplace_back(std::int64_t{f.fid});
    values.emplace_back(cls);
    values.emplace_back(*width);
    values.emplace_back(source);
    values.emplace_back(len);
    table->rows.push_back(std::move(values));
    prepared.push_back(std::move(p));
  }
  warn.flush();
  if (prepared.empty()) {
    std::string why = std::to_string(roads.features.size()) + " features: ";
    why += std::to_string(notLines) + " not lines, " + std::to_string(otherClass) + " of other classes";
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "no road to build (" + why + ")",
                           notLines == roads.features.size() ? "give road centrelines (lines)"
                                                             : "check \"classes\" (default: " + join(kDefaultRoadClasses, ",") + ") and class_attribute"});
  }

  std::optional<std::array<double, 4>> area = std::array<double, 4>{emin - 50, nmin - 50, emax + 50, nmax + 50};
  const TerrainSampler sampler(ground, area);

  // Pass 2: smoothed centrelines with profiles, per part over the terrain.
  RoadBuild out;
  std::vector<RoadGeometry>& geo = out.network.roads;
  const auto k = static_cast<std::size_t>(std::lround(options.profileWindow / 2 / options.spacing));
  std::size_t offTerrain = 0;
  for (const Prepared& p : prepared)
    for (const Line& line : p.lines) {
      Line ctrl = options.controlSpacing > 0 ? resampleLine(line, options.controlSpacing) : line;
      const int per = std::max(2, static_cast<int>(std::ceil(std::max(options.controlSpacing, 1.0) / options.spacing)) * 2);
      const Line fine = resampleLine(catmullRom(ctrl, per), options.spacing);
      // Split at points off the terrain.
      Line run;
      std::vector<double> zs;
      auto flush = [&]() {
        if (run.size() >= 2) {
          RoadGeometry g;
          g.row = p.row;
          g.halfWidth = p.halfWidth;
          g.priority = p.priority;
          g.pts = run;
          g.s.resize(run.size());
          g.s[0] = 0;
          for (std::size_t i = 1; i < run.size(); ++i) g.s[i] = g.s[i - 1] + std::hypot(run[i][0] - run[i - 1][0], run[i][1] - run[i - 1][1]);
          g.z = smooth(zs, k);
          std::vector<double> tilt(run.size(), 0.0);
          for (std::size_t i = 0; i < run.size(); ++i) {
            const geom::Pt& a = run[i > 0 ? i - 1 : i];
            const geom::Pt& b = run[i + 1 < run.size() ? i + 1 : i];
            const double de = b[0] - a[0], dn = b[1] - a[1], L = std::hypot(de, dn);
            if (!(L > 0)) continue;
            const double le = -dn / L, ln = de / L;  // unit vector to the left
            const double zl = sampler.heightAt(run[i][0] + le * p.halfWidth, run[i][1] + ln * p.halfWidth);
            const double zr = sampler.heightAt(run[i][0] - le * p.halfWidth, run[i][1] - ln * p.halfWidth);
            if (std::isfinite(zl) && std::isfinite(zr)) tilt[i] = (zl - zr) / (2 * p.halfWidth);
          }
          g.tilt = smooth(tilt, k);
          for (double& t : g.tilt) t = std::clamp(t, -options.maxCrossSlope, options.maxCrossSlope);
          geo.push_back(std::move(g));
        } else if (!run.empty()) {
          ++offTerrain;
        }
        run.clear();
        zs.clear();
      };
      for (const auto& q : fine) {
        const double z = sampler.heightAt(q[0], q[1]);
        if (!std::isfinite(z)) {
          ++offTerrain;
          flush();
          continue;
        }
        run.push_back(q);
        zs.push_back(z);
      }
      flush();
    }
  if (offTerrain > 0)
    diags.warning(pointer, id,
                  "about " + std::to_string(static_cast<long>(std::lround(static_cast<double>(offTerrain) * options.spacing))) +
                      " m of road centreline are off the terrain and left out",
                  "acquire the elevation over the roads' bbox (or clip the roads to it)");
  if (geo.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "no road is over the terrain", "acquire the elevation over the roads"});

  // Junctions: from the highest priority down, minor profiles blend into the major surfaces.
  std::vector<std::size_t> order(geo.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return geo[a].priority > geo[b].priority; });
  {
    RoadNetwork done;
    std::vector<std::array<double, 4>> boxes;  // of the finished roads
    auto bboxOf = [](const RoadGeometry& g) {
      std::array<double, 4> b{1e300, 1e300, -1e300, -1e300};
      for (const auto& q : g.pts) {
        b[0] = std::min(b[0], q[0]); b[1] = std::min(b[1], q[1]);
        b[2] = std::max(b[2], q[0]); b[3] = std::max(b[3], q[1]);
      }
      return b;
    };
    for (std::size_t oi = 0; oi < order.size(); ++oi) {
      RoadGeometry& g = geo[order[oi]];
      const auto gb = bboxOf(g);
      std::vector<std::size_t> near;
      for (std::size_t j = 0; j < done.roads.size(); ++j) {
        const double r = done.roads[j].halfWidth + g.halfWidth + options.junctionBlend;
        if (gb[0] <= boxes[j][2] + r && gb[2] >= boxes[j][0] - r && gb[1] <= boxes[j][3] + r && gb[3] >= boxes[j][1] - r) near.push_back(j);
      }
      if (!near.empty()) {
        for (std::size_t i = 0; i < g.pts.size(); ++i) {
          double bestW = 0, target = g.z[i];
          for (std::size_t j : near) {
            const RoadGeometry& h = done.roads[j];
            const double r = h.halfWidth + g.halfWidth + options.junctionBlend;
            if (g.pts[i][0] < boxes[j][0] - r || g.pts[i][0] > boxes[j][2] + r || g.pts[i][1] < boxes[j][1] - r || g.pts[i][1] > boxes[j][3] + r) continue;
            const RoadProjection pr = done.project(static_cast<int>(j), g.pts[i][0], g.pts[i][1]);
            const double touch = h.halfWidth + g.halfWidth;
            const double w = pr.dist <= touch ? 1.0 : 1.0 - smoothstep((pr.dist - touch) / std::max(options.junctionBlend, 1e-6));
            if (w > bestW) {
              bestW = w;
              target = pr.surface;
            }
          }
          if (bestW > 0) {
            g.z[i] += (target - g.z[i]) * bestW;
            g.tilt[i] *= 1.0 - bestW;
          }
        }
      }
      done.roads.push_back(g);
      boxes.push_back(gb);
    }
  }
  out.network.index = buildIndex(geo);
  out.network.maxHalfWidth = out.network.index->maxHalfWidth;

  // Area: the union of the corridors, densified, triangulated per tile.
  std::vector<geom::Ring2> lines;
  std::vector<double> hws;
  for (const auto& g : geo) {
    lines.push_back(g.pts);
    hws.push_back(g.halfWidth);
  }
  out.network.area = geom::bufferedLinesUnion(lines, hws, options.spacing, kMinArea);

  Mesh& surf = out.surface;
  surf.name = id;
  surf.role = MeshRole::Roads;
  std::map<std::pair<double, double>, std::uint32_t> vidx;
  std::vector<std::uint32_t> fids;
  const double radius = out.network.index->maxHalfWidth + options.spacing + 1.0;
  auto vertexAt = [&](const geom::Pt& q) {
    auto [it, fresh] = vidx.try_emplace({q[0], q[1]}, 0);
    if (fresh) {
      const RoadProjection pr = out.network.locate(q[0], q[1], radius);
      const double z = pr.road >= 0 ? pr.surface : sampler.heightAt(q[0], q[1]);
      it->second = static_cast<std::uint32_t>(surf.vertexCount());
      surf.positions.insert(surf.positions.end(), {static_cast<float>(q[0]), static_cast<float>(q[1]), static_cast<float>(std::isfinite(z) ? z : 0.0)});
      fids.push_back(pr.road >= 0 ? geo[static_cast<std::size_t>(pr.road)].row : 0);
    }
    return it->second;
  };
  for (const geom::Poly2& poly : out.network.area) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& q : poly.rings[0]) {
      x0 = std::min(x0, q[0]); x1 = std::max(x1, q[0]);
      y0 = std::min(y0, q[1]); y1 = std::max(y1, q[1]);
    }
    const bool small = x1 - x0 <= kTile && y1 - y0 <= kTile;
    std::vector<geom::Poly2> pieces;
    if (small) {
      pieces.push_back(poly);
    } else {
      for (double ty = std::floor(y0 / kTile) * kTile; ty < y1; ty += kTile)
        for (double tx = std::floor(x0 / kTile) * kTile; tx < x1; tx += kTile)
          for (auto& piece : geom::clipToRect(poly, tx, ty, tx + kTile, ty + kTile, 1e-6)) pieces.push_back(std::move(piece));
    }
    for (const auto& piece : pieces)
      for (const auto& t : geom::triangulate(piece)) {
        const std::uint32_t a = vertexAt(t[0]), b = vertexAt(t[1]), c = vertexAt(t[2]);
        surf.indices.insert(surf.indices.end(), {a, b, c});
      }
  }
  surf.featureIds = fids;
  computeNormals(surf);

  // Output mesh: surface + skirt (one quad per outline edge of the union, own vertices).
  Mesh mesh = surf;
  if (options.skirt > 0) {
    for (const geom::Poly2& poly : out.network.area)
      for (const auto& ring : poly.rings)
        for (std::size_t i = 0; i < ring.size(); ++i) {
          const geom::Pt& a = ring[i];
          const geom::Pt& b = ring[(i + 1) % ring.size()];
          const double de = b[0] - a[0], dn = b[1] - a[1], len = std::hypot(de, dn);
          if (!(len > 0)) continue;
          const auto ia = vidx.find({a[0], a[1]}), ib = vidx.find({b[0], b[1]});
          // Outline edges cut at tile borders have their own vertices there; the ring's
          // corners are always vertices. Heights from the road surface as for the top.
          const std::uint32_t va = ia != vidx.end() ? ia->second : vertexAt(a);
          const std::uint32_t vb = ib != vidx.end() ? ib->second : vertexAt(b);
          const float za = surf.positions.size() > 3 * std::size_t(va) ? surf.positions[3 * std::size_t(va) + 2] : 0.f;
          const float zb = surf.positions.size() > 3 * std::size_t(vb) ? surf.positions[3 * std::size_t(vb) + 2] : 0.f;
          const auto nx = static_cast<float>(dn / len), ny = static_cast<float>(-de / len);
          const auto base = static_cast<std::uint32_t>(mesh.vertexCount());
          const auto fa = fids[va], fb = fids[vb];
          const float sk = static_cast<float>(options.skirt);
          const float P[4][3] = {{float(a[0]), float(a[1]), za - sk}, {float(b[0]), float(b[1]), zb - sk}, {float(b[0]), float(b[1]), zb}, {float(a[0]), float(a[1]), za}};
          const std::uint32_t F[4] = {fa, fb, fb, fa};
          for (int v = 0; v < 4; ++v) {
            mesh.positions.insert(mesh.positions.end(), P[v], P[v] + 3);
            mesh.normals.insert(mesh.normals.end(), {nx, ny, 0.f});
            mesh.featureIds.push_back(F[v]);
          }
          mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
        }
  }
  // vertexAt may have added vertices to `surf` after the copy (outline points not on any
  // triangle: not expected, the triangulation uses every ring vertex); keep them consistent.
  surf.featureIds = fids;
  mesh.table = table;
  out.mesh = std::move(mesh);
  return out;
}

std::shared_ptr<Model> addRoads(const Model& terrain, const FeatureSet& roads, const RoadOptions& options, Diagnostics& diags,
                                const std::string& pointer, const std::string& id) {
  RoadBuild b = buildRoads(terrain, roads, options, diags, pointer, id);
  auto model = std::make_shared<Model>(terrain);
  model->meshes.push_back(std::move(b.mesh));
  return model;
}

std::vector<OptionSpec> roadOptionSpecs() {
  return {
      option("features", OptionType::DataRef, "road centrelines (lines: OSM highway ways, Shapefile, GeoJSON, GPKG), in any CRS").req().kind("features"),
      option("class_attribute", OptionType::String, "field holding the road class; default: highway, class, fclass, type"),
      option("classes", OptionType::String,
             "comma-separated classes to keep (\"_link\" suffixes match their class), \"*\" = every line; default: motorway, trunk, primary, "
             "secondary, tertiary, unclassified, residential, living_street, service, track, road"),
      option("width_attribute", OptionType::String, "field holding the width in metres (numbers or \"7 m\"); default: width (also in OSM other_tags)"),
      option("lanes_attribute", OptionType::String, "field holding the lane count (width = lanes x lane_width); default: lanes (also in OSM other_tags)"),
      option("lane_width", OptionType::Number, "metres per lane").def(3.0).range(2.0, 5.0).unit("m"),
      option("widths", OptionType::Object,
             "metres per class, overriding the table: motorway 11, trunk 9, primary 7, secondary 6.5, tertiary 6, unclassified 5, "
             "residential 5, living_street 4.5, service 3.5, track 3, road 5, pedestrian 4, footway/path/cycleway/bridleway/steps 2"),
      option("default_width", OptionType::Number, "width of a class the table does not know").def(4.0).range(1.0, 60.0).unit("m"),
      option("spacing", OptionType::Number, "the smoothed centreline is resampled, and the outline split, every this many metres").def(2.0).range(0.25, 50.0).unit("m"),
      option("control_spacing", OptionType::Number, "equal spacing of the Catmull-Rom control points (thesis 6.3); 0 = the input vertices").def(10.0).range(0.0, 200.0).unit("m"),
      option("profile_window", OptionType::Number, "length of the moving average smoothing the heights along a road (0 = raw terrain)").def(40.0).range(0.0, 1000.0).unit("m"),
      option("max_cross_slope", OptionType::Number, "the road tilts across with the terrain, at most this rise/run (0 = level across)").def(0.03).range(0.0, 0.2),
      option("skirt", OptionType::Number, "depth of the vertical curb walls below the road outline, closing gaps with the terrain (0 = none)").def(0.5).range(0.0, 10.0).unit("m"),
      option("junction_blend", OptionType::Number, "distance over which a minor road's profile blends into the major road it meets").def(20.0).range(0.0, 500.0).unit("m"),
  };
}

OperationDef addRoadsToMeshOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "addRoadsToMesh";
  s.aliases = {"AddRoadsToMesh"};
  s.description =
      "Road surfaces on a terrain from centrelines: class filter, width from attributes / lanes / a class table, centreline "
      "resampled and smoothed (Catmull-Rom), heights smoothed along the road, limited cross slope, junctions merged into one "
      "surface (GEOS union, no overlapping triangles), a skirt below the edges; class, name and width per road "
      "(glTF EXT_mesh_features + EXT_structural_metadata).";
  s.reference = "thesis 5.2, 6.3";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = roadOptionSpecs();
  def.run = [](OpContext& ctx) -> DataValue {
    const auto terrain = ctx.input<Model>(0);
    const std::string ref = ctx.args.has("features") ? ctx.args.string("features") : std::string();
    if (ref.empty()) ctx.fail("argument 'features' is required", "give the id of road centrelines");
    const DataValue v = ctx.get(ref);
    const auto* fs = std::get_if<std::shared_ptr<const FeatureSet>>(&v);
    if (!fs || !*fs)
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/features", ctx.node.id,
                             "argument 'features' of addRoadsToMesh is '" + ref + "', a " + toString(kindOf(v)) + ", not features",
                             "give 'features' the id of road centrelines"});
    return recordStep(addRoads(*terrain, **fs, roadOptionsFromArgs(ctx.args), ctx.diags, ctx.node.pointer, ctx.node.id), ctx,
                      ModelStep::Kind::Roads);
  };
  return def;
}

}  // namespace tg
