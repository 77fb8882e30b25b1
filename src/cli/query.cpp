// `theatergen query` (cli/query.hpp).
#include "cli/query.hpp"

#include <algorithm>

#include "core/atomic_file.hpp"
#include "core/strings.hpp"
#include "graph/node_cache.hpp"
#include "io/writers.hpp"
#include "query/geographic.hpp"
#include "query/terrain_query.hpp"
#include "serve/server.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

App::BuildOptions cacheOptions(const QueryRequest& q) {
  App::BuildOptions options;
  if (!q.outDir.empty()) {
    options.incremental = true;
    options.cacheDir = fs::path(q.outDir) / ".theatergen-cache";
  }
  options.maxMemory = App::defaultMaxMemory();
  return options;
}

// Data `id` of the theater: from the built theater's node cache (when it answers from it), else
// evaluated from the description through the output folder's cache. Sets `resolved` to the id.
DataValue dataOf(const App& app, const QueryRequest& q, const std::string& id, Diagnostics& diags, std::string* resolved = nullptr) {
  if (q.built && q.built->model) {
    std::string problem;
    const auto v = NodeCache::loadNamed(q.built->cacheDir, id, &problem);
    if (!problem.empty()) diags.warning("", id, problem);
    if (!v)
      throw Error("the build cache of '" + q.built->folder.string() + "' holds no data '" + id + "'",
                  "name data of the theater (it was made of " + join(q.built->data, ", ") + "), or give the description: theatergen query THEATER.json KIND -o DIR");
    if (resolved) *resolved = id;
    return *v;
  }
  return app.evaluate(q.description, id, q.vars, diags, cacheOptions(q), resolved);
}

template <class T>
std::shared_ptr<const T> cachedAs(const BuiltTheater& b, const std::string& id) {
  const auto v = NodeCache::loadNamed(b.cacheDir, id);
  const auto* p = v ? std::get_if<std::shared_ptr<const T>>(&*v) : nullptr;
  return p ? *p : nullptr;
}

}  // namespace

void resolveTheater(QueryRequest& q) {
  if (!isBuiltTheater(q.description)) return;
  auto b = std::make_shared<BuiltTheater>(readBuiltTheater(q.description));
  if (q.outDir.empty()) q.outDir = b->cacheDir.parent_path().string();
  std::string terrain = q.terrain;
  if (terrain.empty() && b->model) terrain = b->model->terrain.source;
  if (b->model && (terrain.empty() || !cachedAs<ElevationRaster>(*b, terrain))) b->model.reset();  // the cache alone cannot answer
  std::error_code ec;
  if (!b->model) {
    if (b->description.empty() || !fs::is_regular_file(b->description, ec))
      throw Error("'" + b->file.string() + "' cannot be answered: its folder has no build cache holding its terrain and model (" +
                      (b->cacheDir / "ids.json").string() + " naming " + join(b->data, ", ") + ") and the description it was built from (" +
                      (b->description.empty() ? std::string("none recorded") : "'" + b->description.string() + "'") + ") is not there",
                  "build it with the cache kept (theatergen build THEATER.json -o DIR, without --no-cache), or give the description: "
                  "theatergen query THEATER.json KIND -o DIR");
    q.description = b->description.string();  // the recipe the model carries: its description, through the folder's cache
  } else if (q.terrain.empty()) {
    q.terrain = terrain;
  }
  q.built = std::move(b);
}

std::shared_ptr<const ElevationRaster> loadTerrain(const App& app, const QueryRequest& q, Diagnostics& diags, std::string& id, std::string* pointsCrs) {
  const DataValue value = dataOf(app, q, q.terrain, diags, &id);
  const auto* raster = std::get_if<std::shared_ptr<const ElevationRaster>>(&value);
  if (!raster || !*raster) throw Error("data '" + id + "' is not elevation data", "name an elevation raster with --terrain");
  if (!(*raster)->crs.isGeographic()) return *raster;
  if (!pointsCrs)
    throw Error("data '" + id + "' is in degrees (" + (*raster)->crs.name() + ") and this command needs a projected CRS",
                "reproject it in the description (a Populate with a projected \"crs\")");
  const auto code = (*raster)->crs.epsgCode();
  *pointsCrs = code ? *code : (*raster)->crs.definition();  // points in longitude, latitude by default
  return std::make_shared<const ElevationRaster>(query::projectedTerrain(**raster));
}

std::shared_ptr<const Model> loadLandCover(const App& app, const QueryRequest& q, const ElevationRaster& raster, const std::string& terrainId,
                                           Diagnostics& diags) {
  if (q.landcover.empty()) return nullptr;
  const DataValue value = dataOf(app, q, q.landcover, diags);
  const auto* model = std::get_if<std::shared_ptr<const Model>>(&value);
  if (!model || !*model || !(*model)->landCover)
    throw Error("data '" + q.landcover + "' is not a model with land cover", "name the data made by addLandCover with --landcover");
  if (!(*model)->frame.crs.empty() && !raster.crs.empty() && !(*model)->frame.crs.equivalentTo(raster.crs))
    throw Error("the land cover of '" + q.landcover + "' is in another CRS than terrain '" + terrainId + "'",
                "give --terrain the elevation data the land-covered model was meshed from");
  return *model;
}

std::unique_ptr<query::FeatureScene> loadFeatures(const App& app, const QueryRequest& q, const ElevationRaster& terrain, Diagnostics& diags) {
  if (q.model == "none") return nullptr;
  std::string id = q.model;
  if (id.empty() && q.built && q.built->model) {  // the model the built file was made of, when it has buildings or roads
    const bool has = std::any_of(q.built->model->meshes.begin(), q.built->model->meshes.end(),
                                 [](const Mesh& m) { return (m.role == MeshRole::Buildings || m.role == MeshRole::Roads) && m.triangleCount() > 0; });
    if (!has) return nullptr;
    id = q.built->modelId;
  }
  if (id.empty()) {
    const auto models = app.featureModels(q.description, q.vars, diags);
    if (models.empty()) return nullptr;
    if (models.size() > 1)
      throw Error("the description outputs several models with buildings or roads: " + join(models, ", "), "name one with --model (or --model none: terrain only)");
    id = models.front();
  }
  const DataValue value = dataOf(app, q, id, diags);
  const auto* model = std::get_if<std::shared_ptr<const Model>>(&value);
  if (!model || !*model) throw Error("data '" + id + "' is not a model", "name a model made by addBuildingsToMesh or addRoadsToMesh with --model");
  if (!(*model)->frame.crs.empty() && !terrain.crs.empty() && !(*model)->frame.crs.equivalentTo(terrain.crs))
    throw Error("the model '" + id + "' is in another CRS than the terrain", "give --terrain the elevation data the model was meshed from");
  return std::make_unique<query::FeatureScene>(*model, id);
}

Json runQuery(const App& app, const QueryRequest& q, Diagnostics& diags) {
  if (q.params.kind == "viewshed" && q.out.empty()) throw Error("viewshed needs --out FILE.tif");
  if (q.overlay.empty() && (!q.params.overlayOrigin.empty() || q.params.overlay))
    throw Error("--overlay-origin needs --overlay FILE.glb", "name the GLB to write the draped overlay to");
  std::string id, pointsCrs;
  const auto raster = loadTerrain(app, q, diags, id, &pointsCrs);
  const query::TerrainSurface surface(*raster);
  query::Terrain terrain{id, surface};
  terrain.pointsCrs = pointsCrs;
  const auto features = loadFeatures(app, q, *raster, diags);
  terrain.features = features.get();
  std::vector<std::uint8_t> blocked;
  if (features && q.params.kind == "distance") {  // the shortest path goes round the buildings and water
    blocked = features->obstacleMask(raster->grid);
    terrain.blocked = blocked;
  }
  const std::shared_ptr<const Model> covered = loadLandCover(app, q, *raster, id, diags);
  if (covered) {
    terrain.landCover = covered->landCover.get();
    terrain.landCoverFrame = covered->frame;
  }
  query::QueryParams params = q.params;
  params.overlay = !q.overlay.empty() && params.kind == "viewshed";
  query::Answer a = query::answer(terrain, params, {}, 0);
  if (a.viewshed) {
    writeImage(*a.viewshed, q.out);
    a.json["file"] = q.out;
  }
  if (a.overlay) {
    serve::writeOverlayGlb(*a.overlay, q.overlay);
    a.json["overlay"]["file"] = q.overlay;
  }
  if (a.json.contains("path") && !q.out.empty()) {
    AtomicFile f(q.out);
    f.stream() << a.json["path"].dump(1) << "\n";
    f.commit();
    a.json.erase("path");
    a.json["file"] = q.out;
  }
  return a.json;
}

}  // namespace tg
