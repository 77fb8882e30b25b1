// One property table per glTF file for its features (gltf_feature_table.hpp for the rule).
#include "export/gltf_feature_table.hpp"

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "data/instances.hpp"

namespace tg::gltfmeta {

namespace {

std::string asString(const AttributeValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return std::to_string(*d);
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  return {};
}

AttributeValue converted(const AttributeValue& v, Field::Type to) {
  if (std::holds_alternative<std::monostate>(v)) return v;
  if (to == Field::Type::String) return asString(v);
  if (to == Field::Type::Real) {
    if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  }
  return v;
}

// The merged table of `tables` (in order); `first[k]` the row of table k's row 0.
std::shared_ptr<const PropertyTable> merged(const std::vector<const PropertyTable*>& tables, std::vector<std::uint32_t>& first) {
  auto out = std::make_shared<PropertyTable>();
  out->name = "feature";
  out->fields.push_back({Field::Type::String, "feature_kind"});  // (a source column of that name stays apart: feature_kind_1)
  std::map<std::string, std::size_t> column;  // name -> column of `out`
  for (const PropertyTable* t : tables)
    for (const Field& f : t->fields) {
      const auto [it, fresh] = column.emplace(f.name, out->fields.size());
      if (fresh) {
        out->fields.push_back(f);
        continue;
      }
      Field& m = out->fields[it->second];
      if (m.type == f.type) continue;
      m.type = m.type == Field::Type::String || f.type == Field::Type::String ? Field::Type::String : Field::Type::Real;
    }
  for (const PropertyTable* t : tables) {
    first.push_back(static_cast<std::uint32_t>(out->rows.size()));
    for (const auto& row : t->rows) {
      std::vector<AttributeValue> r(out->fields.size());
      r[0] = t->name.empty() ? std::string("feature") : t->name;
      for (std::size_t c = 0; c < t->fields.size() && c < row.size(); ++c) {
        const std::size_t to = column.at(t->fields[c].name);
        r[to] = converted(row[c], out->fields[to].type);
      }
      out->rows.push_back(std::move(r));
    }
  }
  return out;
}

}  // namespace

std::optional<FeatureMerge> featureMerge(const Model& model) {
  std::vector<const PropertyTable*> tables;
  auto use = [&tables](const PropertyTable* t) {
    if (t && std::find(tables.begin(), tables.end(), t) == tables.end()) tables.push_back(t);
  };
  for (const Mesh& m : model.meshes)
    if (!m.featureIds.empty()) use(m.table.get());
  for (const auto& set : model.instances)
    if (set && !set->instances.empty()) use(set->table.get());
  std::size_t rows = 0;
  for (const PropertyTable* t : tables) rows += t->rows.size();
  if (tables.size() < 2 || rows >= (1u << 24)) return std::nullopt;  // (a float feature id holds 2^24 exactly)
  std::vector<std::uint32_t> first;
  FeatureMerge out;
  out.table = merged(tables, first);
  for (std::size_t k = 0; k < tables.size(); ++k) out.first[tables[k]] = first[k];
  return out;
}

}  // namespace tg::gltfmeta
