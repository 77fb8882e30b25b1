// addVegetation (vegetation.hpp; paper 1.2 "discrete elements" (individual trees) and "surface
// elements" (forests), 1.3 vegetation density as metadata).
//
// Per feature of `features` (in any CRS, taken to the model's frame):
//   - its class key: the class attribute, else natural, then landuse (columns or OSM other_tags),
//     else "tree" for a point; a key missing from the class table skips the feature (warning);
//   - a point (multi-points: each) is one tree: model from leaf_type (needleleaved / broadleaved),
//     else from the species (a conifer name: pine, cedar, yew, fir, spruce, larch, cypress,
//     juniper, sequoia, wellingtonia, thuja, cedrus, pinus, taxus, abies, picea, larix), else the
//     class's; height from the height attribute, else the class height;
//   - a polygon (cleaned and repaired, src/geom, then clipped to the terrain's plan extent) is a
//     stand: round(density x area) stems placed by
//     seeded Poisson-disk sampling (vegetation_place.hpp), heights class height x (1 +- jitter);
//   - a stem whose centre or any of 8 points `clearance` around it lies in a building or on a
//     road surface of the model (the plan of its Buildings and Roads meshes) or in an exclusion
//     polygon is dropped (a point tree: its centre alone); so is one with no terrain under it;
//   - the instance stands at the height of the terrain mesh under it (TerrainSampler: exact on
//     the mesh), turned by a seeded yaw, scaled to its height (crown width x 0.85..1.15).
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>

#include "data/instances.hpp"
#include "ops/feature_util.hpp"
#include "ops/registry.hpp"
#include "ops/vegetation.hpp"
#include "ops/vegetation_models.hpp"
#include "ops/vegetation_place.hpp"
#include "terrain/sampler.hpp"

namespace tg {
namespace {

using namespace opsupport;

constexpr double kMinArea = 1.0;  // square metres: smaller stands are skipped
constexpr double kMaxTreeHeight = 150.0;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

bool isConiferName(const std::string& s) {
  static const std::vector<std::string> words = {"pine", "cedar", "yew", "fir", "spruce", "larch", "cypress", "juniper", "sequoia",
                                                 "wellingtonia", "thuja", "cedrus", "pinus", "taxus", "abies", "picea", "larix", "conifer"};
  const std::string l = toLower(s);
  for (const auto& w : words)
    if (l.find(w) != std::string::npos) return true;
  return false;
}

// A feature in the frame: points and clean polygons in local metres.
struct LocalFeature {
  const Feature* feature;
  std::size_t index;
  std::vector<geom::Pt> points;
  std::vector<geom::Poly2> polygons;
};

class VegetationRun {
 public:
  VegetationRun(const Model& model, const FeatureSet& fs, const VegetationOptions& o, Diagnostics& diags, const std::string& pointer,
                const std::string& id)
      : model_(model), fs_(fs), o_(o), diags_(diags), pointer_(pointer), id_(id), warn_(diags, pointer, id) {
    classField_ = o.classAttribute.empty() ? -1 : requiredField(o.classAttribute, "class_attribute");
    densityField_ = o.densityAttribute.empty() ? -1 : requiredField(o.densityAttribute, "density_attribute");
    heightField_ = o.heightAttribute.empty() ? findField(fs, {"height", "est_height"}) : requiredField(o.heightAttribute, "height_attribute");
    speciesField_ = o.speciesAttribute.empty() ? findField(fs, {"species", "tree_speci", "genus", "taxon"})
                                               : requiredField(o.speciesAttribute, "species_attribute");
    naturalField_ = findField(fs, {"natural"});
    landuseField_ = findField(fs, {"landuse"});
    leafField_ = findField(fs, {"leaf_type"});
    tagsField_ = findField(fs, {"other_tags"});
    set_ = std::make_shared<InstanceSet>();
    set_->name = id;
    set_->prototypes = veg::treePrototypes();
    auto table = std::make_shared<PropertyTable>();
    table->name = "tree";
    table->fields = {{Field::Type::String, "class"}, {Field::Type::String, "species"}, {Field::Type::Real, "height_m"},
                     {Field::Type::String, "landcover"}, {Field::Type::Integer, "fid"}};
    table_ = std::move(table);
    for (const Mesh* m : terrainMeshes(model))
      for (std::size_t v = 0; v < m->vertexCount(); ++v)
        for (std::size_t k = 0; k < 2; ++k) {
          terrainBox_[k] = std::min(terrainBox_[k], double(m->positions[3 * v + k]));
          terrainBox_[k + 2] = std::max(terrainBox_[k + 2], double(m->positions[3 * v + k]));
        }
  }

  // Every feature in local metres (polygons cleaned); grows the bbox of everything.
  std::vector<LocalFeature> localFeatures(const FeatureSet& fs, bool warnings);
  // The samplers of the terrain and of the buildings and roads, the exclusion polygons.
  void prepare(const std::vector<const FeatureSet*>& exclude);
  void addFeature(const LocalFeature& lf);
  std::shared_ptr<Model> finish(VegetationStats* stats);

 private:
  int requiredField(const std::string& name, const std::string& key) const {
    const int i = fs_.fieldIndex(name);
    if (i < 0)
      throw Error(Diagnostic{Severity::Error, {}, pointer_ + "/args/" + key, id_, "the features have no field '" + name + "'",
                             didYouMean(name, fieldNames(fs_))});
    return i;
  }
  // The value of a column, else of the OSM other_tags key (empty when neither has one).
  std::string value(const Feature& f, int field, const char* tag) const {
    if (field >= 0) {
      const AttributeValue& a = f.attributes[static_cast<std::size_t>(field)];
      if (const auto* s = std::get_if<std::string>(&a); s && !s->empty()) return *s;
      if (const auto n = std::get_if<std::int64_t>(&a)) return std::to_string(*n);
      if (const auto d = std::get_if<double>(&a)) return num(*d);
    }
    if (tag && tagsField_ >= 0)
      if (const auto* t = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(tagsField_)]))
        if (auto v = hstoreValue(*t, tag)) return *v;
    return {};
  }
  std::string classKey(const Feature& f, bool point) const;
  bool blocked(double e, double n, double clearance) const;
  void addInstance(double e, double n, std::size_t model, double height, const std::string& species, const std::string& key,
                   const Feature& f, veg::Rng& rng, bool point);
  std::size_t modelOf(const VegetationClass& c, const std::string& leaf, const std::string& species, veg::Rng& rng) const;

  const Model& model_;
  const FeatureSet& fs_;
  const VegetationOptions& o_;
  Diagnostics& diags_;
  const std::string& pointer_;
  const std::string& id_;
  WarningSink warn_;
  int classField_ = -1, densityField_ = -1, heightField_ = -1, speciesField_ = -1;
  int naturalField_ = -1, landuseField_ = -1, leafField_ = -1, tagsField_ = -1;
  double emin_ = 1e300, nmin_ = 1e300, emax_ = -1e300, nmax_ = -1e300;
  std::array<double, 4> terrainBox_{1e300, 1e300, -1e300, -1e300};  // plan extent of the terrain meshes
  std::unique_ptr<TerrainSampler> ground_, occupied_;
  std::vector<veg::PolygonIndex> excluded_;
  std::shared_ptr<InstanceSet> set_;
  std::shared_ptr<PropertyTable> table_;
  VegetationStats stats_;
};

std::vector<LocalFeature> VegetationRun::localFeatures(const FeatureSet& fs, bool warnings) {
  const LocalFrame& frame = model_.frame;
  std::optional<Transformer> toFrame;
  if (!fs.crs.empty() && !frame.crs.empty() && !fs.crs.equivalentTo(frame.crs)) toFrame.emplace(fs.crs, frame.crs);
  auto local = [&](const std::vector<Point3>& pts) {
    std::vector<double> xs, ys;
    for (const Point3& q : pts) xs.push_back(q.x), ys.push_back(q.y);
    if (toFrame) toFrame->transform(xs.data(), ys.data(), nullptr, xs.size());
    std::vector<geom::Pt> out;
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const auto l = frame.toLocal(xs[i], ys[i], 0.0);
      out.push_back({l[0], l[1]});
    }
    return out;
  };
  std::vector<LocalFeature> out;
  for (std::size_t i = 0; i < fs.features.size(); ++i) {
    const Feature& f = fs.features[i];
    LocalFeature lf{&f, i, {}, {}};
    const std::string label = featureLabel(fs, f);
    if (f.geometry.type == Geometry::Type::Point) {
      lf.points = local(f.geometry.points);
    } else if (f.geometry.type == Geometry::Type::Polygon) {
      std::vector<geom::Poly2> input;
      for (const Polygon& poly : f.geometry.polygons) {
        geom::Poly2 p;
        for (const Ring& ring : poly.rings) p.rings.push_back(local(ring));
        input.push_back(std::move(p));
      }
      geom::CleanResult clean = geom::cleanPolygons(input, kMinArea);
      if (clean.polygons.empty()) {
        if (warnings) warn_.add("invalid polygon (skipped)", label + " has an unusable polygon (" + clean.problem + "): skipped",
                                "fix the geometry in the source (at least 3 distinct points and 1 m² of area)");
        continue;
      }
      if (clean.repaired && warnings) ++stats_.repaired;
      if (clean.repaired && warnings)
        warn_.add("invalid polygon (repaired)", label + " has an invalid polygon" + (clean.problem.empty() ? std::string() : " (" + clean.problem + ")") +
                                                    ": repaired with GEOSMakeValid", "check the stand's shape in the output");
      // only the part over the terrain's extent is planted (a country's forest on a town's terrain)
      for (const auto& poly : clean.polygons)
        for (auto& part : geom::clipToRect(poly, terrainBox_[0], terrainBox_[1], terrainBox_[2], terrainBox_[3], kMinArea))
          lf.polygons.push_back(std::move(part));
      if (lf.polygons.empty()) continue;
    } else {
      if (warnings) warn_.add("no point or polygon (skipped)", label + " is neither a point nor a polygon: skipped",
                              "addVegetation takes tree points and stand polygons");
      continue;
    }
    for (const auto& p : lf.points) emin_ = std::min(emin_, p[0]), emax_ = std::max(emax_, p[0]), nmin_ = std::min(nmin_, p[1]), nmax_ = std::max(nmax_, p[1]);
    for (const auto& poly : lf.polygons)
      for (const auto& p : poly.rings[0]) emin_ = std::min(emin_, p[0]), emax_ = std::max(emax_, p[0]), nmin_ = std::min(nmin_, p[1]), nmax_ = std::max(nmax_, p[1]);
    out.push_back(std::move(lf));
  }
  return out;
}

void VegetationRun::prepare(const std::vector<const FeatureSet*>& exclude) {
  const std::vector<const Mesh*> ground = terrainMeshes(model_);
  if (ground.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer_, id_, "the input model has no terrain mesh to put the vegetation on",
                           "give addVegetation a terrain, e.g. the result of HeightMapToMesh"});
  const double margin = o_.clearance + 1.0;
  const std::optional<std::array<double, 4>> area =
      emin_ <= emax_ ? std::optional<std::array<double, 4>>({emin_ - margin, nmin_ - margin, emax_ + margin, nmax_ + margin}) : std::nullopt;
  ground_ = std::make_unique<TerrainSampler>(ground, area);
  std::vector<const Mesh*> occupied;
  for (const Mesh& m : model_.meshes)
    if ((m.role == MeshRole::Buildings || m.role == MeshRole::Roads) && m.triangleCount() > 0) occupied.push_back(&m);
  if (!occupied.empty()) occupied_ = std::make_unique<TerrainSampler>(occupied, area);
  for (const FeatureSet* fs : exclude)
    for (const LocalFeature& lf : localFeatures(*fs, false))
      for (const auto& p : lf.polygons) excluded_.emplace_back(p);
}

bool VegetationRun::blocked(double e, double n, double clearance) const {
  const int around = clearance > 0 ? 8 : 0;
  for (int k = -1; k < around; ++k) {
    const double a = 2 * std::numbers::pi * k / 8;
    const double x = k < 0 ? e : e + clearance * std::cos(a), y = k < 0 ? n : n + clearance * std::sin(a);
    if (occupied_ && !std::isnan(occupied_->heightAt(x, y))) return true;
    for (const auto& p : excluded_)
      if (p.contains(x, y)) return true;
  }
  return false;
}

std::string VegetationRun::classKey(const Feature& f, bool point) const {
  if (classField_ >= 0) return toLower(value(f, classField_, nullptr));
  for (const auto& [field, tag] : {std::pair{naturalField_, "natural"}, std::pair{landuseField_, "landuse"}}) {
    const std::string v = toLower(value(f, field, tag));
    if (!v.empty() && o_.classes.count(v)) return v;
  }
  if (point) return "tree";
  const std::string v = toLower(value(f, naturalField_, "natural"));
  return v.empty() ? toLower(value(f, landuseField_, "landuse")) : v;
}

std::size_t VegetationRun::modelOf(const VegetationClass& c, const std::string& leaf, const std::string& species, veg::Rng& rng) const {
  const std::string l = toLower(leaf);
  std::string m = c.model;
  if (m != "shrub") {
    if (l == "needleleaved") m = "conifer";
    else if (l == "broadleaved") m = "broadleaf";
    else if (l == "mixed") m = "mixed";
    else if (!species.empty()) m = isConiferName(species) ? "conifer" : m == "mixed" ? m : "broadleaf";
  }
  if (m == "mixed") m = rng.uniform() < c.coniferShare ? "conifer" : "broadleaf";
  const auto& names = veg::modelClasses();
  return static_cast<std::size_t>(std::find(names.begin(), names.end(), m) - names.begin());
}

void VegetationRun::addInstance(double e, double n, std::size_t model, double height, const std::string& species, const std::string& key,
                                const Feature& f, veg::Rng& rng, bool point) {
  const double z = ground_->heightAt(e, n);
  const double yaw = 2 * std::numbers::pi * rng.uniform(), width = 0.85 + 0.3 * rng.uniform();
  if (std::isnan(z)) {
    ++stats_.offTerrain;
    return;
  }
  Instance in;
  in.position = {e, n, z};
  in.yaw = yaw;
  in.scale = {height * width, height * width, height};
  in.prototype = static_cast<std::uint32_t>(model);
  in.row = static_cast<std::uint32_t>(table_->rows.size());
  set_->instances.push_back(in);
  table_->rows.push_back({veg::modelClasses()[model], species, height, key, std::int64_t{f.fid}});
  ++(point ? stats_.trees : stats_.stems);
}

void VegetationRun::addFeature(const LocalFeature& lf) {
  const Feature& f = *lf.feature;
  const std::string label = featureLabel(fs_, f);
  const bool point = !lf.points.empty();
  const std::string key = classKey(f, point);
  const auto it = o_.classes.find(key);
  if (it == o_.classes.end()) {
    warn_.add("class missing from the table (skipped)",
              label + (key.empty() ? std::string(" has no class") : " has class '" + key + "', missing from the class table") + ": skipped",
              "add it to \"classes\" (e.g. \"" + (key.empty() ? std::string("forest") : key) + "\": {\"model\": \"mixed\", \"density\": 300}) or set class_attribute");
    return;
  }
  const VegetationClass& c = it->second;
  veg::Rng rng(veg::featureSeed(o_.seed, f.fid, lf.index));
  std::optional<double> height;
  if (heightField_ >= 0 || tagsField_ >= 0) {
    const std::string hv = value(f, heightField_, "height");
    if (!hv.empty()) {
      const auto h = numberOf(AttributeValue{hv});
      if (h && *h > 0 && *h <= kMaxTreeHeight) height = *h;
      else warn_.add("unusable height (class height used)", label + ": height '" + hv + "' is not a tree height in metres: the class height is used", "");
    }
  }
  const std::string species = value(f, speciesField_, "species");
  const std::string leaf = value(f, leafField_, "leaf_type");
  if (point) {
    for (const auto& p : lf.points) {
      if (blocked(p[0], p[1], 0)) {
        ++stats_.excluded;
        warn_.add("tree in a building, on a road or in an exclusion polygon (skipped)",
                  label + " stands in a building, on a road or in an exclusion polygon: skipped", "check the tree's position");
        continue;
      }
      addInstance(p[0], p[1], modelOf(c, leaf, species, rng), height.value_or(c.height), species, key, f, rng, true);
    }
    return;
  }
  double density = c.density;
  if (densityField_ >= 0) {
    const std::string dv = value(f, densityField_, nullptr);
    const std::optional<double> parsed = dv.empty() ? std::nullopt : numberOf(AttributeValue{dv});
    const double dn = parsed.value_or(std::numeric_limits<double>::quiet_NaN());
    const double most = veg::maxDensity(o_.minSpacing);
    if (dn < 0) {
      warn_.add("negative density (skipped)", label + ": density_attribute '" + o_.densityAttribute + "' is " + dv + " stems/ha, negative: skipped", "");
      return;
    }
    if (dn > most) {
      warn_.add("absurd density (capped)", label + ": density_attribute '" + o_.densityAttribute + "' is " + dv + " stems/ha, more than fit " +
                num(o_.minSpacing) + " m apart: " + num(most) + " placed", "lower the density or min_spacing");
      density = most;
    } else if (std::isfinite(dn)) {
      density = dn;
    }
  }
  double area = 0;
  for (const auto& p : lf.polygons) area += geom::area(p);
  const veg::Placement placed = veg::placeStems(lf.polygons, area, density, o_.minSpacing, rng.next());
  if (placed.points.size() < placed.wanted * 0.95)
    warn_.add("stand too small for its stems", label + ": " + std::to_string(placed.points.size()) + " of " + std::to_string(placed.wanted) +
              " stems fit " + num(o_.minSpacing) + " m apart", "lower min_spacing or the density");
  for (const auto& p : placed.points) {
    if (blocked(p[0], p[1], o_.clearance)) {
      ++stats_.excluded;
      continue;
    }
    const double h = height.value_or(c.height) * (1 + o_.heightJitter * (2 * rng.uniform() - 1));
    addInstance(p[0], p[1], modelOf(c, leaf, species, rng), h, species, key, f, rng, false);
  }
}

std::shared_ptr<Model> VegetationRun::finish(VegetationStats* stats) {
  warn_.flush();
  if (stats_.offTerrain > 0)
    diags_.warning(pointer_, id_, std::to_string(stats_.offTerrain) + " trees have no terrain under them: left out",
                   "acquire the elevation over the features' bbox");
  if (stats) *stats = stats_;
  auto out = std::make_shared<Model>(model_);
  if (set_->instances.empty()) {
    diags_.warning(pointer_, id_, "no tree could be placed from the " + std::to_string(fs_.features.size()) + " features",
                   "check that the features are tree points or stand polygons over the terrain, with classes in the table");
    return out;
  }
  set_->table = std::move(table_);
  out->instances.push_back(std::move(set_));
  return out;
}

}  // namespace

std::shared_ptr<Model> addVegetation(const Model& model, const FeatureSet& features, const std::vector<const FeatureSet*>& exclude,
                                     const VegetationOptions& options, Diagnostics& diags, const std::string& pointer,
                                     const std::string& id, VegetationStats* stats) {
  VegetationRun run(model, features, options, diags, pointer, id);
  const std::vector<LocalFeature> local = run.localFeatures(features, true);
  run.prepare(exclude);
  for (const LocalFeature& lf : local) run.addFeature(lf);
  return run.finish(stats);
}

OperationDef addVegetationOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "addVegetation";
  s.aliases = {"AddVegetation", "addTreesToMesh"};
  s.description =
      "Trees from points and forest / scrub stands from polygons (stems per hectare from a class table or an attribute), placed by seeded "
      "Poisson-disk sampling off buildings, roads and exclusion polygons, on the terrain; drawn as instances of generated tree models "
      "(glTF EXT_mesh_gpu_instancing) with class, species and height per instance.";
  s.reference = "paper 1.2 (discrete and surface elements), 1.3 (vegetation density)";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("features", OptionType::DataRef, "tree points and stand polygons (forest, wood, scrub...), in any CRS").req().kind("features"),
      option("exclude", OptionType::DataRefList, "polygons where nothing grows (water bodies...), in any CRS; the model's buildings and roads are always excluded").kind("features"),
      option("classes", OptionType::Object,
             "class table, key = class value (natural / landuse / class_attribute): {\"model\": conifer|broadleaf|shrub|mixed, \"density\": stems/ha, "
             "\"height\": m, \"conifer_share\": 0..1}; merged over the built-in forest, wood, scrub, heath, tree, tree_row"),
      option("class_attribute", OptionType::String, "field holding the class key; default: natural, then landuse (also in OSM other_tags), \"tree\" for points"),
      option("density_attribute", OptionType::String, "field holding stems per hectare of each polygon (overrides the table)"),
      option("height_attribute", OptionType::String, "field holding the tree height in metres; default: height, est_height (also in OSM other_tags)"),
      option("species_attribute", OptionType::String, "field holding the species (kept as metadata; conifer names pick the conifer model); default: species, Tree_speci, genus, taxon"),
      option("seed", OptionType::Integer, "seed of the placement, rotations and heights: the same seed gives the same trees").def(1).range(0, 9007199254740991.0),
      option("min_spacing", OptionType::Number, "least distance between stems of a stand; a density above 5000 / min_spacing² stems/ha is refused").def(1.0).range(0.1, 100.0).unit("m"),
      option("clearance", OptionType::Number, "distance a stand's stems keep from buildings, road surfaces and exclusion polygons").def(1.0).range(0.0, 50.0).unit("m"),
      option("height_jitter", OptionType::Number, "stand stems: height = class height x (1 ± jitter), uniform").def(0.2).range(0.0, 0.9),
  };
  s.checkArgs = [](const Args& args, const std::string& pointer, const std::string& id, Diagnostics& diags) {
    (void)vegetationClasses(args, pointer, id, diags);
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto model = ctx.input<Model>(0);
    const auto features = ctx.data<FeatureSet>(ctx.args.string("features"), "argument 'features'", DataKind::Features);
    std::vector<std::shared_ptr<const FeatureSet>> keep;
    std::vector<const FeatureSet*> exclude;
    for (const std::string& ref : ctx.args.strings("exclude")) {
      keep.push_back(ctx.data<FeatureSet>(ref, "argument 'exclude'", DataKind::Features));
      exclude.push_back(keep.back().get());
    }
    const VegetationOptions options = vegetationOptionsFromArgs(ctx.args, ctx.node.pointer + "/args", ctx.node.id);
    VegetationStats stats;
    auto out = addVegetation(*model, *features, exclude, options, ctx.diags, ctx.node.pointer, ctx.node.id, &stats);
    ctx.eval.noteRepaired(ctx.args.string("features"), ctx.node.id, stats.repaired);  // a quality measure of the stands
    return std::shared_ptr<const Model>(std::move(out));
  };
  return def;
}

}  // namespace tg
