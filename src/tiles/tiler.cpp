// The tileset tiler: OGC 3D Tiles 1.1 quadtrees of a terrain (tiles/tiles.hpp writeTileset).
//
// Paper (Operational theater generation by a descriptive language): Table 1 ("Full large
// zone" 3 h 15 min as one file) and section 5 (perspectives: 3D Tiles "allowing georeferenced
// tiling"). Terrain meshing: terrain/heightfield.hpp (thesis 5.1 grid and the error-bounded
// adaptive mesher, whose block borders are simplified as shared 1D polylines — the property
// that makes independently meshed tiles crack-free here).
//
// In named phases: plan the quadtree (leaf side, levels, the tiles of each level), key the
// settings (resume records of an interrupted build are reused only with the same key), cut the
// overlay (buildings and roads over the levels, other meshes into leaves), build every level from the leaves up
// (each tile: its samples, its terrain and skirt, draped, its buildings grounded on it and its roads
// laid on it, placed in
// ENU, one GLB written with its record), then write tileset.json (tileset_writer.hpp).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "core/hash.hpp"
#include "core/parallel.hpp"
#include "export/gltf.hpp"
#include "terrain/drape.hpp"
#include "tiles/tile_instances.hpp"
#include "terrain/landcover.hpp"
#include "tiles/tile_parts.hpp"
#include "tiles/tile_records.hpp"
#include "tiles/tile_water.hpp"
#include "tiles/tileset_writer.hpp"
#include "tiles/tiles.hpp"

namespace tg {
namespace fs = std::filesystem;
using namespace tiling;

namespace {

constexpr double kFoundation = 0.1;  // metres of wall below a tile's terrain, as addBuildingsToMesh does
constexpr double kRoadClearance = 0.05;  // metres a road drawn at a coarse level stays above that level's terrain

struct TileId {
  int x, y;
};

// The quadtree over the area: leaf tiles of N x N sample intervals, levels 0 (root) to D
// (leaves), a level-l tile sampling every 2^(D-l)-th cell. Only tiles with at least 2 x 2
// samples inside the grid exist.
struct Quadtree {
  GridGeometry full;
  int W = 0, H = 0, N = 0, D = 0;
  double cellMetres = 0;
  std::vector<std::vector<TileId>> tiles;  // per level
  std::size_t total = 0;

  [[nodiscard]] Window window(int level, int x, int y) const {
    const int s = 1 << (D - level);
    Window w;
    w.stride = s;
    w.col0 = x * N * s;
    w.row0 = y * N * s;
    w.nx = std::min(N, (W - 1) / s - x * N) + 1;
    w.ny = std::min(N, (H - 1) / s - y * N) + 1;
    return w;
  }
  // The leaf holding map point (x, y), as y * 2^31 + x; -1 off the area.
  [[nodiscard]] long long leafKey(double x, double y) const {
    const double c = (x - full.x0) / full.dx - 0.5, r = (y - full.y0) / full.dy - 0.5;
    if (!(c >= -0.5 && r >= -0.5 && c <= W - 0.5 && r <= H - 0.5)) return -1;
    const long long tx = std::clamp<long long>(static_cast<long long>(std::floor(c / N)), 0, std::max(0, (W - 2) / N));
    const long long ty = std::clamp<long long>(static_cast<long long>(std::floor(r / N)), 0, std::max(0, (H - 2) / N));
    return ty * (1ll << 31) + tx;
  }
  // The level-`level` tile holding map point (x, y), as y * 2^31 + x; -1 off the area.
  [[nodiscard]] long long tileKey(int level, double x, double y) const {
    const long long leaf = leafKey(x, y);
    if (leaf < 0) return -1;
    const int up = D - level;
    return ((leaf >> 31) >> up) * (1ll << 31) + ((leaf & ((1ll << 31) - 1)) >> up);
  }
  // The side of a level-`level` tile, metres.
  [[nodiscard]] double side(int level) const { return std::ldexp(N * cellMetres, D - level); }
};

bool hasNoData(const std::vector<float>& z) {
  return std::any_of(z.begin(), z.end(), [](float v) { return std::isnan(v); });
}

long long keyOf(TileId id) { return static_cast<long long>(id.y) * (1ll << 31) + id.x; }

// The content box grows by every instance: from just below its base to its top (SCALE up is its
// height), its crown (at most half a unit wide each side: vegetation_models.hpp) around it.
void addInstanceBox(Box& box, const InstanceSet& set) {
  for (const Instance& in : set.instances) {
    const double r = 0.5 * std::max(in.scale[0], in.scale[1]);
    const double lo[3] = {in.position[0] - r, in.position[1] - r, in.position[2] - 0.1 * in.scale[2]};
    const double hi[3] = {in.position[0] + r, in.position[1] + r, in.position[2] + in.scale[2]};
    box.add(lo);
    box.add(hi);
  }
}

Quadtree planQuadtree(const HeightSampler& dem, const LocalFrame& frame, const TilesetOptions& options) {
  Quadtree q;
  q.full = dem.grid();
  q.W = q.full.width;
  q.H = q.full.height;
  const int W = q.W, H = q.H;
  if (W < 2 || H < 2) throw Error("the elevation raster has " + std::to_string(W) + " x " + std::to_string(H) + " cells; tiles need at least 2 x 2");
  q.cellMetres = cellMetres(dem, frame);
  const int span = std::max(W, H) - 1;  // sample intervals across the area
  int N = options.tileCells;
  if (N <= 0 && options.tileSize > 0) N = static_cast<int>(std::lround(options.tileSize / q.cellMetres));
  if (N <= 0 && options.levels > 0) N = static_cast<int>(std::ceil(span / std::ldexp(1.0, options.levels - 1)));
  if (N <= 0) N = options.gltf.compress ? kCompressedTileCells : kTileCells;
  N = std::max(N + (N % 2), 2);  // even: a parent's samples are every second sample of its children
  int D = 0;
  while (static_cast<long long>(N) << D < span) ++D;
  if (options.levels > 0 && options.levels - 1 > D) D = options.levels - 1;
  if (D > 20) throw Error("too many tile levels (" + std::to_string(D + 1) + ")", "raise the tile size");
  q.N = N;
  q.D = D;
  q.tiles.resize(std::size_t(D) + 1);
  for (int l = 0; l <= D; ++l) {
    const long long cover = static_cast<long long>(N) << (D - l);
    for (int y = 0; static_cast<long long>(y) * cover < H - 1; ++y)
      for (int x = 0; static_cast<long long>(x) * cover < W - 1; ++x) q.tiles[std::size_t(l)].push_back({x, y});
    q.total += q.tiles[std::size_t(l)].size();
  }
  return q;
}

// Settings key: a tile record from an earlier build is reused only if it matches.
std::string settingsKey(const Quadtree& q, const LocalFrame& frame, const TilesetOptions& options) {
  const GridGeometry& full = q.full;
  Json settingsJson = {{"grid", {q.W, q.H, full.x0, full.y0, full.dx, full.dy}}, {"crs", frame.crs.wkt()}, {"vunit", frame.vunit},
                       {"N", q.N}, {"D", q.D}, {"max_error", options.maxError}, {"skirt", options.skirtDepth},
                       {"image", options.image ? Json{options.image->grid.width, options.image->grid.height, options.image->grid.x0,
                                                      options.image->grid.y0, options.image->pixels.size()}
                                               : Json()},
                       {"drape", {options.drape.maxSize, options.drape.format, options.drape.quality}},
                       {"texture", {options.gltf.textureFormat, options.gltf.jpegQuality, options.gltf.maxTextureSize}},
                       {"compress", {options.gltf.compress, options.gltf.webpFallback}},
                       {"overlay", options.overlay ? Json(options.overlay->triangleCount()) : Json()}, {"identity", options.identity},
                       {"georeference", options.gltf.extras.value("georeference", Json())}, {"version", 8}};
  if (options.overlay && std::any_of(options.overlay->meshes.begin(), options.overlay->meshes.end(), [](const Mesh& m) { return m.role == MeshRole::Water; }))
    settingsJson["water"] = "every level";  // only then: earlier tiles held water at the leaves only
  if (options.landCover) {  // only then: the key of every build without land cover is unchanged
    std::string layers;  // each layer's name and classes (one layer: its classes alone, as before layers)
    for (const auto& l : options.landCover->layers)
      layers += (options.landCover->layers.size() > 1 && l.table ? l.table->name : "") + std::string(l.classes.begin(), l.classes.end());
    settingsJson["landcover"] = {options.landCover->grid.width, options.landCover->grid.height, options.landCover->grid.x0,
                                 options.landCover->grid.y0, options.landCover->grid.dx, hashBytes(layers),
                                 "mode per level"};  // coarse levels downsampled (older tiles held full-resolution crops)
  }
  return hashBytes(settingsJson.dump());
}

void propagateNoData(const Quadtree& q, std::vector<std::map<std::pair<int, int>, bool>>& out);

// Per level, every tile and whether it may hold NoData, before any leaf is built (a share of a
// build, whose neighbours another process builds): a leaf when one of its samples is NoData (a
// first read of every leaf window, unless `recorded` knows: the record of a leaf an earlier
// process built, -1 when there is none), a coarser tile when one of its children may (its
// samples are some of theirs). A function of the global lattice only (Tiler::keptSides).
std::vector<std::map<std::pair<int, int>, bool>> noDataTiles(const HeightSampler& dem, const Quadtree& q, int threads,
                                                             const std::function<int(TileId)>& recorded) {
  std::vector<std::map<std::pair<int, int>, bool>> out(std::size_t(q.D) + 1);
  const auto& leaves = q.tiles[std::size_t(q.D)];
  std::vector<char> leafHas(leaves.size(), 0);
  parallelFor<NoState>(leaves.size(), threads, [&](std::size_t k, NoState&) {
    const int known = recorded(leaves[k]);
    if (known >= 0) {
      leafHas[k] = static_cast<char>(known);
      return;
    }
    const Window w = q.window(q.D, leaves[k].x, leaves[k].y);
    const std::vector<float> z = dem.sample(w.col0, w.row0, 1, w.nx, w.ny);
    leafHas[k] = hasNoData(z) ? 1 : 0;
  });
  for (std::size_t k = 0; k < leaves.size(); ++k) out[std::size_t(q.D)][{leaves[k].x, leaves[k].y}] = leafHas[k] != 0;
  propagateNoData(q, out);
  return out;
}

// The coarser levels of `out` from its leaves: a tile may hold NoData when one of its children may.
void propagateNoData(const Quadtree& q, std::vector<std::map<std::pair<int, int>, bool>>& out) {
  for (int l = q.D - 1; l >= 0; --l)
    for (const TileId& id : q.tiles[std::size_t(l)]) {
      bool has = false;
      for (int c = 0; c < 4; ++c) {
        auto it = out[std::size_t(l + 1)].find({2 * id.x + (c & 1), 2 * id.y + (c >> 1)});
        has = has || (it != out[std::size_t(l + 1)].end() && it->second);
      }
      out[std::size_t(l)][{id.x, id.y}] = has;
    }
}

// The tiles share `shard` of `shards` builds, per level (TilesetOptions::shard); all of them for
// one share. `split`: the shallowest level built.
std::vector<std::vector<TileId>> shareOf(const Quadtree& q, int shard, int shards, int& split) {
  split = 0;
  if (shards <= 1) return q.tiles;
  split = q.D;
  for (int l = 0; l < q.D; ++l)
    if (q.tiles[std::size_t(l)].size() >= 4 * std::size_t(shards)) {
      split = l;
      break;
    }
  std::vector<TileId> top = q.tiles[std::size_t(split)];
  const auto order = [](TileId t) { return morton(std::uint32_t(t.x), std::uint32_t(t.y)); };
  std::sort(top.begin(), top.end(), [&](TileId a, TileId b) { return order(a) < order(b); });
  std::map<std::pair<int, int>, int> owner;
  for (std::size_t i = 0; i < top.size(); ++i) owner[{top[i].x, top[i].y}] = int(i * std::size_t(shards) / top.size());
  std::vector<std::vector<TileId>> out(q.tiles.size());
  for (int l = split; l <= q.D; ++l)
    for (const TileId& id : q.tiles[std::size_t(l)])
      if (owner[{id.x >> (l - split), id.y >> (l - split)}] == shard) out[std::size_t(l)].push_back(id);
  return out;
}

// A tile's name, t/<level>/<x>/<y>, in 3D Tiles implicit tiling coordinates (TileTree): x from
// the west, y from the south, while the tiler counts rows from the north.
std::string stemOf(int l, int x, int row) {
  return "t/" + std::to_string(l) + "/" + std::to_string(x) + "/" + std::to_string(implicitY(l, row));
}

// Builds the tiles of every level, leaves first, and keeps their records.
class Tiler {
 public:
  Tiler(const HeightSampler& dem, const TilesetOptions& options, const fs::path& folder, const Quadtree& q, const LocalFrame& frame,
        const EnuFrame& enuRoot)
      : dem_(dem), options_(options), folder_(folder), q_(q), frame_(frame), enuRoot_(enuRoot), settings_(settingsKey(q, frame, options)),
        records_(std::size_t(q.D) + 1), optimistic_(options.shards <= 1) {
    for (int l = 0; l <= q.D; ++l)
      for (const TileId& id : q.tiles[std::size_t(l)]) records_[std::size_t(l)][{id.x, id.y}] = TileRecord{};
    landCover_ = landCoverInFrame(options, frame);
    // land cover per level: 2^(D - l) times the texel at level l, so a tile's crop holds about as
    // many texels at every level (the leaves' count) instead of its whole area at full resolution
    for (int l = 0; l <= q.D && landCover_; ++l) landCoverLevels_.push_back(downsampleLandCover(landCover_, 1 << (q.D - l)));
    if (!options.overlay) return;
    // buildings and roads at every level from their own down; the other overlay meshes at the leaves
    // (the overlay is in the frame: overlayInFrame; a geographic DEM's tiles are found in degrees)
    overlay_ = distribute(*options.overlay, keyInGrid(dem, frame, [&q](double x, double y) { return q.leafKey(x, y); }),
                          q.N * q.cellMetres, [](const Mesh& m) { return !isLevelledFeatureMesh(m) && !isLevelledRoadMesh(m); });
    std::vector<std::function<long long(double, double)>> keys;
    for (int l = 0; l <= q.D; ++l) keys.push_back(keyInGrid(dem, frame, [&q, l](double x, double y) { return q.tileKey(l, x, y); }));
    levelled_ = distributeByLevel(
        *options.overlay, q.D, [&keys](int l, double x, double y) { return keys[std::size_t(l)](x, y); }, [&q](int l) { return q.side(l); });
    instances_ = TileInstances(*options.overlay, q.D, [&keys](int l, double x, double y) { return keys[std::size_t(l)](x, y); });
    // water at the coarse levels: simplified within each level's bound (the leaves hold it as it is)
    water_ = waterByLevel(
        *options.overlay, q.D, [&keys](int l, double x, double y) { return keys[std::size_t(l)](x, y); }, [&q](int l) { return q.side(l); },
        [this](int l) { return levelBound(l); });
  }

  // Every level, leaves first, each on the worker threads; seconds per level (root first).
  std::vector<double> run(int& splitLevel) {
    const bool resume = options_.resume && !options_.identity.empty();
    if (!optimistic_)
      noData_ = noDataTiles(dem_, q_, options_.threads, [&](TileId id) {
        if (!resume) return -1;
        const auto old = loadRecord(folder_ / (stemOf(q_.D, id.x, id.y) + ".json"), folder_, settings_);
        const int known = old ? old->noData : -1;
        if (known >= 0) noDataRecorded_.fetch_add(1, std::memory_order_relaxed);
        return known;
      });
    const std::vector<std::vector<TileId>> share = shareOf(q_, options_.shard, options_.shards, splitLevel);
    std::vector<double> seconds(std::size_t(q_.D) + 1, 0.0);
    std::mutex progressMutex;
    TileProgress progress;
    for (const auto& level : share) progress.total += level.size();
    for (int l = q_.D; l >= 0; --l) {
      const auto levelStart = std::chrono::steady_clock::now();
      // Built in Morton order: consecutive tiles share raster blocks, which GDAL's block cache
      // (capped at 128 MiB, io/raster_reader.cpp) then decodes once, where row by row a row of
      // leaves across a 50 km raster outgrows it (measured: 160 s -> see docs/tiles.md).
      std::vector<TileId> list = share[std::size_t(l)];
      std::sort(list.begin(), list.end(), [](TileId a, TileId b) {
        return morton(std::uint32_t(a.x), std::uint32_t(a.y)) < morton(std::uint32_t(b.x), std::uint32_t(b.y));
      });
      progress.level = l;
      const auto build = [&](const std::vector<TileId>& tiles, bool final) {
        parallelFor<std::unique_ptr<EnuFrame>>(tiles.size(), options_.threads, [&](std::size_t k, std::unique_ptr<EnuFrame>& enuHeld) {
          const TileId id = tiles[k];
          const TileRecord rec = tile(l, id, enuHeld, final);
          std::lock_guard<std::mutex> lock(progressMutex);
          records_[std::size_t(l)][{id.x, id.y}] = rec;
          if (!rec.done) return;  // only its NoData, for now
          ++progress.done;
          if (rec.reused) ++progress.reused;
          if (options_.progress) options_.progress(progress);
        });
      };
      build(list, !optimistic_ || l < q_.D);
      if (optimistic_ && l == q_.D) {
        std::set<std::pair<int, int>> wrong;
        const std::vector<TileId> again = leavesToRebuild(wrong);
        progress.total += wrong.size();
        build(again, true);
        for (const auto& key : wrong) rebuilt_ += records_[std::size_t(l)][key].reused ? 0 : 1;
      }
      seconds[std::size_t(l)] = std::chrono::duration<double>(std::chrono::steady_clock::now() - levelStart).count();
    }
    return seconds;
  }

  [[nodiscard]] const std::vector<LevelRecords>& records() const { return records_; }
  // Leaves whose NoData the first pass took from their records instead of reading the DEM.
  [[nodiscard]] std::size_t noDataRecorded() const { return noDataRecorded_.load(); }
  // Leaves built a second time once their neighbours' NoData was known (leavesToRebuild).
  [[nodiscard]] std::size_t rebuiltLeaves() const { return rebuilt_; }

 private:
  // One tile: its record from an interrupted build, or built and written now. `final`: built
  // knowing the NoData of every leaf; else a leaf of the optimistic first pass (keptSides), and
  // for a leaf with buildings or roads only its NoData (a record not `done`: their ground reaches
  // into the neighbours' terrain, built once their NoData is known).
  TileRecord tile(int l, TileId id, std::unique_ptr<EnuFrame>& enuHeld, bool final) {
    const std::string stem = stemOf(l, id.x, id.y);
    const fs::path recordFile = folder_ / (stem + ".json");
    double childError = 0, latticeTruth = 0;
    if (l < q_.D)
      for (int c = 0; c < 4; ++c) {
        auto it = records_[std::size_t(l + 1)].find({2 * id.x + (c & 1), 2 * id.y + (c >> 1)});
        if (it == records_[std::size_t(l + 1)].end()) continue;
        childError = std::max(childError, it->second.error);
        latticeTruth = std::max(latticeTruth, it->second.latticeError + it->second.latticeTruth);
      }
    const bool firstPass = !final && l == q_.D;
    if (auto old = options_.resume && !options_.identity.empty() ? loadRecord(recordFile, folder_, settings_) : std::nullopt) {
      if (firstPass) noDataRecorded_.fetch_add(1, std::memory_order_relaxed);
      // (a leaf the first pass built before its neighbours' NoData was known: kept if it still fits)
      if (firstPass || l < q_.D || old->sides == int(keptSides(l, id, old->noData != 0, true))) return *old;
    }
    const Window w = q_.window(l, id.x, id.y);
    const ElevationRaster r = samples(l, id, w);
    TileRecord rec;
    if (l == q_.D) rec.noData = hasNoData(r.z) ? 1 : 0;
    if (firstPass && hasFeatures(l, id)) return rec;
    rec.done = true;
    const unsigned sides = keptSides(l, id, rec.noData == 1, final);
    rec.sides = int(sides);
    rec.error = std::max(childError, omittedError(l, id));
    if (std::size_t(l) < water_.parts.size() && water_.parts[std::size_t(l)].count(keyOf(id))) rec.error = std::max(rec.error, water_.error[std::size_t(l)]);
    rec.latticeTruth = latticeTruth;
    if (l > 0) writeLattice(folder_ / (stem + ".lat"), r, &rec.latticeError);
    if (!enuHeld) enuHeld = std::make_unique<EnuFrame>(enuRoot_.copy());
    std::vector<Mesh> meshes = terrain(l, w, r, *enuHeld, childError, sides, rec);
    std::vector<Mesh> features = overlay(l, id, *enuHeld);
    if (!meshes.empty() && !features.empty()) {
      const TerrainHeights own(meshes.front());
      Neighbours near(*this, l, id, *enuHeld);
      const GroundAt ground = [&](double x, double y, double z) {
        const double g = own.at(x, y);
        return std::isnan(g) ? near.at(x, y, z) : g;
      };
      groundFeatures(features, ground, kFoundation);
      // the leaves' ground is lowered under the roads (the terrain recipe's keepBelow); above them
      // the coarser terrain may rise over a road: the road is laid on it
      if (l < q_.D) liftRoads(features, ground, kRoadClearance, &own);
    }
    // instances (trees) of the tile's level on its own terrain (tile_instances.hpp: leaves and the level above)
    std::vector<std::shared_ptr<const InstanceSet>> instanced;
    if (!meshes.empty() && instances_.has(l, keyOf(id))) {
      const TerrainHeights own(meshes.front());
      instanced = instances_.extract(l, keyOf(id), [&](double* p) { enuHeld->toEnu(p, 1); }, [&own](double x, double y, double) { return own.at(x, y); });
      for (const auto& set : instanced) addInstanceBox(rec.box, *set);
    }
    for (Mesh& m : features) {
      rec.box.add(m);
      rec.overlayTriangles += m.triangleCount();
      rec.vertices += m.vertexCount();
      meshes.push_back(std::move(m));
    }
    if (!meshes.empty()) {
      Model out;
      out.meshes = std::move(meshes);
      out.instances = std::move(instanced);
      GltfOptions go = options_.gltf;
      go.instanceDetail = l == q_.D ? InstanceDetail::Fine : InstanceDetail::Coarse;
      go.extras["frame"] = "ENU of the tileset root (tileset.json root.transform); glTF y-up";
      go.extras["tile"] = {{"level", l}, {"x", id.x}, {"y", implicitY(l, id.y)}};  // as in its name
      go.publish = Publish::InPlace;  // tiles resume piece by piece: replaced as they are made
      // one position grid per level (same-level borders decode to the same bits); vertices move
      // by at most half a step: the box holds them
      go.positionStep = tilePositionStep(q_.side(l));
      if (go.compress) rec.box.grow(go.positionStep / 2);
      writeGltf(out, folder_ / (stem + ".glb"), go);
      rec.uris.push_back(stem + ".glb");
      rec.content = true;
    }
    for (const auto& u : rec.uris) rec.bytes += fileSize(folder_ / u);
    writeJsonAtomic(recordFile, recordJson(rec, settings_), -1, Publish::InPlace);
    return rec;
  }

  // The tile's samples: read at the leaves; above them, the children's lattices (every second
  // sample: no raster read above the leaves), or read when those files are gone (resumed build).
  ElevationRaster samples(int l, TileId id, const Window& w) const {
    if (l == q_.D) return dem_.sampleRaster(w.col0, w.row0, 1, w.nx, w.ny);
    ElevationRaster r;
    r.crs = dem_.crs();
    r.verticalUnit = dem_.verticalUnit();
    r.grid = sampleGrid(q_.full, w);
    r.z.assign(std::size_t(w.nx) * std::size_t(w.ny), kNaN);
    const int N = q_.N;
    for (int c = 0; c < 4; ++c) {
      const int cx = 2 * id.x + (c & 1), cy = 2 * id.y + (c >> 1);
      if (!records_[std::size_t(l + 1)].count({cx, cy})) continue;
      int lx = 0, ly = 0;
      std::vector<float> z;
      if (!readLattice(folder_ / (stemOf(l + 1, cx, cy) + ".lat"), lx, ly, z)) return dem_.sampleRaster(w.col0, w.row0, w.stride, w.nx, w.ny);
      const int ox = (c & 1) * (N / 2), oy = (c >> 1) * (N / 2);
      for (int j = 0; j < ly && oy + j < w.ny; ++j)
        for (int i = 0; i < lx && ox + i < w.nx; ++i)
          r.z[std::size_t(oy + j) * std::size_t(w.nx) + std::size_t(ox + i)] = z[std::size_t(j) * std::size_t(lx) + std::size_t(i)];
    }
    return r;
  }

  // The error of the features the tile omits and its descendants hold (buildings of deeper levels).
  [[nodiscard]] double omittedError(int l, TileId id) const {
    if (levelled_.omitted.empty()) return 0;
    const auto& o = levelled_.omitted[std::size_t(l)];
    auto it = o.find(keyOf(id));
    return it == o.end() ? 0 : kOmittedFeatureError * it->second;
  }

  // The terrain the same-level neighbours of a tile draw, for its features that reach over its
  // border: each neighbour's terrain meshed again (the mesher is deterministic: the same mesh as
  // that tile's) when a point first falls on it.
  class Neighbours {
   public:
    Neighbours(const Tiler& t, int l, TileId id, const EnuFrame& enu) : t_(t), l_(l), self_(keyOf(id)), enu_(enu) {}
    double at(double x, double y, double z) {
      constexpr double nan = std::numeric_limits<double>::quiet_NaN();
      if (!key_) key_ = keyInGrid(t_.dem_, t_.frame_, [this](double mx, double my) { return t_.q_.tileKey(l_, mx, my); });
      const auto p = enu_.toMap(x, y, z);
      const long long k = key_(p[0], p[1]);
      if (k < 0 || k == self_) return nan;
      auto it = meshes_.find(k);
      if (it == meshes_.end()) {
        const TileId n{int(k & ((1ll << 31) - 1)), int(k >> 31)};
        std::unique_ptr<Ground> g;
        if (t_.records_[std::size_t(l_)].count({n.x, n.y})) {
          g = std::make_unique<Ground>();
          g->mesh = t_.bareTerrain(l_, n, enu_);
          g->heights = std::make_unique<TerrainHeights>(g->mesh);
        }
        it = meshes_.emplace(k, std::move(g)).first;
      }
      return it->second ? it->second->heights->at(x, y) : nan;
    }

   private:
    struct Ground {
      Mesh mesh;
      std::unique_ptr<TerrainHeights> heights;
    };
    const Tiler& t_;
    int l_;
    long long self_;
    const EnuFrame& enu_;
    std::function<long long(double, double)> key_;
    std::map<long long, std::unique_ptr<Ground>> meshes_;
  };

  // The bound a level's terrain is meshed within, metres (0 at the leaves: the full grid).
  [[nodiscard]] double levelBound(int l) const {
    const int s = 1 << (q_.D - l);
    return l == q_.D ? options_.maxError : std::max(options_.maxError, 0.5 * q_.cellMetres) * s;
  }

  // The terrain mesh a tile draws, in ENU, without its skirt and texture (empty when the tile has
  // no valid sample).
  // Only built knowing every leaf's NoData (features are set on it: see tile()).
  Mesh bareTerrain(int l, TileId id, const EnuFrame& enu) const {
    const Window w = q_.window(l, id.x, id.y);
    const ElevationRaster r = samples(l, id, w);
    if (!anyValid(r.z)) return {};
    std::vector<Mesh> m;
    const unsigned sides = keptSides(l, id, false, true);
    m.push_back(std::move(meshWindow(r, w, q_.full, frame_, levelBound(l), 0, sides).terrain));
    toEnu(m, frame_, enu);
    return std::move(m.front());
  }

  // The terrain of a tile, in ENU: meshed within the level's bound with a skirt, draped (the skirt
  // with its border's texture coordinates and normals, so it looks like the ground beside it); the
  // terrain mesh first. Empty when the window has no valid sample.
  std::vector<Mesh> terrain(int l, const Window& w, const ElevationRaster& r, const EnuFrame& enu, double childError,
                            unsigned sides, TileRecord& rec) const {
    if (!anyValid(r.z)) return {};
    const int s = 1 << (q_.D - l);
    const double bound = levelBound(l);
    const double skirt = options_.skirtDepth > 0 ? options_.skirtDepth : std::max(2.0 * bound, s * q_.cellMetres);
    TerrainPiece piece = meshWindow(r, w, q_.full, frame_, bound, skirt, sides);
    if (piece.terrain.indices.empty()) return {};
    rec.measured = piece.measured;
    rec.error = std::max({rec.measured + rec.latticeTruth, childError, rec.error});
    Model tile;
    tile.frame = frame_;
    tile.frame.extent = inFrame(dem_.crs(), sampleGrid(q_.full, w).extent(), frame_);
    tile.meshes.push_back(std::move(piece.terrain));
    if (!piece.skirt.indices.empty()) tile.meshes.push_back(std::move(piece.skirt));
    if (options_.image) {
      try {
        DrapeStats ds;
        tile = *drapeImage(tile, *options_.image, options_.drape, &ds);
      } catch (const Error&) {
        // the tile lies off the image: it stays untextured
      }
    }
    if (landCover_ && !tile.meshes.empty()) {  // the tile's crop of the class raster; the skirt shares it
      drapeLandCover(tile.meshes.front(), landCoverLevels_[std::size_t(l)]);
      for (std::size_t k = 1; k < tile.meshes.size(); ++k) drapeLandCover(tile.meshes[k], tile.meshes.front().landCover);
    }
    std::vector<Mesh> meshes = std::move(tile.meshes);
    const std::vector<std::uint32_t> from = hungFrom(meshes);
    toEnu(meshes, frame_, enu);
    const Mesh& ground = meshes.front();
    for (Mesh& m : meshes) {
      if (m.role == MeshRole::Terrain) computeNormals(m);
      if (m.name == "skirt" && from.size() == m.vertexCount()) shadeAsBorder(m, ground, from);
      rec.box.add(m);
      rec.triangles += m.triangleCount();
      rec.vertices += m.vertexCount();
    }
    return meshes;
  }

  // The sides of tile `id` kept whole (AdaptiveOptions::keepSides): those shared with a tile of
  // its level when either of the two may hold NoData. Their border vertices are then every
  // sample of the side on both, whatever NoData blocks each tile's mesher made.
  // The optimistic first pass over the leaves (not `final`; one process builds every tile) knows
  // only the leaf's own NoData (`selfHas`, from its samples): a leaf that has none keeps no side,
  // as if its neighbours had none either, and leavesToRebuild builds again the few for which that
  // was wrong. Else every leaf's NoData is known (noData_).
  [[nodiscard]] unsigned keptSides(int l, TileId id, bool selfHas, bool final) const {
    const bool guess = optimistic_ && l == q_.D && !final;
    const auto has = [&](int x, int y) {
      if (guess) return false;
      const auto& level = noData_[std::size_t(l)];
      auto it = level.find({x, y});
      return it != level.end() && it->second;
    };
    const auto exists = [&](int x, int y) { return records_[std::size_t(l)].count({x, y}) > 0; };
    const bool self = guess ? selfHas : has(id.x, id.y);
    const int dx[4] = {0, 1, 0, -1}, dy[4] = {-1, 0, 1, 0};  // row 0 (north), last column, last row, column 0
    unsigned sides = 0;
    for (int k = 0; k < 4; ++k)
      if (exists(id.x + dx[k], id.y + dy[k]) && (self || has(id.x + dx[k], id.y + dy[k]))) sides |= 1u << k;
    return sides;
  }

  // After the optimistic first pass over the leaves: every leaf's NoData (noData_, each level),
  // and the leaves to build now that it is known: those without NoData beside one with (they
  // kept no side; keptSides now keeps the shared one: `wrong`), and those with buildings or
  // roads (not built yet). Deterministic: a function of the DEM's NoData, however the threads ran.
  std::vector<TileId> leavesToRebuild(std::set<std::pair<int, int>>& wrong) {
    noData_.assign(std::size_t(q_.D) + 1, {});
    auto& leaves = noData_[std::size_t(q_.D)];
    for (const auto& [key, rec] : records_[std::size_t(q_.D)]) leaves[key] = rec.noData != 0;  // unknown (-1): may
    propagateNoData(q_, noData_);
    const auto has = [&](int x, int y) { auto it = leaves.find({x, y}); return it != leaves.end() && it->second; };
    for (const auto& [key, holds] : leaves)
      if (!holds && (has(key.first, key.second - 1) || has(key.first + 1, key.second) || has(key.first, key.second + 1) ||
                     has(key.first - 1, key.second)))
        wrong.insert(key);
    std::set<std::pair<int, int>> again = wrong;
    for (const auto& [key, rec] : records_[std::size_t(q_.D)])
      if (!rec.done) again.insert(key);
    std::vector<TileId> out;
    for (const auto& [x, y] : again) out.push_back(TileId{x, y});
    std::sort(out.begin(), out.end(), [](TileId a, TileId b) { return morton(std::uint32_t(a.x), std::uint32_t(a.y)) < morton(std::uint32_t(b.x), std::uint32_t(b.y)); });
    return out;
  }

  // The skirt takes the normals, texture coordinates and texture of the border vertices it hangs
  // from: no lit or white seam where tiles meet.
  // `from[v]`: the vertex of `ground` skirt vertex v hangs from (kNoVertex: none, e.g. off the
  // image; it takes the values of the skirt vertex before it, made along the same border).
  static void shadeAsBorder(Mesh& skirt, const Mesh& ground, const std::vector<std::uint32_t>& from) {
    const bool normals = ground.normals.size() == ground.positions.size(), uvs = ground.uvs.size() == 2 * ground.vertexCount();
    if (normals) skirt.normals.resize(skirt.positions.size());
    if (uvs) skirt.uvs.resize(2 * skirt.vertexCount());
    std::uint32_t last = kNoVertex;
    for (std::size_t v = 0; v < from.size(); ++v) {
      const std::uint32_t g = from[v] != kNoVertex ? from[v] : last;
      last = g;
      if (g == kNoVertex) continue;
      for (std::size_t c = 0; normals && c < 3; ++c) skirt.normals[3 * v + c] = ground.normals[3 * std::size_t(g) + c];
      for (std::size_t c = 0; uvs && c < 2; ++c) skirt.uvs[2 * v + c] = ground.uvs[2 * std::size_t(g) + c];
    }
    if (uvs) skirt.texture = ground.texture;
  }

  static constexpr std::uint32_t kNoVertex = 0xffffffffu;

  // The land cover raster with its grid moved into the tiles' frame (same CRS; else none).
  static std::shared_ptr<const LandCoverRaster> landCoverInFrame(const TilesetOptions& o, const LocalFrame& frame) {
    if (!o.landCover) return nullptr;
    const LocalFrame& from = o.landCoverFrame;
    if (!from.crs.empty() && !frame.crs.empty() && !from.crs.equivalentTo(frame.crs)) return nullptr;
    const auto m = from.toMap(o.landCover->grid.x0, o.landCover->grid.y0, 0.0);
    const auto l = frame.toLocal(m[0], m[1], 0.0);
    const double k = frame.unit / from.unit;
    if (l[0] == o.landCover->grid.x0 && l[1] == o.landCover->grid.y0 && k == 1.0) return o.landCover;
    auto r = std::make_shared<LandCoverRaster>(*o.landCover);
    r->grid.x0 = l[0];
    r->grid.y0 = l[1];
    r->grid.dx *= k;
    r->grid.dy *= k;
    return r;
  }

  // Per vertex of the "skirt" mesh of `meshes` (in the frame, before ENU: a skirt vertex has the
  // horizontal position of the border vertex it hangs from, bit for bit), that vertex in the
  // first mesh, the terrain as draped (draping renumbers the terrain's vertices). Empty without
  // a skirt.
  static std::vector<std::uint32_t> hungFrom(const std::vector<Mesh>& meshes) {
    const auto skirt = std::find_if(meshes.begin(), meshes.end(), [](const Mesh& m) { return m.name == "skirt"; });
    if (meshes.empty() || skirt == meshes.end()) return {};
    const auto key = [](const float* p) {
      std::uint32_t x = 0, y = 0;
      std::memcpy(&x, p, 4);
      std::memcpy(&y, p + 1, 4);
      return (std::uint64_t(x) << 32) | y;
    };
    const Mesh& ground = meshes.front();
    std::unordered_map<std::uint64_t, std::uint32_t> at;
    at.reserve(ground.vertexCount());
    for (std::size_t v = 0; v < ground.vertexCount(); ++v) at.emplace(key(&ground.positions[3 * v]), std::uint32_t(v));
    std::vector<std::uint32_t> from(skirt->vertexCount(), kNoVertex);
    for (std::size_t v = 0; v < from.size(); ++v) {
      auto it = at.find(key(&skirt->positions[3 * v]));
      if (it != at.end()) from[v] = it->second;
    }
    return from;
  }

  // The overlay meshes a tile draws, in ENU: the buildings and roads of its level and coarser
  // ones, and at the leaves the other overlay meshes.
  std::vector<Mesh> overlay(int l, TileId id, const EnuFrame& enu) const {
    std::vector<Mesh> out;
    if (!options_.overlay) return out;
    const auto place = [&](double* p) { enu.toEnu(p, 1); };
    if (!levelled_.parts.empty()) {
      auto it = levelled_.parts[std::size_t(l)].find(keyOf(id));
      if (it != levelled_.parts[std::size_t(l)].end()) out = extractOverlay(*options_.overlay, it->second, place);
    }
    if (l == q_.D) {
      auto it = overlay_.find(keyOf(id));
      if (it != overlay_.end())
        for (Mesh& m : extractOverlay(*options_.overlay, it->second, place)) out.push_back(std::move(m));
    } else if (std::size_t(l) < water_.parts.size()) {
      auto it = water_.parts[std::size_t(l)].find(keyOf(id));
      if (it != water_.parts[std::size_t(l)].end())
        for (Mesh& m : extractOverlay(water_.models[std::size_t(l)], it->second, place)) out.push_back(std::move(m));
    }
    return out;
  }

  // Whether tile `id` of level l draws buildings, roads or other overlay meshes (overlay()).
  [[nodiscard]] bool hasFeatures(int l, TileId id) const {
    if (!options_.overlay) return false;
    if (!levelled_.parts.empty() && levelled_.parts[std::size_t(l)].count(keyOf(id))) return true;
    if (std::size_t(l) < water_.parts.size() && water_.parts[std::size_t(l)].count(keyOf(id))) return true;
    return l == q_.D && overlay_.count(keyOf(id)) > 0;
  }

  const HeightSampler& dem_;
  const TilesetOptions& options_;
  const fs::path& folder_;
  const Quadtree& q_;
  const LocalFrame& frame_;
  std::shared_ptr<const LandCoverRaster> landCover_;  // options_.landCover in frame_ (null: none)
  std::vector<std::shared_ptr<const LandCoverRaster>> landCoverLevels_;  // per level, downsampled (downsampleLandCover)
  const EnuFrame& enuRoot_;
  const std::string settings_;
  OverlayParts overlay_;         // leaves: overlay meshes that are neither buildings nor roads
  LevelledFeatures levelled_;    // every level: buildings and roads
  TileInstances instances_;      // the leaves and the level above: instanced trees
  WaterLevels water_;            // levels above the leaves: the water simplified within their bound
  std::vector<LevelRecords> records_;
  std::vector<std::map<std::pair<int, int>, bool>> noData_;  // per level: tile -> may hold NoData
  std::atomic<std::size_t> noDataRecorded_{0};
  // One process builds every tile: the leaves are built without knowing their neighbours' NoData
  // first (no read of the whole DEM before the first leaf), then the few it changes again.
  bool optimistic_ = false;
  std::size_t rebuilt_ = 0;
};

}  // namespace

TilesetReport writeTileset(const HeightSampler& dem, const TilesetOptions& options, const fs::path& folder) {
  const LocalFrame frame = areaFrame(dem);
  const Quadtree q = planQuadtree(dem, frame, options);
  // one georeference: the PROJ operation chosen for the area places the origin, the root and every vertex
  const EnuFrame enuRoot(frame.crs, frame.origin[0], frame.origin[1], frame.origin[2], frame.extent);
  TilesetOptions placed = options;
  const std::shared_ptr<const Model> overlay = overlayInFrame(options.overlay, frame);
  placed.overlay = overlay.get();
  placed.gltf.extras["georeference"] = georeferenceJson(enuRoot.operation());
  Tiler tiler(dem, placed, folder, q, frame, enuRoot);
  fs::create_directories(folder);
  TilesetReport report;
  report.georef = enuRoot.operation();
  report.levels = q.D + 1;
  report.tileCells = q.N;
  report.leafSizeMetres = q.N * q.cellMetres;
  report.levelSeconds = tiler.run(report.splitLevel);
  report.noDataRecorded = tiler.noDataRecorded();
  report.rebuiltLeaves = tiler.rebuiltLeaves();
  if (options.shards > 1) {  // a share: its tiles and lattices only, for the build that finishes it
    for (const auto& level : tiler.records())
      for (const auto& [key, r] : level)
        if (r.done && r.content) ++report.tiles;
    return report;
  }
  TilesetLayout layout;
  layout.levels = q.D + 1;
  layout.tileCells = q.N;
  layout.leafSizeMetres = q.N * q.cellMetres;
  layout.leafBound = options.maxError;
  layout.tiling = options.tiling;
  layout.extras = options.tilesetExtras;
  std::shared_ptr<Transformer> toFrame;
  if (dem.crs().isGeographic()) toFrame = std::make_shared<Transformer>(dem.crs(), frame.crs);
  layout.samplePosition = [&q, toFrame](double col, double row) {
    std::array<double, 2> p = {q.full.x0 + col * q.full.dx, q.full.y0 + row * q.full.dy};
    if (toFrame) toFrame->transform(&p[0], &p[1], nullptr, 1);
    return p;
  };
  writeTilesetJson(tiler.records(), layout, frame, enuRoot, folder, report);
  // the lattices were only needed to build the parents
  std::error_code ec;
  for (int l = 1; l <= q.D; ++l)
    for (const auto& id : q.tiles[std::size_t(l)]) fs::remove(folder / (stemOf(l, id.x, id.y) + ".lat"), ec);
  return report;
}

}  // namespace tg
