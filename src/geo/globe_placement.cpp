#include "geo/globe_placement.hpp"

#include <cmath>

#include "core/diagnostics.hpp"

namespace tg {

GlobePlacement placeOnGlobe(const Crs& crs, const std::array<double, 3>& origin, double unit, const Extent& area) {
  if (crs.empty()) throw Error("cannot place a model with no CRS on the globe", "give its data a CRS (\"crs\" on the Source)");
  const Extent aoi = area.valid() ? area : Extent{origin[0], origin[1], origin[0], origin[1]};
  const Transformer toGeo = Transformer::best(crs, Crs::fromUser("EPSG:4979"), true, aoi);
  const auto toEcefPoint = [&toGeo](double x, double y, double zz) {
    const auto g = toGeo.transform(x, y, zz);
    return geodeticToEcef(g[0], g[1], g[2]);
  };
  const double z = origin[2];
  GlobePlacement p;
  p.operation = toGeo.operation();
  const auto g = toGeo.transform(origin[0], origin[1], z);
  p.ecef = geodeticToEcef(g[0], g[1], g[2]);
  if (!std::isfinite(p.ecef[0]) || !std::isfinite(g[0]))
    throw Error("PROJ cannot convert the origin (" + std::to_string(origin[0]) + ", " + std::to_string(origin[1]) + ") of " + crs.name() +
                " to WGS 84");
  p.longitude = g[0];
  p.latitude = g[1];
  p.height = g[2];
  const double lam = p.longitude * M_PI / 180.0, phi = p.latitude * M_PI / 180.0;
  const std::array<double, 3> east{-std::sin(lam), std::cos(lam), 0.0};
  const std::array<double, 3> north{-std::sin(phi) * std::cos(lam), -std::sin(phi) * std::sin(lam), std::cos(phi)};
  const std::array<double, 3> up{std::cos(phi) * std::cos(lam), std::cos(phi) * std::sin(lam), std::sin(phi)};
  auto setColumns = [&](std::array<double, 16>& m, const std::array<double, 3>& c0, const std::array<double, 3>& c1,
                        const std::array<double, 3>& c2) {
    for (int i = 0; i < 3; ++i) {
      m[static_cast<std::size_t>(i)] = c0[static_cast<std::size_t>(i)];
      m[static_cast<std::size_t>(4 + i)] = c1[static_cast<std::size_t>(i)];
      m[static_cast<std::size_t>(8 + i)] = c2[static_cast<std::size_t>(i)];
      m[static_cast<std::size_t>(12 + i)] = p.ecef[static_cast<std::size_t>(i)];
    }
    m[3] = m[7] = m[11] = 0.0;
    m[15] = 1.0;
  };
  setColumns(p.enuToEcef, east, north, up);
  // Grid axes through PROJ: ECEF displacement per local metre along x and y.
  const double h = 50.0 / unit;  // 50 m in CRS units
  auto axis = [&](double dx, double dy) {
    const auto a = toEcefPoint(origin[0] - dx, origin[1] - dy, z);
    const auto b = toEcefPoint(origin[0] + dx, origin[1] + dy, z);
    std::array<double, 3> v{};
    for (std::size_t i = 0; i < 3; ++i) v[i] = (b[i] - a[i]) / 100.0;
    return v;
  };
  // Local "up" is already metres (LocalFrame applies vunit): one metre along the normal.
  setColumns(p.frameToEcef, axis(h, 0), axis(0, h), up);
  return p;
}

}  // namespace tg
