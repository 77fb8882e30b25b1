#pragma once
// Helpers shared by the feature operations (addBuildingsToMesh, addRoadsToMesh,
// extractRoadsFromLidar): attribute parsing (numbers with units, OSM other_tags), feature labels
// for messages, capped warnings, a bucket grid of 3D points, the terrain meshes of a model, and
// the per-feature property table.
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/strings.hpp"
#include "data/features.hpp"
#include "data/mesh.hpp"

namespace tg::opsupport {

constexpr std::size_t kWarningsPerKind = 20;

// A number at the start of `s` with an optional unit, in metres: "12", "12.5 m", "12,5m", "40 ft", "40'".
inline std::optional<double> parseLengthString(const std::string& s) {
  std::string t;
  for (char ch : s) t.push_back(ch == ',' ? '.' : ch);
  std::size_t i = 0;
  while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i;
  double v = 0;
  const auto [end, ec] = std::from_chars(t.data() + i, t.data() + t.size(), v);
  if (ec != std::errc()) return std::nullopt;
  std::string unit = toLower(std::string_view(end, static_cast<std::size_t>(t.data() + t.size() - end)));
  unit.erase(std::remove_if(unit.begin(), unit.end(), [](unsigned char ch) { return std::isspace(ch); }), unit.end());
  if (unit.empty() || unit == "m" || unit == "metres" || unit == "meters" || unit == "metre" || unit == "meter") return v;
  if (unit == "ft" || unit == "feet" || unit == "foot" || unit == "'") return v * 0.3048;
  if (unit == "cm") return v / 100.0;
  return std::nullopt;
}

// A number attribute, or a length string (parseLengthString).
inline std::optional<double> numberOf(const AttributeValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* s = std::get_if<std::string>(&v)) return parseLengthString(*s);
  return std::nullopt;
}

// The value of `key` in an OSM hstore string (ogr2ogr's other_tags: "k"=>"v","k2"=>"v2").
inline std::optional<std::string> hstoreValue(const std::string& tags, const std::string& key) {
  const std::string needle = "\"" + key + "\"=>\"";
  const std::size_t at = tags.find(needle);
  if (at == std::string::npos) return std::nullopt;
  const std::size_t from = at + needle.size();
  const std::size_t to = tags.find('"', from);
  if (to == std::string::npos) return std::nullopt;
  return tags.substr(from, to - from);
}

// Linear-interpolated percentile p (0..100) of a non-empty vector (sorted in place).
inline double percentileOf(std::vector<double>& v, double p) {
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// "feature fid N of layer 'x'" for messages.
inline std::string featureLabel(const FeatureSet& fs, const Feature& f) {
  std::string layer = fs.layer;
  const int li = fs.fieldIndex("_layer");
  if (li >= 0)
    if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(li)])) layer = *s;
  return "feature fid " + std::to_string(f.fid) + (layer.empty() ? std::string() : " of layer '" + layer + "'");
}

// Warnings of one kind, the first few in full, then one summary.
class WarningSink {
 public:
  WarningSink(Diagnostics& d, std::string pointer, std::string id) : d_(d), pointer_(std::move(pointer)), id_(std::move(id)) {}
  void add(const std::string& kind, const std::string& message, const std::string& hint) {
    auto& n = counts_[kind];
    if (++n <= kWarningsPerKind) d_.warning(pointer_, id_, message, hint);
  }
  void flush() {
    for (const auto& [kind, n] : counts_)
      if (n > kWarningsPerKind)
        d_.warning(pointer_, id_, std::to_string(n - kWarningsPerKind) + " more features: " + kind);
  }

 private:
  Diagnostics& d_;
  std::string pointer_, id_;
  std::map<std::string, std::size_t> counts_;
};

// Points (local east, north, up) bucketed on a square grid for footprint queries.
class PointIndex {
 public:
  void build(std::vector<std::array<double, 3>> pts, double cell) {
    pts_ = std::move(pts);
    cell_ = cell;
    if (pts_.empty()) return;
    double emin = pts_[0][0], nmin = pts_[0][1], emax = emin, nmax = nmin;
    for (const auto& p : pts_) {
      emin = std::min(emin, p[0]); emax = std::max(emax, p[0]);
      nmin = std::min(nmin, p[1]); nmax = std::max(nmax, p[1]);
    }
    e0_ = emin;
    n0_ = nmin;
    cols_ = static_cast<long>((emax - emin) / cell_) + 1;
    rows_ = static_cast<long>((nmax - nmin) / cell_) + 1;
    std::vector<std::size_t> count(static_cast<std::size_t>(cols_ * rows_) + 1, 0);
    for (const auto& p : pts_) ++count[bucket(p[0], p[1]) + 1];
    for (std::size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    start_ = count;
    order_.resize(pts_.size());
    for (std::size_t i = 0; i < pts_.size(); ++i) order_[count[bucket(pts_[i][0], pts_[i][1])]++] = i;
  }
  template <class F> void forEachIn(double emin, double nmin, double emax, double nmax, F&& fn) const {
    if (pts_.empty()) return;
    const long c0 = std::max(0L, static_cast<long>(std::floor((emin - e0_) / cell_)));
    const long c1 = std::min(cols_ - 1, static_cast<long>(std::floor((emax - e0_) / cell_)));
    const long r0 = std::max(0L, static_cast<long>(std::floor((nmin - n0_) / cell_)));
    const long r1 = std::min(rows_ - 1, static_cast<long>(std::floor((nmax - n0_) / cell_)));
    for (long r = r0; r <= r1; ++r)
      for (long c = c0; c <= c1; ++c) {
        const auto b = static_cast<std::size_t>(r * cols_ + c);
        for (std::size_t i = start_[b]; i < start_[b + 1]; ++i) fn(pts_[order_[i]]);
      }
  }
  [[nodiscard]] bool empty() const { return pts_.empty(); }

 private:
  [[nodiscard]] std::size_t bucket(double e, double n) const {
    const long c = std::clamp(static_cast<long>((e - e0_) / cell_), 0L, cols_ - 1);
    const long r = std::clamp(static_cast<long>((n - n0_) / cell_), 0L, rows_ - 1);
    return static_cast<std::size_t>(r * cols_ + c);
  }
  std::vector<std::array<double, 3>> pts_;
  std::vector<std::size_t> order_, start_;
  double e0_ = 0, n0_ = 0, cell_ = 1;
  long cols_ = 0, rows_ = 0;
};


// The first field named (case-insensitively) like one of `names`, -1 when none.
inline int findField(const FeatureSet& fs, const std::vector<std::string>& names) {
  for (const auto& want : names)
    for (std::size_t i = 0; i < fs.fields.size(); ++i)
      if (iequals(fs.fields[i].name, want)) return static_cast<int>(i);
  return -1;
}

inline std::vector<std::string> fieldNames(const FeatureSet& fs) {
  std::vector<std::string> names;
  for (const auto& f : fs.fields) names.push_back(f.name);
  return names;
}

// The terrain meshes of `model` (role Terrain, with triangles): the ground buildings and roads go on.
inline std::vector<const Mesh*> terrainMeshes(const Model& model) {
  std::vector<const Mesh*> ground;
  for (const auto& m : model.meshes)
    if (m.role == MeshRole::Terrain && m.triangleCount() > 0) ground.push_back(&m);
  return ground;
}

// The property table of the meshes made from `fs` (class `name`, one row per feature made): the
// source fields, then fid and `computed`. A computed column whose name a source field already
// has is called tg_<name>.
inline std::shared_ptr<PropertyTable> featureTable(const FeatureSet& fs, std::string name, const std::vector<Field>& computed) {
  auto table = std::make_shared<PropertyTable>();
  table->name = std::move(name);
  table->fields = fs.fields;
  auto computedName = [&](const std::string& n) { return fs.fieldIndex(n) >= 0 ? "tg_" + n : n; };
  table->fields.push_back({Field::Type::Integer, computedName("fid")});
  for (const Field& c : computed) table->fields.push_back({c.type, computedName(c.name)});
  return table;
}

// Appends the row of feature `f` of `fs` to a featureTable: its source attributes (missing ones
// null), its fid, then `computed` (in the order of the table's computed columns).
inline void addFeatureRow(PropertyTable& table, const FeatureSet& fs, const Feature& f, std::vector<AttributeValue> computed) {
  std::vector<AttributeValue> values = f.attributes;
  values.resize(fs.fields.size());
  values.emplace_back(std::int64_t{f.fid});
  for (AttributeValue& v : computed) values.push_back(std::move(v));
  table.rows.push_back(std::move(values));
}


}  // namespace tg::opsupport
