// quantized-mesh-1.0 terrain and its image pyramid (tiles/quantized_mesh.hpp), written from the
// specification (CesiumGS/quantized-mesh README: the 88-byte header, zig-zag delta vertex data,
// high-water-mark indices, edge indices, extensions 1 octvertexnormals and 2 watermask; layer.json
// as TileJSON 2.1.0) and the TMS layout of the OSGeo Tile Map Service specification.
#include "tiles/quantized_mesh.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "geo/ecef.hpp"
#include "terrain/heightfield.hpp"
#include "tiles/image_pyramid.hpp"
#include "tiles/tile_parts.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

using namespace geographic;

constexpr double kPi = 3.14159265358979323846;
constexpr double kWgs84A = 6378137.0, kWgs84B = 6356752.314245179;
constexpr int kQuant = 32767;  // u, v, height: 0..32767

// Lattice step of level L, degrees: one expression for every tile, so shared samples are the same doubles.
double latticeStep(int level, int n) { return 180.0 / (double(n) * std::ldexp(1.0, level)); }

struct Writer;

// The samples of one tile's lattice with a ring of one sample around it (for the normals):
// (n + 3)^2, i and j in -1..n+1, j from the south.
struct Lattice {
  int n = 0, side = 0;
  std::vector<float> h;       // ellipsoidal height, metres (0 where no data)
  std::vector<float> z;       // the DEM's height, metres; NaN where no data
  std::vector<double> lon, lat;
  [[nodiscard]] std::size_t at(int i, int j) const { return std::size_t(j + 1) * std::size_t(side) + std::size_t(i + 1); }
};

// One thread's PROJ objects.
struct ThreadGeo {
  std::unique_ptr<Transformer> dem;    // DEM CRS -> EPSG:4979
  std::unique_ptr<Transformer> image;  // image CRS -> EPSG:4326
};

struct Writer {
  const HeightSampler& dem;
  const QuantizedMeshOptions& o;
  fs::path folder;
  Transformer toGeo;                   // the one operation, DEM CRS -> EPSG:4979
  std::array<double, 4> extent{};      // degrees
  double cellMetres = 1;
  int n = 64;

  Writer(const HeightSampler& d, const QuantizedMeshOptions& opt, fs::path f, Transformer t)
      : dem(d), o(opt), folder(std::move(f)), toGeo(std::move(t)) {}

  // Every s-th DEM cell at level L: the largest power of two s with s cells within the lattice step.
  [[nodiscard]] int strideOf(int level) const {
    const double step = latticeStep(level, n) * kMetresPerDegree;
    int s = 1;
    while (s < (1 << 20) && 2.0 * s * cellMetres <= step) s *= 2;
    return s;
  }

  [[nodiscard]] double boundOf(int level, int deepest) const {
    if (level == deepest) return o.maxError;
    return std::max(o.maxError, kCesiumLevelZeroError / std::ldexp(1.0, level));
  }

  // A tile's lattice positions, heights 0 and no data.
  [[nodiscard]] Lattice positions(int level, int tx, int ty) const {
    Lattice L;
    L.n = n;
    L.side = n + 3;
    const std::size_t count = std::size_t(L.side) * std::size_t(L.side);
    L.h.assign(count, 0.0f);
    L.z.assign(count, std::numeric_limits<float>::quiet_NaN());
    L.lon.resize(count);
    L.lat.resize(count);
    const double step = latticeStep(level, n);
    for (int j = -1; j <= n + 1; ++j)
      for (int i = -1; i <= n + 1; ++i) {
        const long long gi = static_cast<long long>(tx) * n + i, gj = static_cast<long long>(ty) * n + j;
        const std::size_t k = L.at(i, j);
        L.lon[k] = -180.0 + double(gi) * step;
        L.lat[k] = std::clamp(-90.0 + double(gj) * step, -90.0, 90.0);
      }
    return L;
  }

  Lattice sample(int level, int tx, int ty, int stride, Transformer& t) const {
    Lattice L = positions(level, tx, ty);
    const double margin = 2 * latticeStep(level, n);
    std::vector<std::size_t> inside;
    std::vector<double> xs, ys, zs;
    for (int j = -1; j <= n + 1; ++j)
      for (int i = -1; i <= n + 1; ++i) {
        const std::size_t k = L.at(i, j);
        if (L.lon[k] >= extent[0] - margin && L.lon[k] <= extent[2] + margin && L.lat[k] >= extent[1] - margin &&
            L.lat[k] <= extent[3] + margin) {
          inside.push_back(k);
          xs.push_back(L.lon[k]);
          ys.push_back(L.lat[k]);
          zs.push_back(0.0);
        }
      }
    if (inside.empty()) return L;
    t.inverse(xs.data(), ys.data(), zs.data(), xs.size());
    const GridGeometry& g = dem.grid();
    // fractional cell coordinates (cell centres at whole numbers)
    std::vector<double> cs(xs.size()), rs(xs.size());
    double cmin = 1e300, cmax = -1e300, rmin = 1e300, rmax = -1e300;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      cs[k] = (xs[k] - g.x0) / g.dx - 0.5;
      rs[k] = (ys[k] - g.y0) / g.dy - 0.5;
      if (!std::isfinite(cs[k]) || !std::isfinite(rs[k])) continue;
      cmin = std::min(cmin, cs[k]), cmax = std::max(cmax, cs[k]);
      rmin = std::min(rmin, rs[k]), rmax = std::max(rmax, rs[k]);
    }
    if (!(cmax >= -1 && rmax >= -1 && cmin <= g.width && rmin <= g.height)) return L;
    const auto down = [stride](double v) { return int(std::floor(std::floor(v) / stride)) * stride; };
    const int col0 = std::max(down(std::max(cmin, -1.0)), -stride);
    const int row0 = std::max(down(std::max(rmin, -1.0)), -stride);
    const int col1 = int(std::ceil(std::min(cmax, double(g.width)))), row1 = int(std::ceil(std::min(rmax, double(g.height))));
    const int nx = (col1 - col0) / stride + 2, ny = (row1 - row0) / stride + 2;
    const std::vector<float> cells = dem.sample(col0, row0, stride, nx, ny);
    const double vunit = dem.verticalUnit() > 0 ? dem.verticalUnit() : 1.0;
    std::vector<std::size_t> valid;
    std::vector<double> hx, hy, hz;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      if (!std::isfinite(cs[k]) || !std::isfinite(rs[k])) continue;
      const double fc = (cs[k] - col0) / stride, fr = (rs[k] - row0) / stride;
      const int i0 = int(std::floor(fc)), j0 = int(std::floor(fr));
      const double u = fc - i0, v = fr - j0;
      double sum = 0, wsum = 0;
      for (int c = 0; c < 4; ++c) {
        const int ii = i0 + (c & 1), jj = j0 + (c >> 1);
        if (ii < 0 || jj < 0 || ii >= nx || jj >= ny) continue;
        const float zc = cells[std::size_t(jj) * std::size_t(nx) + std::size_t(ii)];
        const double w = ((c & 1) ? u : 1 - u) * ((c >> 1) ? v : 1 - v);
        if (std::isnan(zc) || w <= 0) continue;
        sum += w * zc;
        wsum += w;
      }
      // no data: no valid cell, or the valid ones weigh less than half (the point lies more than
      // half a cell beyond the last valid centre: off the raster's cells)
      if (wsum < 0.5) continue;
      const float zm = float(sum / wsum * vunit);
      L.z[inside[k]] = zm;
      valid.push_back(inside[k]);
      hx.push_back(xs[k]);
      hy.push_back(ys[k]);
      hz.push_back(double(zm));
    }
    if (!valid.empty()) t.transform(hx.data(), hy.data(), hz.data(), hx.size());
    for (std::size_t k = 0; k < valid.size(); ++k) L.h[valid[k]] = std::isfinite(hz[k]) ? float(hz[k]) : 0.0f;
    return L;
  }
};

// ---- encoding ----------------------------------------------------------------------------------

void put(std::vector<std::uint8_t>& b, const void* p, std::size_t n) {
  const auto* c = static_cast<const std::uint8_t*>(p);
  b.insert(b.end(), c, c + n);  // little-endian host (x86-64, aarch64)
}
void putU16(std::vector<std::uint8_t>& b, std::uint16_t v) { put(b, &v, 2); }
void putU32(std::vector<std::uint8_t>& b, std::uint32_t v) { put(b, &v, 4); }
void putF64(std::vector<std::uint8_t>& b, double v) { put(b, &v, 8); }
void putF32(std::vector<std::uint8_t>& b, float v) { put(b, &v, 4); }

std::uint16_t zigZag(int delta) { return std::uint16_t((unsigned(delta) << 1) ^ unsigned(delta >> 31)); }

// Oct encoding of a unit vector into two bytes (Cigolle et al. 2014, as CesiumJS decodes it).
std::array<std::uint8_t, 2> octEncode(double x, double y, double z) {
  const double l1 = std::fabs(x) + std::fabs(y) + std::fabs(z);
  double ox = x / l1, oy = y / l1;
  if (z < 0) {
    const double tx = ox;
    ox = (1 - std::fabs(oy)) * (tx >= 0 ? 1 : -1);
    oy = (1 - std::fabs(tx)) * (oy >= 0 ? 1 : -1);
  }
  const auto snorm = [](double v) { return std::uint8_t(std::lround((std::clamp(v, -1.0, 1.0) * 0.5 + 0.5) * 255.0)); };
  return {snorm(ox), snorm(oy)};
}

std::array<double, 3> up(double lon, double lat) {
  const double lo = lon * kPi / 180, la = lat * kPi / 180;
  return {std::cos(la) * std::cos(lo), std::cos(la) * std::sin(lo), std::sin(la)};
}

struct TileResult {
  std::size_t triangles = 0, vertices = 0;
  std::uintmax_t bytes = 0;
  double measured = 0;
  float minH = 0, maxH = 0;  // ellipsoidal heights of the samples with data (hasData)
  bool hasData = false;
};

// The horizon occlusion point of ECEF points (CesiumJS's EllipsoidalOccluder, in ellipsoid-scaled
// space), in the direction `dir` (scaled, unit). When a point lies too far round the ellipsoid
// for one (level-0 tiles span a hemisphere), a point a million radii out along `dir`: a point at
// infinity in the direction of a tile's centre is below the horizon only when the whole
// hemisphere around it is, which holds every tile within it.
std::array<double, 3> horizonPoint(const std::vector<std::array<double, 3>>& pts, const std::array<double, 3>& dir) {
  double best = 0;
  for (const auto& p : pts) {
    const double sx = p[0] / kWgs84A, sy = p[1] / kWgs84A, sz = p[2] / kWgs84B;
    double m2 = sx * sx + sy * sy + sz * sz;
    double m = std::sqrt(m2);
    const double dx = sx / m, dy = sy / m, dz = sz / m;
    m2 = std::max(1.0, m2);
    m = std::max(1.0, m);
    const double cosA = dx * dir[0] + dy * dir[1] + dz * dir[2];
    const double cx = dy * dir[2] - dz * dir[1], cy = dz * dir[0] - dx * dir[2], cz = dx * dir[1] - dy * dir[0];
    const double sinA = std::sqrt(cx * cx + cy * cy + cz * cz);
    const double cosB = 1.0 / m, sinB = std::sqrt(m2 - 1.0) * cosB;
    const double den = cosA * cosB - sinA * sinB;
    if (!(den > 1e-9)) return {dir[0] * 1e6, dir[1] * 1e6, dir[2] * 1e6};
    best = std::max(best, 1.0 / den);
  }
  return {dir[0] * best, dir[1] * best, dir[2] * best};
}

// A tile's lattice meshed within `bound`, its vertices in order of first use (high-water-mark
// indices need it), on the lattice (is, js) and quantized (us, vs: 0..32767).
struct TileMesh {
  std::vector<int> us, vs, is, js;
  std::vector<float> hs;  // ellipsoidal heights, metres
  std::vector<std::uint32_t> tris;
  float minH = 0, maxH = 0;  // of the vertices
  double measured = 0;       // metres, against the lattice
};

TileMesh meshTile(const Lattice& L, int n, double bound) {
  TileMesh tm;
  // the tile's lattice as a raster, row 0 north
  ElevationRaster r;
  r.grid.width = r.grid.height = n + 1;
  r.z.resize(std::size_t(n + 1) * std::size_t(n + 1));
  for (int row = 0; row <= n; ++row)
    for (int col = 0; col <= n; ++col) r.z[std::size_t(row) * std::size_t(n + 1) + std::size_t(col)] = L.h[L.at(col, n - row)];
  GridPlacement pl;  // east = col, north = -row: counter-clockwise seen from above is counter-clockwise in (u, v)
  pl.e0 = 0, pl.de = 1, pl.n0 = 0, pl.dn = -1;
  Mesh m;
  if (bound > 0) {
    AdaptiveOptions ao;
    ao.maxError = bound;
    ao.threads = 1;
    AdaptiveStats st;
    m = triangulateAdaptive(r, pl, ao, &st);
    tm.measured = st.measuredMaxError;
  } else {
    m = triangulateGrid(r, pl);
  }
  // vertices in the order of first use (high-water-mark indices need it)
  const std::size_t nv = m.vertexCount();
  std::vector<std::uint32_t> order(nv, 0xffffffffu);
  std::vector<std::uint32_t> byNew;
  std::vector<std::uint32_t>& tris = tm.tris;
  tris.reserve(m.indices.size());
  std::vector<int> col(nv), row(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    col[v] = int(std::lround(m.positions[3 * v]));
    row[v] = int(std::lround(-m.positions[3 * v + 1]));
  }
  const auto uOf = [n](int c) { return int(std::lround(double(c) * kQuant / n)); };
  for (std::size_t k = 0; k + 2 < m.indices.size(); k += 3) {
    std::array<std::uint32_t, 3> tri = {m.indices[k], m.indices[k + 1], m.indices[k + 2]};
    // counter-clockwise in (u, v) (v north): (col, -row)
    const double ax = col[tri[0]], ay = -row[tri[0]], bx = col[tri[1]], by = -row[tri[1]], cx = col[tri[2]], cy = -row[tri[2]];
    const double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (area == 0) continue;
    if (area < 0) std::swap(tri[1], tri[2]);
    for (std::uint32_t v : tri) {
      if (order[v] == 0xffffffffu) {
        order[v] = std::uint32_t(byNew.size());
        byNew.push_back(v);
      }
      tris.push_back(order[v]);
    }
  }
  const std::size_t vc = byNew.size();
  if (vc > 65536) throw Error("quantized-mesh: a tile has " + std::to_string(vc) + " vertices (16-bit indices hold 65536)");
  std::vector<int>&us = tm.us, &vs = tm.vs, &is = tm.is, &js = tm.js;
  std::vector<float>& hs = tm.hs;
  us.resize(vc), vs.resize(vc), is.resize(vc), js.resize(vc), hs.resize(vc);
  float& minH = tm.minH;
  float& maxH = tm.maxH;
  minH = std::numeric_limits<float>::infinity(), maxH = -minH;
  for (std::size_t k = 0; k < vc; ++k) {
    is[k] = col[byNew[k]];
    js[k] = n - row[byNew[k]];
    us[k] = uOf(is[k]);
    vs[k] = uOf(js[k]);
    hs[k] = L.h[L.at(is[k], js[k])];
    minH = std::min(minH, hs[k]);
    maxH = std::max(maxH, hs[k]);
  }
  return tm;
}

// The tile's bytes (uncompressed): header, vertices, indices, edges, extensions 1 and 2.
std::vector<std::uint8_t> encodeTile(const TileMesh& tm, const Lattice& L, int level, int tx, int ty, double quantum, double waterLevel) {
  const int n = L.n;
  const std::size_t vc = tm.us.size();
  const std::vector<int>&us = tm.us, &vs = tm.vs, &is = tm.is, &js = tm.js;
  const std::vector<float>& hs = tm.hs;
  const std::vector<std::uint32_t>& tris = tm.tris;
  // heights on the level's grid of multiples of `quantum`: minHeight the multiple at or below the
  // lowest vertex, maxHeight 32767 quanta above (both exact in float32, quantumOf sees to it)
  const double dmin = std::floor(double(tm.minH) / quantum) * quantum, dmax = dmin + kQuant * quantum;
  const auto minH = float(dmin), maxH = float(dmax);
  if (double(minH) != dmin || double(maxH) != dmax || double(tm.maxH) > dmax)
    throw Error("quantized-mesh: a tile's heights do not fit its level's height quantum (internal)");
  std::vector<int> hq(vc);
  for (std::size_t k = 0; k < vc; ++k) hq[k] = std::clamp(int(std::lround((double(hs[k]) - dmin) / quantum)), 0, kQuant);
  // decoded positions (what a reader gets), ECEF
  const double deg = tileDegrees(level);
  const double west = -180.0 + tx * deg, south = -90.0 + ty * deg;
  std::vector<std::array<double, 3>> ecef(vc);
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t k = 0; k < vc; ++k) {
    const double lon = west + double(us[k]) / kQuant * deg, lat = south + double(vs[k]) / kQuant * deg;
    const double t = double(hq[k]) / kQuant;  // as CesiumJS decodes it (Math.lerp)
    const double h = (1.0 - t) * dmin + t * dmax;
    ecef[k] = geodeticToEcef(lon, lat, h);
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], ecef[k][c]), hi[c] = std::max(hi[c], ecef[k][c]);
  }
  std::array<double, 3> sc{};
  for (int c = 0; c < 3; ++c) sc[c] = 0.5 * (lo[c] + hi[c]);
  double radius = 0;
  for (const auto& p : ecef) radius = std::max(radius, std::hypot(p[0] - sc[0], p[1] - sc[1], p[2] - sc[2]));
  radius += 0.001;
  const auto centre = geodeticToEcef(west + deg / 2, south + deg / 2, 0.5 * (double(tm.minH) + double(tm.maxH)));
  const auto mid = geodeticToEcef(west + deg / 2, south + deg / 2, 0.0);
  std::array<double, 3> dir = {mid[0] / kWgs84A, mid[1] / kWgs84A, mid[2] / kWgs84B};
  {
    const double l = std::hypot(dir[0], dir[1], dir[2]);
    for (double& d : dir) d /= l;
  }
  const auto horizon = horizonPoint(ecef, dir);

  std::vector<std::uint8_t> b;
  b.reserve(88 + 4 + vc * 10 + tris.size() * 2 + 64);
  for (double v : centre) putF64(b, v);
  putF32(b, minH);
  putF32(b, maxH);
  for (double v : sc) putF64(b, v);
  putF64(b, radius);
  for (double v : horizon) putF64(b, v);
  putU32(b, std::uint32_t(vc));
  for (const std::vector<int>* arr : {&us, &vs, static_cast<const std::vector<int>*>(&hq)}) {
    int prev = 0;
    for (int v : *arr) {
      putU16(b, zigZag(v - prev));
      prev = v;
    }
  }
  if (b.size() % 2) b.push_back(0);  // 2-byte alignment of IndexData16
  putU32(b, std::uint32_t(tris.size() / 3));
  std::uint32_t highest = 0;
  for (std::uint32_t idx : tris) {
    const std::uint32_t code = highest - idx;
    putU16(b, std::uint16_t(code));
    if (code == 0) ++highest;
  }
  // edge indices: west (u = 0) and east (u = 32767) south to north, south (v = 0) and north west to east
  const auto edge = [&](bool byU, int value) {
    std::vector<std::uint32_t> e;
    for (std::size_t k = 0; k < vc; ++k)
      if ((byU ? us[k] : vs[k]) == value) e.push_back(std::uint32_t(k));
    std::sort(e.begin(), e.end(), [&](std::uint32_t a, std::uint32_t c) { return byU ? vs[a] < vs[c] : us[a] < us[c]; });
    putU32(b, std::uint32_t(e.size()));
    for (std::uint32_t k : e) putU16(b, std::uint16_t(k));
  };
  edge(true, 0);
  edge(false, 0);
  edge(true, kQuant);
  edge(false, kQuant);
  // extension 1: oct-encoded ECEF normals, from the lattice (the same samples on both sides of a border)
  b.push_back(1);
  putU32(b, std::uint32_t(2 * vc));
  for (std::size_t k = 0; k < vc; ++k) {
    const int i = is[k], j = js[k];
    const auto P = [&](int a, int c) {
      const std::size_t s = L.at(a, c);
      return geodeticToEcef(L.lon[s], L.lat[s], L.h[s]);
    };
    const auto e0 = P(i - 1, j), e1 = P(i + 1, j), n0 = P(i, j - 1), n1 = P(i, j + 1);
    const std::array<double, 3> E = {e1[0] - e0[0], e1[1] - e0[1], e1[2] - e0[2]}, N = {n1[0] - n0[0], n1[1] - n0[1], n1[2] - n0[2]};
    std::array<double, 3> nr = {E[1] * N[2] - E[2] * N[1], E[2] * N[0] - E[0] * N[2], E[0] * N[1] - E[1] * N[0]};
    const auto u = up(L.lon[L.at(i, j)], L.lat[L.at(i, j)]);
    double len = std::hypot(nr[0], nr[1], nr[2]);
    if (!(len > 1e-9) || !std::isfinite(len)) nr = u, len = 1;
    if (nr[0] * u[0] + nr[1] * u[1] + nr[2] * u[2] < 0) len = -len;
    const auto oct = octEncode(nr[0] / len, nr[1] / len, nr[2] / len);
    b.push_back(oct[0]);
    b.push_back(oct[1]);
  }
  // extension 2: the water mask (rows north to south, columns west to east)
  b.push_back(2);
  std::vector<std::uint8_t> mask;
  if (!std::isnan(waterLevel)) {
    mask.assign(std::size_t(256) * 256, 0);
    for (int py = 0; py < 256; ++py)
      for (int px = 0; px < 256; ++px) {
        const double fi = (px + 0.5) / 256.0 * n, fj = n - (py + 0.5) / 256.0 * n;
        const int i0 = std::min(int(fi), n - 1), j0 = std::min(int(fj), n - 1);
        const double a = fi - i0, c = fj - j0;
        double sum = 0, ws = 0;
        for (int q = 0; q < 4; ++q) {
          const float z = L.z[L.at(i0 + (q & 1), j0 + (q >> 1))];
          const double wt = ((q & 1) ? a : 1 - a) * ((q >> 1) ? c : 1 - c);
          if (std::isnan(z) || wt <= 0) continue;
          sum += wt * z;
          ws += wt;
        }
        if (ws >= 0.5 && sum / ws <= waterLevel) mask[std::size_t(py) * 256 + std::size_t(px)] = 255;
      }
    if (std::all_of(mask.begin(), mask.end(), [&](std::uint8_t v) { return v == mask.front(); })) mask.resize(1);
  } else {
    mask.assign(1, 0);
  }
  putU32(b, std::uint32_t(mask.size()));
  b.insert(b.end(), mask.begin(), mask.end());

  return b;
}

// A tile's sampled heights (Lattice::h, z), kept from the first pass for the second.
struct SampledHeights {
  std::vector<float> h, z;
};

// One tile: sampled (or `cached`), meshed, encoded, written.
TileResult writeTile(const Writer& w, int level, int tx, int ty, int stride, double bound, double quantum, Transformer& t,
                     SampledHeights& cached) {
  TileResult res;
  const int n = w.n;
  Lattice L;
  if (!cached.h.empty()) {  // the first pass's samples
    L = w.positions(level, tx, ty);
    L.h = std::move(cached.h);
    L.z = std::move(cached.z);
    cached = {};
  } else {
    L = w.sample(level, tx, ty, stride, t);
  }
  float dataMin = std::numeric_limits<float>::infinity(), dataMax = -dataMin;  // over the samples with data
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      if (!std::isnan(L.z[L.at(i, j)])) {
        res.hasData = true;
        dataMin = std::min(dataMin, L.h[L.at(i, j)]);
        dataMax = std::max(dataMax, L.h[L.at(i, j)]);
      }
  const TileMesh tm = meshTile(L, n, bound);
  res.measured = tm.measured;
  res.minH = dataMin;
  res.maxH = dataMax;
  const std::vector<std::uint8_t> b = encodeTile(tm, L, level, tx, ty, quantum, w.o.waterLevel);
  const std::vector<std::uint8_t> out = w.o.gzip ? gzipBytes(b) : b;
  const fs::path file = w.folder / std::to_string(level) / std::to_string(tx) / (std::to_string(ty) + ".terrain");
  AtomicFile f(file, Publish::InPlace);
  f.stream().write(reinterpret_cast<const char*>(out.data()), std::streamsize(out.size()));
  f.commit();
  res.bytes = out.size();
  res.triangles = tm.tris.size() / 3;
  res.vertices = tm.us.size();
  return res;
}

// The height range of a tile's lattice (0..n), metres: what its mesh's vertices can reach; its
// samples into `keep` when set.
std::pair<float, float> rangeOf(const Writer& w, int level, int tx, int ty, int stride, Transformer& t, SampledHeights* keep) {
  Lattice L = w.sample(level, tx, ty, stride, t);
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (int j = 0; j <= w.n; ++j)
    for (int i = 0; i <= w.n; ++i) lo = std::min(lo, L.h[L.at(i, j)]), hi = std::max(hi, L.h[L.at(i, j)]);
  if (keep) keep->h = std::move(L.h), keep->z = std::move(L.z);
  return {lo, hi};
}

// The height quantum of a level whose tiles span `ranges`: the smallest power of two (metres, at
// least 2^-20) with every range [lo, hi] within floor(lo / q) q + 32767 q, and every multiple of q
// the tile's header floats can take exact in float32 (|floor(lo / q)| + 2 * 32767 < 2^24: the
// header's minimum is the multiple at or below the lowest vertex, up to 32767 above floor(lo / q)).
double quantumOf(const std::vector<std::pair<float, float>>& ranges) {
  double widest = 0;
  for (const auto& [lo, hi] : ranges) widest = std::max(widest, double(hi) - double(lo));
  int e = -20;
  while (e < 40 && std::ldexp(double(kQuant), e) < widest) ++e;
  for (;; ++e) {
    const double q = std::ldexp(1.0, e);
    const bool fits = std::all_of(ranges.begin(), ranges.end(), [q](const std::pair<float, float>& r) {
      const double k = std::floor(double(r.first) / q);
      return double(r.second) <= (k + kQuant) * q && std::fabs(k) + 2.0 * kQuant < 16777216.0;
    });
    if (fits || e >= 40) return q;
  }
}

struct Job {
  int level, x, y;
};

// The first pass: every tile's lattice height range (jobs of `levels`), and from them each level's
// height quantum and bounds (the mesher's: the level's less half the quantum). The samples go to
// `cache` (one per job) when they fit in kCacheBytes; otherwise the second pass samples again.
constexpr double kCacheBytes = 256.0 * 1024 * 1024;
void quantizeLevels(const Writer& w, std::vector<QuantizedMeshLevel>& levels, const std::vector<Job>& jobs, int deepest,
                    TileProgress& progress, std::mutex& progressMutex, std::vector<SampledHeights>& cache) {
  const double side = w.n + 3;
  cache.assign(double(jobs.size()) * side * side * 2 * sizeof(float) <= kCacheBytes ? jobs.size() : 0, {});
  std::vector<std::pair<float, float>> ranges(jobs.size());
  parallelFor<ThreadGeo>(jobs.size(), w.o.threads, [&](std::size_t k, ThreadGeo& geo) {
    if (!geo.dem) geo.dem = std::make_unique<Transformer>(w.toGeo.clone());
    const Job& j = jobs[k];
    ranges[k] = rangeOf(w, j.level, j.x, j.y, levels[std::size_t(j.level)].stride, *geo.dem, cache.empty() ? nullptr : &cache[k]);
    std::lock_guard<std::mutex> lock(progressMutex);
    ++progress.done;
    progress.level = j.level;
    if (w.o.progress) w.o.progress(progress);
  });
  for (auto& lv : levels) {
    std::vector<std::pair<float, float>> mine;
    for (std::size_t k = 0; k < jobs.size(); ++k)
      if (jobs[k].level == lv.level) mine.push_back(ranges[k]);
    lv.quantum = quantumOf(mine);
    const double bound = w.boundOf(lv.level, deepest);
    lv.meshBound = std::max(0.0, bound - lv.quantum / 2);
    lv.bound = lv.meshBound > 0 ? bound : lv.quantum / 2;
  }
}

}  // namespace

std::vector<std::uint8_t> gzipBytes(const std::vector<std::uint8_t>& bytes) {
  z_stream zs{};
  if (deflateInit2(&zs, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw Error("gzip: zlib's deflateInit2 failed");
  std::vector<std::uint8_t> out(deflateBound(&zs, uLong(bytes.size())) + 32);
  zs.next_in = const_cast<Bytef*>(bytes.data());
  zs.avail_in = uInt(bytes.size());
  zs.next_out = out.data();
  zs.avail_out = uInt(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  const std::size_t written = zs.total_out;
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw Error("gzip: zlib's deflate failed (" + std::to_string(rc) + ")");
  out.resize(written);
  return out;
}

QuantizedMeshReport writeQuantizedMesh(const HeightSampler& dem, const QuantizedMeshOptions& o, const fs::path& folder) {
  if (dem.crs().empty()) throw Error("quantized-mesh: the elevation raster has no CRS", "declare \"crs\" on its source");
  if (o.tileSamples < 8 || o.tileSamples > 250) throw Error("quantized-mesh: tile_samples must be 8..250");
  const GridGeometry& g = dem.grid();
  if (g.width < 2 || g.height < 2) throw Error("quantized-mesh: the elevation raster has fewer than 2 x 2 cells");
  const Crs geo3d = Crs::fromUser("EPSG:4979");
  Writer w(dem, o, folder, Transformer::best(dem.crs(), geo3d, true, g.extent()));
  w.n = o.tileSamples;
  QuantizedMeshReport rep;
  rep.georef = w.toGeo.operation();
  if (w.toGeo.heightsApproximate())
    rep.warning = "the heights' vertical CRS (" + dem.crs().verticalName() +
                  ") has no grid PROJ can apply: tiles take the heights as ellipsoidal (off by the geoid undulation)";
  const Extent ex = w.toGeo.transformExtent(g.extent());
  if (!ex.valid() || !std::isfinite(ex.xmin) || !std::isfinite(ex.xmax))
    throw Error("quantized-mesh: PROJ cannot take the elevation raster's extent to longitude / latitude");
  if (ex.xmax - ex.xmin > 180 || ex.xmin < -180 || ex.xmax > 180 || ex.ymin < -89.9 || ex.ymax > 89.9)
    throw Error("quantized-mesh: the elevation raster spans " + std::to_string(ex.xmin) + ".." + std::to_string(ex.xmax) +
                    " degrees of longitude, " + std::to_string(ex.ymin) + ".." + std::to_string(ex.ymax) + " of latitude",
                "tiles over the antimeridian or a pole are not written; acquire a smaller bbox");
  w.extent = {ex.xmin, ex.ymin, ex.xmax, ex.ymax};
  rep.extent = w.extent;
  w.cellMetres = cellMetres(g, dem.crs());
  int deepest = o.maxLevel;
  if (deepest <= 0) {
    deepest = 1;
    while (deepest < kDeepest && latticeStep(deepest, w.n) * kMetresPerDegree > w.cellMetres) ++deepest;
  }
  deepest = std::clamp(deepest, 1, kDeepest);
  fs::create_directories(folder);

  // the terrain, every level (independent tiles: any order)
  std::vector<Job> jobs;
  rep.levels.resize(std::size_t(deepest) + 1);
  for (int l = 0; l <= deepest; ++l) {
    QuantizedMeshLevel& lv = rep.levels[std::size_t(l)];
    lv.level = l;
    tileRange(l, w.extent, lv.x0, lv.y0, lv.x1, lv.y1);
    lv.stride = w.strideOf(l);
    for (int y = lv.y0; y <= lv.y1; ++y)
      for (int x = lv.x0; x <= lv.x1; ++x) jobs.push_back({l, x, y});
  }
  std::mutex progressMutex;
  TileProgress progress;
  progress.total = 2 * jobs.size();
  std::vector<SampledHeights> cache;
  quantizeLevels(w, rep.levels, jobs, deepest, progress, progressMutex, cache);
  std::vector<TileResult> results(jobs.size());
  parallelFor<ThreadGeo>(jobs.size(), o.threads, [&](std::size_t k, ThreadGeo& geo) {
    if (!geo.dem) geo.dem = std::make_unique<Transformer>(w.toGeo.clone());
    const Job& j = jobs[k];
    const QuantizedMeshLevel& lv = rep.levels[std::size_t(j.level)];
    SampledHeights none;
    results[k] = writeTile(w, j.level, j.x, j.y, lv.stride, lv.meshBound, lv.quantum, *geo.dem,
                           cache.empty() ? none : cache[k]);
    std::lock_guard<std::mutex> lock(progressMutex);
    ++progress.done;
    progress.level = j.level;
    if (o.progress) o.progress(progress);
  });
  rep.minHeight = 1e300;
  rep.maxHeight = -1e300;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    QuantizedMeshLevel& lv = rep.levels[std::size_t(jobs[k].level)];
    const TileResult& r = results[k];
    ++lv.tiles;
    lv.triangles += r.triangles;
    lv.vertices += r.vertices;
    lv.measured = std::max(lv.measured, r.measured);
    rep.tiles++;
    rep.triangles += r.triangles;
    rep.vertices += r.vertices;
    rep.bytes += r.bytes;
    if (jobs[k].level == deepest && r.hasData) {
      rep.minHeight = std::min(rep.minHeight, double(r.minH));
      rep.maxHeight = std::max(rep.maxHeight, double(r.maxH));
    }
  }
  if (rep.minHeight > rep.maxHeight) rep.minHeight = rep.maxHeight = 0;

  // the image pyramid
  Json imagery;
  if (o.image) {
    ImagePyramidOptions io;
    io.maxLevel = o.imageMaxLevel;
    io.format = o.imageFormat;
    io.quality = o.imageQuality;
    io.threads = o.threads;
    io.title = o.name;
    const ImagePyramidReport ir = writeImagePyramid(*o.image, dem.crs(), io, folder / "imagery");
    rep.imageTiles = ir.tiles;
    rep.imageLevels = ir.levels;
    rep.imageBytes = ir.bytes;
    const auto& e = ir.rectangle;
    imagery = {{"tms", "imagery"}, {"url", "imagery/{z}/{x}/{reverseY}." + ir.extension}, {"format", ir.extension}, {"minzoom", 0},
               {"maxzoom", ir.levels - 1}, {"tile_size", kImageTile}, {"rectangle", {e[0], e[1], e[2], e[3]}}, {"tiles", ir.tiles}};
  }

  // layer.json, last
  Json available = Json::array();
  Json levels = Json::array();
  for (const auto& lv : rep.levels) {
    available.push_back(Json::array({{{"startX", lv.x0}, {"startY", lv.y0}, {"endX", lv.x1}, {"endY", lv.y1}}}));
    levels.push_back({{"level", lv.level}, {"tiles", lv.tiles}, {"triangles", lv.triangles}, {"dem_stride", lv.stride},
                      {"bound_m", lv.bound}, {"mesh_bound_m", lv.meshBound}, {"height_quantum_m", lv.quantum},
                      {"measured_error_m", lv.measured}});
  }
  Json extras = {{"heights", "WGS 84 ellipsoidal heights, metres (EPSG:4979)"},
                 {"crs", dem.crs().definition()},
                 {"georeference", georeferenceJson(rep.georef)},
                 {"tile_samples", w.n},
                 {"gzip", o.gzip},
                 {"extent_degrees", {w.extent[0], w.extent[1], w.extent[2], w.extent[3]}},
                 {"min_height", rep.minHeight},
                 {"max_height", rep.maxHeight},
                 {"outside", "samples without data lie on the ellipsoid (height 0)"},
                 {"water_level", std::isnan(o.waterLevel) ? Json() : Json(o.waterLevel)},
                 {"levels", levels}};
  if (!imagery.is_null()) extras["imagery"] = imagery;
  const Json layer = {{"tilejson", "2.1.0"},
                      {"name", o.name},
                      {"description", "quantized-mesh-1.0 terrain written by theatergen"},
                      {"version", "1.0.0"},
                      {"format", "quantized-mesh-1.0"},
                      {"attribution", ""},
                      {"scheme", "tms"},
                      {"tiles", {"{z}/{x}/{y}.terrain?v={version}"}},
                      {"projection", "EPSG:4326"},
                      {"bounds", {-180.0, -90.0, 180.0, 90.0}},
                      {"minzoom", 0},
                      {"maxzoom", deepest},
                      {"extensions", {"octvertexnormals", "watermask"}},
                      {"available", available},
                      {"theatergen", extras}};
  rep.layer = folder / "layer.json";
  tiling::writeJsonAtomic(rep.layer, layer, 1, Publish::WithBuild);
  return rep;
}

}  // namespace tg
