#pragma once
// The resume records of a tileset build (tiles/tiles.hpp writeTileset): every tile's record
// <y>.json is written last, so a tile is complete when its record is, and an interrupted build
// reuses the tiles whose record has the same settings key; the lattice files <y>.lat hand a tile's
// samples to its parent. Internal to src/tiles.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/mesh.hpp"
#include "data/raster.hpp"

namespace tg::tiling {

// An axis-aligned box in the tileset's ENU frame.
struct Box {
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[3] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                  -std::numeric_limits<double>::infinity()};
  [[nodiscard]] bool valid() const { return lo[0] <= hi[0]; }
  void add(const double p[3]) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  void add(const Box& b) {
    if (!b.valid()) return;
    add(b.lo);
    add(b.hi);
  }
  void add(const Mesh& m) {
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const double p[3] = {m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
      add(p);
    }
  }
  void grow(double d) {  // every side moves out by d
    for (int k = 0; k < 3; ++k) {
      lo[k] -= d;
      hi[k] += d;
    }
  }
  [[nodiscard]] Json json() const {  // 3D Tiles box: centre and three half-axes (min 1 cm)
    Json b = Json::array();
    double c[3], h[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = 0.5 * (lo[k] + hi[k]);
      h[k] = std::max(0.5 * (hi[k] - lo[k]), 0.01) * (1 + 1e-9) + 1e-6;
    }
    b = {c[0], c[1], c[2], h[0], 0.0, 0.0, 0.0, h[1], 0.0, 0.0, 0.0, h[2]};
    return b;
  }
  [[nodiscard]] Json minmax() const { return {lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]}; }
  static Box from(const Json& j) {
    Box b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = j.at(std::size_t(k)).get<double>();
      b.hi[k] = j.at(std::size_t(k + 3)).get<double>();
    }
    return b;
  }
};

// What a tile holds, as recorded beside it.
struct TileRecord {
  bool done = false;
  bool content = false;
  double error = 0;     // geometricError
  double measured = 0;  // its own mesh's error against its own lattice
  double latticeError = 0;  // largest gap between its lattice and the parent's (every 2nd sample), bilinear
  double latticeTruth = 0;  // bound of its lattice's distance to every cell (0 at the leaves)
  Box box;              // content only
  std::vector<std::string> uris;
  std::size_t triangles = 0, overlayTriangles = 0, vertices = 0;
  std::uintmax_t bytes = 0;
  // Leaves: 1 when one of the window's samples is NoData, 0 when none is; -1 unknown (coarser
  // tiles, older records). A resumed or final build (after shares) reads it instead of the DEM.
  int noData = -1;
  // The sides of its terrain kept whole (AdaptiveOptions::keepSides, Tiler::keptSides); -1 unknown.
  int sides = -1;
  bool reused = false;
};

// The record of a tile, with the build's settings key.
Json recordJson(const TileRecord& r, const std::string& settings);

// The record `file` when it exists, has `settings` and every file it names is in `folder`.
std::optional<TileRecord> loadRecord(const std::filesystem::path& file, const std::filesystem::path& folder, const std::string& settings);

// A tile's lattice decimated by 2 (its parent's samples): raw int32 nx, ny, then float32 rows.
// *gap: how far (metres) the samples the parent drops lie from the bilinear surface of those it keeps.
void writeLattice(const std::filesystem::path& file, const ElevationRaster& r, double* gap);

// Reads a lattice file; false when it is missing or malformed.
bool readLattice(const std::filesystem::path& file, int& nx, int& ny, std::vector<float>& z);

}  // namespace tg::tiling
