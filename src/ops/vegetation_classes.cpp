// The class table of addVegetation (vegetation.hpp): built-in rows, the description's rows merged
// in, and the checks `check` and `build` share.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/strings.hpp"
#include "ops/vegetation.hpp"
#include "ops/vegetation_place.hpp"

namespace tg {

std::map<std::string, VegetationClass> defaultVegetationClasses() {
  return {{"forest", {"mixed", 350, 18, 0.5}}, {"wood", {"mixed", 350, 18, 0.5}},   {"scrub", {"shrub", 2000, 2.5, 0}},
          {"heath", {"shrub", 800, 1.0, 0}},   {"tree", {"broadleaf", 0, 12, 0}}, {"tree_row", {"broadleaf", 300, 10, 0}}};
}

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

constexpr double kMaxHeight = 150.0;  // metres: the tallest trees are about 115 m

const std::vector<std::string>& models() {
  static const std::vector<std::string> m = {"conifer", "broadleaf", "shrub", "mixed"};
  return m;
}

}  // namespace

std::map<std::string, VegetationClass> vegetationClasses(const Args& args, const std::string& pointer, const std::string& id, Diagnostics& diags) {
  std::map<std::string, VegetationClass> table = defaultVegetationClasses();
  const double spacing = args.has("min_spacing") ? args.number("min_spacing") : 1.0;
  const double most = veg::maxDensity(spacing);
  const std::string cp = pointer + "/classes";
  if (!args.has("classes")) return table;
  const Json& classes = args.json().at("classes");
  if (!classes.is_object()) return table;  // validateOptions reported it
  for (const auto& [key, row] : classes.items()) {
    const std::string kp = cp + "/" + key;
    if (!row.is_object()) {
      diags.error(kp, id, "class '" + key + "' is not an object", R"(e.g. {"model": "conifer", "density": 400, "height": 20})");
      continue;
    }
    const std::string k = toLower(key);
    VegetationClass c = table.count(k) ? table[k] : VegetationClass{};
    for (const auto& [field, v] : row.items()) {
      const std::string fp = kp + "/" + field;
      if (field == "model") {
        const std::string m = v.is_string() ? v.get<std::string>() : std::string();
        if (std::find(models().begin(), models().end(), m) == models().end())
          diags.error(fp, id, "class '" + key + "': model " + v.dump() + " is not one of conifer, broadleaf, shrub, mixed", didYouMean(m, models()));
        else
          c.model = m;
        continue;
      }
      if (field != "density" && field != "height" && field != "conifer_share") {
        diags.error(fp, id, "class '" + key + "' has an unknown field '" + field + "'",
                    didYouMean(field, {"model", "density", "height", "conifer_share"}));
        continue;
      }
      if (!v.is_number() || !std::isfinite(v.get<double>())) {
        diags.error(fp, id, "class '" + key + "': " + field + " must be a number, not " + v.dump());
        continue;
      }
      const double x = v.get<double>();
      if (field == "density") {
        if (x < 0) diags.error(fp, id, "class '" + key + "': density " + v.dump() + " stems/ha is negative", "give 0 (no stems) or more");
        else if (x > most)
          diags.error(fp, id, "class '" + key + "': density " + v.dump() + " stems/ha is more than fit " + num(spacing) +
                                  " m apart (at most " + num(most) + " stems/ha)",
                      "lower the density or min_spacing");
        else c.density = x;
      } else if (field == "height") {
        if (x <= 0 || x > kMaxHeight)
          diags.error(fp, id, "class '" + key + "': height " + v.dump() + " m is not in (0, " + num(kMaxHeight) + "]");
        else c.height = x;
      } else {
        if (x < 0 || x > 1) diags.error(fp, id, "class '" + key + "': conifer_share " + v.dump() + " is not in [0, 1]");
        else c.coniferShare = x;
      }
    }
    table[k] = c;
  }
  return table;
}

VegetationOptions vegetationOptionsFromArgs(const Args& args, const std::string& pointer, const std::string& id) {
  VegetationOptions o;
  Diagnostics d;
  o.classes = vegetationClasses(args, pointer, id, d);
  if (d.hasErrors()) throw Error(std::move(d));
  if (args.has("class_attribute")) o.classAttribute = args.string("class_attribute");
  if (args.has("density_attribute")) o.densityAttribute = args.string("density_attribute");
  if (args.has("height_attribute")) o.heightAttribute = args.string("height_attribute");
  if (args.has("species_attribute")) o.speciesAttribute = args.string("species_attribute");
  if (args.has("seed")) o.seed = static_cast<std::uint64_t>(args.integer("seed"));
  if (args.has("min_spacing")) o.minSpacing = args.number("min_spacing");
  if (args.has("clearance")) o.clearance = args.number("clearance");
  if (args.has("height_jitter")) o.heightJitter = args.number("height_jitter");
  return o;
}

}  // namespace tg
