#pragma once
// Common NoData sentinels are never heights (docs/safety.md, issue 11): an elevation cell holding
// -9999, -32768, a value of magnitude 1e38 or more (±3.4e38, the float maximum, and beyond), NaN
// or ±Inf is NoData unless the acquisition says "sentinels": "heights" (then only NaN and ±Inf,
// which no height can be, are NoData). Internal to src/io; no GDAL here.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace tg::io {

// True for -9999, -32768, |v| >= 1e38, NaN and ±Inf.
inline bool isNoDataSentinel(double v) { return v == -9999.0 || v == -32768.0 || !(std::fabs(v) < 1e38); }

// How many cells held each sentinel (NaN counted as one value).
class SentinelCounts {
 public:
  void add(double v, std::uint64_t n = 1);
  void merge(const SentinelCounts& other);
  [[nodiscard]] std::uint64_t total() const;
  [[nodiscard]] bool empty() const { return total() == 0; }
  // "40 cells hold -9999 and 3 hold NaN" (values in increasing order, NaN last).
  [[nodiscard]] std::string describe() const;

 private:
  std::uint64_t nan_ = 0;
  std::vector<std::pair<double, std::uint64_t>> values_;  // sorted by value
};

// What a raster cell is: the declared NoData (the band's or "nodata"; NaN matches NaN), a counted
// sentinel, or a height.
class CellRule {
 public:
  CellRule(std::optional<double> nodata, bool sentinelsAreHeights)
      : hasNd_(nodata.has_value()), nd_(nodata.value_or(0.0)), ndIsNan_(hasNd_ && std::isnan(nd_)),
        sentinelsAreHeights_(sentinelsAreHeights) {}
  // True when `v` is a height; sentinels that are not (and not the declared NoData) go to `counts`.
  bool height(double v, SentinelCounts& counts) const {
    if (hasNd_ && (v == nd_ || (ndIsNan_ && std::isnan(v)))) return false;
    if (!isNoDataSentinel(v) || (sentinelsAreHeights_ && std::isfinite(v))) return true;
    counts.add(v);
    return false;
  }

 private:
  bool hasNd_;
  double nd_;
  bool ndIsNan_;
  bool sentinelsAreHeights_;
};

}  // namespace tg::io
