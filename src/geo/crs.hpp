#pragma once
// Coordinate reference systems and transformations: the only PROJ wrapper in theatergen.
//
// A Crs is built from what a user writes ("EPSG:3946", a WKT string, a PROJ string, "OGC:CRS84")
// and is always used in "GIS order": x = easting or longitude, y = northing or latitude
// (PROJ's normalize-for-visualization), whatever axis order the authority defines.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "geo/extent.hpp"

namespace tg {

class Crs {
 public:
  Crs() = default;  // the empty / unknown CRS
  // Throws tg::Error naming `definition` and what PROJ said when it cannot be understood.
  static Crs fromUser(const std::string& definition);
  // Returns nullopt (and fills `why`) instead of throwing.
  static std::optional<Crs> tryFromUser(const std::string& definition, std::string* why = nullptr);

  [[nodiscard]] bool empty() const { return !impl_; }
  [[nodiscard]] const std::string& definition() const;  // as given by the user
  [[nodiscard]] std::string wkt() const;                // WKT2:2019
  [[nodiscard]] std::string name() const;
  [[nodiscard]] std::optional<std::string> epsgCode() const;  // "EPSG:3946" when identified
  [[nodiscard]] bool isGeographic() const;              // lon/lat in degrees
  [[nodiscard]] bool isProjected() const;
  // Metres per unit of the horizontal axes (1 for metres, 0.3048006096 for US survey feet).
  // For a geographic CRS: NaN (degrees are not a length).
  [[nodiscard]] double linearUnitToMetre() const;
  [[nodiscard]] std::string linearUnitName() const;
  [[nodiscard]] bool equivalentTo(const Crs& other) const;
  // A compound definition ("EPSG:3946+5773", a COMPOUNDCRS WKT) keeps its horizontal part for
  // every planimetric use; its vertical part is only used for heights: to place them on the
  // globe (ECEF, see Transformer's `heightsFromVerticalCrs`) and to move them between datums
  // (Transformer::heights, the queries' Z). The vertical CRS's name ("EGM96 height"), empty
  // when the definition has none: heights are then taken as ellipsoidal where it matters.
  [[nodiscard]] std::string verticalName() const;
  // Whether the CRS says what its heights are: a compound CRS (a vertical part) or a 3D
  // geographic CRS (EPSG:4979: ellipsoidal heights). Transformer::heights moves Z between two such.
  [[nodiscard]] bool hasHeights() const;
  // WKT2:2019 of the whole compound CRS when there is a vertical part, else wkt(): what a file's
  // metadata should record so that its heights keep their datum.
  [[nodiscard]] std::string wktWithHeights() const;
  // The horizontal CRS as ESRI WKT1 (one line), what a `.prj` sidecar holds (ArcGIS, QGIS, GDAL,
  // Terra Vista and Blender GIS read it); empty for the empty CRS or when PROJ cannot express it.
  [[nodiscard]] std::string wktEsri() const;
  // The horizontal CRS as a PROJ string ("+proj=lcc +lat_0=46 ... +units=m +no_defs +type=crs",
  // PROJ 5 conventions; what OpenDRIVE's <geoReference> holds), with the datum's shift to WGS 84
  // (+towgs84, +nadgrids) when PROJ knows one; empty for the empty CRS or when PROJ cannot
  // express it.
  [[nodiscard]] std::string projString() const;
  // Semi-major and semi-minor axes of the datum's ellipsoid, metres; nullopt for the empty CRS
  // or when PROJ gives none.
  [[nodiscard]] std::optional<std::array<double, 2>> ellipsoidAxes() const;

  struct Impl;
  [[nodiscard]] const Impl* impl() const { return impl_.get(); }

 private:
  std::shared_ptr<const Impl> impl_;
};

// The PROJ coordinate operation a Transformer applies.
struct OperationInfo {
  std::string name;       // PROJ's name, e.g. "Inverse of Krovak East North (Greenwich) + S-JTSK to WGS 84 (5)"
  // metres, as PROJ's database gives it; < 0: unknown. 0 for a conversion (PROJ gives -1 there).
  double accuracy = -1;
  bool ballpark = false;  // a ballpark transformation (datum shift ignored or heights passed through)
  // PJ_TYPE_CONVERSION, or a concatenated operation of conversions only (a projection change on
  // one datum, e.g. EPSG:4326 to EPSG:32632): exact, so `accuracy` is 0.
  bool conversion = false;
  // "1 m", "unknown" or "ballpark"
  [[nodiscard]] std::string accuracyText() const;
  // Worse than `metres` (or ballpark, or of unknown accuracy; a conversion is exact).
  [[nodiscard]] bool worseThan(double metres) const { return ballpark || accuracy < 0 || accuracy > metres; }
};

// A transformation between two CRSs, both in GIS order. Not thread-safe: use one per thread.
class Transformer {
 public:
  Transformer(const Crs& from, const Crs& to);  // throws tg::Error
  // With `heightsFromVerticalCrs`, heights of `from` are in its vertical CRS when it has one
  // (a compound definition): PROJ converts them, e.g. EGM96 heights to ellipsoidal heights on
  // the way to ECEF. When PROJ lacks the grid it needs, it passes heights through unchanged
  // (a "ballpark" operation): heightsApproximate() then says so.
  Transformer(const Crs& from, const Crs& to, bool heightsFromVerticalCrs);
  // The one most accurate operation PROJ knows for `area` (in `from` units; an invalid extent:
  // no area of interest): proj_create_operations with that area, missing grids discarded,
  // ballpark operations taken only when nothing better exists. Unlike the constructors (PROJ's
  // proj_create_crs_to_crs, which may switch operation from point to point), every point goes
  // through the same operation, reported by operation(). Throws tg::Error.
  static Transformer best(const Crs& from, const Crs& to, bool heightsFromVerticalCrs, const Extent& area);
  // X, Y and Z between two CRSs that say what their heights are (Crs::hasHeights): e.g.
  // ellipsoidal heights of EPSG:4979 to the EGM96 heights of EPSG:32632+5773 through PROJ's
  // geoid grid. The first operation PROJ ranks that is not a ballpark one, with every grid it
  // needs installed: throws tg::Error naming the grid when PROJ's data lacks it (Debian's
  // proj-data ships egm96_15.gtx, not EGM2008 nor national geoids), and when PROJ knows only a
  // ballpark (heights passed through) or no operation.
  static Transformer heights(const Crs& from, const Crs& to);
  ~Transformer();
  Transformer(Transformer&&) noexcept;
  Transformer& operator=(Transformer&&) noexcept;
  Transformer(const Transformer&) = delete;
  Transformer& operator=(const Transformer&) = delete;

  // Transforms in place; z may be null. Returns false if any point failed (set to NaN).
  bool transform(double* x, double* y, double* z, std::size_t n) const;
  [[nodiscard]] std::array<double, 3> transform(double x, double y, double z = 0.0) const;
  // The extent covering `e` after transformation (edges densified with 21 points per side).
  [[nodiscard]] Extent transformExtent(const Extent& e) const;
  // The inverse (to -> from) through the same operation; false if any point failed (NaN).
  bool inverse(double* x, double* y, double* z, std::size_t n) const;
  // The operation applied (name empty for the identity).
  [[nodiscard]] const OperationInfo& operation() const { return op_; }
  // The same operation with its own PROJ object (for another thread).
  [[nodiscard]] Transformer clone() const;
  [[nodiscard]] bool isIdentity() const { return identity_; }
  // True when `from` has a vertical CRS that this transformation does not really apply (no grid).
  [[nodiscard]] bool heightsApproximate() const { return heightsApproximate_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool identity_ = false;
  bool heightsApproximate_ = false;
  OperationInfo op_;
  Transformer() = default;
};

// The UTM zone CRS (WGS 84 / UTM) containing the given longitude/latitude, e.g. "EPSG:32631".
Crs utmCrsFor(double lon, double lat);

}  // namespace tg
