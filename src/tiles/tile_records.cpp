// Resume records and lattice files of a tileset build (tiles/tile_records.hpp).
#include "tiles/tile_records.hpp"

#include <cmath>
#include <fstream>

#include "core/atomic_file.hpp"

namespace tg::tiling {
namespace fs = std::filesystem;

Json recordJson(const TileRecord& r, const std::string& settings) {
  Json j = {{"settings", settings}, {"content", r.content}, {"geometric_error", r.error}, {"measured_error", r.measured},
            {"lattice_error", r.latticeError}, {"lattice_truth", r.latticeTruth},
            {"uris", r.uris}, {"triangles", r.triangles}, {"overlay_triangles", r.overlayTriangles}, {"vertices", r.vertices}, {"bytes", r.bytes}};
  if (r.box.valid()) j["box"] = r.box.minmax();
  if (r.noData >= 0) j["nodata"] = r.noData == 1;
  if (r.sides >= 0) j["sides"] = r.sides;
  return j;
}

std::optional<TileRecord> loadRecord(const fs::path& file, const fs::path& folder, const std::string& settings) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  try {
    std::ifstream in(file);
    const Json j = Json::parse(in);
    if (j.value("settings", std::string()) != settings) return std::nullopt;
    TileRecord r;
    r.done = true;
    r.reused = true;
    r.content = j.at("content").get<bool>();
    r.error = j.at("geometric_error").get<double>();
    r.measured = j.at("measured_error").get<double>();
    r.latticeError = j.at("lattice_error").get<double>();
    r.latticeTruth = j.at("lattice_truth").get<double>();
    r.uris = j.at("uris").get<std::vector<std::string>>();
    r.triangles = j.at("triangles").get<std::size_t>();
    r.overlayTriangles = j.at("overlay_triangles").get<std::size_t>();
    r.vertices = j.value("vertices", std::size_t(0));
    r.bytes = j.at("bytes").get<std::uintmax_t>();
    if (j.contains("box")) r.box = Box::from(j.at("box"));
    if (j.contains("nodata")) r.noData = j.at("nodata").get<bool>() ? 1 : 0;
    r.sides = j.value("sides", -1);
    for (const auto& u : r.uris)
      if (!fs::exists(folder / u, ec)) return std::nullopt;
    return r;
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable record: rebuild the tile
  }
}

void writeLattice(const fs::path& file, const ElevationRaster& r, double* gap) {
  const int nx = (r.grid.width - 1) / 2 + 1, ny = (r.grid.height - 1) / 2 + 1;
  std::vector<float> z(std::size_t(nx) * std::size_t(ny));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) z[std::size_t(j) * std::size_t(nx) + std::size_t(i)] = r.at(2 * i, 2 * j);
  // how far the samples the parent drops are from the bilinear surface of those it keeps
  double worst = 0;
  for (int j = 0; j < r.grid.height; ++j)
    for (int i = 0; i < r.grid.width; ++i) {
      if ((i % 2 == 0 && j % 2 == 0) || std::isnan(r.at(i, j))) continue;
      const int i0 = i - i % 2, j0 = j - j % 2, i1 = std::min(i0 + 2, r.grid.width - 1), j1 = std::min(j0 + 2, r.grid.height - 1);
      if ((i1 == i0 && i % 2) || (j1 == j0 && j % 2)) continue;
      const double a = r.at(i0, j0), b = r.at(i1, j0), c = r.at(i0, j1), d = r.at(i1, j1);
      if (std::isnan(a) || std::isnan(b) || std::isnan(c) || std::isnan(d)) continue;
      const double u = i1 > i0 ? double(i - i0) / (i1 - i0) : 0.0, v = j1 > j0 ? double(j - j0) / (j1 - j0) : 0.0;
      const double h = (a * (1 - u) + b * u) * (1 - v) + (c * (1 - u) + d * u) * v;
      worst = std::max(worst, std::fabs(h - r.at(i, j)));
    }
  *gap = worst * r.verticalUnit;
  AtomicFile f(file);
  const std::int32_t dims[2] = {nx, ny};
  f.stream().write(reinterpret_cast<const char*>(dims), sizeof dims);
  f.stream().write(reinterpret_cast<const char*>(z.data()), static_cast<std::streamsize>(z.size() * sizeof(float)));
  f.commit();
}

bool readLattice(const fs::path& file, int& nx, int& ny, std::vector<float>& z) {
  std::ifstream in(file, std::ios::binary);
  std::int32_t dims[2] = {0, 0};
  if (!in.read(reinterpret_cast<char*>(dims), sizeof dims) || dims[0] <= 0 || dims[1] <= 0 || dims[0] > 1 << 20 || dims[1] > 1 << 20)
    return false;
  nx = dims[0];
  ny = dims[1];
  z.resize(std::size_t(nx) * std::size_t(ny));
  return static_cast<bool>(in.read(reinterpret_cast<char*>(z.data()), static_cast<std::streamsize>(z.size() * sizeof(float))));
}

}  // namespace tg::tiling
