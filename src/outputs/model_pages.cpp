// A model cut into a grid of pages (outputs/model_pages.hpp).
#include "outputs/model_pages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"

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
// the nearest border page.
struct Grid {
  Box box;
  int cols = 1, rows = 1;
  [[nodiscard]] std::size_t pageOf(double x, double y) const {
    const double w = (box.xmax - box.xmin) / cols, h = (box.ymax - box.ymin) / rows;
    const int c = w > 0 ? std::clamp(static_cast<int>(std::floor((x - box.xmin) / w)), 0, cols - 1) : 0;
    const int r = h > 0 ? std::clamp(static_cast<int>(std::floor((box.ymax - y) / h)), 0, rows - 1) : 0;
    return static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c);
  }
};

// The page of each triangle of `m`: its centroid's, or for a building its feature's box centre.
std::vector<std::size_t> trianglePages(const Mesh& m, const Grid& g) {
  const auto& p = m.positions;
  std::vector<std::size_t> page(m.triangleCount());
  if (m.role == MeshRole::Buildings && m.featureIds.size() == m.vertexCount()) {
    std::unordered_map<std::uint32_t, Box> boxes;
    for (std::size_t v = 0; v < m.vertexCount(); ++v) boxes[m.featureIds[v]].add(p[3 * v], p[3 * v + 1]);
    std::unordered_map<std::uint32_t, std::size_t> of;
    for (const auto& [id, b] : boxes) of[id] = g.pageOf(0.5 * (b.xmin + b.xmax), 0.5 * (b.ymin + b.ymax));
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

}  // namespace

std::vector<ModelPage> pageModel(const Model& model, int cols, int rows) {
  if (cols < 1 || rows < 1) throw Error("a paged model needs at least 1 x 1 pages");
  Grid g;
  g.cols = cols;
  g.rows = rows;
  for (const bool terrainOnly : {true, false}) {
    for (const Mesh& m : model.meshes)
      if (!terrainOnly || m.role == MeshRole::Terrain)
        for (std::size_t v = 0; v < m.vertexCount(); ++v) g.box.add(m.positions[3 * v], m.positions[3 * v + 1]);
    if (g.box.valid()) break;
  }
  if (!g.box.valid()) throw Error("cannot page a model without vertices");
  const std::size_t n = std::size_t(cols) * std::size_t(rows);
  std::vector<ModelPage> pages(n);
  const double w = (g.box.xmax - g.box.xmin) / cols, h = (g.box.ymax - g.box.ymin) / rows;
  for (std::size_t k = 0; k < n; ++k) {
    ModelPage& p = pages[k];
    p.column = static_cast<int>(k % std::size_t(cols));
    p.row = static_cast<int>(k / std::size_t(cols));
    p.xmin = g.box.xmin + w * p.column;
    p.xmax = p.column + 1 == cols ? g.box.xmax : g.box.xmin + w * (p.column + 1);
    p.ymax = g.box.ymax - h * p.row;
    p.ymin = p.row + 1 == rows ? g.box.ymin : g.box.ymax - h * (p.row + 1);
    p.model.frame = model.frame;
    const auto lo = model.frame.toMap(p.xmin, p.ymin, 0), hi = model.frame.toMap(p.xmax, p.ymax, 0);
    p.model.frame.extent = Extent{lo[0], lo[1], hi[0], hi[1]};
  }
  for (const Mesh& m : model.meshes) {
    std::vector<std::vector<std::size_t>> tris(n), segs(n);
    const std::vector<std::size_t> tp = trianglePages(m, g);
    for (std::size_t t = 0; t < tp.size(); ++t) tris[tp[t]].push_back(t);
    for (std::size_t s = 0; 2 * s + 1 < m.lines.size(); ++s) {
      const std::size_t a = m.lines[2 * s], b = m.lines[2 * s + 1];
      segs[g.pageOf(0.5 * (m.positions[3 * a] + m.positions[3 * b]), 0.5 * (m.positions[3 * a + 1] + m.positions[3 * b + 1]))].push_back(s);
    }
    for (std::size_t k = 0; k < n; ++k)
      if (!tris[k].empty() || !segs[k].empty()) pages[k].model.meshes.push_back(subMesh(m, tris[k], segs[k]));
  }
  std::erase_if(pages, [](const ModelPage& p) { return p.model.meshes.empty(); });
  return pages;
}

}  // namespace tg
