// `theatergen query` (cli/query.hpp).
#include "cli/query.hpp"

#include "core/atomic_file.hpp"
#include "core/strings.hpp"
#include "io/writers.hpp"
#include "query/terrain_query.hpp"
#include "serve/server.hpp"

namespace tg {
namespace fs = std::filesystem;

std::shared_ptr<const ElevationRaster> loadTerrain(const App& app, const QueryRequest& q, Diagnostics& diags, std::string& id) {
  App::BuildOptions options;
  if (!q.outDir.empty()) {
    options.incremental = true;
    options.cacheDir = fs::path(q.outDir) / ".theatergen-cache";
  }
  options.maxMemory = App::defaultMaxMemory();
  const DataValue value = app.evaluate(q.description, q.terrain, q.vars, diags, options, &id);
  const auto* raster = std::get_if<std::shared_ptr<const ElevationRaster>>(&value);
  if (!raster || !*raster) throw Error("data '" + id + "' is not elevation data", "name an elevation raster with --terrain");
  if ((*raster)->crs.isGeographic())
    throw Error("data '" + id + "' is in degrees (" + (*raster)->crs.name() + "); queries need a projected CRS for now",
                "reproject it in the description (a Populate with a projected \"crs\")");
  return *raster;
}

std::shared_ptr<const Model> loadLandCover(const App& app, const QueryRequest& q, const ElevationRaster& raster, const std::string& terrainId,
                                           Diagnostics& diags) {
  if (q.landcover.empty()) return nullptr;
  App::BuildOptions options;
  if (!q.outDir.empty()) {
    options.incremental = true;
    options.cacheDir = fs::path(q.outDir) / ".theatergen-cache";
  }
  std::string modelId;
  const DataValue value = app.evaluate(q.description, q.landcover, q.vars, diags, options, &modelId);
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
  if (id.empty()) {
    const auto models = app.featureModels(q.description, q.vars, diags);
    if (models.empty()) return nullptr;
    if (models.size() > 1)
      throw Error("the description outputs several models with buildings or roads: " + join(models, ", "), "name one with --model (or --model none: terrain only)");
    id = models.front();
  }
  App::BuildOptions options;
  if (!q.outDir.empty()) {
    options.incremental = true;
    options.cacheDir = fs::path(q.outDir) / ".theatergen-cache";
  }
  options.maxMemory = App::defaultMaxMemory();
  const DataValue value = app.evaluate(q.description, id, q.vars, diags, options);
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
  std::string id;
  const auto raster = loadTerrain(app, q, diags, id);
  const query::TerrainSurface surface(*raster);
  query::Terrain terrain{id, surface};
  const auto features = loadFeatures(app, q, *raster, diags);
  terrain.features = features.get();
  std::vector<std::uint8_t> blocked;
  if (features && q.params.kind == "distance") {  // the shortest path goes round the buildings
    blocked = features->buildingMask(raster->grid);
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
