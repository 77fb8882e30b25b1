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
// buildRoads drives these as named phases: RoadsRun (checks, fields, pass 1, centrelines and
// profiles), blendJunctions, then meshRoadArea (road_surface.cpp) for the geometry.
#include "ops/roads.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>

#include "core/strings.hpp"
#include "ops/feature_util.hpp"
#include "ops/rederive.hpp"
#include "ops/road_surface.hpp"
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

// Plan extent (local metres) of the prepared roads' vertices.
struct PlanBox {
  double emin = 1e300, nmin = 1e300, emax = -1e300, nmax = -1e300;
};

// A road of pass 1: its row in the property table, half width, junction priority (class rank,
// then width) and its lines in local metres.
struct PreparedRoad {
  std::uint32_t row;
  double halfWidth;
  int priority;
  std::vector<Line> lines;
};

// A road's width (metres) and where it came from.
struct RoadWidth {
  double width;
  std::string source;
};

// One buildRoads call up to the smoothed centrelines: its inputs, the attribute fields, the
// transform to the frame, the warnings and the property table. The driver buildRoads runs the
// phases in order.
class RoadsRun {
 public:
  RoadsRun(const Model& terrain, const FeatureSet& roads, const RoadOptions& options, Diagnostics& diags,
           const std::string& pointer, const std::string& id)
      : terrain_(terrain), roads_(roads), options_(options), diags_(diags), pointer_(pointer), id_(id), argPtr_(pointer + "/args"),
        frame_(terrain.frame), warn_(diags, pointer, id),
        table_(featureTable(roads, "road",
                            {{Field::Type::String, "road_class"}, {Field::Type::Real, "width_m"},
                             {Field::Type::String, "width_source"}, {Field::Type::Real, "length_m"}})) {}

  // The terrain meshes of the input model; throws when there is none or spacing is not > 0.
  [[nodiscard]] std::vector<const Mesh*> checkInputs() const;
  // The class, width, lanes and OSM tags fields (explicit ones must exist) and the class filter.
  void findFields();
  // The roads' transform to the frame when their CRS differs.
  void frameTransform();
  // Pass 1: the kept line features in local metres with class, width and a table row each (the
  // others skipped, with a warning); `box` grows by their vertices. Throws when no road is left.
  [[nodiscard]] std::vector<PreparedRoad> prepareRoads(PlanBox& box);
  // Pass 2: the smoothed centrelines with height and cross-slope profiles, one per part of a
  // line over the terrain (a warning for the parts off it). Throws when no part is over it.
  [[nodiscard]] std::vector<RoadGeometry> centrelines(const std::vector<PreparedRoad>& prepared, const TerrainSampler& sampler) const;
  [[nodiscard]] std::shared_ptr<const PropertyTable> table() const { return table_; }
  // Name and class of each table row (data/road_network.hpp RoadCentreline).
  struct RowInfo {
    std::string name, roadClass;
  };
  [[nodiscard]] const std::vector<RowInfo>& rows() const { return rows_; }

 private:
  // Width of feature `f` of class `cls`: width attribute, else lanes x laneWidth, else the class table, else the default.
  [[nodiscard]] RoadWidth widthOf(const Feature& f, const std::string& cls) const;
  // The lines of `f` in local metres (repeated points dropped; lines under 2 points left out);
  // `box` grows by their points, `len` by their lengths.
  [[nodiscard]] std::vector<Line> linesToFrame(const Feature& f, PlanBox& box, double& len) const;
  // The runs of the resampled spline `fine` of road `p` over the terrain, as RoadGeometry added
  // to `geo`; `offTerrain` counts the points off it (and single-point runs).
  void splitOverTerrain(const PreparedRoad& p, const Line& fine, const TerrainSampler& sampler, std::size_t k,
                        std::vector<RoadGeometry>& geo, std::size_t& offTerrain) const;
  // One run over the terrain of road `p`: arc lengths, heights `zs` smoothed over k samples each
  // side, cross slope from the terrain at the edges smoothed likewise and clamped.
  [[nodiscard]] RoadGeometry profile(const PreparedRoad& p, const Line& run, const std::vector<double>& zs, std::size_t k,
                                     const TerrainSampler& sampler) const;

  const Model& terrain_;
  const FeatureSet& roads_;
  const RoadOptions& options_;
  Diagnostics& diags_;
  const std::string& pointer_;
  const std::string& id_;
  const std::string argPtr_;
  const LocalFrame& frame_;
  int classField_ = -1, widthField_ = -1, lanesField_ = -1, tagsField_ = -1, nameField_ = -1;
  bool allClasses_ = false;
  std::vector<std::string> keep_;  // classes kept (unless allClasses_)
  std::optional<Transformer> toFrame_;
  WarningSink warn_;
  std::shared_ptr<PropertyTable> table_;
  std::vector<RowInfo> rows_;
};

std::vector<const Mesh*> RoadsRun::checkInputs() const {
  std::vector<const Mesh*> ground = terrainMeshes(terrain_);
  if (ground.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer_, id_, "the input model has no terrain mesh to put the roads on",
                           "give addRoadsToMesh a terrain, e.g. the result of HeightMapToMesh"});
  if (!(options_.spacing > 0))
    throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/spacing", id_, "spacing must be > 0 metres", "e.g. 2"});
  return ground;
}

void RoadsRun::findFields() {
  auto explicitField = [&](const std::string& name, const char* arg) {
    const int f = roads_.fieldIndex(name);
    if (f < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/" + arg, id_, "the road features have no field '" + name + "'",
                             didYouMean(name, fieldNames(roads_))});
    return f;
  };
  classField_ = options_.classAttribute.empty() ? findField(roads_, {"highway", "class", "fclass", "type", "road_class"})
                                                : explicitField(options_.classAttribute, "class_attribute");
  widthField_ = options_.widthAttribute.empty() ? findField(roads_, {"width", "breedte", "largeur"}) : explicitField(options_.widthAttribute, "width_attribute");
  lanesField_ = options_.lanesAttribute.empty() ? findField(roads_, {"lanes"}) : explicitField(options_.lanesAttribute, "lanes_attribute");
  tagsField_ = findField(roads_, {"other_tags"});
  nameField_ = findField(roads_, {"name", "naam", "nom"});
  allClasses_ = options_.classes.size() == 1 && options_.classes[0] == "*";
  keep_ = options_.classes.empty() ? kDefaultRoadClasses : options_.classes;
  if (classField_ < 0 && !allClasses_ && !options_.classes.empty())
    throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/classes", id_,
                           "classes are given but the road features have no class field (highway, class, fclass, type)",
                           "set class_attribute to the field holding the road class, or \"classes\": \"*\""});
}

void RoadsRun::frameTransform() {
  if (!roads_.crs.empty() && !frame_.crs.empty() && !roads_.crs.equivalentTo(frame_.crs)) toFrame_.emplace(roads_.crs, frame_.crs);
}

RoadWidth RoadsRun::widthOf(const Feature& f, const std::string& cls) const {
  std::optional<std::string> tags;
  if (tagsField_ >= 0)
    if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(tagsField_)])) tags = *s;
  auto attr = [&](int field, const char* tag) -> std::optional<double> {
    if (field >= 0) {
      const auto& v = f.attributes[static_cast<std::size_t>(field)];
      if (!std::holds_alternative<std::monostate>(v)) return numberOf(v);
    }
    if (tags)
      if (auto t = hstoreValue(*tags, tag)) return numberOf(AttributeValue(*t));
    return std::nullopt;
  };
  if (auto w = attr(widthField_, "width"); w && *w >= 1.0 && *w <= 60.0) return {*w, "attribute"};
  if (auto l = attr(lanesField_, "lanes"); l && *l >= 1 && *l <= 12) return {std::round(*l) * options_.laneWidth, "lanes"};
  if (auto it = options_.widths.find(cls); it != options_.widths.end()) return {it->second, "class"};
  if (auto it2 = defaultRoadWidths().find(cls); it2 != defaultRoadWidths().end()) return {it2->second, "class"};
  return {options_.defaultWidth, "default"};
}

std::vector<Line> RoadsRun::linesToFrame(const Feature& f, PlanBox& box, double& len) const {
  std::vector<Line> lines;
  for (const auto& line : f.geometry.lines) {
    std::vector<double> xs, ys;
    for (const Point3& q : line) {
      xs.push_back(q.x);
      ys.push_back(q.y);
    }
    if (toFrame_) toFrame_->transform(xs.data(), ys.data(), nullptr, xs.size());
    Line l;
    for (std::size_t i = 0; i < xs.size(); ++i) {
      if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) continue;
      const auto q = frame_.toLocal(xs[i], ys[i], 0.0);
      if (!l.empty() && std::hypot(q[0] - l.back()[0], q[1] - l.back()[1]) < 1e-3) continue;
      l.push_back({q[0], q[1]});
      box.emin = std::min(box.emin, q[0]); box.emax = std::max(box.emax, q[0]);
      box.nmin = std::min(box.nmin, q[1]); box.nmax = std::max(box.nmax, q[1]);
    }
    if (l.size() < 2) continue;
    len += length(l);
    lines.push_back(std::move(l));
  }
  return lines;
}

std::vector<PreparedRoad> RoadsRun::prepareRoads(PlanBox& box) {
  std::vector<PreparedRoad> prepared;
  std::size_t notLines = 0, otherClass = 0;
  for (const Feature& f : roads_.features) {
    const std::string label = featureLabel(roads_, f);
    if (f.geometry.type != Geometry::Type::Line || f.geometry.lines.empty()) {
      ++notLines;
      warn_.add("not a line (skipped)", label + " is not a line: skipped", "addRoadsToMesh takes road centrelines (lines)");
      continue;
    }
    std::string cls;
    if (classField_ >= 0)
      if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(classField_)])) cls = baseClass(*s);
    if (!allClasses_ && classField_ >= 0 && std::find(keep_.begin(), keep_.end(), cls) == keep_.end()) {
      ++otherClass;
      continue;
    }
    const RoadWidth width = widthOf(f, cls);
    PreparedRoad p;
    p.halfWidth = width.width / 2;
    p.priority = classRank(cls) * 1000 + static_cast<int>(std::lround(width.width * 10));
    double len = 0;
    p.lines = linesToFrame(f, box, len);
    if (p.lines.empty()) {
      warn_.add("degenerate line (skipped)", label + " has fewer than 2 distinct points: skipped", "fix the geometry in the source");
      continue;
    }
    p.row = static_cast<std::uint32_t>(table_->rows.size());
    addFeatureRow(*table_, roads_, f, {cls, width.width, width.source, len});
    RowInfo info{{}, cls};
    if (nameField_ >= 0)
      if (const auto* nm = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(nameField_)])) info.name = *nm;
    rows_.push_back(std::move(info));
    prepared.push_back(std::move(p));
  }
  warn_.flush();
  if (prepared.empty()) {
    std::string why = std::to_string(roads_.features.size()) + " features: ";
    why += std::to_string(notLines) + " not lines, " + std::to_string(otherClass) + " of other classes";
    throw Error(Diagnostic{Severity::Error, {}, pointer_, id_, "no road to build (" + why + ")",
                           notLines == roads_.features.size() ? "give road centrelines (lines)"
                                                              : "check \"classes\" (default: " + join(kDefaultRoadClasses, ",") + ") and class_attribute"});
  }
  return prepared;
}

RoadGeometry RoadsRun::profile(const PreparedRoad& p, const Line& run, const std::vector<double>& zs, std::size_t k,
                               const TerrainSampler& sampler) const {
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
  for (double& t : g.tilt) t = std::clamp(t, -options_.maxCrossSlope, options_.maxCrossSlope);
  return g;
}

void RoadsRun::splitOverTerrain(const PreparedRoad& p, const Line& fine, const TerrainSampler& sampler, std::size_t k,
                                std::vector<RoadGeometry>& geo, std::size_t& offTerrain) const {
  Line run;
  std::vector<double> zs;
  auto flush = [&]() {
    if (run.size() >= 2) {
      geo.push_back(profile(p, run, zs, k, sampler));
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

std::vector<RoadGeometry> RoadsRun::centrelines(const std::vector<PreparedRoad>& prepared, const TerrainSampler& sampler) const {
  std::vector<RoadGeometry> geo;
  const auto k = static_cast<std::size_t>(std::lround(options_.profileWindow / 2 / options_.spacing));
  std::size_t offTerrain = 0;
  for (const PreparedRoad& p : prepared)
    for (const Line& line : p.lines) {
      Line ctrl = options_.controlSpacing > 0 ? resampleLine(line, options_.controlSpacing) : line;
      const int per = std::max(2, static_cast<int>(std::ceil(std::max(options_.controlSpacing, 1.0) / options_.spacing)) * 2);
      splitOverTerrain(p, resampleLine(catmullRom(ctrl, per), options_.spacing), sampler, k, geo, offTerrain);
    }
  if (offTerrain > 0)
    diags_.warning(pointer_, id_,
                   "about " + std::to_string(static_cast<long>(std::lround(static_cast<double>(offTerrain) * options_.spacing))) +
                       " m of road centreline are off the terrain and left out",
                   "acquire the elevation over the roads' bbox (or clip the roads to it)");
  if (geo.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer_, id_, "no road is over the terrain", "acquire the elevation over the roads"});
  return geo;
}

// Junctions: from the highest priority down, minor profiles (z, tilt) blend into the surfaces of
// the major roads already done within junctionBlend metres of their edges.
void blendJunctions(std::vector<RoadGeometry>& geo, double junctionBlend) {
  std::vector<std::size_t> order(geo.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return geo[a].priority > geo[b].priority; });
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
      const double r = done.roads[j].halfWidth + g.halfWidth + junctionBlend;
      if (gb[0] <= boxes[j][2] + r && gb[2] >= boxes[j][0] - r && gb[1] <= boxes[j][3] + r && gb[3] >= boxes[j][1] - r) near.push_back(j);
    }
    if (!near.empty()) {
      for (std::size_t i = 0; i < g.pts.size(); ++i) {
        double bestW = 0, target = g.z[i];
        for (std::size_t j : near) {
          const RoadGeometry& h = done.roads[j];
          const double r = h.halfWidth + g.halfWidth + junctionBlend;
          if (g.pts[i][0] < boxes[j][0] - r || g.pts[i][0] > boxes[j][2] + r || g.pts[i][1] < boxes[j][1] - r || g.pts[i][1] > boxes[j][3] + r) continue;
          const RoadProjection pr = done.project(static_cast<int>(j), g.pts[i][0], g.pts[i][1]);
          const double touch = h.halfWidth + g.halfWidth;
          const double w = pr.dist <= touch ? 1.0 : 1.0 - smoothstep((pr.dist - touch) / std::max(junctionBlend, 1e-6));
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
  RoadsRun run(terrain, roads, options, diags, pointer, id);
  const std::vector<const Mesh*> ground = run.checkInputs();
  run.findFields();
  run.frameTransform();

  // Pass 1: lines in the frame, class, width.
  PlanBox box;
  const std::vector<PreparedRoad> prepared = run.prepareRoads(box);
  std::optional<std::array<double, 4>> area = std::array<double, 4>{box.emin - 50, box.nmin - 50, box.emax + 50, box.nmax + 50};
  const TerrainSampler sampler(ground, area);

  // Pass 2: smoothed centrelines with profiles, per part over the terrain; junctions blended.
  RoadBuild out;
  out.network.roads = run.centrelines(prepared, sampler);
  blendJunctions(out.network.roads, options.junctionBlend);
  out.network.index = buildIndex(out.network.roads);
  out.network.maxHalfWidth = out.network.index->maxHalfWidth;

  // Area, surface and skirt (road_surface.cpp).
  meshRoadArea(out, sampler, options, id);
  out.mesh.table = run.table();

  // The centrelines as meshed, kept with the meshes (for road network writers: OpenDRIVE).
  auto net = std::make_shared<RoadNetworkData>();
  net->spacing = options.spacing;
  for (const RoadGeometry& g : out.network.roads) {
    RoadCentreline c;
    c.feature = g.row;
    if (g.row < run.rows().size()) {
      c.name = run.rows()[g.row].name;
      c.roadClass = run.rows()[g.row].roadClass;
    }
    c.halfWidth = g.halfWidth;
    c.priority = g.priority;
    c.pts = g.pts;
    c.s = g.s;
    c.z = g.z;
    c.tilt = g.tilt;
    net->roads.push_back(std::move(c));
  }
  out.mesh.roadNetwork = net;
  out.surface.roadNetwork = net;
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
  s.provides = {"roads"};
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
