// bench_terrain: grid and adaptive terrain meshing on a deterministic synthetic 1 m DEM (or a
// raw float32 raster), measured by the independent referee (measureMaxError).
//
//   bench_terrain [--size N] [--raw file.f32 W H cell [nodata]] [--errors 0.5,0.1]
//                 [--modes grid,adaptive] [--threads N] [--block N]
//                 [--write-u16 out.u16]         (quantised heights for hmm, with an ENVI .hdr)
//                 [--hmm-mesh hmm.raw]           (measure a mesh written by our hmm driver)
//                 [--dem synthetic|rough]        (rough: metre-scale roughness, 1 cm steps)
//                 [--roughness A]                (rough: amplitude of its coarsest octave, default 2 m)
//                 [--hmm DRIVER [--hmm-z Z]]     (runs hmm per bound in the same run, see below)
//                 [--write-f32 out.f32]          (the raster, to rerun it with --raw)
//
// DRIVER is bench_hmm_driver (bench/hmm_driver.cpp, built when cmake is given TG_HMM_SRC =
// fogleman/hmm's src/ folder: its Triangulator, Heightmap and ThreadPool, unchanged), or any
// program with its interface: `DRIVER in.u16 W H Z bound out.raw` loads
// the 16-bit heights (h / 65535 * Z metres, Z = 300 synthetic, 655.35 rough, or --hmm-z), runs
// Triangulator::Run(bound / Z) on hmm's default thread pool, prints
// "... triangles ... wall W cpu C" (triangulation only, CPU = user + sys of the process) and
// writes uint32 nv, nt, int32 (col, row) per vertex and int32 index triples. Its mesh is then
// measured here by the same referee as ours.
//
// Synthetic heights are quantised to 65536 steps over 0..300 m so the same values can be fed
// to fogleman/hmm as a 16-bit PNG (hmm -z 300).
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "terrain/heightfield.hpp"

namespace {

std::uint32_t hash2(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  std::uint32_t h = std::uint32_t(x) * 0x8da6b343u ^ std::uint32_t(y) * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 13; h *= 0x85ebca6bu; h ^= h >> 16;
  return h;
}
// gradient noise in [-1, 1]
double noise(double x, double y, std::uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const std::int32_t ix = std::int32_t(fx), iy = std::int32_t(fy);
  const double dx = x - fx, dy = y - fy;
  const auto grad = [&](std::int32_t cx, std::int32_t cy, double px, double py) {
    const double a = double(hash2(cx, cy, seed)) * (6.283185307179586 / 4294967296.0);
    return std::cos(a) * px + std::sin(a) * py;
  };
  const auto fade = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  const double u = fade(dx), v = fade(dy);
  const double n00 = grad(ix, iy, dx, dy), n10 = grad(ix + 1, iy, dx - 1, dy);
  const double n01 = grad(ix, iy + 1, dx, dy - 1), n11 = grad(ix + 1, iy + 1, dx - 1, dy - 1);
  return 1.4142 * ((n00 * (1 - u) + n10 * u) * (1 - v) + (n01 * (1 - u) + n11 * u) * v);
}

// Ridged multifractal mountains + fBm hills, carved by a winding valley system; 1 m cells.
std::vector<float> synthDem(int n) {
  std::vector<double> h(std::size_t(n) * std::size_t(n));
  double lo = 1e30, hi = -1e30;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double px = x / 1400.0, py = y / 1400.0;
      // domain warp
      const double wx = px + 0.25 * noise(px * 1.3, py * 1.3, 7), wy = py + 0.25 * noise(px * 1.3 + 5.2, py * 1.3, 8);
      double ridged = 0, amp = 1, freq = 1, weight = 1;
      for (int o = 0; o < 8; ++o) {
        double s = 1.0 - std::fabs(noise(wx * freq, wy * freq, 11u + std::uint32_t(o)));
        s *= s * weight;
        weight = std::clamp(s * 1.6, 0.0, 1.0);
        ridged += s * amp;
        amp *= 0.42;
        freq *= 2.03;
      }
      double fbm = 0;
      amp = 1; freq = 4;
      for (int o = 0; o < 9; ++o) {
        fbm += noise(px * freq, py * freq, 40u + std::uint32_t(o)) * amp;
        amp *= 0.4;
        freq *= 2.0;
      }
      const double valley = std::fabs(noise(wx * 0.9, wy * 0.9, 99));
      const double carve = 1.0 - std::exp(-valley * valley * 40.0);
      const double v = (0.7 * ridged + 0.25 * fbm + 0.3) * (0.35 + 0.65 * carve);
      h[std::size_t(y) * std::size_t(n) + std::size_t(x)] = v;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  std::vector<float> z(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double q = std::round((h[i] - lo) / (hi - lo) * 65535.0);
    z[i] = float(q * (300.0 / 65535.0));
  }
  return z;
}

// The "rough" case: the same landscape (0..300 m) with metre-scale roughness (rocks, scree,
// vegetation left in a DSM-like surface: fBm from 64 m down to 2 m wavelengths, `amplitude` at the
// coarsest, each octave 0.6 of the last), quantised to 1 cm (so -z 655.35 feeds it to hmm
// exactly as 16-bit steps).
std::vector<float> roughDem(int n, double amplitude) {
  std::vector<float> z = synthDem(n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      double r = 0, amp = amplitude, wl = 64.0;
      for (int o = 0; o < 6; ++o) {
        r += amp * noise(x / wl, y / wl, 200u + std::uint32_t(o));
        amp *= 0.6;
        wl *= 0.5;
      }
      float& v = z[std::size_t(y) * std::size_t(n) + std::size_t(x)];
      v = float(std::round((double(v) + amplitude + r) * 100.0) / 100.0);
    }
  return z;
}

double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

long peakRssMb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024;
}

// FNV-1a of the mesh's positions and indices (to tell whether two builds give the same mesh)
std::uint64_t meshHash(const tg::Mesh& m) {
  std::uint64_t h = 1469598103934665603ull;
  const auto add = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  add(m.positions.data(), m.positions.size() * sizeof(float));
  add(m.indices.data(), m.indices.size() * sizeof(std::uint32_t));
  return h;
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// One run of an external hmm driver (hmm_drv in.u16 W H zscale bound out.raw, see the header):
// its own triangulation-only wall and CPU seconds, parsed from its line "... wall W cpu C".
struct HmmRun {
  bool ok = false;
  double wall = 0, cpu = 0;
};
HmmRun runHmm(const std::string& driver, const std::string& u16, int w, int h, double zRange, const std::string& bound,
              const std::string& out) {
  HmmRun res;
  const std::string cmd = "'" + driver + "' '" + u16 + "' " + std::to_string(w) + " " + std::to_string(h) + " " +
                          std::to_string(zRange) + " " + bound + " '" + out + "'";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return res;
  char line[512];
  while (std::fgets(line, sizeof line, p)) {
    std::fputs(line, stderr);
    const char* wp = std::strstr(line, "wall ");
    const char* cp = std::strstr(line, "cpu ");
    if (wp && cp) {
      res.wall = std::atof(wp + 5);
      res.cpu = std::atof(cp + 4);
      res.ok = true;
    }
  }
  res.ok = pclose(p) == 0 && res.ok;
  return res;
}

// Reads a mesh written by the hmm driver (uint32 nv, nt; int32 (col, row) per vertex; int32
// triangles) and places it like ours, heights from the raster.
tg::Mesh readHmmMesh(const std::string& path, const tg::ElevationRaster& r, const tg::GridPlacement& pl) {
  std::ifstream f(path, std::ios::binary);
  std::uint32_t nv = 0, nt = 0;
  f.read(reinterpret_cast<char*>(&nv), 4);
  f.read(reinterpret_cast<char*>(&nt), 4);
  std::vector<std::int32_t> pts(2 * std::size_t(nv)), tri(3 * std::size_t(nt));
  f.read(reinterpret_cast<char*>(pts.data()), std::streamsize(pts.size() * 4));
  f.read(reinterpret_cast<char*>(tri.data()), std::streamsize(tri.size() * 4));
  tg::Mesh m;
  for (std::uint32_t i = 0; i < nv; ++i) {
    const int c = pts[2 * i], rr = pts[2 * i + 1];
    m.positions.insert(m.positions.end(), {float(pl.e0 + c * pl.de), float(pl.n0 + rr * pl.dn), r.at(c, rr)});
  }
  m.indices.assign(tri.begin(), tri.end());
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  int size = 4097, threads = 0, block = 0;
  bool flips = true;
  std::string raw, u16Out, f32Out, hmmMesh, hmmDriver, dem = "synthetic", caseName;
  double hmmZ = 0, roughness = 2.0;
  int rw = 0, rh = 0;
  double cell = 1.0, nodata = NAN;
  std::vector<std::string> errors{"0.5", "0.1"}, modes{"grid", "adaptive"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto need = [&](int k) {
      if (i + k >= argc) { std::fprintf(stderr, "%s needs %d argument(s)\n", a.c_str(), k); std::exit(2); }
    };
    if (a == "--size") { need(1); size = std::atoi(argv[++i]); }
    else if (a == "--raw") {
      need(4);
      raw = argv[++i]; rw = std::atoi(argv[++i]); rh = std::atoi(argv[++i]); cell = std::atof(argv[++i]);
      if (i + 1 < argc) {  // optional NoData value: any number (also negative)
        char* end = nullptr;
        const double v = std::strtod(argv[i + 1], &end);
        if (end && *end == 0 && end != argv[i + 1]) { nodata = v; ++i; }
      }
    }
    else if (a == "--dem") {
      need(1); dem = argv[++i];
      if (dem != "synthetic" && dem != "rough") { std::fprintf(stderr, "--dem synthetic|rough\n"); return 2; }
    }
    else if (a == "--roughness") { need(1); roughness = std::atof(argv[++i]); }
    else if (a == "--name") { need(1); caseName = argv[++i]; }
    else if (a == "--errors") { need(1); errors = splitList(argv[++i]); }
    else if (a == "--modes") { need(1); modes = splitList(argv[++i]); }
    else if (a == "--threads") { need(1); threads = std::atoi(argv[++i]); }
    else if (a == "--no-flips") { flips = false; }
    else if (a == "--block") { need(1); block = std::atoi(argv[++i]); }
    else if (a == "--write-u16") { need(1); u16Out = argv[++i]; }
    else if (a == "--hmm-mesh") { need(1); hmmMesh = argv[++i]; }
    else if (a == "--hmm") { need(1); hmmDriver = argv[++i]; }
    else if (a == "--hmm-z") { need(1); hmmZ = std::atof(argv[++i]); }
    else if (a == "--write-f32") { need(1); f32Out = argv[++i]; }
    else { std::fprintf(stderr, "unknown argument %s (see the header of bench_terrain.cpp)\n", a.c_str()); return 2; }
  }
  if (caseName.empty()) caseName = raw.empty() ? dem : "raw";
  // 16-bit steps for hmm: 300 m / 65535 (synthetic), 1 cm (rough)
  const double zRange = hmmZ > 0 ? hmmZ : dem == "rough" ? 655.35 : 300.0;
  tg::ElevationRaster r;
  const auto g0 = std::chrono::steady_clock::now();
  if (!raw.empty()) {
    r.grid.width = rw; r.grid.height = rh;
    r.z.resize(std::size_t(rw) * std::size_t(rh));
    std::ifstream f(raw, std::ios::binary);
    f.read(reinterpret_cast<char*>(r.z.data()), std::streamsize(r.z.size() * sizeof(float)));
    if (!f) { std::fprintf(stderr, "cannot read %zu floats from %s\n", r.z.size(), raw.c_str()); return 1; }
    for (float& v : r.z)
      if (!std::isnan(nodata) && (v == float(nodata) || v < -1e30f)) v = NAN;
  } else {
    r.grid.width = r.grid.height = size;
    r.z = dem == "rough" ? roughDem(size, roughness) : synthDem(size);
  }
  r.grid.dx = cell; r.grid.dy = -cell;
  const double genSec = std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
  std::fprintf(stderr, "raster %dx%d ready in %.2f s\n", r.grid.width, r.grid.height, genSec);
  if (!f32Out.empty()) {
    std::ofstream f(f32Out, std::ios::binary);
    f.write(reinterpret_cast<const char*>(r.z.data()), std::streamsize(r.z.size() * sizeof(float)));
  }
  tg::GridPlacement pl;
  pl.de = cell; pl.dn = -cell;
  if (!hmmDriver.empty() && u16Out.empty()) u16Out = "/tmp/bench_terrain_" + std::to_string(getpid()) + ".u16";
  if (!u16Out.empty()) {
    std::vector<std::uint16_t> q(r.z.size());
    for (std::size_t i = 0; i < q.size(); ++i)
      q[i] = std::uint16_t(std::clamp(std::lround(double(r.z[i]) / zRange * 65535.0), 0L, 65535L));
    std::ofstream f(u16Out, std::ios::binary);
    f.write(reinterpret_cast<const char*>(q.data()), std::streamsize(q.size() * 2));
    std::ofstream hd(u16Out.substr(0, u16Out.rfind('.')) + ".hdr");
    hd << "ENVI\nsamples = " << r.grid.width << "\nlines = " << r.grid.height
       << "\nbands = 1\nheader offset = 0\nfile type = ENVI Standard\ndata type = 12\ninterleave = bsq\nbyte order = 0\n";
    std::fprintf(stderr, "wrote %s (+ .hdr); hmm -z %g\n", u16Out.c_str(), zRange);
  }
  std::printf("| case | size | mode | max_error req (m) | measured max error (m) | triangles | vertices | wall (s) | cpu (s) | peak RSS (MB) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  const std::string sz = std::to_string(r.grid.width) + "x" + std::to_string(r.grid.height);
  if (!hmmMesh.empty()) {
    const tg::Mesh m = readHmmMesh(hmmMesh, r, pl);
    std::size_t unc = 0;
    const double e = tg::measureMaxError(r, pl, m, &unc);
    std::printf("| %s | %s | hmm (measured here) | - | %.6f | %zu | %zu | see hmm log | - | - |\n", caseName.c_str(), sz.c_str(), e,
                m.triangleCount(), m.vertexCount());
    std::fprintf(stderr, "hmm mesh: uncovered valid cells %zu\n", unc);
  }
  struct Ratio { std::string bound; double tri, cpu; };
  std::vector<Ratio> ratios;
  for (const auto& mode : modes) {
    if (mode == "grid") {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpuSeconds();
      tg::Mesh m = tg::triangulateGrid(r, pl);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double cs = cpuSeconds() - c0;
      std::size_t unc = 0;
      const double e = tg::measureMaxError(r, pl, m, &unc);
      std::printf("| %s | %s | grid | 0 | %.6f | %zu | %zu | %.3f | %.3f | %ld |\n", caseName.c_str(), sz.c_str(), e,
                  m.triangleCount(), m.vertexCount(), s, cs, peakRssMb());
      continue;
    }
    for (const auto& es : errors) {
      tg::AdaptiveOptions o;
      o.maxError = std::atof(es.c_str());
      o.threads = threads;
      o.blockSize = block;
      o.dataFlips = flips;
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpuSeconds();
      tg::Mesh m = tg::triangulateAdaptive(r, pl, o);  // no stats: time the mesher alone
      const double cs = cpuSeconds() - c0;
      const double ws = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::size_t unc = 0, bad = 0;
      const double measured = tg::measureMaxError(r, pl, m, &unc, &bad);
      std::printf("| %s | %s | adaptive%s (%d thr) | %s | %.6f | %zu | %zu | %.3f | %.3f | %ld |\n", caseName.c_str(), sz.c_str(),
                  flips ? "" : " no-flips", threads, es.c_str(), measured, m.triangleCount(), m.vertexCount(), ws, cs, peakRssMb());
      if (unc || bad) std::fprintf(stderr, "adaptive %s: %zu valid cells uncovered, %zu NoData covered\n", es.c_str(), unc, bad);
      std::fprintf(stderr, "adaptive %s: mesh hash %016llx\n", es.c_str(), static_cast<unsigned long long>(meshHash(m)));
      std::fflush(stdout);
      if (!hmmDriver.empty()) {
        const std::string out = u16Out + "." + es + ".raw";
        const HmmRun hr = runHmm(hmmDriver, u16Out, r.grid.width, r.grid.height, zRange, es, out);
        if (!hr.ok) { std::fprintf(stderr, "hmm driver %s failed\n", hmmDriver.c_str()); continue; }
        const tg::Mesh hm = readHmmMesh(out, r, pl);
        std::remove(out.c_str());
        std::size_t hu = 0;
        const double he = tg::measureMaxError(r, pl, hm, &hu);
        std::printf("| %s | %s | fogleman/hmm | %s | %.6f | %zu | %zu | %.3f | %.3f | - |\n", caseName.c_str(), sz.c_str(), es.c_str(), he,
                    hm.triangleCount(), hm.vertexCount(), hr.wall, hr.cpu);
        if (hu) std::fprintf(stderr, "hmm %s: %zu valid cells uncovered\n", es.c_str(), hu);
        ratios.push_back({es, double(m.triangleCount()) / double(hm.triangleCount()), cs / hr.cpu});
        std::fflush(stdout);
      }
    }
  }
  if (!ratios.empty()) {
    std::printf("\n| bound (m) | triangles / hmm's | CPU s / hmm's |\n|---|---:|---:|\n");
    for (const auto& q : ratios) std::printf("| %s | %.3f | %.3f |\n", q.bound.c_str(), q.tri, q.cpu);
  }
  if (!hmmDriver.empty()) {
    std::remove(u16Out.c_str());
    std::remove((u16Out.substr(0, u16Out.rfind('.')) + ".hdr").c_str());
  }
  return 0;
}
