// bench_hmm_driver: runs fogleman/hmm's greedy-insertion triangulator (Triangulator, Heightmap,
// ThreadPool from its src/ folder, unchanged; built only when TG_HMM_SRC names that folder, see
// bench/CMakeLists.txt) on the 16-bit heights bench_terrain writes, for bench_terrain --hmm.
//
//   bench_hmm_driver in.u16 W H Z bound out.raw
//
// in.u16: W x H little-endian uint16 heights, row-major; hmm reads them as h / 65535 (as from
// its 16-bit PNGs) and its z scale is Z metres, so the bound (metres) is passed as bound / Z.
// Timed: Triangulator::Run and the result lists (no file I/O), wall and CPU (user + sys of the
// process: hmm's pool threads included). Prints "hmm bound B: T triangles P points wall W cpu C"
// and writes out.raw: uint32 nv, nt, then int32 (col, row) per vertex and int32 index triples.
#include <sys/resource.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <vector>

#include "triangulator.h"

namespace {
double cpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: %s in.u16 W H Z bound out.raw\n", argv[0]);
    return 2;
  }
  const int w = std::atoi(argv[2]), h = std::atoi(argv[3]);
  const double zScale = std::atof(argv[4]), bound = std::atof(argv[5]);
  if (w < 2 || h < 2 || !(zScale > 0) || !(bound > 0)) {
    std::fprintf(stderr, "bad arguments\n");
    return 2;
  }
  std::vector<std::uint16_t> q(std::size_t(w) * std::size_t(h));
  std::ifstream in(argv[1], std::ios::binary);
  in.read(reinterpret_cast<char*>(q.data()), std::streamsize(q.size() * 2));
  if (!in) {
    std::fprintf(stderr, "cannot read %zu heights from %s\n", q.size(), argv[1]);
    return 1;
  }
  std::vector<float> data(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) data[i] = float(q[i]) * (1.f / 65535.f);  // as hmm's PNG loader
  const auto hm = std::make_shared<Heightmap>(w, h, data);
  const auto pool = std::make_shared<ThreadPool>();
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpuSeconds();
  Triangulator tri(hm, pool);
  tri.Run(float(bound / zScale), 0, 0);
  const auto points = tri.Points(1.f);  // (x, -y, z)
  const auto triangles = tri.Triangles();
  const double cpu = cpuSeconds() - c0;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("hmm bound %g: %zu triangles %zu points wall %.3f cpu %.3f\n", bound, triangles.size(), points.size(), wall, cpu);
  std::ofstream out(argv[6], std::ios::binary);
  const std::uint32_t nv = std::uint32_t(points.size()), nt = std::uint32_t(triangles.size());
  out.write(reinterpret_cast<const char*>(&nv), 4);
  out.write(reinterpret_cast<const char*>(&nt), 4);
  for (const auto& p : points) {
    const std::int32_t v[2] = {std::int32_t(p.x), std::int32_t(-p.y)};
    out.write(reinterpret_cast<const char*>(v), 8);
  }
  for (const auto& t : triangles) {
    const std::int32_t v[3] = {t.x, t.y, t.z};
    out.write(reinterpret_cast<const char*>(v), 12);
  }
  return out ? 0 : 1;
}
