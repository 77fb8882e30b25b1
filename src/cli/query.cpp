// `theatergen query` (cli/query.hpp).
#include "cli/query.hpp"

#include <cmath>
#include <numbers>

#include "io/writers.hpp"
#include "query/terrain_query.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

void need(const std::vector<double>& p, std::size_t n, const std::string& option) {
  if (p.size() != n) throw Error(option + " needs " + std::to_string(n) + " numbers, not " + std::to_string(p.size()), "e.g. " + option + (n == 2 ? " 845120.5,6518200" : " 845120.5,6518200,312.5"));
  for (double v : p)
    if (!std::isfinite(v)) throw Error(option + " holds a number that is not finite");
}

Json point(const query::Point3& p) { return Json::array({p.x, p.y, p.z}); }

}  // namespace

Json runQuery(const App& app, const QueryRequest& q, Diagnostics& diags) {
  App::BuildOptions options;
  if (!q.outDir.empty()) {
    options.incremental = true;
    options.cacheDir = fs::path(q.outDir) / ".theatergen-cache";
  }
  options.maxMemory = App::defaultMaxMemory();
  std::string id;
  const DataValue value = app.evaluate(q.description, q.terrain, q.vars, diags, options, &id);
  const auto* raster = std::get_if<std::shared_ptr<const ElevationRaster>>(&value);
  if (!raster || !*raster) throw Error("data '" + id + "' is not elevation data", "name an elevation raster with --terrain");
  if ((*raster)->crs.isGeographic())
    throw Error("data '" + id + "' is in degrees (" + (*raster)->crs.name() + "); queries need a projected CRS for now",
                "reproject it in the description (a Populate with a projected \"crs\")");
  const query::TerrainSurface surface(**raster);
  Json answer = {{"terrain", id}, {"crs", (*raster)->crs.name()}, {"query", q.kind}};
  if (q.kind == "height") {
    need(q.at, 2, "--at");
    const auto h = surface.height(q.at[0], q.at[1]);
    answer["at"] = q.at;
    answer["height"] = h ? Json(*h) : Json();
    if (!h) answer["why"] = "outside the terrain or over NoData";
    return answer;
  }
  if (q.kind == "los") {
    need(q.from, 3, "--from");
    need(q.to, 3, "--to");
    query::Point3 a{q.from[0], q.from[1], q.from[2]}, b{q.to[0], q.to[1], q.to[2]};
    if (q.aboveGround) {
      const auto ha = surface.height(a.x, a.y), hb = surface.height(b.x, b.y);
      if (!ha || !hb) throw Error(std::string("--above-ground: the ") + (!ha ? "--from" : "--to") + " point is not over the terrain", "give points inside it, over valid data");
      a.z += *ha;
      b.z += *hb;
    }
    query::SightOptions so;
    so.curvature = q.curvature;
    so.refraction = q.refraction;
    const query::Sight s = surface.lineOfSight(a, b, so);
    answer["from"] = point(a);
    answer["to"] = point(b);
    answer["visible"] = s.visible;
    answer["length"] = s.length;
    answer["curvature"] = so.curvature ? Json(so.refraction) : Json(false);
    if (!s.visible) answer["obstruction"] = {{"point", point(s.obstruction)}, {"distance", s.distance}, {"blocked_by", "terrain"}};
    return answer;
  }
  if (q.kind == "viewshed") {
    need(q.at, 2, "--at");
    if (q.out.empty()) throw Error("viewshed needs --out FILE.tif");
    if (!(q.radius > 0)) throw Error("viewshed needs --radius M > 0");
    const GridGeometry& g = (*raster)->grid;
    const double cell = std::min(std::fabs(g.dx), std::fabs(g.dy));
    constexpr double kMaxCells = 1e8;
    if (std::numbers::pi * (q.radius / cell) * (q.radius / cell) > kMaxCells)
      throw Error("--radius " + std::to_string(q.radius) + " m covers more than 1e8 cells of " + std::to_string(cell) + " m", "give a smaller radius");
    query::ViewshedOptions vo;
    vo.observerHeight = q.observerHeight;
    vo.targetHeight = q.targetHeight;
    vo.radius = q.radius;
    vo.sight.curvature = q.curvature;
    vo.sight.refraction = q.refraction;
    const query::Viewshed v = query::viewshed(surface, q.at[0], q.at[1], vo);
    Image img;
    img.grid = v.grid;
    img.georeferenced = true;
    img.crs = (*raster)->crs;
    img.channels = 1;
    img.pixels = v.visible;
    writeImage(img, q.out);
    answer["at"] = q.at;
    answer["radius"] = q.radius;
    answer["visible_cells"] = v.visibleCells;
    answer["tested_cells"] = v.testedCells;
    answer["file"] = q.out;
    return answer;
  }
  throw Error("unknown query '" + q.kind + "'", "height, los or viewshed");
}

}  // namespace tg
