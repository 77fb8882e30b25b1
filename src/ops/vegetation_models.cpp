// Generated tree models for addVegetation (vegetation_models.hpp): low-polygon surfaces of
// revolution, the usual stand-ins of game and simulation engines for distant vegetation.
#include "ops/vegetation_models.hpp"

#include <array>
#include <cmath>
#include <numbers>

namespace tg::veg {
namespace {

using Profile = std::vector<std::array<double, 2>>;  // (radius, up) from bottom to top

// A surface of revolution of `profile` around the up axis with `sides` sides, facing outwards
// (counter-clockwise seen from outside); a profile point of radius 0 is a single pole vertex.
Mesh lathe(const Profile& profile, int sides, const std::string& name) {
  Mesh m;
  m.name = name;
  std::vector<std::vector<std::uint32_t>> rings;
  for (const auto& [r, u] : profile) {
    std::vector<std::uint32_t> ring;
    const int n = r == 0 ? 1 : sides;
    for (int j = 0; j < n; ++j) {
      const double phi = 2 * std::numbers::pi * j / sides;
      ring.push_back(static_cast<std::uint32_t>(m.vertexCount()));
      m.positions.insert(m.positions.end(), {static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)), static_cast<float>(u)});
    }
    rings.push_back(std::move(ring));
  }
  auto at = [](const std::vector<std::uint32_t>& ring, int j) { return ring.size() == 1 ? ring[0] : ring[static_cast<std::size_t>(j % static_cast<int>(ring.size()))]; };
  for (std::size_t k = 0; k + 1 < rings.size(); ++k) {
    const auto& a = rings[k];
    const auto& b = rings[k + 1];
    for (int j = 0; j < sides; ++j) {
      if (a.size() > 1) m.indices.insert(m.indices.end(), {at(a, j), at(a, j + 1), at(b, j + 1)});
      if (b.size() > 1) m.indices.insert(m.indices.end(), {at(a, j), at(b, j + 1), at(b, j)});
    }
  }
  computeNormals(m);
  return m;
}

// An ellipsoid of radius `r` and vertical half-axis `h` centred at height `c`, `rings` latitudes.
Profile ellipsoid(double r, double h, double c, int rings) {
  Profile p;
  for (int k = 0; k <= rings; ++k) {
    const double t = -std::numbers::pi / 2 + std::numbers::pi * k / rings;
    p.push_back({k == 0 || k == rings ? 0.0 : r * std::cos(t), c + h * std::sin(t)});
  }
  return p;
}

constexpr std::array<float, 4> kTrunk{0.30f, 0.20f, 0.12f, 1.0f};
constexpr std::array<float, 4> kConifer{0.08f, 0.25f, 0.10f, 1.0f};
constexpr std::array<float, 4> kBroadleaf{0.18f, 0.42f, 0.12f, 1.0f};
constexpr std::array<float, 4> kShrub{0.30f, 0.45f, 0.15f, 1.0f};

}  // namespace

double crownRadius(std::size_t c) {
  static constexpr std::array<double, 3> r{0.25, 0.32, 0.5};
  return r[c < r.size() ? c : 0];
}

std::vector<InstancePrototype> treePrototypes() {
  std::vector<InstancePrototype> out(3);
  out[0].name = "conifer";
  out[0].fine = {{lathe({{0, -0.05}, {0.035, -0.05}, {0.035, 0.2}, {0, 0.2}}, 8, "conifer_trunk"), kTrunk},
                 {lathe({{0, 0.12}, {0.25, 0.15}, {0.1, 0.5}, {0.18, 0.48}, {0, 1.0}}, 12, "conifer_crown"), kConifer}};
  out[0].coarse = {{lathe({{0, 0.1}, {0.22, 0.12}, {0, 1.0}}, 4, "conifer_coarse"), kConifer}};
  out[1].name = "broadleaf";
  out[1].fine = {{lathe({{0, -0.05}, {0.045, -0.05}, {0.04, 0.45}, {0, 0.45}}, 8, "broadleaf_trunk"), kTrunk},
                 {lathe(ellipsoid(0.32, 0.36, 0.64, 7), 10, "broadleaf_crown"), kBroadleaf}};
  out[1].coarse = {{lathe(ellipsoid(0.32, 0.36, 0.64, 2), 4, "broadleaf_coarse"), kBroadleaf}};
  out[2].name = "shrub";
  out[2].fine = {{lathe(ellipsoid(0.5, 0.55, 0.45, 6), 10, "shrub_crown"), kShrub}};
  out[2].coarse = {{lathe(ellipsoid(0.5, 0.55, 0.45, 2), 4, "shrub_coarse"), kShrub}};
  return out;
}

}  // namespace tg::veg
