// bench_laz: LAZ decoding speed of theatergen's own LASzip decoder (io/laz_decoder.hpp) on one
// core: decoded point records per second (every field; for layered LAZ also the fields a point
// cloud keeps, the other layers skipped), the same on 2 threads sharing the chunks (wall rate,
// and CPU rate per core), and the full LAS reader path (records to a cloud) per second, CPU
// seconds beside wall time.
//
// Every repeat is also timed on its own (CPU time of the process, CLOCK_PROCESS_CPUTIME_ID): a
// line under the totals gives the median repeat's rate per core and the fastest repeat's ("best
// of N repeats (least disturbed)"). On a shared, noisy host the totals and medians move with the
// load; the best repeat is the closest to what the decoder does undisturbed (a repeat is never
// faster than the code allows, only slower). The first repeat starts cold (caches, page faults).
//
//   bench_laz [--repeat N] [--lazperf node_modules/laz-perf] [--decode-only | --decode-cloud] [file.laz ...]
//
// --decode-only runs only the one-core record decode with every field (--decode-cloud: with the
// cloud's fields, layered LAZ), e.g. under `valgrind --tool=callgrind` to count instructions per
// point.
// --lazperf runs the npm laz-perf WebAssembly decoder (node bench/lazperf.js) on the same files
// in the same run and prints the ratios of the speeds per core, for the totals, the median
// repeats and the best repeats (lazperf.js times its repeats the same way; install it anywhere
// with `npm install laz-perf`).
//
// Without a file, the shared samples laz_samples/autzen_trim.laz (point format 3, point-wise,
// 110,000 points) and ign_lidarhd/lidarhd_870000_6618000_subset.laz (point format 8, layered,
// extra bytes, 70,840 points) are used (../shared/data, or TG_SHARED_DATA). The machine's load
// average is printed first: on a loaded machine the figures are lower bounds.
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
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

std::vector<std::filesystem::path> defaultFiles() {
  const char* env = std::getenv("TG_SHARED_DATA");
  for (const std::filesystem::path& base : {std::filesystem::path(env ? env : ""), std::filesystem::path("../shared/data"),
                                           std::filesystem::path("/work/wt/shared/data"), std::filesystem::path("/work/shared/data")}) {
    std::vector<std::filesystem::path> found;
    for (const char* f : {"laz_samples/autzen_trim.laz", "ign_lidarhd/lidarhd_870000_6618000_subset.laz"})
      if (!base.empty() && std::filesystem::exists(base / f)) found.push_back(base / f);
    if (!found.empty()) return found;
  }
  return {};
}

double processCpuSeconds() {  // nanosecond resolution, for one repeat
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Timing {
  double wall = 0, cpu = 0;
  std::uint64_t points = 0;
  std::size_t repeats = 0;
  double median = 0, best = 0;  // the median and the fastest repeat's M points per CPU second
  [[nodiscard]] double perCore() const { return cpu > 0 ? 1e-6 * static_cast<double>(points) / cpu : 0; }
};

double medianOf(std::vector<double> v) {  // the mean of the two middle values for an even count (as lazperf.js)
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

template <typename F>
Timing measure(int repeat, F&& f) {
  Timing t;
  std::vector<double> rates;
  const double c0 = cpuSeconds();
  const auto w0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeat; ++r) {
    const double rc = processCpuSeconds();
    const std::uint64_t n = f();
    const double dc = processCpuSeconds() - rc;
    t.points += n;
    if (dc > 0) rates.push_back(1e-6 * static_cast<double>(n) / dc);
  }
  t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  t.cpu = cpuSeconds() - c0;
  t.repeats = rates.size();
  t.median = medianOf(rates);
  t.best = rates.empty() ? 0 : *std::max_element(rates.begin(), rates.end());
  return t;
}

// The totals' line, then the repeats' line (the same format as lazperf.js's, which
// lazperfRepeats parses).
void print(const char* what, const std::string& file, const Timing& t) {
  std::printf("%-9s %-28s %10llu points  wall %7.3f s  cpu %7.3f s  %6.2f M points/s (wall)  %6.2f M points/s per core (cpu)\n",
              what, file.c_str(), static_cast<unsigned long long>(t.points), t.wall, t.cpu,
              1e-6 * static_cast<double>(t.points) / t.wall, t.perCore());
  std::printf("%-9s %-28s per repeat, M points/s per core (cpu): median %6.2f, best of %zu repeats (least disturbed) %6.2f\n",
              "", "", t.median, t.repeats, t.best);
}

// laz-perf on `file` through node: its line is printed as it is; the timing is parsed from it.
std::optional<Timing> lazperf(const std::string& module, int repeat, const std::string& file) {
  const auto script = std::filesystem::path(TG_BENCH_DIR) / "lazperf.js";
  const std::string cmd = "node '" + script.string() + "' '" + module + "' " + std::to_string(repeat) + " '" + file + "'";
  std::fflush(stdout);
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return std::nullopt;
  char line[512];
  std::optional<Timing> t;
  while (std::fgets(line, sizeof line, p)) {
    std::fputs(line, stdout);
    // the repeats' line after the totals' line
    const char* rep = std::strstr(line, "(cpu): median");
    if (t && rep && std::sscanf(rep, "(cpu): median %lf, best of %zu repeats (least disturbed) %lf", &t->median, &t->repeats, &t->best) == 3)
      continue;
    Timing got;
    const char* at = std::strstr(line, " points  wall");
    if (!at || std::sscanf(at, " points  wall %lf s  cpu %lf s", &got.wall, &got.cpu) != 2) continue;
    const char* digits = at;
    while (digits > line && digits[-1] >= '0' && digits[-1] <= '9') --digits;
    got.points = std::strtoull(digits, nullptr, 10);
    t = got;
  }
  if (pclose(p) != 0) std::fprintf(stderr, "bench_laz: laz-perf run failed (%s)\n", cmd.c_str());
  return t;
}

tg::io::LazFields cloudFields() {  // what readLasPoints keeps
  tg::io::LazFields cloud;
  cloud.flags = cloud.scanAngle = cloud.userData = cloud.pointSourceId = cloud.gpsTime = cloud.nir = cloud.extraBytes =
      cloud.wavePacket = false;
  return cloud;
}

enum class Decode { Everything, All, Cloud };  // the whole bench, or one decode (--decode-only, --decode-cloud)

void benchFile(const std::filesystem::path& file, int repeat, const std::string& module, Decode decode) {
  tg::io::LasFileBytes bytes(file);
  const tg::io::LasHeader h = tg::io::readLasHeader(bytes, file.string());
  const std::string name = file.filename().string();
  std::printf("%s: LAS %d.%d, point format %d, %u-byte records, %llu points, %llu bytes, %d repeats\n", name.c_str(),
              h.versionMajor, h.versionMinor, h.pointFormat, h.recordLength, static_cast<unsigned long long>(h.pointCount),
              static_cast<unsigned long long>(bytes.size()), repeat);
  std::vector<unsigned char> buf(std::size_t{1} << 21);
  const std::size_t batch = buf.size() / h.recordLength;
  const auto records = [&](const tg::io::LazFields& fields) {
    tg::io::LazPointReader r(bytes, h, file.string(), fields);
    std::uint64_t n = 0;
    while (const std::size_t got = r.read(buf.data(), batch)) n += got;
    return n;
  };
  if (decode == Decode::Cloud) {
    print("selected", name, measure(repeat, [&] { return records(cloudFields()); }));
    return;
  }
  const Timing all = measure(repeat, [&] { return records({}); });
  print("records", name, all);
  if (decode == Decode::All) return;
  // The chunks shared among threads (chunk i to thread i mod T), each with its own file and
  // reader: the chunk table gives every chunk's offset, so chunks decode independently.
  for (const unsigned threads : {2u}) {
    Timing t = measure(repeat, [&] {
      std::vector<std::uint64_t> got(threads, 0);
      std::vector<std::thread> pool;
      for (unsigned k = 0; k < threads; ++k)
        pool.emplace_back([&, k] {
          tg::io::LasFileBytes own(file);
          tg::io::LazPointReader r(own, h, file.string());
          std::vector<std::size_t> mine;
          for (std::size_t c = k; c < r.chunkCount(); c += threads) mine.push_back(c);
          r.selectChunks(mine);
          std::vector<unsigned char> b(std::size_t{1} << 21);
          while (const std::size_t n = r.read(b.data(), b.size() / h.recordLength)) got[k] += n;
        });
      for (auto& th : pool) th.join();
      std::uint64_t n = 0;
      for (const auto g : got) n += g;
      return n;
    });
    print(threads == 2 ? "2 threads" : "threads", name, t);
  }
  if (h.pointFormat >= 6) {
    print("selected", name, measure(repeat, [&] { return records(cloudFields()); }));
  }
  print("cloud", name, measure(repeat, [&] {
          return static_cast<std::uint64_t>(tg::io::readLasPoints(bytes, h, {}, file.string()).size());
        }));
  if (module.empty()) return;
  if (const auto lp = lazperf(module, repeat, file.string()); lp && lp->perCore() > 0) {
    std::printf("ratio     %-28s records per core: theatergen / laz-perf = %.2f\n", name.c_str(), all.perCore() / lp->perCore());
    if (lp->median > 0 && lp->best > 0)
      std::printf("ratio     %-28s per repeat: median / median = %.2f, best / best = %.2f\n", name.c_str(), all.median / lp->median,
                  all.best / lp->best);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 5;
  std::string module;
  Decode decode = Decode::Everything;
  std::vector<std::filesystem::path> files;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--lazperf") == 0 && i + 1 < argc) module = argv[++i];
    else if (std::strcmp(argv[i], "--decode-only") == 0) decode = Decode::All;
    else if (std::strcmp(argv[i], "--decode-cloud") == 0) decode = Decode::Cloud;
    else files.emplace_back(argv[i]);
  }
  if (files.empty()) files = defaultFiles();
  if (files.empty()) {
    std::fprintf(stderr, "bench_laz: the shared LAZ samples were not found (set TG_SHARED_DATA or give a file)\n");
    return 2;
  }
  std::string load;
  std::getline(std::ifstream("/proc/loadavg"), load);
  std::printf("load average: %s (2 cores shared: a loaded machine gives lower figures)\n", load.c_str());
  try {
    for (const auto& file : files) benchFile(file, repeat, module, decode);
  } catch (const tg::Error& e) {
    std::fprintf(stderr, "bench_laz: %s\n", e.what());
    return 1;
  }
  return 0;
}
