#pragma once
// Earth-centred frames for georeferenced tiles (3D Tiles 1.1, issue 5).
//
// An EnuFrame is the local east-north-up tangent frame at one ground point. One georeference per
// frame: ONE PROJ operation from the map CRS to WGS 84 geographic 3D (EPSG:4979), the most
// accurate PROJ knows for the frame's area (Transformer::best), gives every point's longitude,
// latitude and ellipsoidal height, and the exact geodetic -> geocentric conversion on the WGS 84
// ellipsoid gives its ECEF position (EPSG:4978). So the origin's lon/lat, the root transform and
// every vertex agree to rounding (for S-JTSK / Krovak, PROJ's direct EPSG:5514 -> EPSG:4978
// operation, 6 m, and its EPSG:5514 -> EPSG:4326 one, 1 m, put the same point 7.47 m apart). Map points of a projected CRS are converted
// exactly (per point, through PROJ to ECEF, then rotated into ENU), so a mesh stored in ENU and
// placed with transform() lands where PROJ puts each vertex: there is no flat-earth or grid-
// convergence approximation (over 50 km the Earth's curvature alone is ~50 m).
// Heights: z of the map CRS is passed to PROJ as it is. For a 2D projected CRS PROJ takes it
// as an ellipsoidal height (no geoid applied). A compound CRS ("EPSG:3946+5773") gives heights
// in its vertical CRS, which PROJ converts to ellipsoidal heights with its geoid grid (EGM96 is
// in Debian's proj-data); without the grid PROJ passes them through and heightsApproximate()
// is true.
#include <array>
#include <memory>

#include "geo/crs.hpp"

namespace tg {

class EnuFrame {
 public:
  // The ENU frame at map point (x, y, z) of `crs` (projected or geographic). Throws tg::Error
  // when `crs` is empty or PROJ cannot transform the point to ECEF.
  EnuFrame(const Crs& crs, double x, double y, double z);
  // The same, the operation chosen for `area` (in `crs` units: the output's extent).
  EnuFrame(const Crs& crs, double x, double y, double z, const Extent& area);
  ~EnuFrame();
  EnuFrame(EnuFrame&&) noexcept;
  EnuFrame& operator=(EnuFrame&&) noexcept;

  // Map point of the frame's CRS -> ENU metres (east, north, up) relative to the origin.
  // Not thread-safe (one PROJ transformation): use one EnuFrame per thread (copy() is cheap).
  [[nodiscard]] std::array<double, 3> toEnu(double x, double y, double z) const;
  // Converts n points in place (xyz triplets); false if any failed (left NaN).
  bool toEnu(double* xyz, std::size_t n) const;
  // ENU -> ECEF as a 4x4 column-major matrix (3D Tiles `transform`): columns east, north, up
  // unit vectors and the origin's ECEF position.
  [[nodiscard]] std::array<double, 16> transform() const;
  // ENU metres -> map point of the frame's CRS, through the same operation inverted.
  [[nodiscard]] std::array<double, 3> toMap(double e, double n, double u) const;
  // The PROJ operation every point goes through (name, accuracy in metres, ballpark).
  [[nodiscard]] const OperationInfo& operation() const { return toGeo_->operation(); }
  [[nodiscard]] const std::array<double, 3>& originEcef() const { return ecef0_; }
  [[nodiscard]] double longitude() const { return lon_; }  // degrees
  [[nodiscard]] double latitude() const { return lat_; }   // degrees
  [[nodiscard]] double height() const { return h_; }       // ellipsoidal height of the origin, metres
  [[nodiscard]] EnuFrame copy() const;                      // same frame, its own transformation
  // The CRS has a vertical part but PROJ had no grid to apply it: heights are placed as if
  // they were ellipsoidal (off by the geoid undulation, tens of metres).
  [[nodiscard]] bool heightsApproximate() const { return heightsApproximate_; }

 private:
  EnuFrame() = default;
  std::unique_ptr<Transformer> toGeo_;  // map CRS -> EPSG:4979
  Crs crs_;
  std::array<double, 3> ecef0_{};
  std::array<double, 9> rot_{};  // rows: east, north, up (ECEF components)
  double lon_ = 0, lat_ = 0, h_ = 0;
  bool heightsApproximate_ = false;
};

// WGS 84 geodetic (degrees, ellipsoidal height in metres) -> ECEF (EPSG:4978, metres), exact.
std::array<double, 3> geodeticToEcef(double lon, double lat, double h);
// ECEF -> WGS 84 geodetic (degrees, metres): iterated to convergence (well under a micrometre).
std::array<double, 3> ecefToGeodetic(double x, double y, double z);

}  // namespace tg
