// bench_tiles: the paper's Table 1 rows "Full large zone" (50 km x 50 km, 3 h 15 min) and
// "Full zone split into 16 tiles" (1 h 07 min) on the synthetic region at 1 m, through the
// whole pipeline (description -> build): the large zone as a 3D Tiles 1.1 tileset (adaptive,
// 0.5 m at the leaves), the split as 4 x 4 GLB files (adaptive, 0.5 m). 50 km x 50 km at 1 m is
// 2.5e9 cells (10 GB of Float32 before compression), so by default the areas measured are
// 4, 16, 64 and 400 km^2; time and memory per km^2 show whether the cost grows linearly, and
// the last column extrapolates to 2500 km^2. Each case runs in its own child process (its own
// peak RSS), at 1 and at 2 threads, and with and without the compressed glTF of issue 12
// (KHR_mesh_quantization + EXT_meshopt_compression: the tileset's default, the split's option):
// the same error bound at the leaves, in fewer bytes (the bytes columns) and more CPU; the
// tileset's leaves are then 512 cells instead of 256 (its default when compressed, tiles.hpp).
//   bench_tiles [WORKDIR] [SIZES_KM] [THREADS]     e.g. bench_tiles bench-work 2,4,8,20 1,2
// Regions are generated once into WORKDIR/region_<size>km (DEM only) and reused; any raster
// GDAL reads can stand there as dem.tif (e.g. a VRT mosaic of a generated region, to reach
// 50 km x 50 km without generating it: generation takes longer than the build).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "isolated.hpp"
#include "cli/app.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

struct Result {
  double total = 0, cpu = 0, bytes = 0;
  long tilesetJson = 0;  // bytes of tileset.json (3D Tiles; implicit from 200 tiles)
  long triangles = 0, rssKiB = 0, files = 0;
  bool ok = false;
};

Result runCase(const fs::path& region, const fs::path& work, bool tileset, int threads, bool compress) {
  const std::string tag = std::string(tileset ? "tiles" : "split") + "_" + region.filename().string() + "_t" + std::to_string(threads) +
                          (compress ? "_c" : "_u");
  const fs::path desc = work / (tag + ".json");
  const fs::path resultFile = work / (tag + ".result");
  nlohmann::json output = tileset ? nlohmann::json{{"format", "3DTILES"}, {"data", {"T"}}, {"file", tag + "/tileset.json"},
                                                   {"constraints", {{"max_error", 0.5}, {"resume", false}, {"compress", compress}}}}
                                  : nlohmann::json{{"format", "GLTF"}, {"data", {"T"}}, {"file", tag + "/theater.glb"},
                                                   {"constraints", {{"tiles", {4, 4}}, {"compress", compress}}}};
  const nlohmann::json j = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (region / "dem.tif").string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "H"}}}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}}}},
      {"Outputs", {output}}};
  std::ofstream(desc) << j.dump(2);
  std::error_code ec;
  fs::remove_all(work / tag, ec);
  const nlohmann::json r = tg::bench::runIsolated(resultFile, [&] {
    App app;
    Diagnostics d;
    App::BuildOptions opts;
    opts.threads = threads;
    const auto t0 = std::chrono::steady_clock::now();
    const auto rep = app.build(desc, work, {}, d, opts);
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    long files = 0;
    for (const auto& e : fs::recursive_directory_iterator(work / tag))
      if (e.path().extension() == ".glb") ++files;
    const fs::path root = work / tag / "tileset.json";
    const long rootBytes = fs::exists(root) ? static_cast<long>(fs::file_size(root)) : 0;
    return nlohmann::json{{"total", total},   {"triangles", rep.outputs.at(0).triangles}, {"files", files},
                          {"bytes", rep.outputs.at(0).bytes}, {"tileset_json", rootBytes}};
  });
  Result res;
  if (!r.is_object()) return res;
  res.ok = true;
  res.total = r["total"];
  res.cpu = r["cpu_s"];
  res.rssKiB = r["rss_kib"];
  res.triangles = r["triangles"];
  res.files = r["files"];
  res.bytes = r["bytes"];
  res.tilesetJson = r["tileset_json"];
  fs::remove_all(work / tag, ec);  // keep the disk use of the benchmark small
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path work = fs::absolute(argc > 1 ? argv[1] : "bench-work");
  std::vector<double> sizes{2, 4, 8, 20};
  if (argc > 2) {
    sizes.clear();
    std::stringstream ss(argv[2]);
    std::string item;
    while (std::getline(ss, item, ',')) sizes.push_back(std::stod(item));
  }
  std::vector<int> threadCounts{1, 2};
  if (argc > 3) {
    threadCounts.clear();
    std::stringstream ss(argv[3]);
    std::string item;
    while (std::getline(ss, item, ',')) threadCounts.push_back(std::stoi(item));
  }
  fs::create_directories(work);
  std::printf("| area | case | threads | wall (s) | CPU (s) | s per km² | triangles | GLB files | bytes | bytes per km² | compressed / uncompressed | tileset.json bytes | peak RSS (MiB) | speed-up 1 -> 2 threads | extrapolated to 2500 km² | paper (50 km x 50 km, 4 cores) |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n");
  for (double km : sizes) {
    const fs::path region = work / ("region_" + std::to_string(static_cast<int>(km)) + "km");
    if (!fs::exists(region / "dem.tif")) {
      RegionOptions o;
      o.width = o.height = km * 1000.0;
      o.resolution = 1.0;
      o.lasDensity = 0;
      o.ortho = false;
      o.vectors = false;
      const auto g0 = std::chrono::steady_clock::now();
      generateRegion(o, region);
      std::fprintf(stderr, "generated %s in %.1f s\n", region.c_str(),
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count());
    }
    const double area = km * km;
    for (const bool tileset : {true, false}) {
      double oneThread[2] = {0, 0};  // wall at 1 thread, uncompressed and compressed
      for (const int threads : threadCounts) {
        double uncompressedBytes = 0;
        for (const bool compress : {false, true}) {
          const Result r = runCase(region, work, tileset, threads, compress);
          std::string name = tileset ? "Full large zone (3D Tiles, 0.5 m" : "Full zone split into 16 tiles (4 x 4 GLB, 0.5 m";
          // The tileset's leaves: 512 cells compressed, 256 uncompressed (the defaults; tiles.hpp)
          if (tileset) name += compress ? ", compressed, 512-cell leaves)" : ", uncompressed, 256-cell leaves)";
          else name += compress ? ", compressed)" : ", uncompressed)";
          const char* paper = tileset ? "3 h 15 min" : "1 h 07 min";
          if (!r.ok) {
            std::printf("| %.0f km² | %s | %d | failed | | | | | | | | | | | | %s |\n", area, name.c_str(), threads, paper);
            continue;
          }
          if (!compress) uncompressedBytes = r.bytes;
          if (threads == 1) oneThread[compress] = r.total;
          char speedup[32] = "", ratio[32] = "";
          if (threads == 2 && oneThread[compress] > 0) std::snprintf(speedup, sizeof speedup, "%.2f", oneThread[compress] / r.total);
          if (compress && uncompressedBytes > 0) std::snprintf(ratio, sizeof ratio, "%.3f", r.bytes / uncompressedBytes);
          const double extrapolated = r.total / area * 2500.0;
          char rootJson[32] = "";
          if (r.tilesetJson > 0) std::snprintf(rootJson, sizeof rootJson, "%ld", r.tilesetJson);
          std::printf("| %.0f km² | %s | %d | %.2f | %.2f | %.3f | %ld | %ld | %.0f | %.0f | %s | %s | %.0f | %s | %.0f min | %s |\n", area, name.c_str(), threads,
                      r.total, r.cpu, r.total / area, r.triangles, r.files, r.bytes, r.bytes / area, ratio, rootJson,
                      static_cast<double>(r.rssKiB) / 1024.0, speedup, extrapolated / 60.0, paper);
          std::fflush(stdout);
        }
      }
    }
  }
  std::printf("\nPaper: AMD Ryzen 5 3400G, 4 cores. Here: %ld cores available (shared).\n", sysconf(_SC_NPROCESSORS_ONLN));
  return 0;
}
