#include "geo/ecef.hpp"

#include <cmath>
#include <numbers>

#include "core/diagnostics.hpp"

namespace tg {

namespace {
constexpr double kA = 6378137.0;                // WGS 84 semi-major axis
constexpr double kF = 1.0 / 298.257223563;      // flattening
constexpr double kE2 = kF * (2.0 - kF);         // first eccentricity squared
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

std::array<double, 3> geodeticToEcef(double lon, double lat, double h) {
  const double lo = lon * kDeg, la = lat * kDeg;
  const double s = std::sin(la), c = std::cos(la);
  const double n = kA / std::sqrt(1.0 - kE2 * s * s);
  return {(n + h) * c * std::cos(lo), (n + h) * c * std::sin(lo), (n * (1.0 - kE2) + h) * s};
}

std::array<double, 3> ecefToGeodetic(double x, double y, double z) {
  const double p = std::hypot(x, y);
  const double lon = std::atan2(y, x);
  double lat = std::atan2(z, p * (1.0 - kE2)), h = 0;
  for (int i = 0; i < 20; ++i) {
    const double s = std::sin(lat), c = std::cos(lat);
    const double n = kA / std::sqrt(1.0 - kE2 * s * s);
    // near the poles p/c is ill-conditioned: take the height from z instead
    h = std::fabs(c) > 1e-6 ? p / c - n : std::fabs(z) / std::fabs(s) - n * (1.0 - kE2);
    const double next = std::atan2(z, p * (1.0 - kE2 * n / (n + h)));
    const bool done = std::fabs(next - lat) < 1e-14;
    lat = next;
    if (done) break;
  }
  const double s = std::sin(lat), c = std::cos(lat);
  const double n = kA / std::sqrt(1.0 - kE2 * s * s);
  h = std::fabs(c) > 1e-6 ? p / c - n : std::fabs(z) / std::fabs(s) - n * (1.0 - kE2);
  return {lon / kDeg, lat / kDeg, h};
}

EnuFrame::EnuFrame(const Crs& crs, double x, double y, double z) : EnuFrame(crs, x, y, z, Extent{x, y, x, y}) {}

EnuFrame::EnuFrame(const Crs& crs, double x, double y, double z, const Extent& area) : crs_(crs) {
  if (crs.empty()) throw Error("a georeferenced ENU frame needs a CRS", "give the data a CRS (declare \"crs\" on the source)");
  toGeo_ = std::make_unique<Transformer>(Transformer::best(crs, Crs::fromUser("EPSG:4979"), true, area));
  heightsApproximate_ = toGeo_->heightsApproximate();
  const auto g = toGeo_->transform(x, y, z);
  if (!std::isfinite(g[0]) || !std::isfinite(g[1]) || !std::isfinite(g[2]))
    throw Error("PROJ cannot place the point (" + std::to_string(x) + ", " + std::to_string(y) + ") of " + crs.name() + " on the globe",
                "check the CRS and the coordinates");
  ecef0_ = geodeticToEcef(g[0], g[1], g[2]);
  lon_ = g[0];
  lat_ = g[1];
  h_ = g[2];
  const double lo = lon_ * kDeg, la = lat_ * kDeg;
  const double sl = std::sin(lo), cl = std::cos(lo), sp = std::sin(la), cp = std::cos(la);
  rot_ = {-sl, cl, 0.0,             // east
          -sp * cl, -sp * sl, cp,   // north
          cp * cl, cp * sl, sp};    // up
}

EnuFrame::~EnuFrame() = default;
EnuFrame::EnuFrame(EnuFrame&&) noexcept = default;
EnuFrame& EnuFrame::operator=(EnuFrame&&) noexcept = default;

EnuFrame EnuFrame::copy() const {
  EnuFrame f;
  f.toGeo_ = std::make_unique<Transformer>(toGeo_->clone());
  f.crs_ = crs_;
  f.heightsApproximate_ = heightsApproximate_;
  f.ecef0_ = ecef0_;
  f.rot_ = rot_;
  f.lon_ = lon_;
  f.lat_ = lat_;
  f.h_ = h_;
  return f;
}

std::array<double, 3> EnuFrame::toEnu(double x, double y, double z) const {
  double p[3] = {x, y, z};
  toEnu(p, 1);
  return {p[0], p[1], p[2]};
}

bool EnuFrame::toEnu(double* xyz, std::size_t n) const {
  bool ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    double* p = xyz + 3 * i;
    const auto g = toGeo_->transform(p[0], p[1], p[2]);
    const auto e = geodeticToEcef(g[0], g[1], g[2]);
    const double d[3] = {e[0] - ecef0_[0], e[1] - ecef0_[1], e[2] - ecef0_[2]};
    for (int k = 0; k < 3; ++k)
      p[k] = rot_[std::size_t(3 * k)] * d[0] + rot_[std::size_t(3 * k + 1)] * d[1] + rot_[std::size_t(3 * k + 2)] * d[2];
    ok = ok && std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
  }
  return ok;
}

std::array<double, 3> EnuFrame::toMap(double e, double n, double u) const {
  double ecef[3];
  for (int k = 0; k < 3; ++k)
    ecef[k] = ecef0_[std::size_t(k)] + rot_[std::size_t(k)] * e + rot_[std::size_t(3 + k)] * n + rot_[std::size_t(6 + k)] * u;
  auto g = ecefToGeodetic(ecef[0], ecef[1], ecef[2]);
  toGeo_->inverse(&g[0], &g[1], &g[2], 1);
  return g;
}

std::array<double, 16> EnuFrame::transform() const {
  // column j = axis j in ECEF: ENU->ECEF rotation is the transpose of rot_
  return {rot_[0], rot_[1], rot_[2], 0.0,  //
          rot_[3], rot_[4], rot_[5], 0.0,  //
          rot_[6], rot_[7], rot_[8], 0.0,  //
          ecef0_[0], ecef0_[1], ecef0_[2], 1.0};
}

}  // namespace tg
