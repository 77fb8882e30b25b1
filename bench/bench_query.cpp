// bench_query: the simulation queries of issue 13 (query/terrain_query.hpp) on the synthetic
// region at 1 m (2 km x 2 km by default, the example theater's size): line-of-sight throughput
// for lines of about 1 km between points 2 m above the ground (batch API, 1 and 2 threads),
// the brute-force reference's speed for scale, ground distance over ~1 km (the draped straight
// path, the shortest path under 30 degrees), and a viewshed next to gdal_viewshed (GDAL's
// approximation) from the same observer in the same run: time, CPU, agreement; the same lines
// against the terrain and the region theater's buildings and roads (Embree), and lines in its town.
//   bench_query [WORKDIR] [SIZE_M] [PAIRS] [PATHS]     e.g. bench_query bench-work 2000 1000000 40
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include "cli/app.hpp"
#include "io/sources.hpp"
#include "io/writers.hpp"
#include "query/distance.hpp"
#include "query/features.hpp"
#include "query/terrain_query.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec) + double(u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double childCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec) + double(u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Clock {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double cpu0 = cpuSeconds();
  [[nodiscard]] double wall() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
  [[nodiscard]] double cpu() const { return cpuSeconds() - cpu0; }
};

// The same lines against the terrain and the buildings and roads of the region's theater
// (generateRegion's files; adaptive terrain, addBuildingsToMesh, addRoadsToMesh): max pyramid +
// Embree, 1 and 2 threads; then lines of 0.1..0.4 km through the town; the brute-force reference.
void featureRows(const fs::path& work, int size, const std::vector<query::Point3>& from, const std::vector<query::Point3>& to) {
  RegionOptions o;
  o.width = o.height = size;
  o.ortho = false;
  o.lasDensity = 0;
  const fs::path dir = work / ("region_" + std::to_string(size));
  const RegionFiles f = generateRegion(o, dir);
  const Json b = Json::array({o.x0, o.y0, o.x0 + size, o.y0 + size});
  const Json meshArgs = {{"mode", "adaptive"}, {"max_error", 0.5}}, bArgs = {{"features", "LoadedBuildings"}, {"height_attribute", "height"}},
             rArgs = {{"features", "LoadedRoads"}};
  const Json d = {
      {"Sources",
       {{{"id", "SD"}, {"type", "localAccess"}, {"path", f.dem.string()}, {"format", "GTiff"}, {"crs", o.crs}},
        {{"id", "SB"}, {"type", "localAccess"}, {"path", f.buildings.string()}, {"crs", o.crs}},
        {{"id", "SR"}, {"type", "localAccess"}, {"path", f.roads.string()}, {"crs", o.crs}}}},
      {"Populate",
       {{{"source", "SD"}, {"id", "LoadedDEM"}, {"bbox", b}, {"crs", o.crs}},
        {{"source", "SB"}, {"id", "LoadedBuildings"}, {"bbox", b}, {"crs", o.crs}},
        {{"source", "SR"}, {"id", "LoadedRoads"}, {"bbox", b}, {"crs", o.crs}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedDEM"}, {"id", "TerrainMesh"}, {"args", meshArgs},
         {"then",
          {{{"operation", "addBuildingsToMesh"}, {"id", "WithBuildings"}, {"args", bArgs},
            {"then", {{{"operation", "addRoadsToMesh"}, {"id", "Theater"}, {"args", rArgs}}}}}}}}}},
      {"Outputs", {{{"format", "GLTF"}, {"data", {"Theater"}}, {"file", "theater.glb"}}}}};
  const fs::path desc = dir / "theater.json";
  std::ofstream(desc) << d.dump(1);
  App app;
  Diagnostics diags;
  const DataValue dem = app.evaluate(desc, "LoadedDEM", {}, diags, App::BuildOptions{});
  const DataValue model = app.evaluate(desc, "Theater", {}, diags, App::BuildOptions{});
  const auto* r = std::get_if<std::shared_ptr<const ElevationRaster>>(&dem);
  const auto* m = std::get_if<std::shared_ptr<const Model>>(&model);
  if (!r || !*r || !m || !*m) {
    std::printf("| (the theater with buildings could not be made) | | | | | | | |\n");
    return;
  }
  const query::TerrainSurface s(**r);
  const Clock prep;
  const query::FeatureScene scene(*m, "Theater");
  const double prepWall = prep.wall();
  const auto row = [&](const char* what, const std::vector<query::Point3>& a, const std::vector<query::Point3>& e, int threads) {
    std::vector<query::Obstructed> out(a.size());
    const Clock c;
    query::lineOfSight(s, &scene, a, e, out, {}, threads);
    const double wall = c.wall(), cpu = c.cpu();
    std::size_t visible = 0, byFeature = 0;
    for (const auto& q : out) visible += q.sight.visible, byFeature += q.feature.has_value();
    std::printf("| %s | %d | %zu | %.3f | %.3f | %.0f | %.0f | %.1f %% (%.1f %% blocked by a building or road) |\n", what, threads, a.size(), wall, cpu,
                double(a.size()) / wall, double(a.size()) / cpu, 100.0 * double(visible) / double(a.size()), 100.0 * double(byFeature) / double(a.size()));
    return out;
  };
  for (int threads : {1, 2}) row("line of sight, ~1 km, terrain + buildings and roads (Embree)", from, to, threads);
  // lines of 0.1..0.4 km from and to points 2 m above the ground around the town
  const RegionLayout l = regionLayout(o);
  std::mt19937_64 rng(9);
  const double half = l.padHalfSize + 100;
  std::uniform_real_distribution<double> ux(l.townX - half, l.townX + half), uy(l.townY - half, l.townY + half), ul(100, 400), ua(0, 2 * std::numbers::pi);
  std::vector<query::Point3> a, e;
  while (a.size() < from.size()) {
    const double x = ux(rng), y = uy(rng), len = ul(rng), ang = ua(rng);
    const double x2 = x + len * std::cos(ang), y2 = y + len * std::sin(ang);
    const auto h1 = s.height(x, y), h2 = s.height(x2, y2);
    if (!h1 || !h2) continue;
    a.push_back({x, y, *h1 + 2});
    e.push_back({x2, y2, *h2 + 2});
  }
  std::vector<query::Obstructed> town;
  for (int threads : {1, 2}) town = row("line of sight, 0.1-0.4 km in the town, terrain + buildings and roads (Embree)", a, e, threads);
  const std::size_t n = std::min<std::size_t>(a.size(), 2000);
  const Clock c;
  std::size_t disagree = 0;
  for (std::size_t i = 0; i < n; ++i) disagree += query::lineOfSightBruteForce(s, &scene, a[i], e[i]).sight.visible != town[i].sight.visible;
  std::printf("| brute-force reference (every block, every triangle), in the town | 1 | %zu | %.3f | %.3f | %.0f | %.0f | (%zu disagree) |\n", n, c.wall(),
              c.cpu(), double(n) / c.wall(), double(n) / c.cpu(), disagree);
  std::printf("(Embree scene: %zu triangles of %zu buildings and roads, built in %.3f s)\n", scene.triangleCount(), scene.featureCount(), prepWall);
  // viewsheds with and without the buildings and roads, one thread: from the region's centre
  // (radius 0.45 x size, as the terrain rows) and from 30 m west of the town's centre (radius 500 m)
  std::printf("\n| viewshed, one thread | observer | radius (m) | eye, target (m) | wall (s) | CPU (s) | visible cells | roof cells | lines cast on the features |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  const GridGeometry& g = (*r)->grid;
  const std::pair<double, double> centre{g.cellX(g.width / 2), g.cellY(g.height / 2)}, nearTown{l.townX - 30.5, l.townY + 0.5};
  for (const auto& [where, at, radius] : {std::tuple{"region centre", centre, 0.45 * size}, std::tuple{"by the town", nearTown, 500.0}})
    for (const auto& [eyeH, targetH] : {std::pair{10.0, 2.0}, std::pair{1.8, 0.0}})
      for (const query::FeatureScene* features : {static_cast<const query::FeatureScene*>(nullptr), &scene}) {
        query::ViewshedOptions vo;
        vo.observerHeight = eyeH;
        vo.targetHeight = targetH;
        vo.radius = radius;
        vo.threads = 1;
        const Clock vc;
        const query::Viewshed v = query::viewshed(s, features, at.first, at.second, vo, true);
        std::printf("| %s | %s | %.0f | %g, %g | %.3f | %.3f | %zu | %zu | %zu |\n", features ? "terrain + buildings and roads" : "terrain only", where, radius, eyeH,
                    targetH, vc.wall(), vc.cpu(), v.visibleCells, v.roofCells, v.featureRays);
      }
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path work = fs::absolute(argc > 1 ? argv[1] : "bench-work");
  const int size = argc > 2 ? std::atoi(argv[2]) : 2000;
  const std::size_t pairs = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1000000;
  const std::size_t paths = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 40;
  fs::create_directories(work);
  const ElevationRaster r = regionDem({}, size, size);  // the south-west size x size cells of 1 m
  const fs::path dem = work / ("query_dem_" + std::to_string(size) + ".tif");
  writeElevationGeoTiff(r, dem);
  const Clock prep;
  const query::TerrainSurface s(r);
  std::printf("synthetic region %d m x %d m at 1 m; max pyramid built in %.3f s\n\n", size, size, prep.wall());

  // random lines of 0.8..1.2 km, both ends 2 m above the surface
  std::mt19937_64 rng(7);
  const GridGeometry& g = r.grid;
  std::uniform_real_distribution<double> ux(g.cellX(0), g.cellX(g.width - 1)), uy(g.cellY(g.height - 1), g.cellY(0)), ul(800, 1200),
      ua(0, 2 * std::numbers::pi);
  std::vector<query::Point3> from, to;
  while (from.size() < pairs) {
    const double x = ux(rng), y = uy(rng), l = ul(rng), a = ua(rng);
    const double x2 = x + l * std::cos(a), y2 = y + l * std::sin(a);
    const auto h1 = s.height(x, y), h2 = s.height(x2, y2);
    if (!h1 || !h2) continue;
    from.push_back({x, y, *h1 + 2});
    to.push_back({x2, y2, *h2 + 2});
  }
  std::vector<query::Sight> out(pairs);
  std::printf("| query | threads | count | wall (s) | CPU (s) | per second (wall) | per CPU second | visible |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  for (int threads : {1, 2}) {
    const Clock c;
    s.lineOfSight(from, to, out, {}, threads);
    const double wall = c.wall(), cpu = c.cpu();
    std::size_t visible = 0;
    for (const auto& q : out) visible += q.visible;
    std::printf("| line of sight, ~1 km | %d | %zu | %.3f | %.3f | %.0f | %.0f | %.1f %% |\n", threads, pairs, wall, cpu, double(pairs) / wall,
                double(pairs) / cpu, 100.0 * double(visible) / double(pairs));
  }
  {
    const std::size_t n = std::min<std::size_t>(pairs, 10000);
    const Clock c;
    std::size_t disagree = 0;
    for (std::size_t i = 0; i < n; ++i) disagree += s.lineOfSightBruteForce(from[i], to[i]).visible != out[i].visible;
    std::printf("| brute-force reference, ~1 km | 1 | %zu | %.3f | %.3f | %.0f | %.0f | (%zu disagree) |\n", n, c.wall(), c.cpu(), double(n) / c.wall(),
                double(n) / c.cpu(), disagree);
  }
  featureRows(work, size, from, to);
  {  // ground distance over the same ~1 km pairs, one thread
    const std::size_t n = std::min(pairs, paths), drapes = std::min<std::size_t>(pairs, 10000);
    Clock c;
    double length = 0;
    for (std::size_t i = 0; i < drapes; ++i) length += query::drape(s, from[i].x, from[i].y, to[i].x, to[i].y).length;
    std::printf("| draped straight path, ~1 km | 1 | %zu | %.3f | %.3f | %.0f | %.0f | (mean %.0f m) |\n", drapes, c.wall(), c.cpu(), double(drapes) / c.wall(),
                double(drapes) / c.cpu(), length / double(drapes));
    for (double limit : {30.0, 10.0}) {
      c = Clock{};
      std::size_t reachable = 0, searched = 0;
      double ratio = 0;  // shortest / draped straight
      query::PathOptions po;
      po.maxSlopeDegrees = limit;
      for (std::size_t i = 0; i < n; ++i) {
        const query::GroundPath p = query::shortestPath(s, from[i].x, from[i].y, to[i].x, to[i].y, po);
        reachable += p.reachable;
        searched += p.searchedCells;
        if (p.reachable) ratio += p.length / query::drape(s, from[i].x, from[i].y, to[i].x, to[i].y).length;
      }
      std::printf("| shortest path under %.0f degrees, ~1 km | 1 | %zu | %.3f | %.3f | %.2f | %.2f | (%zu reachable, mean %.0f cells searched, %.3f x the straight) |\n", limit,
                  n, c.wall(), c.cpu(), double(n) / c.wall(), double(n) / c.cpu(), reachable, double(searched) / double(std::max<std::size_t>(n, 1)),
                  reachable ? ratio / double(reachable) : 0.0);
    }
  }

  // viewsheds from the centre, radius 0.45 x size: a 10 m eye and 2 m targets, then a 1.8 m eye
  // and targets on the ground (query's defaults)
  const double ox = g.cellX(size / 2), oy = g.cellY(size / 2), radius = 0.45 * size;
  for (const auto& [eyeH, targetH] : {std::pair{10.0, 2.0}, std::pair{1.8, 0.0}}) {
    query::ViewshedOptions vo;
    vo.observerHeight = eyeH;
    vo.targetHeight = targetH;
    vo.radius = radius;
    std::printf("\n| viewshed (radius %.0f m, eye %g m, target %g m) | threads | wall (s) | CPU (s) | visible cells | agreement with gdal_viewshed |\n", radius,
                eyeH, targetH);
    std::printf("| --- | ---: | ---: | ---: | ---: | ---: |\n");
    query::Viewshed ours;
    for (int threads : {1, 2}) {
      vo.threads = threads;
      const Clock c;
      ours = query::viewshed(s, ox, oy, vo);
      std::printf("| theatergen (exact; %zu of %zu cells traced on their own line, %zu on its last %g m) | %d | %.3f | %.3f | %zu | |\n", ours.exactCells,
                  ours.testedCells, ours.endCells, 8 * std::fabs(g.dx), threads, c.wall(), c.cpu(), ours.visibleCells);
    }
    const fs::path gv = work / "query_gdal_viewshed.tif";
    char cmd[1024];
    std::snprintf(cmd, sizeof cmd, "gdal_viewshed -q -ox %.3f -oy %.3f -oz %g -tz %g -md %.3f -cc 0 -vv 255 -iv 0 -ov 0 '%s' '%s'", ox, oy, eyeH, targetH,
                  radius, dem.c_str(), gv.c_str());
    const double childCpu0 = childCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = std::system(cmd);
    const double gWall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), gCpu = childCpuSeconds() - childCpu0;
    if (rc != 0) {
      std::printf("| gdal_viewshed | 1 | failed (%d) | | | |\n", rc);
      return 0;
    }
    // read GDAL's result back through the project's own reader
    SourceDecl src;
    src.id = "g";
    src.path = gv;
    src.pointer = "/Sources/0";
    AcquisitionDecl acq;
    acq.source = "g";
    acq.id = "v";
    acq.args = {{"margin", 0}};
    acq.pointer = "/Populate/0";
    const auto value = acquire(acq, src);
    const auto* gr = std::get_if<std::shared_ptr<const ElevationRaster>>(&value);
    std::size_t agree = 0, both = 0, gVisible = 0;
    if (gr && *gr) {
      const int dc = int(std::lround(((*gr)->grid.x0 - g.x0) / g.dx)), dr = int(std::lround(((*gr)->grid.y0 - g.y0) / g.dy));
      for (int row = 0; row < (*gr)->grid.height; ++row)
        for (int c = 0; c < (*gr)->grid.width; ++c) {
          const int oc = c + dc, orow = row + dr;
          if (oc < 0 || orow < 0 || oc >= size || orow >= size) continue;
          if (std::hypot(g.cellX(oc) - ox, g.cellY(orow) - oy) > radius - 1) continue;
          ++both;
          const bool theirs = (*gr)->at(c, row) > 127;
          gVisible += theirs;
          agree += theirs == (ours.visible[std::size_t(orow) * std::size_t(size) + std::size_t(oc)] == 255);
        }
    }
    std::printf("| gdal_viewshed (GDAL 3.6, approximate) | 1 | %.3f | %.3f | %zu | %.4f (%zu of %zu cells) |\n", gWall, gCpu, gVisible,
                both ? double(agree) / double(both) : 0.0, agree, both);
  }
  std::printf("\n%u cores available (shared).\n", std::thread::hardware_concurrency());
  return 0;
}
