// GLB splits: the area cut into cols x rows GLB files with an index (tiles/tiles.hpp writeGlbSplit;
// the paper's Table 1 "Full zone split into 16 tiles").
#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <mutex>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "geo/globe_placement.hpp"
#include "terrain/drape.hpp"
#include "tiles/tile_parts.hpp"
#include "tiles/tiles.hpp"

namespace tg {
namespace fs = std::filesystem;
using namespace tiling;

namespace {

constexpr int kChunk = 1024;

// The chunks of window `w`: windows of at most kChunk cells a side, from its corner. Files of a
// row (column) of the split share their rows (columns), so chunks across a file border do too.
std::vector<Window> chunksOf(const Window& w) {
  std::vector<Window> out;
  for (int cy = 0; cy < w.ny - 1; cy += kChunk)
    for (int cx = 0; cx < w.nx - 1; cx += kChunk) {
      Window c;
      c.col0 = w.col0 + cx;
      c.row0 = w.row0 + cy;
      c.nx = std::min(kChunk, w.nx - 1 - cx) + 1;
      c.ny = std::min(kChunk, w.ny - 1 - cy) + 1;
      out.push_back(c);
    }
  return out;
}

// Which chunks of the split may hold NoData, read once before any is meshed, by their corners.
// A chunk side shared with a chunk holding NoData (in the same file or the next) keeps every
// sample on both (AdaptiveOptions::keepSides): the mesher's NoData blocks depend on the chunk.
class NoDataChunks {
 public:
  NoDataChunks(const HeightSampler& dem, const std::vector<Window>& files, int threads) {
    std::vector<Window> all;
    for (const Window& f : files)
      for (const Window& c : chunksOf(f)) all.push_back(c);
    std::vector<char> has(all.size(), 0);
    parallelFor<NoState>(all.size(), threads, [&](std::size_t k, NoState&) {
      const std::vector<float> z = dem.sample(all[k].col0, all[k].row0, 1, all[k].nx, all[k].ny);
      has[k] = std::any_of(z.begin(), z.end(), [](float v) { return std::isnan(v); }) ? 1 : 0;
    });
    for (std::size_t k = 0; k < all.size(); ++k) {
      const Window& c = all[k];
      topLeft_[{c.col0, c.row0}] = topRight_[{c.col0 + c.nx - 1, c.row0}] = bottomLeft_[{c.col0, c.row0 + c.ny - 1}] = has[k] != 0;
    }
  }
  [[nodiscard]] unsigned keptSides(const Window& c) const {
    const bool self = topLeft_.at({c.col0, c.row0});
    const auto side = [&](const Corners& m, int col, int row) {
      auto it = m.find({col, row});
      return it != m.end() && (self || it->second);
    };
    return (side(bottomLeft_, c.col0, c.row0) ? 1u : 0u) | (side(topLeft_, c.col0 + c.nx - 1, c.row0) ? 2u : 0u) |
           (side(topLeft_, c.col0, c.row0 + c.ny - 1) ? 4u : 0u) | (side(topRight_, c.col0, c.row0) ? 8u : 0u);
  }

 private:
  using Corners = std::map<std::pair<int, int>, bool>;
  Corners topLeft_, topRight_, bottomLeft_;
};

// The terrain of window `w`, meshed in chunks of kChunk cells (each its own window, so memory
// stays small whatever the file's area), merged on their shared border samples. `error` is
// raised to the largest measured error of a chunk.
Mesh meshInChunks(const HeightSampler& dem, const Window& w, const LocalFrame& frame, double maxError, const NoDataChunks& noData,
                  double& error) {
  const GridGeometry& full = dem.grid();
  Mesh merged;
  merged.name = "terrain";
  merged.role = MeshRole::Terrain;
  std::unordered_map<std::uint64_t, std::uint32_t> byCell;
  for (const Window& c : chunksOf(w)) {
    const ElevationRaster r = dem.sampleRaster(c.col0, c.row0, 1, c.nx, c.ny);
    if (!anyValid(r.z)) continue;
    TerrainPiece piece = meshWindow(r, c, full, frame, maxError, 1.0, noData.keptSides(c));
    error = std::max(error, piece.measured);
    const Mesh& m = piece.terrain;
    std::vector<std::uint32_t> remap(m.vertexCount());
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      // shared border samples have bitwise-identical positions (meshWindow), also when projected
      const std::uint64_t key = (std::uint64_t(std::bit_cast<std::uint32_t>(m.positions[3 * v])) << 32) |
                                std::bit_cast<std::uint32_t>(m.positions[3 * v + 1]);
      auto [it, added] = byCell.emplace(key, static_cast<std::uint32_t>(merged.vertexCount()));
      if (added)
        for (int d = 0; d < 3; ++d) merged.positions.push_back(m.positions[3 * v + std::size_t(d)]);
      remap[v] = it->second;
    }
    for (auto i : m.indices) merged.indices.push_back(remap[i]);
  }
  return merged;
}

}  // namespace

GlbSplitReport writeGlbSplit(const HeightSampler& dem, const GlbSplitOptions& options, const fs::path& path) {
  const LocalFrame frame = areaFrame(dem);
  const GridGeometry& full = dem.grid();
  const int W = full.width, H = full.height;
  if (options.cols < 1 || options.rows < 1) throw Error("a split needs at least 1 x 1 tiles");
  if (W - 1 < options.cols || H - 1 < options.rows)
    throw Error("cannot split " + std::to_string(W) + " x " + std::to_string(H) + " cells into " + std::to_string(options.cols) + " x " +
                    std::to_string(options.rows) + " tiles",
                "use fewer tiles");
  const auto cut = [](int i, int n, int cells) { return static_cast<int>(std::lround(double(i) * double(cells - 1) / double(n))); };
  const std::string stem = path.stem().string(), ext = path.extension().string();
  const fs::path dir = path.parent_path();
  const auto leafKey = [&](double x, double y) -> long long {
    const double c = (x - full.x0) / full.dx - 0.5, r = (y - full.y0) / full.dy - 0.5;
    if (!(c >= -0.5 && r >= -0.5 && c <= W - 0.5 && r <= H - 0.5)) return -1;
    int tx = 0, ty = 0;
    while (tx + 1 < options.cols && c >= cut(tx + 1, options.cols, W)) ++tx;
    while (ty + 1 < options.rows && r >= cut(ty + 1, options.rows, H)) ++ty;
    return static_cast<long long>(ty) * options.cols + tx;
  };
  OverlayParts overlay;
  const double tileMetres = cellMetres(dem, frame) * std::min(double(W - 1) / options.cols, double(H - 1) / options.rows);
  const std::shared_ptr<const Model> placed = overlayInFrame(options.overlay, frame);
  if (placed) overlay = distribute(*placed, keyInGrid(dem, frame, leafKey), tileMetres);

  const std::size_t n = std::size_t(options.cols) * std::size_t(options.rows);
  struct Entry {
    fs::path file;
    Extent extent;
    std::size_t triangles = 0, vertices = 0;
    double error = 0;
  };
  std::vector<Entry> entries(n);
  std::mutex progressMutex;
  TileProgress progress;
  progress.total = n;
  std::vector<Window> windows(n);
  for (std::size_t k = 0; k < n; ++k) {
    const int tx = static_cast<int>(k % std::size_t(options.cols)), ty = static_cast<int>(k / std::size_t(options.cols));
    Window& w = windows[k];
    w.col0 = cut(tx, options.cols, W);
    w.row0 = cut(ty, options.rows, H);
    w.nx = cut(tx + 1, options.cols, W) - w.col0 + 1;
    w.ny = cut(ty + 1, options.rows, H) - w.row0 + 1;
  }
  // One georeference for every file: the most accurate operation for the whole area.
  GlbSplitReport rep;
  Json georef;
  try {
    const Extent area = inFrame(dem.crs(), full.extent(), frame);
    const GlobePlacement p = placeOnGlobe(frame.crs, frame.origin, frame.unit, area);
    georef = georeferenceJson(p.operation);
    georef["origin_lon_lat"] = {p.longitude, p.latitude};
    rep.georef = p.operation;
    rep.placed = true;
  } catch (const Error&) {
    // a CRS PROJ cannot place on the globe: the files keep their CRS and origin only
  }
  const NoDataChunks noData(dem, windows, options.threads);
  const double step = tilePositionStep(cellMetres(dem, frame) * std::max(double(W - 1) / options.cols, double(H - 1) / options.rows));
  parallelFor<NoState>(n, options.threads, [&](std::size_t k, NoState&) {
    const int tx = static_cast<int>(k % std::size_t(options.cols)), ty = static_cast<int>(k / std::size_t(options.cols));
    const Window& w = windows[k];
    Entry& e = entries[k];
    e.file = dir / (stem + "_" + std::to_string(tx) + "_" + std::to_string(ty) + ext);
    const GridGeometry g = sampleGrid(full, w);
    e.extent = inFrame(dem.crs(), Extent{g.cellX(0), g.cellY(w.ny - 1), g.cellX(w.nx - 1), g.cellY(0)}, frame);
    Model tile;
    tile.frame = frame;
    tile.frame.extent = e.extent;
    Mesh merged = meshInChunks(dem, w, frame, options.maxError, noData, e.error);
    if (!merged.indices.empty()) {
      computeNormals(merged);
      tile.meshes.push_back(std::move(merged));
    }
    if (options.image && !tile.meshes.empty()) {
      try {
        tile = *drapeImage(tile, *options.image, options.drape, nullptr);
      } catch (const Error&) {
        // off the image: untextured
      }
    }
    if (placed) {
      auto it = overlay.find(static_cast<long long>(k));
      if (it != overlay.end())
        for (Mesh& m : extractOverlay(*placed, it->second, [&](double* q) {
               const auto p = frame.toLocal(q[0], q[1], q[2]);
               q[0] = p[0];
               q[1] = p[1];
               q[2] = p[2];
             }))
          tile.meshes.push_back(std::move(m));
    }
    if (tile.meshes.empty())
      throw Error("tile " + std::to_string(tx) + ", " + std::to_string(ty) + " of " + path.filename().string() + " has no valid cell",
                  "split into fewer tiles or acquire a bbox with data");
    e.triangles = tile.triangleCount();
    for (const Mesh& m : tile.meshes) e.vertices += m.vertexCount();
    GltfOptions go = options.gltf;
    go.positionStep = step;  // one grid for every file: shared borders decode to the same bits
    go.extras["tile"] = {{"column", tx}, {"row", ty}, {"columns", options.cols}, {"rows", options.rows}};
    if (!georef.is_null()) go.extras["georeference"] = georef;
    writeGltf(tile, e.file, go);
    std::lock_guard<std::mutex> lock(progressMutex);
    ++progress.done;
    if (options.progress) options.progress(progress);
  });
  Json index;
  index["crs"] = frame.crs.epsgCode().value_or(frame.crs.definition());
  index["crs_wkt"] = frame.crs.wktWithHeights();
  index["origin"] = {frame.origin[0], frame.origin[1], frame.origin[2]};
  index["columns"] = options.cols;
  index["rows"] = options.rows;
  index["axes"] = "x=east, y=up, z=-north (metres from origin)";
  if (!georef.is_null()) index["georeference"] = georef;
  Extent all;
  for (std::size_t k = 0; k < n; ++k) {
    const Entry& e = entries[k];
    all.expand(e.extent);
    index["tiles"].push_back({{"file", e.file.filename().string()},
                              {"column", int(k % std::size_t(options.cols))},
                              {"row", int(k / std::size_t(options.cols))},
                              {"extent", {e.extent.xmin, e.extent.ymin, e.extent.xmax, e.extent.ymax}},
                              {"triangles", e.triangles},
                              {"max_error_m", e.error}});
    rep.files.push_back(e.file);
    rep.triangles += e.triangles;
    rep.vertices += e.vertices;
    rep.bytes += fileSize(stagedPath(e.file));
    rep.maxError = std::max(rep.maxError, e.error);
  }
  index["extent"] = {all.xmin, all.ymin, all.xmax, all.ymax};
  rep.index = dir / (stem + "_index.json");
  writeJsonAtomic(rep.index, index, 1, Publish::WithBuild);
  return rep;
}

}  // namespace tg
