// Instances over the tiles (tile_instances.hpp for the rule).
#include "tiles/tile_instances.hpp"

#include <cmath>

namespace tg::tiling {

TileInstances::TileInstances(const Model& overlay, int D, const std::function<long long(int level, double x, double y)>& keyOf)
    : overlay_(&overlay), D_(D), byLevel_(std::size_t(D) + 1) {
  for (std::size_t s = 0; s < overlay.instances.size(); ++s) {
    const InstanceSet& set = *overlay.instances[s];
    for (std::size_t i = 0; i < set.instances.size(); ++i) {
      const auto& p = set.instances[i].position;
      const auto m = overlay.frame.toMap(p[0], p[1], p[2]);
      for (int l = D; l >= 0 && l >= D - kInstanceParentLevels; --l) {
        const long long key = keyOf(l, m[0], m[1]);
        if (key >= 0) byLevel_[std::size_t(l)][key].emplace_back(s, i);
      }
    }
  }
}

bool TileInstances::has(int level, long long key) const {
  return level >= 0 && std::size_t(level) < byLevel_.size() && byLevel_[std::size_t(level)].count(key) > 0;
}

std::vector<std::shared_ptr<const InstanceSet>> TileInstances::extract(int level, long long key, const std::function<void(double*)>& place,
                                                                       const std::function<double(double, double, double)>& ground) const {
  std::vector<std::shared_ptr<const InstanceSet>> out;
  if (!has(level, key)) return out;
  std::map<std::size_t, std::shared_ptr<InstanceSet>> sets;     // overlay set -> the tile's
  std::map<std::size_t, std::shared_ptr<PropertyTable>> tables;  // and its rows
  for (const auto& [s, i] : byLevel_[std::size_t(level)].at(key)) {
    const InstanceSet& src = *overlay_->instances[s];
    auto& dst = sets[s];
    if (!dst) {
      dst = std::make_shared<InstanceSet>();
      dst->name = src.name;
      dst->prototypes = src.prototypes;
      if (src.table) {
        auto t = std::make_shared<PropertyTable>();
        t->name = src.table->name;
        t->fields = src.table->fields;
        dst->table = tables[s] = std::move(t);
      }
    }
    Instance in = src.instances[i];
    const auto m = overlay_->frame.toMap(in.position[0], in.position[1], in.position[2]);
    double p[3] = {m[0], m[1], m[2]};
    double north[3] = {m[0], m[1] + 1.0 / overlay_->frame.unit, m[2]};
    place(p);
    place(north);
    const double z = ground(p[0], p[1], p[2]);
    if (std::isnan(z)) continue;
    in.position = {p[0], p[1], z};
    in.yaw += std::atan2(-(north[0] - p[0]), north[1] - p[1]);  // the grid's north in ENU
    if (src.table) {
      PropertyTable* t = tables[s].get();
      in.row = static_cast<std::uint32_t>(t->rows.size());
      t->rows.push_back(src.table->rows[src.instances[i].row]);
    }
    dst->instances.push_back(in);
  }
  for (auto& [s, set] : sets)
    if (!set->instances.empty()) out.push_back(std::move(set));
  return out;
}

}  // namespace tg::tiling
