#pragma once
// Quality measures of data (paper section 5: "data-quality measurements" to choose sources by an
// objective criterion, "approximation error on the CRS or comparison with another data marked
// as trustworthy"). The names are the language's (scene/expr.hpp measureDefs(), documented in
// docs/language.md "Quality measures"); this file computes them from a value.
//
// The measures of one data are a compact JSON object:
//   elevation: {"kind": "elevation", "resolution": m, "coverage": 0..1, "nodata_share": 0..1,
//               "min": m, "max": m, "crs_accuracy": m | "unknown", "crs_operation": "...",
//               "vs": {"<trusted id>": {"bias": m, "rmse": m, "max_diff": m, "compared_share": 0..1}}}
//   features:  {"kind": "features", "count": n, "invalid": n, "invalid_share": 0..1,
//               "attributes": {"<field>": share with a value}, "used_attributes": [...]}
//   pointcloud:{"kind": "pointcloud", "count": n, "points_per_m2": x, "coverage": 0..1,
//               "classes": {"<ASPRS class>": n}}
// Images and models have no measures (null).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/value.hpp"
#include "geo/crs.hpp"

namespace tg {

struct QualityInputs {
  std::optional<Extent> bbox;  // the requested bbox (lineage's acquisition), in `bboxCrs`
  std::string bboxCrs;         // empty: the data's own CRS
  // The PROJ operation that reprojected the data (nullopt: not reprojected -> 0 m).
  std::optional<OperationInfo> reprojection;
  // Elevation rasters marked "trusted" to compare with (never the data itself).
  std::vector<std::pair<std::string, std::shared_ptr<const ElevationRaster>>> trusted;
  std::vector<std::string> usedAttributes;  // features: attributes the consuming operations name
};

// The measures of `value` (null for images and models). Never throws for odd data: empty
// rasters give NaN-free zeros (nodata_share 1, coverage 0).
Json measureQuality(const DataValue& value, const QualityInputs& in);

// One measure ("nodata_share", "rmse_vs:T", "attribute_share:height", "class_share:2") out of
// measureQuality's object; NaN when absent or unknown.
double qualityValue(const Json& measures, const std::string& measure);

// Height differences of `a` minus `b` over their overlap: each valid cell centre of `a` taken
// to `b`'s CRS (when both have one and they differ) and compared with `b` interpolated
// bilinearly inside the hull of its cell centres (the nearest cell next to NoData). Heights in metres (verticalUnit applied).
struct RasterComparison {
  double bias = 0, rmse = 0, maxDiff = 0;
  double comparedShare = 0;  // compared cells / all cells of `a`
  std::size_t compared = 0;
};
RasterComparison compareRasters(const ElevationRaster& a, const ElevationRaster& b);

}  // namespace tg
