// A model cut into a grid of pages (outputs/model_pages.hpp).
#include "outputs/model_pages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"
#include "meshoptimizer.h"

namespace tg {

namespace {

constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();

struct Box {
  double xmin = std::numeric_limits<double>::infinity(), ymin = xmin;
  double xmax = -std::numeric_limits<double>::infinity(), ymax = xmax;
  void add(double x, double y) {
    xmin = std::min(xmin, x);
    ymin = std::min(ymin, y);
    xmax = std::max(xmax, x);
    ymax = std::max(ymax, y);
  }
  [[nodiscard]] bool valid() const { return xmin <= xmax && ymin <= ymax; }
};

// The page of a point: clamped into the grid, so what lies outside the terrain's box goes to
// the nearest border page; `shift` levels up, the page of 2^shift x 2^shift pages holding it.
struct Grid {
  Box box;
  int cols = 1, rows = 1;
  int shift = 0;
  [[nodiscard]] int levelCols() const { return ((cols - 1) >> shift) + 1; }
  [[nodiscard]] int levelRows() const { return ((rows - 1) >> shift) + 1; }
  [[nodiscard]] std::size_t pageOf(double x, double y) const {
    const double w = (box.xmax - box.xmin) / cols, h = (box.ymax - box.ymin) / rows;
    const int c = w > 0 ? std::clamp(static_cast<int>(std::floor((x - box.xmin) / w)), 0, cols - 1) : 0;
    const int r = h > 0 ? std::clamp(static_cast<int>(std::floor((box.ymax - y) / h)), 0, rows - 1) : 0;
    return static_cast<std::size_t>(r >> shift) * static_cast<std::size_t>(levelCols()) + static_cast<std::size_t>(c >> shift);
  }
};

constexpr std::size_t kLeftOut = std::numeric_limits<std::size_t>::max();

// The page of each triangle of `m`: its centroid's, or for a building its feature's box centre
// (kLeftOut for a building whose box diagonal is below minBuilding; each counted in leftOut).
std::vector<std::size_t> trianglePages(const Mesh& m, const Grid& g, double minBuilding, std::vector<std::size_t>& leftOut) {
  const auto& p = m.positions;
  std::vector<std::size_t> page(m.triangleCount());
  if (m.role == MeshRole::Buildings && m.featureIds.size() == m.vertexCount()) {
    std::unordered_map<std::uint32_t, Box> boxes;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) boxes[m.featureIds[v]].add(p[3 * v], p[3 * v + 1]);
    std::unordered_map<std::uint32_t, std::size_t> of;
    for (const auto& [id, b] : boxes) {
      const std::size_t k = g.pageOf(0.5 * (b.xmin + b.xmax), 0.5 * (b.ymin + b.ymax));
      const bool keep = std::hypot(b.xmax - b.xmin, b.ymax - b.ymin) >= minBuilding;
      if (!keep) ++leftOut[k];
      of[id] = keep ? k : kLeftOut;
    }
    for (std::size_t t = 0; t < page.size(); ++t) page[t] = of.at(m.featureIds[m.indices[3 * t]]);
    return page;
  }
  for (std::size_t t = 0; t < page.size(); ++t) {
    double x = 0, y = 0;
    for (int k = 0; k < 3; ++k) {
      const std::size_t v = m.indices[3 * t + std::size_t(k)];
      x += p[3 * v];
      y += p[3 * v + 1];
    }
    page[t] = g.pageOf(x / 3.0, y / 3.0);
  }
  return page;
}

// The part of `m` made of triangles `tris` and segments `segs` (indices into its lists).
Mesh subMesh(const Mesh& m, const std::vector<std::size_t>& tris, const std::vector<std::size_t>& segs) {
  Mesh out;
  out.name = m.name;
  out.role = m.role;
  out.table = m.table;
  std::vector<std::uint32_t> remap(m.vertexCount(), kUnused);
  const auto use = [&](std::uint32_t v) {
    if (remap[v] == kUnused) {
      remap[v] = static_cast<std::uint32_t>(out.positions.size() / 3);
      for (int d = 0; d < 3; ++d) out.positions.push_back(m.positions[3 * std::size_t(v) + std::size_t(d)]);
      if (!m.normals.empty())
        for (int d = 0; d < 3; ++d) out.normals.push_back(m.normals[3 * std::size_t(v) + std::size_t(d)]);
      if (!m.uvs.empty())
        for (int d = 0; d < 2; ++d) out.uvs.push_back(m.uvs[2 * std::size_t(v) + std::size_t(d)]);
      if (!m.featureIds.empty()) out.featureIds.push_back(m.featureIds[v]);
    }
    return remap[v];
  };
  for (std::size_t t : tris)
    for (int k = 0; k < 3; ++k) out.indices.push_back(use(m.indices[3 * t + std::size_t(k)]));
  for (std::size_t s : segs)
    for (int k = 0; k < 2; ++k) out.lines.push_back(use(m.lines[2 * s + std::size_t(k)]));
  if (m.texture && !out.uvs.empty()) {
    // the pixels the uvs reach, one of margin; uvs moved into the crop
    const Image& img = *m.texture;
    const int W = img.grid.width, H = img.grid.height;
    double u0 = 1, v0 = 1, u1 = 0, v1 = 0;
    for (std::size_t i = 0; i < out.uvs.size(); i += 2) {
      u0 = std::min(u0, double(out.uvs[i]));
      u1 = std::max(u1, double(out.uvs[i]));
      v0 = std::min(v0, double(out.uvs[i + 1]));
      v1 = std::max(v1, double(out.uvs[i + 1]));
    }
    const int c0 = std::clamp(static_cast<int>(std::floor(u0 * W)) - 1, 0, W - 1);
    const int c1 = std::clamp(static_cast<int>(std::ceil(u1 * W)) + 1, c0 + 1, W);
    const int r0 = std::clamp(static_cast<int>(std::floor(v0 * H)) - 1, 0, H - 1);
    const int r1 = std::clamp(static_cast<int>(std::ceil(v1 * H)) + 1, r0 + 1, H);
    if (c0 == 0 && r0 == 0 && c1 == W && r1 == H) {
      out.texture = m.texture;
    } else {
      auto crop = std::make_shared<Image>(cropImage(img, c0, r0, c1 - c0, r1 - r0));
      crop->encoding = img.encoding;
      crop->encodingQuality = img.encodingQuality;
      out.texture = crop;
      for (std::size_t i = 0; i < out.uvs.size(); i += 2) {
        out.uvs[i] = static_cast<float>((double(out.uvs[i]) * W - c0) / (c1 - c0));
        out.uvs[i + 1] = static_cast<float>((double(out.uvs[i + 1]) * H - r0) / (r1 - r0));
      }
    }
  }
  return out;
}

// The largest vertical distance between the triangles `tri` (into m's vertices, a subset of
// them) and m's triangles over the ground both cover: both are linear on each piece of their
// overlay, so the largest is at a vertex of m (the coarse triangle under it found through a
// bucket grid, the one it is deepest inside, so a vertex on an edge takes either side; the
// vertices of `tri` are m's, at distance 0) or where an edge of m crosses an edge of `tri`.
// Infinity when a vertex has no triangle around it.
double verticalError(const Mesh& m, const std::vector<std::uint32_t>& tri) {
  const auto& p = m.positions;
  Box b;
  for (const std::uint32_t v : m.indices) b.add(p[3 * std::size_t(v)], p[3 * std::size_t(v) + 1]);
  const std::size_t nt = tri.size() / 3;
  if (nt == 0 || !b.valid()) return std::numeric_limits<double>::infinity();
  const int nb = std::clamp(static_cast<int>(std::sqrt(double(nt) / 2.0)), 1, 1024);
  const double cw = std::max(b.xmax - b.xmin, 1e-9) / nb, ch = std::max(b.ymax - b.ymin, 1e-9) / nb;
  const auto cell = [&](double v, double lo, double size) { return std::clamp(static_cast<int>(std::floor((v - lo) / size)), 0, nb - 1); };
  std::vector<std::vector<std::uint32_t>> buckets(std::size_t(nb) * std::size_t(nb));
  for (std::size_t t = 0; t < nt; ++t) {
    Box tb;
    for (int k = 0; k < 3; ++k) tb.add(p[3 * std::size_t(tri[3 * t + std::size_t(k)])], p[3 * std::size_t(tri[3 * t + std::size_t(k)]) + 1]);
    for (int r = cell(tb.ymin, b.ymin, ch); r <= cell(tb.ymax, b.ymin, ch); ++r)
      for (int c = cell(tb.xmin, b.xmin, cw); c <= cell(tb.xmax, b.xmin, cw); ++c)
        buckets[std::size_t(r) * std::size_t(nb) + std::size_t(c)].push_back(static_cast<std::uint32_t>(t));
  }
  std::vector<char> seen(m.vertexCount(), 0);
  double worst = 0;
  for (const std::uint32_t v : m.indices) {
    if (seen[v]) continue;
    seen[v] = 1;
    const double x = p[3 * std::size_t(v)], y = p[3 * std::size_t(v) + 1], z = p[3 * std::size_t(v) + 2];
    double best = -std::numeric_limits<double>::infinity(), zAt = z;
    for (const std::uint32_t t : buckets[std::size_t(cell(y, b.ymin, ch)) * std::size_t(nb) + std::size_t(cell(x, b.xmin, cw))]) {
      const float* a = &p[3 * std::size_t(tri[3 * std::size_t(t)])];
      const float* q = &p[3 * std::size_t(tri[3 * std::size_t(t) + 1])];
      const float* r = &p[3 * std::size_t(tri[3 * std::size_t(t) + 2])];
      const double d = (double(q[1]) - r[1]) * (double(a[0]) - r[0]) + (double(r[0]) - q[0]) * (double(a[1]) - r[1]);
      if (std::abs(d) < 1e-12) continue;
      const double l0 = ((double(q[1]) - r[1]) * (x - r[0]) + (double(r[0]) - q[0]) * (y - r[1])) / d;
      const double l1 = ((double(r[1]) - a[1]) * (x - r[0]) + (double(a[0]) - r[0]) * (y - r[1])) / d;
      const double l2 = 1.0 - l0 - l1;
      const double inside = std::min({l0, l1, l2});
      if (inside > best) {
        best = inside;
        zAt = l0 * a[2] + l1 * q[2] + l2 * r[2];
      }
    }
    if (best < -1e-3) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, std::abs(zAt - z));
  }
  // where an edge of m crosses an edge of `tri`: both surfaces are linear along both edges there
  const auto at = [&](std::uint32_t v, int d) { return double(p[3 * std::size_t(v) + std::size_t(d)]); };
  for (std::size_t t = 0; 3 * t + 2 < m.indices.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t va = m.indices[3 * t + std::size_t(k)], vb = m.indices[3 * t + std::size_t((k + 1) % 3)];
      if (va > vb) continue;  // an edge two triangles share, once (a border edge of the other orientation is taken by its own triangle)
      const double ax = at(va, 0), ay = at(va, 1), ex = at(vb, 0) - ax, ey = at(vb, 1) - ay;
      const int c0 = cell(std::min(ax, ax + ex), b.xmin, cw), c1 = cell(std::max(ax, ax + ex), b.xmin, cw);
      const int r0 = cell(std::min(ay, ay + ey), b.ymin, ch), r1 = cell(std::max(ay, ay + ey), b.ymin, ch);
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c)
          for (const std::uint32_t u : buckets[std::size_t(r) * std::size_t(nb) + std::size_t(c)])
            for (int j = 0; j < 3; ++j) {
              const std::uint32_t q0 = tri[3 * std::size_t(u) + std::size_t(j)], q1 = tri[3 * std::size_t(u) + std::size_t((j + 1) % 3)];
              const double qx = at(q0, 0), qy = at(q0, 1), fx = at(q1, 0) - qx, fy = at(q1, 1) - qy;
              const double den = ex * fy - ey * fx;
              if (std::abs(den) < 1e-12) continue;
              const double sa = ((qx - ax) * fy - (qy - ay) * fx) / den, sq = ((qx - ax) * ey - (qy - ay) * ex) / den;
              if (sa <= 0 || sa >= 1 || sq <= 0 || sq >= 1) continue;
              const double zf = at(va, 2) + sa * (at(vb, 2) - at(va, 2)), zg = at(q0, 2) + sq * (at(q1, 2) - at(q0, 2));
              worst = std::max(worst, std::abs(zf - zg));
            }
    }
  return worst;
}

// `m` (a page's terrain) simplified within maxError metres vertically (verticalError), border
// locked; its texture scaled down by `factor` per side. `measured`: the error it has.
Mesh simplifyTerrain(const Mesh& m, double maxError, int factor, double& measured) {
  measured = 0;
  Mesh out = m;
  const std::size_t nv = m.vertexCount();
  if (m.indices.size() > 6 && maxError > 0) {
    const float scale = meshopt_simplifyScale(m.positions.data(), nv, 3 * sizeof(float));
    double target = maxError;
    for (int attempt = 0; attempt < 8 && scale > 0; ++attempt, target *= 0.5) {
      std::vector<std::uint32_t> idx(m.indices.size());
      idx.resize(meshopt_simplify(idx.data(), m.indices.data(), m.indices.size(), m.positions.data(), nv, 3 * sizeof(float), 0,
                                  static_cast<float>(target / scale), meshopt_SimplifyLockBorder, nullptr));
      const double e = verticalError(m, idx);
      if (e <= maxError) {
        Mesh s = m;
        s.indices = std::move(idx);
        std::vector<std::size_t> all(s.triangleCount());
        for (std::size_t t = 0; t < all.size(); ++t) all[t] = t;
        out = subMesh(s, all, {});
        measured = e;
        break;
      }
    }
  }
  if (out.texture && factor > 1) {
    const Image& img = *out.texture;
    const int size = std::max(1, (std::max(img.grid.width, img.grid.height) + factor - 1) / factor);
    auto small = std::make_shared<Image>(downsampleToFit(img, size));
    small->encoding = img.encoding;
    small->encodingQuality = img.encodingQuality;
    out.texture = small;
  }
  return out;
}

// The pages of `g` (its level: g.shift) with their boxes, frames and shares of the meshes `use`
// keeps (buildings below minBuilding left out), empty pages dropped.
std::vector<ModelPage> cut(const Model& model, const Grid& g, double minBuilding, const std::function<bool(const Mesh&)>& use,
                           const std::function<Mesh(const Mesh&, ModelPage&)>& finish) {
  const int lc = g.levelCols(), lr = g.levelRows();
  const std::size_t n = std::size_t(lc) * std::size_t(lr);
  std::vector<ModelPage> pages(n);
  const double w = (g.box.xmax - g.box.xmin) / g.cols, h = (g.box.ymax - g.box.ymin) / g.rows;
  for (std::size_t k = 0; k < n; ++k) {
    ModelPage& p = pages[k];
    p.column = static_cast<int>(k % std::size_t(lc));
    p.row = static_cast<int>(k / std::size_t(lc));
    const int c0 = p.column << g.shift, c1 = std::min((p.column + 1) << g.shift, g.cols);
    const int r0 = p.row << g.shift, r1 = std::min((p.row + 1) << g.shift, g.rows);
    p.xmin = g.box.xmin + w * c0;
    p.xmax = c1 == g.cols ? g.box.xmax : g.box.xmin + w * c1;
    p.ymax = g.box.ymax - h * r0;
    p.ymin = r1 == g.rows ? g.box.ymin : g.box.ymax - h * r1;
    p.model.frame = model.frame;
    const auto lo = model.frame.toMap(p.xmin, p.ymin, 0), hi = model.frame.toMap(p.xmax, p.ymax, 0);
    p.model.frame.extent = Extent{lo[0], lo[1], hi[0], hi[1]};
  }
  std::vector<std::size_t> leftOut(n, 0);
  for (const Mesh& m : model.meshes) {
    if (!use(m)) continue;
    std::vector<std::vector<std::size_t>> tris(n), segs(n);
    const std::vector<std::size_t> tp = trianglePages(m, g, minBuilding, leftOut);
    for (std::size_t t = 0; t < tp.size(); ++t)
      if (tp[t] != kLeftOut) tris[tp[t]].push_back(t);
    for (std::size_t s = 0; 2 * s + 1 < m.lines.size(); ++s) {
      const std::size_t a = m.lines[2 * s], b = m.lines[2 * s + 1];
      segs[g.pageOf(0.5 * (m.positions[3 * a] + m.positions[3 * b]), 0.5 * (m.positions[3 * a + 1] + m.positions[3 * b + 1]))].push_back(s);
    }
    for (std::size_t k = 0; k < n; ++k)
      if (!tris[k].empty() || !segs[k].empty()) pages[k].model.meshes.push_back(finish(subMesh(m, tris[k], segs[k]), pages[k]));
  }
  for (std::size_t k = 0; k < n; ++k) pages[k].buildingsLeftOut = leftOut[k];
  std::erase_if(pages, [](const ModelPage& p) { return p.model.meshes.empty(); });
  return pages;
}

Grid gridOf(const Model& model, int cols, int rows, int shift) {
  if (cols < 1 || rows < 1) throw Error("a paged model needs at least 1 x 1 pages");
  Grid g;
  g.cols = cols;
  g.rows = rows;
  g.shift = shift;
  for (const bool terrainOnly : {true, false}) {
    for (const Mesh& m : model.meshes)
      if (!terrainOnly || m.role == MeshRole::Terrain)
        for (std::size_t v = 0; v < m.vertexCount(); ++v) g.box.add(m.positions[3 * v], m.positions[3 * v + 1]);
    if (g.box.valid()) break;
  }
  if (!g.box.valid()) throw Error("cannot page a model without vertices");
  return g;
}

}  // namespace

std::vector<ModelPage> pageModel(const Model& model, int cols, int rows) {
  return cut(model, gridOf(model, cols, rows, 0), 0.0, [](const Mesh&) { return true; }, [](const Mesh& m, ModelPage&) { return m; });
}

std::vector<ModelPage> coarsePages(const Model& model, int cols, int rows, int shift, double maxError, double minBuilding) {
  if (shift < 1) throw Error("a coarser level is at least one level above the pages");
  const int factor = 1 << std::min(shift, 30);
  const auto use = [](const Mesh& m) { return m.role == MeshRole::Terrain || m.role == MeshRole::Buildings; };
  const auto finish = [&](const Mesh& m, ModelPage& p) {
    if (m.role != MeshRole::Terrain) return m;
    double e = 0;
    Mesh s = simplifyTerrain(m, maxError, factor, e);
    p.error = std::max(p.error, e);
    return s;
  };
  return cut(model, gridOf(model, cols, rows, shift), minBuilding, use, finish);
}

}  // namespace tg
