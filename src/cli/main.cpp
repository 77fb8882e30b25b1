// theatergen command line: check, build, graph, ops, synth, schema, docs, view, query, serve.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <tuple>
#include <utility>

#include "cli/app.hpp"
#include "cli/query.hpp"
#include "cli/cluster.hpp"
#include "cli/view.hpp"
#include "cli/progress.hpp"
#include "core/atomic_file.hpp"
#include "core/strings.hpp"
#include "serve/server.hpp"
#include "scene/schema.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

Variables parseVars(const std::vector<std::string>& items) {
  Variables v;
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--var '" + item + "' is not NAME=VALUE", "e.g. --var data=out/region");
    v[item.substr(0, eq)] = item.substr(eq + 1);
  }
  return v;
}

// --plugins DIR / --plugins=DIR anywhere on the command line: needed before the CLI is built,
// since the help lists the operations plugins add.
std::vector<fs::path> pluginArgs(int argc, char** argv) {
  std::vector<fs::path> dirs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--plugins" && i + 1 < argc) dirs.emplace_back(argv[++i]);
    else if (a.rfind("--plugins=", 0) == 0) dirs.emplace_back(a.substr(10));
  }
  return dirs;
}

// -q / --quiet anywhere on the command line: only errors are printed (needed before parsing, for
// the warnings of plugins loaded before the CLI is built).
bool gQuiet = false;

bool quietArg(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string a = argv[i]; a == "-q" || a == "--quiet") return true;
  return false;
}

fs::path exeDir(const char* argv0) {
  std::error_code ec;
  fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) self = fs::absolute(argv0);
  return self.parent_path();
}

// Every diagnostic; with -q, errors only.
void printDiagnostics(const Diagnostics& d) {
  for (const auto& item : d.items())
    if (!gQuiet || item.severity == Severity::Error) std::cerr << item.format() << "\n";
}

void writeText(const fs::path& path, const std::string& text) {
  AtomicFile f(path);
  f.stream() << text;
  f.commit();
}

}  // namespace

namespace {

// The operations and output formats, for the help's footer.
std::string helpFooter(const App& app) {
  std::string s = "\nOperations (use `theatergen ops NAME` for arguments):\n";
  for (const auto& d : app.operations().all()) {
    s += "  " + d.signature.name + "  " + d.signature.description + "\n";
    if (const fs::path p = app.pluginOf(d.signature.name); !p.empty()) s += "      (plugin: " + p.string() + ")\n";
  }
  s += "\nOutput formats:\n";
  for (const auto& o : app.catalog().outputs) s += "  " + o.format + " (" + join(o.extensions, ", ") + ")  " + o.description + "\n";
  return s;
}

// Every option of every subcommand, and the subcommands (set when given).
struct Command {
  CLI::App *check = nullptr, *build = nullptr, *graph = nullptr, *ops = nullptr, *synth = nullptr, *schema = nullptr,
           *docs = nullptr, *view = nullptr, *query = nullptr, *serve = nullptr;
  QueryRequest queryRequest, serveRequest;
  serve::ServeOptions serveOptions;
  std::vector<std::string> pluginDirsGiven;  // read before parsing (pluginArgs); declared so CLI11 accepts it
  std::string file, outDir, graphFormat = "text", opName, schemaOut, docsOut = "docs";
  std::vector<std::string> vars;
  bool noProbe = false, allowExec = false, noBuildCache = false, noProgress = false, graphQuality = false;
  std::string reportFile, cacheDir, buildCacheDir, maxMemory, shard;
  App::BuildOptions buildOptions;
  RegionOptions region;
  std::string synthDir;
  double heightM = 0;
  ViewOptions viewOptions;
  std::string viewPath, viewCesium, viewDescription, viewTerrain;
};

// "8G", "512M", "64k", "1000000" (bytes), "0" (no limit): binary multiples; nullopt when not a size.
std::optional<std::uint64_t> parseSize(const std::string& text) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  std::string unit = toLower(text.substr(used));
  if (!unit.empty() && unit.back() == 'b') unit.pop_back();
  if (!unit.empty() && unit.back() == 'i') unit.pop_back();
  static const std::string units = "kmgt";
  double scale = 1;
  if (unit.size() == 1 && units.find(unit[0]) != std::string::npos) scale = std::pow(1024.0, static_cast<double>(units.find(unit[0]) + 1));
  else if (!unit.empty()) return std::nullopt;
  const double bytes = v * scale;
  if (!(bytes >= 0) || bytes > 1.8e19) return std::nullopt;
  return static_cast<std::uint64_t>(bytes);
}

// "K/N" with 0 <= K < N, N >= 1.
std::optional<std::pair<int, int>> parseShard(const std::string& v) {
  const auto slash = v.find('/');
  if (slash == std::string::npos) return std::nullopt;
  try {
    std::size_t a = 0, b = 0;
    const int k = std::stoi(v.substr(0, slash), &a), n = std::stoi(v.substr(slash + 1), &b);
    if (a != slash || b != v.size() - slash - 1 || n < 1 || n > 100000 || k < 0 || k >= n) return std::nullopt;
    return std::make_pair(k, n);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

void addCheckAndBuild(CLI::App& cli, Command& c) {
  c.check = cli.add_subcommand("check", "Validate a description: every problem, with its JSON pointer and id; exit 1 on errors");
  c.check->add_option("FILE", c.file, "description file (.json)")->required();
  c.check->add_option("--var", c.vars, "set a ${NAME} variable: NAME=VALUE (repeatable)");
  c.check->add_flag("--no-probe", c.noProbe, "do not open source files (skip extent checks)");

  auto* build = c.build = cli.add_subcommand("build", "Build every output of a description");
  build->add_option("FILE", c.file, "description file (.json)")->required();
  build->add_option("-o,--output", c.outDir, "folder for relative output files (default: the description's folder)");
  build->add_option("--var", c.vars, "set a ${NAME} variable: NAME=VALUE (repeatable)");
  build->add_option("--report", c.reportFile, "also write the build report as JSON to this file");
  build->add_flag("--allow-exec", c.allowExec,
                  "let external process blocks run any program (else only those in allow_exec of ~/.config/theatergen/config.json)");
  c.check->add_flag("--allow-exec", c.allowExec, "check as if processes were allowed (no warning for them)");
  build->add_option("--cache", c.cacheDir, "download cache of geoserver sources (default: $XDG_CACHE_HOME/theatergen or ~/.cache/theatergen)");
  build->add_flag("--offline", c.buildOptions.remote.offline, "contact no server: geoserver sources are read from the download cache only");
  build->add_option("--cache-dir", c.buildCacheDir,
                    "incremental-build cache: reused data nodes and outputs (default: <output folder>/.theatergen-cache; docs/incremental.md)");
  build->add_flag("--no-cache", c.noBuildCache, "rebuild everything; neither read nor write the incremental-build cache");
  build->add_option("--shard", c.shard,
                    "build one share of the tiles of the 3DTILES outputs, K of N (0-based), into the shared output folder; a build "
                    "without --shard then reuses them and writes the rest (docs/cluster.md). Under mpirun, each rank is a share")
      ->check(CLI::Validator([](std::string& v) { return parseShard(v) ? std::string() : "not K/N with 0 <= K < N"; }, "K/N"));
  build->add_option("--threads", c.buildOptions.threads, "worker threads of tiled outputs (0 = every core)")->check(CLI::Range(0, 1024))->capture_default_str();
  build->add_flag("--no-progress", c.noProgress, "no progress output for tiled outputs");
  build->add_option("--max-memory", c.maxMemory,
                    "the most the data of one build may hold, e.g. 8G or 512M (0: no limit); each node is estimated before it is read "
                    "(default: 3/4 of the machine's memory, or of its cgroup limit)")
      ->check(CLI::Validator([](std::string& v) { return parseSize(v) ? std::string() : "not a size such as 8G, 512M or 0"; }, "SIZE"));
}

void addOthers(CLI::App& cli, Command& c) {
  c.graph = cli.add_subcommand("graph", "Print the data DAG (lineage) of a description");
  c.graph->add_option("FILE", c.file, "description file (.json)")->required();
  c.graph->add_option("--format", c.graphFormat, "text (tree per output) or dot (Graphviz)")->check(CLI::IsMember({"text", "dot"}));
  c.graph->add_option("--var", c.vars, "set a ${NAME} variable: NAME=VALUE (repeatable)");
  c.graph->add_flag("--quality", c.graphQuality,
                    "read the data and print the quality measures of every elevation, feature set and point cloud, the choices of "
                    "choose blocks and what conditions skip (docs/language.md \"Quality measures\")");
  c.graph->add_option("--cache-dir", c.buildCacheDir, "with --quality: read and store data and measures in this incremental-build cache");

  c.ops = cli.add_subcommand("ops", "List operations and their arguments");
  c.ops->add_option("NAME", c.opName, "one operation");

  auto* synth = c.synth = cli.add_subcommand("synth", "Generate the deterministic synthetic region (DEM, orthophoto, buildings, roads, LAS)");
  RegionOptions& region = c.region;
  synth->add_option("DIR", c.synthDir, "output folder")->required();
  synth->add_option("--size", region.width, "east-west size in metres")->capture_default_str();
  synth->add_option("--height", c.heightM, "north-south size in metres (default: same as --size)");
  synth->add_option("--resolution", region.resolution, "DEM cell size in metres")->capture_default_str();
  synth->add_option("--ortho-resolution", region.orthoResolution, "orthophoto pixel size in metres")->capture_default_str();
  synth->add_option("--seed", region.seed, "random seed (same seed, same files)")->capture_default_str();
  synth->add_option("--las-density", region.lasDensity, "LAS points per square metre (0: no LAS)")->capture_default_str();
  synth->add_option("--crs", region.crs, "projected CRS of the region")->capture_default_str();
  synth->add_option("--x0", region.x0, "west edge (CRS units)")->capture_default_str();
  synth->add_option("--y0", region.y0, "south edge (CRS units)")->capture_default_str();

  c.schema = cli.add_subcommand("schema", "Print the JSON Schema of the description language (for editors)");
  c.schema->add_option("-o,--output", c.schemaOut, "write to this file instead of stdout");

  c.docs = cli.add_subcommand("docs", "Write docs/operations.md from the operation declarations");
  c.docs->add_option("-o,--output", c.docsOut, "folder")->capture_default_str();

  auto* query = c.query = cli.add_subcommand("query", "Ask a theater's full-resolution terrain: height at a point, line of sight, viewshed, ground distance (JSON on stdout)");
  QueryRequest& q = c.queryRequest;
  query->add_option("THEATER", q.description, "the theater's description (.json), or a built theater: its output folder, a .glb or a tileset.json")->required();
  query->add_option("KIND", q.params.kind, "height, los, viewshed, distance or features")->required()->check(CLI::IsMember({"height", "los", "viewshed", "distance", "features"}));
  query->add_option("-o,--output", q.outDir, "the built output folder: its build cache answers without reading the DEM again");
  query->add_option("--terrain", q.terrain, "elevation data id (default: the description's only one)");
  query->add_option("--model", q.model, "model data id whose buildings and roads block sight lines and answer height and features (default: the only output model with them; none: terrain only)");
  query->add_option("--box", q.params.box, "features: XMIN,YMIN,XMAX,YMAX")->delimiter(',');
  query->add_option("--landcover", q.landcover, "height: also the land cover class and properties at the point, from this model (made by addLandCover)");
  query->add_option("--var", c.vars, "set a ${NAME} variable: NAME=VALUE (repeatable)");
  query->add_option("--at", q.params.at, "X,Y in the terrain's CRS (height, viewshed)")->delimiter(',');
  query->add_option("--from", q.params.from, "X,Y,Z: the line's first point (los); X,Y: the path's (distance)")->delimiter(',');
  query->add_option("--to", q.params.to, "X,Y,Z: its last point (los); X,Y (distance)")->delimiter(',');
  query->add_option("--crs", q.params.crs, "the CRS of the points (EPSG:4326 lon,lat, a PROJ string; default: the terrain's); with heights (EPSG:4979, a compound CRS) their Z too");
  query->add_option("--max-slope", q.params.maxSlope, "distance: steepest slope the shortest path may take, degrees")->capture_default_str();
  query->add_flag("--above-ground", q.params.aboveGround, "los: Z are metres above the surface (the one --above names)");
  query->add_option("--above", q.params.above, "los --above-ground (implied), viewshed heights: above the top surface (the roof or road at the point, else the terrain; the default with buildings and roads) or the terrain")
      ->check(CLI::IsMember({"top", "terrain"}));
  query->add_flag("--curvature", q.params.curvature, "allow for the Earth's curvature and refraction");
  query->add_option("--refraction", q.params.refraction, "refraction coefficient with --curvature")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  query->add_option("--radius", q.params.radius, "viewshed radius, metres");
  query->add_option("--observer-height", q.params.observerHeight, "viewshed: eye height above the surface, metres")->capture_default_str();
  query->add_option("--target-height", q.params.targetHeight, "viewshed: target height above the surface, metres")->capture_default_str();
  query->add_option("--out", q.out, "viewshed: GeoTIFF to write (255 visible, 0 hidden or out of range); distance: the path's GeoJSON");
  query->add_option("--overlay", q.overlay, "viewshed: also write its draped overlay, a GLB (green visible, red hidden cells within the radius; docs/queries.md)");
  query->add_option("--overlay-origin", q.params.overlayOrigin, "viewshed: X,Y,Z (in --crs) of the overlay's frame, the theater's origin (default: the observer's ground point)")->delimiter(',');
  query->add_option("--overlay-lift", q.params.overlayLift, "viewshed: metres the overlay lies over the surface (0..100)")->capture_default_str();

  auto* srv = c.serve = cli.add_subcommand("serve", "Serve a theater's queries (height, los, viewshed) as JSON over HTTP on 127.0.0.1, with an OpenAPI document and its output folder's files");
  srv->add_option("THEATER", c.serveRequest.description, "the theater's description (.json), or a built theater: its output folder, a .glb or a tileset.json")->required();
  srv->add_option("-o,--output", c.serveRequest.outDir, "the built output folder: its build cache gives the terrain, its files are served under /files/");
  srv->add_option("--terrain", c.serveRequest.terrain, "elevation data id (default: the description's only one)");
  srv->add_option("--landcover", c.serveRequest.landcover, "/height: also the land cover class and properties at the point, from this model (made by addLandCover)");
  srv->add_option("--model", c.serveRequest.model, "model data id whose buildings and roads block sight lines and answer height and /features (default: the only output model with them; none: terrain only)");
  srv->add_option("--var", c.vars, "set a ${NAME} variable: NAME=VALUE (repeatable)");
  srv->add_option("--port", c.serveOptions.port, "TCP port (0: any free port; the URL printed says which)")->capture_default_str();
  srv->add_option("--host", c.serveOptions.host, "address to listen on (keep the loopback unless you mean to share it)")->capture_default_str();
  srv->add_option("--threads", c.serveOptions.threads, "workers: connections served at once")->capture_default_str()->check(CLI::Range(1, 256));

  auto* view = c.view = cli.add_subcommand("view", "Serve an output folder (tileset.json, quantized-mesh layer.json or GLB files) on 127.0.0.1 with a CesiumJS globe page");
  view->add_option("PATH", c.viewPath, "output folder, tileset.json, layer.json or .glb")->required();
  view->add_option("--port", c.viewOptions.port, "TCP port (0: any free port; the URL printed says which)")->capture_default_str();
  view->add_option("--host", c.viewOptions.host, "address to listen on (keep the loopback unless you mean to share it)")->capture_default_str();
  view->add_option("--description", c.viewDescription, "the theater's description (.json): adds the line-of-sight tool, answered from its terrain (the output folder's build cache, as `serve`)");
  view->add_option("--terrain", c.viewTerrain, "with --description: elevation data id (default: the description's only one)");
  view->add_option("--var", c.vars, "with --description: set a ${NAME} variable: NAME=VALUE (repeatable)");
  view->add_option("--cesium", c.viewCesium, "CesiumJS Build/Cesium folder (default: tools/node_modules/cesium/Build/Cesium, $THEATERGEN_CESIUM)");
}

int runCheck(const App& app, const Command& c) {
  Diagnostics d;
  app.check(c.file, parseVars(c.vars), d, !c.noProbe);
  printDiagnostics(d);
  if (d.hasErrors()) {
    std::cerr << c.file << ": " << d.errorCount() << " error(s)\n";
    return 1;
  }
  if (!gQuiet) std::cout << c.file << ": ok\n";
  return 0;
}

// One build (or one share of it: options.shards > 1); 0 when it succeeded.
int buildOnce(const App& app, const Command& c, const App::BuildOptions& options, bool writeReport) {
  Diagnostics d;
  try {
    const auto report = app.build(c.file, c.outDir, parseVars(c.vars), d, options);
    printDiagnostics(d);
    if (!gQuiet) {
      std::cout << "built " << c.file;
      if (options.shards > 1) std::cout << " (share " << options.shard << " of " << options.shards << ")";
      std::cout << "\n" << report.toText();
    }
    if (writeReport && !c.reportFile.empty()) writeText(c.reportFile, report.toJson().dump(2) + "\n");
    return 0;
  } catch (const Error& e) {
    printDiagnostics(d);
    printDiagnostics(e.diagnostics());
    std::cerr << "build failed: " << e.diagnostics().errorCount() << " error(s)\n";
    return 1;
  }
}

// A build, a share of one (--shard), or under mpirun a share per rank, then rank 0 finishes it
// (cli/cluster.hpp).
int runBuild(const App& app, Command& c, const Cluster& cluster) {
  App::BuildOptions& o = c.buildOptions;
  o.remote.cacheDir = c.cacheDir;
  o.incremental = !c.noBuildCache;
  o.cacheDir = c.buildCacheDir;
  o.maxMemory = c.maxMemory.empty() ? App::defaultMaxMemory() : *parseSize(c.maxMemory);
  if (!c.noProgress && !gQuiet) o.progress = TileProgressPrinter();
  if (!c.shard.empty()) std::tie(o.shard, o.shards) = *parseShard(c.shard);
  const ClusterRank& me = cluster.self();
  if (me.size <= 1 || o.shards > 1) return buildOnce(app, c, o, true);
  App::BuildOptions share = o;
  share.shard = me.rank;
  share.shards = me.size;
  const int rc = buildOnce(app, c, share, false);
  const bool everyShare = cluster.allDone(rc == 0);
  if (me.rank != 0) return rc;
  // rank 0 finishes: every tile a share built is reused, those of a failed share are built here
  if (!everyShare && !gQuiet) std::cerr << "note: a share failed; rank 0 builds its tiles too\n";
  return buildOnce(app, c, o, true);
}

int runGraph(const App& app, const Command& c) {
  Diagnostics d;
  const Scene scene = app.check(c.file, parseVars(c.vars), d, false);
  if (d.hasErrors()) {
    printDiagnostics(d);
    return 1;
  }
  const DataGraph g = DataGraph::fromScene(scene, app.catalog());
  if (!c.graphQuality) {
    std::cout << (c.graphFormat == "dot" ? g.toDot() : g.toText());
    return 0;
  }
  App::BuildOptions o;
  o.incremental = !c.buildCacheDir.empty();
  o.cacheDir = c.buildCacheDir;
  Diagnostics qd;
  try {
    const Json q = app.measure(c.file, parseVars(c.vars), qd, o);
    printDiagnostics(qd);
    for (const auto& n : q["nodes"]) {
      std::cout << n["id"].get<std::string>() << ": ";
      if (n["status"] == "skipped") std::cout << "skipped: " << n["reason"].get<std::string>() << "\n";
      else std::cout << n["quality"].dump() << "\n";
      if (n.contains("decision")) std::cout << "  decision: " << n["decision"].dump() << "\n";
    }
  } catch (const Error& e) {
    printDiagnostics(e.diagnostics());
    return 1;
  }
  return 0;
}

int runSynth(Command& c) {
  RegionOptions& region = c.region;
  region.height = c.heightM > 0 ? c.heightM : region.width;
  const RegionFiles files = generateRegion(region, c.synthDir);
  if (gQuiet) return 0;
  std::cout << "synthetic region (" << region.width << " m x " << region.height << " m, " << region.resolution << " m, " << region.crs
            << ") written to " << fs::absolute(c.synthDir).string() << "\n";
  for (const auto& p : {files.dem, files.ortho, files.buildings, files.roads, files.las})
    if (!p.empty()) std::cout << "  " << p.string() << "\n";
  return 0;
}

// theatergen serve: the terrain loaded once, then served until SIGINT / SIGTERM (exit 0).
int runServe(const App& app, Command& c) {
  Diagnostics d;
  c.serveRequest.vars = parseVars(c.vars);
  resolveTheater(c.serveRequest);
  std::string id;
  const auto raster = loadTerrain(app, c.serveRequest, d, id, &c.serveOptions.pointsCrs);
  const query::TerrainSurface surface(*raster);
  const auto features = loadFeatures(app, c.serveRequest, *raster, d);
  c.serveOptions.files = c.serveRequest.outDir;
  c.serveOptions.features = features.get();
  std::vector<std::uint8_t> blocked;
  if (features) blocked = features->obstacleMask(raster->grid);  // shortest paths go round the buildings and water
  c.serveOptions.blocked = blocked;
  const auto covered = loadLandCover(app, c.serveRequest, *raster, id, d);
  if (covered) {
    c.serveOptions.landCover = covered->landCover.get();
    c.serveOptions.landCoverFrame = covered->frame;
  }
  printDiagnostics(d);
  serve::Server server(id, surface, c.serveOptions);
  const int port = server.bind();
  if (features)
    std::cout << "with the buildings and roads of '" << features->id() << "' (" << features->featureCount() << " features, " << features->triangleCount()
              << " triangles; " << features->waterMeshCount() << " water meshes)" << std::endl;
  std::cout << "serving the terrain '" << id << "' at http://" << c.serveOptions.host << ":" << port << "/ (OpenAPI: /openapi.json; Ctrl-C to stop)"
            << std::endl;
  server.runUntilSignal();
  if (!gQuiet) std::cout << "stopped" << std::endl;
  return 0;
}

// Runs the subcommand given.
int run(App& app, Command& c, const Cluster& cluster) {
  app.setAllowExec(c.allowExec);
  if (*c.check) return runCheck(app, c);
  if (*c.build) return runBuild(app, c, cluster);
  if (*c.view) {
    c.viewOptions.path = c.viewPath;
    c.viewOptions.cesiumDir = c.viewCesium;
    const std::string path = c.viewPath;
    c.viewOptions.onListening = [path](const std::string& url) {
      std::cout << "serving " << fs::absolute(path).lexically_normal().string() << " at " << url << " (Ctrl-C to stop)" << std::endl;
    };
    std::shared_ptr<const ElevationRaster> raster;
    std::optional<query::TerrainSurface> surface;
    if (!c.viewDescription.empty()) {  // the line-of-sight tool's terrain, loaded as `serve` does
      QueryRequest r;
      r.description = c.viewDescription;
      r.terrain = c.viewTerrain;
      std::error_code ec;
      r.outDir = (fs::is_directory(c.viewPath, ec) ? fs::path(c.viewPath) : fs::path(c.viewPath).parent_path()).string();
      r.vars = parseVars(c.vars);
      Diagnostics d;
      raster = loadTerrain(app, r, d, c.viewOptions.terrainId);
      printDiagnostics(d);
      surface.emplace(*raster);
      c.viewOptions.surface = &*surface;
    }
    serveView(c.viewOptions);
    return 0;
  }
  if (*c.graph) return runGraph(app, c);
  if (*c.serve) return runServe(app, c);
  if (*c.query) {
    Diagnostics d;
    c.queryRequest.vars = parseVars(c.vars);
    resolveTheater(c.queryRequest);
    const Json answer = runQuery(app, c.queryRequest, d);
    printDiagnostics(d);
    std::cout << answer.dump(2) << "\n";
    return 0;
  }
  if (*c.ops) {
    std::cout << app.operationsHelp(c.opName);
    return 0;
  }
  if (*c.synth) return runSynth(c);
  if (*c.schema) {
    const std::string text = sceneSchema(app.catalog()).dump(2) + "\n";
    if (c.schemaOut.empty()) std::cout << text;
    else writeText(c.schemaOut, text);
    return 0;
  }
  if (*c.docs) {
    writeText(fs::path(c.docsOut) / "operations.md", app.operationsMarkdown());
    if (!gQuiet) std::cout << "wrote " << (fs::path(c.docsOut) / "operations.md").string() << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Cluster cluster(argc, argv);  // MPI_Init inside an MPI job, before the arguments are read
  try {
    App app;
    {
      const auto given = pluginArgs(argc, argv);
      Diagnostics pd;
      gQuiet = quietArg(argc, argv);
      app.loadPlugins(pluginDirs(given, exeDir(argv[0])), given, pd);
      printDiagnostics(pd);
    }
    CLI::App cli{"theatergen: simulation-ready 3D operational theaters from one JSON description"};
    cli.require_subcommand(1);
    cli.fallthrough();
    Command c;
    cli.add_option("--plugins", c.pluginDirsGiven,
                   "folder of plugins to load (repeatable; also $THEATERGEN_PLUGIN_PATH, default <exe dir>/../lib/theatergen/plugins)");
    bool quiet = false;  // read before parsing (quietArg); declared so CLI11 accepts it anywhere
    cli.add_flag("-q,--quiet", quiet, "print errors only: no warnings, notes, progress, build report or \"ok\"");
    cli.footer(helpFooter(app));
    addCheckAndBuild(cli, c);
    addOthers(cli, c);
    cli.set_version_flag("--version", std::string("theatergen ") + TG_VERSION + ", " + clusterSupport());
    try {
      cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      // --help and --version exit 0; every usage error exits 2 (CLI11's own codes are 100+)
      const int rc = cli.exit(e);
      return rc == 0 ? 0 : 2;
    }
    return run(app, c, cluster);
  } catch (const Error& e) {
    printDiagnostics(e.diagnostics());
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "theatergen: internal error: " << e.what() << "\n";
    return 2;
  }
}
