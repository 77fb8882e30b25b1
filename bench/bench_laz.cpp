// bench_laz: LAZ decoding speed of theatergen's own LASzip decoder (io/laz_decoder.hpp) on one
// core: decoded point records per second, and the full LAS reader path (records to a cloud) per
// second, CPU seconds beside wall time.
//
//   bench_laz [--repeat N] [--lazperf node_modules/laz-perf] [file.laz ...]
//
// --lazperf runs the npm laz-perf WebAssembly decoder (node bench/lazperf.js) on the same files
// in the same run, for comparison (install it anywhere with `npm install laz-perf`).
//
// Without a file, the shared sample laz_samples/autzen_trim.laz (point format 3, 110,000 points)
// is used (../shared/data, or TG_SHARED_DATA).
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"

namespace {

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::filesystem::path defaultFile() {
  const char* env = std::getenv("TG_SHARED_DATA");
  for (const std::filesystem::path& base : {std::filesystem::path(env ? env : ""), std::filesystem::path("../shared/data"),
                                           std::filesystem::path("/work/wt/shared/data"), std::filesystem::path("/work/wt/shared")}) {
    const auto p = base / "laz_samples" / "autzen_trim.laz";
    if (!base.empty() && std::filesystem::exists(p)) return p;
  }
  return {};
}

struct Timing {
  double wall = 0, cpu = 0;
  std::uint64_t points = 0;
};

template <typename F>
Timing measure(int repeat, F&& f) {
  Timing t;
  const double c0 = cpuSeconds();
  const auto w0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeat; ++r) t.points += f();
  t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  t.cpu = cpuSeconds() - c0;
  return t;
}

void print(const char* what, const std::string& file, const Timing& t) {
  std::printf("%-9s %-28s %10llu points  wall %7.3f s  cpu %7.3f s  %6.2f M points/s (wall)  %6.2f M points/s per core (cpu)\n",
              what, file.c_str(), static_cast<unsigned long long>(t.points), t.wall, t.cpu, 1e-6 * t.points / t.wall,
              1e-6 * t.points / t.cpu);
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 5;
  std::string lazperf;
  std::vector<std::filesystem::path> files;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--lazperf") == 0 && i + 1 < argc) lazperf = argv[++i];
    else files.emplace_back(argv[i]);
  }
  if (files.empty()) {
    const auto p = defaultFile();
    if (p.empty()) {
      std::fprintf(stderr, "bench_laz: laz_samples/autzen_trim.laz not found (set TG_SHARED_DATA or give a file)\n");
      return 2;
    }
    files.push_back(p);
  }
  try {
    for (const auto& file : files) {
      tg::io::LasFileBytes bytes(file);
      const tg::io::LasHeader h = tg::io::readLasHeader(bytes, file.string());
      const std::string name = file.filename().string();
      std::printf("%s: LAS %d.%d, point format %d, %u-byte records, %llu points, %llu bytes, %d repeats\n", name.c_str(),
                  h.versionMajor, h.versionMinor, h.pointFormat, h.recordLength,
                  static_cast<unsigned long long>(h.pointCount), static_cast<unsigned long long>(bytes.size()), repeat);
      std::vector<unsigned char> buf(std::size_t{1} << 16 << 5);
      const std::size_t batch = buf.size() / h.recordLength;
      print("records", name, measure(repeat, [&] {
              tg::io::LazPointReader r(bytes, h, file.string());
              std::uint64_t n = 0;
              while (const std::size_t got = r.read(buf.data(), batch)) n += got;
              return n;
            }));
      print("cloud", name, measure(repeat, [&] {
              return static_cast<std::uint64_t>(tg::io::readLasPoints(bytes, h, {}, file.string()).size());
            }));
      if (!lazperf.empty()) {
        std::fflush(stdout);
        const auto script = std::filesystem::path(TG_BENCH_DIR) / "lazperf.js";
        const std::string cmd = "node '" + script.string() + "' '" + lazperf + "' " + std::to_string(repeat) + " '" +
                                file.string() + "'";
        if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "bench_laz: laz-perf run failed (%s)\n", cmd.c_str());
      }
    }
  } catch (const tg::Error& e) {
    std::fprintf(stderr, "bench_laz: %s\n", e.what());
    return 1;
  }
  return 0;
}
