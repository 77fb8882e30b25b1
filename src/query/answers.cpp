// The JSON answers of the simulation queries (query/answers.hpp).
#include "query/answers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/diagnostics.hpp"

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

// The end points of a line: Z read as heights above the surface with aboveGround.
std::pair<Point3, Point3> endPoints(const Terrain& t, const std::vector<double>& from, const std::vector<double>& to, bool aboveGround,
                                    const QueryLimits& limits) {
  Point3 a = checkedPoint(t, from, 3, "from", limits), b = checkedPoint(t, to, 3, "to", limits);
  if (aboveGround) {
    const auto ha = t.surface.height(a.x, a.y), hb = t.surface.height(b.x, b.y);
    if (!ha || !hb)
      throw Error(limits.optionPrefix + "above-ground: the " + limits.optionPrefix + (!ha ? "from" : "to") + " point is over NoData",
                  "give points over valid data, or absolute heights");
    a.z += *ha;
    b.z += *hb;
  }
  return {a, b};
}

// A line's own fields of the los answer.
void sightJson(Json& j, const Point3& a, const Point3& b, const Sight& s) {
  j["from"] = point(a);
  j["to"] = point(b);
  j["visible"] = s.visible;
  j["length"] = s.length;
  if (!s.visible) j["obstruction"] = {{"point", point(s.obstruction)}, {"distance", s.distance}, {"blocked_by", "terrain"}};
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
  Viewshed v = viewshed(t.surface, at.x, at.y, vo);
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
  json["visible_cells"] = v.visibleCells;
  json["tested_cells"] = v.testedCells;
  return {std::move(json), std::move(img)};
}

}  // namespace

Answer answer(const Terrain& t, const QueryParams& q, const QueryLimits& limits, int threads) {
  Json json = {{"terrain", t.id}, {"crs", t.surface.raster().crs.name()}, {"query", q.kind}};
  checkRefraction(q, limits);
  if (q.kind == "height") {
    const Point3 p = checkedPoint(t, q.at, 2, "at", limits);
    const auto h = t.surface.height(p.x, p.y);
    json["at"] = q.at;
    json["height"] = h ? Json(*h) : Json();
    if (!h) json["why"] = "over NoData";
    return {std::move(json), std::nullopt};
  }
  if (q.kind == "los") {
    const auto [a, b] = endPoints(t, q.from, q.to, q.aboveGround, limits);
    sightJson(json, a, b, t.surface.lineOfSight(a, b, sightOf(q)));
    json["curvature"] = curvatureJson(q);
    return {std::move(json), std::nullopt};
  }
  if (q.kind == "viewshed") return viewshedAnswer(t, q, limits, threads, std::move(json));
  throw Error("unknown query '" + q.kind + "'", "height, los or viewshed");
}

Json losBatch(const Terrain& t, std::span<const std::vector<double>> from, std::span<const std::vector<double>> to, const QueryParams& q,
              const QueryLimits& limits) {
  checkRefraction(q, limits);
  if (from.size() != to.size())
    throw Error("the batch has " + std::to_string(from.size()) + " 'from' points and " + std::to_string(to.size()) + " 'to' points", "give one 'to' for each 'from'");
  if (from.size() > limits.maxBatch)
    throw Error("the batch has " + std::to_string(from.size()) + " lines, more than " + std::to_string(limits.maxBatch),
                "split it into batches of at most " + std::to_string(limits.maxBatch));
  std::vector<Point3> a(from.size()), b(from.size());
  for (std::size_t i = 0; i < from.size(); ++i) {
    try {
      std::tie(a[i], b[i]) = endPoints(t, from[i], to[i], q.aboveGround, limits);
    } catch (const Error& e) {
      const Diagnostic& d = e.diagnostics().items().front();
      throw Error("line " + std::to_string(i) + ": " + d.message, d.hint);
    }
  }
  std::vector<Sight> sights(from.size());
  t.surface.lineOfSight(a, b, sights, sightOf(q), 1);
  Json results = Json::array();
  for (std::size_t i = 0; i < sights.size(); ++i) {
    Json r = Json::object();
    sightJson(r, a[i], b[i], sights[i]);
    results.push_back(std::move(r));
  }
  return {{"terrain", t.id}, {"crs", t.surface.raster().crs.name()}, {"query", "los_batch"}, {"count", sights.size()},
          {"curvature", curvatureJson(q)}, {"results", std::move(results)}};
}

}  // namespace tg::query
