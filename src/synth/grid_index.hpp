#pragma once
// A uniform grid over [0, w] x [0, h] listing items by bounding box (CSR layout), for the
// synthetic region's point queries (roads and buildings near a point).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace tg::synth {

// Uniform-grid index (CSR layout) of items by bounding box.
struct GridIndex {
  double cell = 32;
  int nx = 1, ny = 1;
  std::vector<std::uint32_t> start, items;
  void build(double w, double h, double cellSize, const std::vector<std::array<double, 4>>& boxes) {
    cell = cellSize;
    nx = std::max(1, static_cast<int>(std::ceil(w / cell)));
    ny = std::max(1, static_cast<int>(std::ceil(h / cell)));
    std::vector<std::uint32_t> count(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) + 1, 0);
    auto forCells = [&](const std::array<double, 4>& b, auto&& fn) {
      const int c0 = std::clamp(static_cast<int>(std::floor(b[0] / cell)), 0, nx - 1);
      const int c1 = std::clamp(static_cast<int>(std::floor(b[2] / cell)), 0, nx - 1);
      const int r0 = std::clamp(static_cast<int>(std::floor(b[1] / cell)), 0, ny - 1);
      const int r1 = std::clamp(static_cast<int>(std::floor(b[3] / cell)), 0, ny - 1);
      if (b[2] < 0 || b[3] < 0 || b[0] > w || b[1] > h) return;
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c) fn(static_cast<std::size_t>(r) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(c));
    };
    for (const auto& b : boxes) forCells(b, [&](std::size_t k) { ++count[k + 1]; });
    for (std::size_t k = 1; k < count.size(); ++k) count[k] += count[k - 1];
    start = count;
    items.resize(count.back());
    std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
    for (std::size_t i = 0; i < boxes.size(); ++i)
      forCells(boxes[i], [&](std::size_t k) { items[fill[k]++] = static_cast<std::uint32_t>(i); });
  }
  // Items whose box may contain (x, y): [begin, end) into `items`.
  [[nodiscard]] std::pair<const std::uint32_t*, const std::uint32_t*> at(double x, double y) const {
    const int c = static_cast<int>(std::floor(x / cell)), r = static_cast<int>(std::floor(y / cell));
    if (c < 0 || r < 0 || c >= nx || r >= ny) return {nullptr, nullptr};
    const std::size_t k = static_cast<std::size_t>(r) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(c);
    return {items.data() + start[k], items.data() + start[k + 1]};
  }
};

}  // namespace tg::synth
