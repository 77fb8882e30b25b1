#include "io/nodata_sentinels.hpp"

#include <algorithm>
#include <sstream>

namespace tg::io {

void SentinelCounts::add(double v, std::uint64_t n) {
  if (std::isnan(v)) {
    nan_ += n;
    return;
  }
  auto it = std::lower_bound(values_.begin(), values_.end(), v, [](const auto& p, double x) { return p.first < x; });
  if (it != values_.end() && it->first == v) it->second += n;
  else values_.insert(it, {v, n});
}

void SentinelCounts::merge(const SentinelCounts& other) {
  nan_ += other.nan_;
  for (const auto& [v, n] : other.values_) add(v, n);
}

std::uint64_t SentinelCounts::total() const {
  std::uint64_t n = nan_;
  for (const auto& p : values_) n += p.second;
  return n;
}

std::string SentinelCounts::describe() const {
  std::vector<std::string> parts;
  auto valueText = [](double v) {
    if (std::isinf(v)) return std::string(v > 0 ? "+Inf" : "-Inf");
    std::ostringstream o;
    o.precision(9);
    o << v;
    return o.str();
  };
  auto part = [](std::uint64_t n, const std::string& v) { return std::to_string(n) + (n == 1 ? " cell holds " : " cells hold ") + v; };
  for (const auto& [v, n] : values_) parts.push_back(part(n, valueText(v)));
  if (nan_) parts.push_back(part(nan_, "NaN"));
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i == 0 ? "" : (i + 1 == parts.size() ? " and " : ", ")) + parts[i];
  return out;
}

}  // namespace tg::io
