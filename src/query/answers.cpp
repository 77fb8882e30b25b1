// The JSON answers of the simulation queries (query/answers.hpp).
#include "query/answers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "query/distance.hpp"
#include "query/viewshed_overlay.hpp"

namespace tg::query {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// The span of the cell centres (the surface's extent): [x0, x1] x [y0, y1].
struct Span {
  double x0, x1, y0, y1;
};

Span spanOf(const TerrainSurface& s) {
  const GridGeometry& g = s.raster().grid;
  const double xa = g.cellX(0), xb = g.cellX(g.width - 1), ya = g.cellY(0), yb = g.cellY(g.height - 1);
  return {std::min(xa, xb), std::max(xa, xb), std::min(ya, yb), std::max(ya, yb)};
}

// The point `name` with n finite numbers inside the terrain's span; throws Error otherwise.
// 1e8, 4e6, or the number as it is.
std::string count(double v) {
  const int e = v >= 10 ? int(std::floor(std::log10(v))) : 0;
  const double m = v / std::pow(10.0, e);
  if (e >= 6 && std::fabs(m - std::round(m)) < 1e-9) return num(std::round(m)) + "e" + std::to_string(e);
  return num(v);
}

Point3 checkedPoint(const Terrain& t, const std::vector<double>& p, std::size_t n, const std::string& name, const QueryLimits& limits) {
  const std::string opt = limits.optionPrefix + name;
  if (p.size() != n)
    throw Error(opt + " needs " + std::to_string(n) + " numbers, not " + std::to_string(p.size()),
                "e.g. " + opt + (n == 2 ? " 845120.5,6518200" : " 845120.5,6518200,312.5") + " (X,Y" + (n == 2 ? "" : ",Z") + " in the terrain's CRS)");
  for (double v : p)
    if (!std::isfinite(v)) throw Error(opt + " holds a number that is not finite (NaN or infinite)", "give finite coordinates in metres");
  const Span s = spanOf(t.surface);
  if (p[0] < s.x0 || p[0] > s.x1 || p[1] < s.y0 || p[1] > s.y1)
    throw Error(opt + " (" + num(p[0]) + ", " + num(p[1]) + ") is outside the terrain '" + t.id + "'",
                "it spans x " + num(s.x0) + " .. " + num(s.x1) + ", y " + num(s.y0) + " .. " + num(s.y1) + " (" + t.surface.raster().crs.name() + ")");
  return {p[0], p[1], n > 2 ? p[2] : 0.0};
}

Json point(const Point3& p) { return Json::array({p.x, p.y, p.z}); }

SightOptions sightOf(const QueryParams& q) {
  SightOptions so;
  so.curvature = q.curvature;
  so.refraction = q.refraction;
  return so;
}

void checkRefraction(const QueryParams& q, const QueryLimits& limits) {
  if (!(q.refraction >= 0 && q.refraction <= 1))
    throw Error(limits.optionPrefix + "refraction " + num(q.refraction) + " is not in 0..1", "the standard atmosphere's coefficient is 0.13");
}

// Whether heights above the surface are above the top surface (roof, road) or the terrain.
bool onTopOf(const Terrain& t, const QueryParams& q, const QueryLimits& limits) {
  if (q.above.empty()) return t.features != nullptr;
  if (q.above == "top") return true;
  if (q.above == "terrain") return false;
  throw Error(limits.optionPrefix + "above '" + q.above + "' is not top or terrain",
              "top: heights above the roof or road at the point (the height answer's top; the default with buildings and roads), terrain: above the ground");
}

// The top surface at (x, y): the highest of the terrain and the features' triangles there.
Json topJson(const Terrain& t, double x, double y, const std::optional<double>& ground) {
  const auto f = t.features ? t.features->top(x, y) : std::nullopt;
  if (f && (!ground || f->point.z >= *ground)) {
    Json j = t.features->featureJson(f->feature);
    j["height"] = f->point.z;
    return j;
  }
  return {{"kind", "terrain"}, {"height", ground ? Json(*ground) : Json()}};
}

// The end points of a line: Z read as heights above the surface with aboveGround (the top surface
// or the terrain: onTopOf), and then `echo` says which surface and its height at each end.
std::pair<Point3, Point3> endPoints(const Terrain& t, const std::vector<double>& from, const std::vector<double>& to, bool aboveGround, bool onTop,
                                    const QueryLimits& limits, Json* echo) {
  Point3 a = checkedPoint(t, from, 3, "from", limits), b = checkedPoint(t, to, 3, "to", limits);
  if (aboveGround) {
    const auto ga = t.surface.height(a.x, a.y), gb = t.surface.height(b.x, b.y);
    const auto ha = onTop ? topHeight(t.surface, t.features, a.x, a.y) : ga, hb = onTop ? topHeight(t.surface, t.features, b.x, b.y) : gb;
    if (!ha || !hb)
      throw Error(limits.optionPrefix + "above-ground: the " + limits.optionPrefix + (!ha ? "from" : "to") + " point is over NoData",
                  "give points over valid data, or absolute heights");
    if (echo) {
      const auto surface = [&](const Point3& p, const std::optional<double>& g) {
        return onTop ? topJson(t, p.x, p.y, g) : Json{{"kind", "terrain"}, {"height", *g}};
      };
      *echo = {{"surface", onTop ? "top" : "terrain"}, {"from", surface(a, ga)}, {"to", surface(b, gb)}};
    }
    a.z += *ha;
    b.z += *hb;
  }
  return {a, b};
}

// A line's own fields of the los answer: what blocks it is {"kind": "terrain"}, or the feature's
// {"kind": "building"|"road", "id", "mesh", "attributes"}.
void sightJson(Json& j, const Point3& a, const Point3& b, const Obstructed& o, const FeatureScene* features) {
  const Sight& s = o.sight;
  j["from"] = point(a);
  j["to"] = point(b);
  j["visible"] = s.visible;
  j["length"] = s.length;
  if (s.visible) return;
  Json by = o.feature && features ? features->featureJson(o.feature->feature) : Json{{"kind", "terrain"}};
  j["obstruction"] = {{"point", point(s.obstruction)}, {"distance", s.distance}, {"blocked_by", std::move(by)}};
}

// The buildings and roads at a point or meeting a box.
Answer featuresAnswer(const Terrain& t, const QueryParams& q, const QueryLimits& limits, Json json) {
  if (!t.features)
    throw Error("the theater has no model with buildings or roads to ask about", "name a model made by addBuildingsToMesh or addRoadsToMesh with " +
                                                                                     limits.optionPrefix + "model");
  const bool box = !q.box.empty();
  if (box == !q.at.empty())
    throw Error("features needs " + limits.optionPrefix + "at X,Y or " + limits.optionPrefix + "box XMIN,YMIN,XMAX,YMAX (one of them)",
                "e.g. " + limits.optionPrefix + "box 1840100,5171300,1840200,5171400");
  double x0, y0, x1, y1;
  if (box) {
    const std::string opt = limits.optionPrefix + "box";
    if (q.box.size() != 4) throw Error(opt + " needs 4 numbers, not " + std::to_string(q.box.size()), "XMIN,YMIN,XMAX,YMAX in the terrain's CRS");
    for (double v : q.box)
      if (!std::isfinite(v)) throw Error(opt + " holds a number that is not finite (NaN or infinite)", "give finite coordinates in metres");
    if (q.box[0] > q.box[2] || q.box[1] > q.box[3]) throw Error(opt + ": XMIN > XMAX or YMIN > YMAX", "XMIN,YMIN,XMAX,YMAX");
    x0 = q.box[0], y0 = q.box[1], x1 = q.box[2], y1 = q.box[3];
    json["box"] = q.box;
  } else {
    const Point3 p = checkedPoint(t, q.at, 2, "at", limits);
    x0 = x1 = p.x;
    y0 = y1 = p.y;
    json["at"] = q.at;
  }
  std::size_t total = 0;
  const auto found = t.features->featuresIn(x0, y0, x1, y1, limits.maxFeatures, total);
  Json list = Json::array();
  for (const FeatureRef& f : found) list.push_back(t.features->featureJson(f));
  json["model"] = t.features->id();
  json["count"] = total;
  json["truncated"] = total > found.size();
  json["cap"] = limits.maxFeatures;
  json["features"] = std::move(list);
  return {std::move(json), std::nullopt};
}

Json curvatureJson(const QueryParams& q) { return q.curvature ? Json(q.refraction) : Json(false); }

Answer viewshedAnswer(const Terrain& t, const QueryParams& q, const QueryLimits& limits, int threads, Json json) {
  const Point3 at = checkedPoint(t, q.at, 2, "at", limits);
  const std::string radius = limits.optionPrefix + "radius";
  if (!std::isfinite(q.radius) || !(q.radius > 0)) throw Error("viewshed needs " + radius + " M > 0 (metres)", "e.g. " + radius + " 500");
  if (!std::isfinite(q.observerHeight) || !std::isfinite(q.targetHeight))
    throw Error("the observer and target heights must be finite numbers", "metres above the surface, e.g. 1.8 and 0");
  const GridGeometry& g = t.surface.raster().grid;
  const double cell = std::min(std::fabs(g.dx), std::fabs(g.dy));
  const double cells = std::numbers::pi * (q.radius / cell) * (q.radius / cell);
  if (cells > limits.maxViewshedCells) {
    const double maxRadius = std::sqrt(limits.maxViewshedCells / std::numbers::pi) * cell;
    throw Error(radius + " " + num(q.radius) + " m covers more than " + count(limits.maxViewshedCells) + " cells of " + num(cell) + " m",
                "give a smaller radius (at most " + num(std::floor(maxRadius)) + " m)");
  }
  ViewshedOptions vo;
  vo.observerHeight = q.observerHeight;
  vo.targetHeight = q.targetHeight;
  vo.radius = q.radius;
  vo.sight = sightOf(q);
  vo.threads = threads;
  const bool onTop = onTopOf(t, q, limits);
  const auto base = onTop ? topHeight(t.surface, t.features, at.x, at.y) : t.surface.height(at.x, at.y);
  if (!base) throw Error(limits.optionPrefix + "at (" + num(at.x) + ", " + num(at.y) + ") is over NoData", "give an observer over valid data");
  vo.eyeBase = *base;
  Viewshed v = viewshed(t.surface, t.features, at.x, at.y, vo, onTop);
  Image img;
  img.grid = v.grid;
  img.georeferenced = true;
  img.crs = t.surface.raster().crs;
  img.channels = 1;
  img.pixels = std::move(v.visible);
  json["at"] = q.at;
  json["radius"] = q.radius;
  json["observer_height"] = q.observerHeight;
  json["target_height"] = q.targetHeight;
  json["curvature"] = curvatureJson(q);
  json["above"] = onTop ? "top" : "terrain";
  json["eye"] = point({at.x, at.y, *base + q.observerHeight});
  json["observer"] = json["eye"];  // the eye point (the view page marks it)
  json["visible_cells"] = v.visibleCells;
  json["tested_cells"] = v.testedCells;
  if (t.features) {
    json["model"] = t.features->id();
    json["roof_cells"] = v.roofCells;
  }
  return {std::move(json), std::move(img)};
}

// An option as the request names it: "--max-slope" on the command line, "max_slope" in JSON.
std::string optionName(const QueryLimits& limits, std::string name) {
  if (limits.optionPrefix != "--") std::replace(name.begin(), name.end(), '-', '_');
  return limits.optionPrefix + name;
}

// The maximum slope of a distance query: finite, 0 < s < 90 degrees.
void checkSlope(const QueryParams& q, const QueryLimits& limits) {
  const std::string opt = optionName(limits, "max-slope");
  if (!(q.maxSlope > 0 && q.maxSlope < 90)) throw Error(opt + " " + num(q.maxSlope) + " is not between 0 and 90 degrees (both excluded)", "e.g. " + opt + " 30");
}

Json lengthsJson(const PathLengths& l) {
  return {{"length", l.length}, {"horizontal", l.horizontal}, {"climb", l.climb}, {"descent", l.descent}};
}

Answer distanceAnswer(const Terrain& t, const QueryParams& q, const QueryLimits& limits, Json json) {
  const Point3 a = checkedPoint(t, q.from, 2, "from", limits), b = checkedPoint(t, q.to, 2, "to", limits);
  checkSlope(q, limits);
  const Drape d = drape(t.surface, a.x, a.y, b.x, b.y);
  PathOptions po;
  po.maxSlopeDegrees = q.maxSlope;
  po.maxCells = limits.maxPathCells;
  po.blocked = t.blocked;
  const GroundPath p = shortestPath(t.surface, a.x, a.y, b.x, b.y, po);
  const auto surfacePoint = [&](const Point3& pt) {
    const auto h = t.surface.height(pt.x, pt.y);
    return Json::array({pt.x, pt.y, h ? Json(*h) : Json()});
  };
  json["from"] = surfacePoint(a);
  json["to"] = surfacePoint(b);
  json["max_slope"] = q.maxSlope;
  json["straight"] = lengthsJson(d);
  json["straight"]["gaps"] = d.gaps;
  json["straight"]["gap_length"] = d.gapLength;
  json["straight"]["steepest"] = d.steepest;
  Json shortest = {{"reachable", p.reachable}, {"searched_cells", p.searchedCells}, {"box_cells", p.boxCells}};
  if (p.reachable) {
    shortest.update(lengthsJson(p));
    shortest["vertices"] = p.vertices.size();
    Json coords = Json::array();
    for (const Point3& v : p.vertices) coords.push_back(point(v));
    Json props = lengthsJson(p);
    props["crs"] = t.surface.raster().crs.name();
    props["max_slope"] = q.maxSlope;
    json["path"] = {{"type", "Feature"}, {"properties", props}, {"geometry", {{"type", "LineString"}, {"coordinates", std::move(coords)}}}};
  } else {
    shortest["why"] = p.why;
  }
  json["shortest"] = std::move(shortest);
  json["obstacles"] = {{"model", t.features ? Json(t.features->id()) : Json()}, {"mask", !t.blocked.empty()},
                       {"building_cells", p.buildingCells}, {"water_cells", p.waterCells}};
  return {std::move(json), std::nullopt};
}

// A point given in `crs` moved to the terrain's CRS (its X,Y; Z by toTerrainZ). Throws Error when PROJ
// cannot transform it.
void toTerrainCrs(const Transformer& tr, std::vector<double>& p, const std::string& name, const std::string& crs, const QueryLimits& limits) {
  if (p.size() < 2) return;  // checkedPoint names what is missing
  const double x = p[0], y = p[1];
  if (!std::isfinite(x) || !std::isfinite(y)) return;  // and what is not finite
  const auto out = tr.transform(x, y, 0.0);
  if (!std::isfinite(out[0]) || !std::isfinite(out[1]))
    throw Error(limits.optionPrefix + name + " (" + num(x) + ", " + num(y) + ") in " + crs + " does not transform to the terrain's CRS",
                "give X,Y in " + crs + " in GIS order (longitude, latitude for a geographic CRS)");
  p[0] = out[0];
  p[1] = out[1];
}

// A point's Z given in `crs` moved to the terrain's heights (X,Y still in `crs`). Throws Error
// when PROJ cannot transform it.
void toTerrainZ(const Transformer& tr, std::vector<double>& p, const std::string& name, const std::string& crs, const QueryLimits& limits) {
  if (p.size() != 3 || !std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return;  // checkedPoint names what is wrong
  const auto out = tr.transform(p[0], p[1], p[2]);
  if (!std::isfinite(out[2]))
    throw Error(limits.optionPrefix + name + " (" + num(p[0]) + ", " + num(p[1]) + ", " + num(p[2]) + ") in " + crs + " has no height in the terrain's vertical datum",
                "give a point inside the geoid grid's area");
  p[2] = out[2];
}

// Heights between the asked CRS and the terrain's: transformed when both say what their heights
// are (Crs::hasHeights: a compound or a 3D geographic CRS), with `note` saying how; when only
// the asked CRS does, Z stay the terrain's heights and `note` says why. Empty when the asked
// CRS has no heights (Z are the terrain's heights, as asked).
struct Heights {
  std::optional<Transformer> to, back;
  std::string note;
};

Heights heightsOf(const Terrain& t, const QueryParams& q) {
  Heights h;
  if (q.crs.empty()) return h;
  const auto asked = Crs::tryFromUser(q.crs);
  const Crs& terrain = t.surface.raster().crs;
  if (!asked || !asked->hasHeights()) return h;
  if (!terrain.hasHeights()) {
    h.note = "not transformed: the terrain's CRS (" + terrain.name() + ") has no vertical datum, so Z are the terrain's heights";
    return h;
  }
  h.to = Transformer::heights(*asked, terrain);
  h.back = Transformer::heights(terrain, *asked);
  h.note = "transformed: " + h.to->operation().name;
  return h;
}

// The transformation from the query's CRS to the terrain's; nullopt when the query has none.
std::optional<Transformer> transformerOf(const Terrain& t, const QueryParams& q, const QueryLimits& limits) {
  if (q.crs.empty()) return std::nullopt;
  const auto crs = Crs::tryFromUser(q.crs);
  if (!crs) throw Error(limits.optionPrefix + "crs '" + q.crs + "' is not a CRS PROJ knows", "e.g. EPSG:4326 (longitude, latitude) or a PROJ string");
  return Transformer(*crs, t.surface.raster().crs);
}

// The answer's points again in the asked CRS (X,Y transformed back; Z kept, a height in the
// terrain's vertical datum, unless `heights` moves it to the asked CRS's), under "in_asked_crs":
// at, from, to, the obstruction and the path's vertices. A point PROJ cannot transform back is null.
void addAskedCrs(Json& json, const Transformer& back, const std::string& crs, const Transformer* heights = nullptr) {
  const auto moved = [&](const Json& p) {
    if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number()) return Json();
    const auto out = back.transform(p[0].get<double>(), p[1].get<double>(), 0.0);
    if (!std::isfinite(out[0]) || !std::isfinite(out[1])) return Json();
    Json q = p;
    q[0] = out[0];
    q[1] = out[1];
    if (heights && p.size() > 2 && p[2].is_number()) {
      const auto z = heights->transform(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      q[2] = std::isfinite(z[2]) ? Json(z[2]) : Json();
    }
    return q;
  };
  Json asked = {{"crs", crs}};
  for (const char* key : {"at", "from", "to", "observer"})
    if (json.contains(key)) asked[key] = moved(json[key]);
  if (json.contains("obstruction")) asked["obstruction"] = moved(json["obstruction"]["point"]);
  if (json.contains("path")) {
    Json coords = Json::array();
    for (const Json& v : json["path"]["geometry"]["coordinates"]) coords.push_back(moved(v));
    asked["path"] = std::move(coords);
  }
  json["in_asked_crs"] = std::move(asked);
}

// The transformation back from the terrain's CRS to the asked one.
Transformer backTo(const Terrain& t, const QueryParams& q) { return Transformer(t.surface.raster().crs, *Crs::tryFromUser(q.crs)); }

// The viewshed's draped overlay (query/viewshed_overlay.hpp) in the asked CRS's frame at the
// overlay origin (default: the observer's ground point there), with its summary under "overlay".
void addOverlay(Answer& a, const Terrain& t, const QueryParams& q, const Transformer* heightsBack, const QueryLimits& limits) {
  const std::string opt = optionName(limits, "overlay-origin"), lift = optionName(limits, "overlay-lift");
  if (!(q.overlayLift >= 0 && q.overlayLift <= 100)) throw Error(lift + " " + num(q.overlayLift) + " is not in 0..100 metres", "e.g. " + lift + " 0.5");
  std::optional<Transformer> xy;
  if (!q.crs.empty()) xy = backTo(t, q);
  OverlayFrame f;
  f.crs = q.crs.empty() ? t.surface.raster().crs : *Crs::tryFromUser(q.crs);
  f.xy = xy ? &*xy : nullptr;
  f.z = heightsBack;
  f.lift = q.overlayLift;
  const Json& at = a.json["at"];
  const double x = at[0].get<double>(), y = at[1].get<double>();
  if (q.overlayOrigin.empty()) {
    std::vector<double> o{x, y, *t.surface.height(x, y)};
    if (xy) {
      const auto p = xy->transform(o[0], o[1], 0.0);
      o[0] = p[0], o[1] = p[1];
    }
    if (heightsBack) o[2] = heightsBack->transform(x, y, o[2])[2];
    f.origin = {o[0], o[1], o[2]};
  } else {
    if (q.overlayOrigin.size() != 3) throw Error(opt + " needs 3 numbers, not " + std::to_string(q.overlayOrigin.size()), "X,Y,Z of the theater's frame origin (its GLB's or tileset's origin)");
    for (double v : q.overlayOrigin)
      if (!std::isfinite(v)) throw Error(opt + " holds a number that is not finite (NaN or infinite)", "give finite coordinates");
    f.origin = {q.overlayOrigin[0], q.overlayOrigin[1], q.overlayOrigin[2]};
  }
  Overlay o = viewshedOverlay(t.surface, *a.viewshed, x, y, q.radius, f);
  const Mesh& m = o.model.meshes.front();
  a.json["overlay"] = {{"crs", f.crs.name()},
                       {"origin", f.origin},
                       {"lift", f.lift},
                       {"cells", {o.cellsX, o.cellsY}},
                       {"first_cell", {o.firstColumn, o.firstRow}},
                       {"stride", o.stride},
                       {"visible_cells", o.visibleCells},
                       {"hidden_cells", o.hiddenCells},
                       {"vertices", m.vertexCount()},
                       {"triangles", m.triangleCount()}};
  a.overlay = std::make_shared<const Model>(std::move(o.model));
}

}  // namespace

Answer answer(const Terrain& t, const QueryParams& given, const QueryLimits& limits, int threads) {
  Json json = {{"terrain", t.id}, {"crs", t.surface.raster().crs.name()}, {"query", given.kind}};
  QueryParams q = given;
  if (q.crs.empty()) q.crs = t.pointsCrs;
  q.aboveGround = q.aboveGround || (q.kind == "los" && !q.above.empty());
  Heights hz;
  if (const auto tr = transformerOf(t, q, limits)) {
    hz = heightsOf(t, q);
    Json input = {{"crs", q.crs}};
    for (auto [p, name] : {std::pair{&q.at, "at"}, std::pair{&q.from, "from"}, std::pair{&q.to, "to"}})
      if (!p->empty()) {
        input[name] = *p;
        if (hz.to && !q.aboveGround) toTerrainZ(*hz.to, *p, name, q.crs, limits);
        toTerrainCrs(*tr, *p, name, q.crs, limits);
      }
    if (!hz.note.empty()) input["heights"] = hz.note;
    if (q.box.size() == 4) {  // the box of its four corners in the terrain's CRS
      input["box"] = q.box;
      double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
      for (const auto& [cx, cy] : {std::pair{0, 1}, std::pair{2, 1}, std::pair{0, 3}, std::pair{2, 3}}) {
        std::vector<double> c = {q.box[std::size_t(cx)], q.box[std::size_t(cy)]};
        toTerrainCrs(*tr, c, "box", q.crs, limits);
        x0 = std::min(x0, c[0]), y0 = std::min(y0, c[1]), x1 = std::max(x1, c[0]), y1 = std::max(y1, c[1]);
      }
      if (std::isfinite(x0 + y0 + x1 + y1)) q.box = {x0, y0, x1, y1};
    }
    json["input"] = std::move(input);
  }
  const Transformer* heightsBack = hz.back ? &*hz.back : nullptr;
  checkRefraction(q, limits);
  if (q.kind == "height") {
    const Point3 p = checkedPoint(t, q.at, 2, "at", limits);
    const auto h = t.surface.height(p.x, p.y);
    json["at"] = q.at;
    json["height"] = h ? Json(*h) : Json();
    if (!h) json["why"] = "over NoData";
    if (t.features) json["top"] = topJson(t, p.x, p.y, h);
    if (!q.crs.empty()) addAskedCrs(json, backTo(t, q), q.crs, heightsBack);
    if (heightsBack && h) {
      const auto z = heightsBack->transform(p.x, p.y, *h);
      json["in_asked_crs"]["height"] = std::isfinite(z[2]) ? Json(z[2]) : Json();
    }
    if (t.landCover) json["landcover"] = landCoverJson(*t.landCover, t.landCoverFrame, p.x, p.y);
    return {std::move(json), std::nullopt};
  }
  if (q.kind == "los") {
    Json above;
    const auto [a, b] = endPoints(t, q.from, q.to, q.aboveGround, onTopOf(t, q, limits), limits, &above);
    sightJson(json, a, b, lineOfSight(t.surface, t.features, a, b, sightOf(q)), t.features);
    if (!above.is_null()) json["above_ground"] = std::move(above);
    if (t.features) json["model"] = t.features->id();
    json["curvature"] = curvatureJson(q);
    if (!q.crs.empty()) addAskedCrs(json, backTo(t, q), q.crs, heightsBack);
    return {std::move(json), std::nullopt};
  }
  if (q.kind == "features") return featuresAnswer(t, q, limits, std::move(json));
  if (q.kind == "viewshed") {
    Answer a = viewshedAnswer(t, q, limits, threads, std::move(json));
    if (q.overlay) addOverlay(a, t, q, heightsBack, limits);
    if (!q.crs.empty()) addAskedCrs(a.json, backTo(t, q), q.crs, heightsBack);
    return a;
  }
  if (q.kind == "distance") {
    Answer a = distanceAnswer(t, q, limits, std::move(json));
    if (!q.crs.empty()) addAskedCrs(a.json, backTo(t, q), q.crs, heightsBack);
    return a;
  }
  throw Error("unknown query '" + q.kind + "'", "height, los, viewshed, distance or features");
}

Json losBatch(const Terrain& t, std::span<const std::vector<double>> from, std::span<const std::vector<double>> to, const QueryParams& given,
              const QueryLimits& limits) {
  QueryParams q = given;
  if (q.crs.empty()) q.crs = t.pointsCrs;
  q.aboveGround = q.aboveGround || !q.above.empty();
  checkRefraction(q, limits);
  if (from.size() != to.size())
    throw Error("the batch has " + std::to_string(from.size()) + " 'from' points and " + std::to_string(to.size()) + " 'to' points", "give one 'to' for each 'from'");
  if (from.size() > limits.maxBatch)
    throw Error("the batch has " + std::to_string(from.size()) + " lines, more than " + std::to_string(limits.maxBatch),
                "split it into batches of at most " + std::to_string(limits.maxBatch));
  std::vector<Point3> a(from.size()), b(from.size());
  std::vector<Json> above(from.size());
  const bool onTop = onTopOf(t, q, limits);
  const auto tr = transformerOf(t, q, limits);
  const Heights hz = tr ? heightsOf(t, q) : Heights{};
  for (std::size_t i = 0; i < from.size(); ++i) {
    try {
      std::vector<double> f = from[i], e = to[i];
      if (hz.to && !q.aboveGround) {
        toTerrainZ(*hz.to, f, "from", q.crs, limits);
        toTerrainZ(*hz.to, e, "to", q.crs, limits);
      }
      if (tr) {
        toTerrainCrs(*tr, f, "from", q.crs, limits);
        toTerrainCrs(*tr, e, "to", q.crs, limits);
      }
      std::tie(a[i], b[i]) = endPoints(t, f, e, q.aboveGround, onTop, limits, &above[i]);
    } catch (const Error& e) {
      const Diagnostic& d = e.diagnostics().items().front();
      throw Error("line " + std::to_string(i) + ": " + d.message, d.hint);
    }
  }
  std::vector<Sight> sights(from.size());
  if (!t.features) t.surface.lineOfSight(a, b, sights, sightOf(q), 1);
  Json results = Json::array();
  const std::optional<Transformer> back = tr ? std::optional<Transformer>(backTo(t, q)) : std::nullopt;
  for (std::size_t i = 0; i < sights.size(); ++i) {
    Json r = Json::object();
    const Obstructed o = t.features ? lineOfSight(t.surface, t.features, a[i], b[i], sightOf(q)) : Obstructed{sights[i], std::nullopt};
    sightJson(r, a[i], b[i], o, t.features);
    if (!above[i].is_null()) r["above_ground"] = std::move(above[i]);
    if (back) addAskedCrs(r, *back, q.crs, hz.back ? &*hz.back : nullptr);
    results.push_back(std::move(r));
  }
  Json out = {{"terrain", t.id}, {"crs", t.surface.raster().crs.name()}, {"query", "los_batch"}, {"count", sights.size()},
              {"curvature", curvatureJson(q)}, {"results", std::move(results)}};
  if (!hz.note.empty()) out["heights"] = hz.note;
  return out;
}

Json landCoverJson(const LandCoverRaster& r, const LocalFrame& frame, double x, double y) {
  const auto l = frame.toLocal(x, y, 0.0);
  const double c = std::floor((l[0] - r.grid.x0) / r.grid.dx), row = std::floor((l[1] - r.grid.y0) / r.grid.dy);
  const bool inside = c >= 0 && row >= 0 && c < r.grid.width && row < r.grid.height;
  const std::size_t cell = inside ? static_cast<std::size_t>(row) * static_cast<std::size_t>(r.grid.width) + static_cast<std::size_t>(c) : 0;
  // one layer's answer: its class value and the properties of that row of its class table
  auto layerJson = [&](const LandCoverLayer& layer) {
    const std::size_t k = inside && cell < layer.classes.size() ? layer.classes[cell] : 0;
    Json out = {{"value", k}};
    if (!layer.table || k >= layer.table->rows.size()) return out;
    for (std::size_t f = 0; f < layer.table->fields.size() && f < layer.table->rows[k].size(); ++f) {
      const AttributeValue& v = layer.table->rows[k][f];
      Json jv;
      if (const auto* i = std::get_if<std::int64_t>(&v)) jv = *i;
      else if (const auto* d = std::get_if<double>(&v)) jv = *d;
      else if (const auto* s = std::get_if<std::string>(&v)) jv = *s;
      out[layer.table->fields[f].name] = std::move(jv);
    }
    return out;
  };
  if (r.layers.empty()) return Json{{"value", 0}};
  Json out = layerJson(r.layers.front());
  if (r.layers.size() > 1) {  // every layer by its name (the first one also at the top, as with one layer)
    Json layers = Json::object();
    for (const LandCoverLayer& layer : r.layers) layers[layer.table ? layer.table->name : "landcover"] = layerJson(layer);
    out["layers"] = std::move(layers);
  }
  return out;
}

}  // namespace tg::query
