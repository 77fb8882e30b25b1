// addWaterToMesh: lakes and rivers on a terrain (paper 1.2: sea and lakes are surface elements,
// rivers continuous elements; 1.3: their metadata). The bed is carved into the raster the model's
// terrain was meshed from, found through its recipe (Model::terrain: the flattened or conformed
// raster when flattenTerrain / conformTerrainToRoads changed the ground, else the acquired
// elevation), the way conformTerrainToRoads cuts roads (thesis 5.2); the carved raster is
// re-meshed with the terrain's own settings (water and shore cells at full resolution) and the
// water surface is made from the re-meshed terrain's own triangles (terrain/water.hpp), so the
// water meets the shore with no gap. Buildings are kept as they are: no water or shore cell lies
// within one cell of them, nor of an untagged road; water passes under bridge and culvert roads
// (lifted clear of it) and over ford roads (lowered under it) (ops/water_crossings.hpp;
// docs/landscape.md, "Water").
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <set>
#include <sstream>

#include "ops/feature_util.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "ops/water_crossings.hpp"
#include "terrain/sampler.hpp"
#include "terrain/terrain_mesh.hpp"
#include "terrain/water.hpp"

namespace tg {

namespace {

using opsupport::findField;
using opsupport::hstoreValue;
using opsupport::numberOf;

const std::map<std::string, double>& defaultWaterWidths() {
  static const std::map<std::string, double> w = {{"river", 20.0}, {"canal", 8.0}, {"stream", 3.0}, {"drain", 2.0}, {"ditch", 1.5}};
  return w;
}

std::set<std::string> classSet(const std::string& csv) {
  std::set<std::string> out;
  std::string cur;
  for (char ch : csv + ",") {
    if (ch == ',') {
      if (!cur.empty()) out.insert(toLower(cur));
      cur.clear();
    } else if (ch != ' ') {
      cur.push_back(ch);
    }
  }
  return out;
}

std::optional<std::string> stringOf(const AttributeValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  return std::nullopt;
}

struct Settings {
  std::vector<std::string> classAttributes;  // in order
  std::set<std::string> areaClasses, riverClasses;
  bool everyArea = false, everyRiver = false;
  std::map<std::string, double> widths;
  double defaultWidth = 3.0;
  std::string widthAttribute = "width";
  std::string levelAttribute;
  double depth = 1.0, riverDepth = 0.5, uphill = 2.0, clearance = 1.0, fordDepth = 0.2;
};

Settings settingsOf(const Args& a) {
  Settings s;
  const std::string ca = a.has("class_attribute") ? a.string("class_attribute") : std::string();
  s.classAttributes = ca.empty() ? std::vector<std::string>{"waterway", "natural", "landuse", "water", "class"}
                                 : std::vector<std::string>{ca};
  s.areaClasses = classSet(a.string("area_classes"));
  s.riverClasses = classSet(a.string("river_classes"));
  s.everyArea = s.areaClasses.count("*") > 0;
  s.everyRiver = s.riverClasses.count("*") > 0;
  s.widths = defaultWaterWidths();
  if (a.has("widths") && a.json().at("widths").is_object())
    for (const auto& [k, v] : a.json().at("widths").items())
      if (v.is_number()) s.widths[toLower(k)] = v.get<double>();
  s.defaultWidth = a.number("default_width");
  if (a.has("width_attribute") && !a.string("width_attribute").empty()) s.widthAttribute = a.string("width_attribute");
  if (a.has("level_attribute")) s.levelAttribute = a.string("level_attribute");
  s.depth = a.number("depth");
  s.riverDepth = a.number("river_depth");
  s.uphill = a.number("uphill_tolerance");
  s.clearance = a.number("bridge_clearance");
  s.fordDepth = a.number("ford_depth");
  return s;
}

// The water features of one feature set, as bodies in the model's frame, with their table rows.
class Collector {
 public:
  Collector(const Settings& s, const LocalFrame& frame, double zUp, PropertyTable& table, opsupport::WarningSink& warn)
      : s_(s), frame_(frame), zUp_(zUp), table_(table), warn_(warn) {}

  void add(const FeatureSet& fs) {
    std::optional<Transformer> tr;
    if (!fs.crs.empty() && !frame_.crs.empty() && !fs.crs.equivalentTo(frame_.crs)) tr.emplace(fs.crs, frame_.crs);
    const int tags = findField(fs, {"other_tags"});
    const int nameField = findField(fs, {"name", "naam", "nom"});
    std::vector<int> classFields;
    for (const auto& c : s_.classAttributes) classFields.push_back(findField(fs, {c}));
    const int widthField = findField(fs, {s_.widthAttribute});
    const int levelField = s_.levelAttribute.empty() ? -1 : findField(fs, {s_.levelAttribute});
    const int tunnelField = findField(fs, {"tunnel"}), layerField = findField(fs, {"layer"});
    const auto attr = [&](const Feature& f, int field, const std::string& key) -> std::optional<std::string> {
      if (field >= 0)
        if (auto v = stringOf(f.attributes[std::size_t(field)])) return v;
      if (tags >= 0)
        if (const auto* t = std::get_if<std::string>(&f.attributes[std::size_t(tags)])) return hstoreValue(*t, key);
      return std::nullopt;
    };
    const auto local = [&](const Point3& p) {
      double x = p.x, y = p.y;
      if (tr) tr->transform(&x, &y, nullptr, 1);
      const auto l = frame_.toLocal(x, y, 0.0);
      return std::array<double, 2>{l[0], l[1]};
    };
    for (const Feature& f : fs.features) {
      const bool area = f.geometry.type == Geometry::Type::Polygon, line = f.geometry.type == Geometry::Type::Line;
      std::string cls;
      for (std::size_t k = 0; k < classFields.size() && cls.empty(); ++k) {
        const auto v = attr(f, classFields[k], s_.classAttributes[k]);
        if (!v) continue;
        const std::string c = toLower(*v);
        if ((area && (s_.everyArea || s_.areaClasses.count(c))) || (line && (s_.everyRiver || s_.riverClasses.count(c)))) cls = c;
      }
      if (cls.empty()) {
        ++notWater;
        continue;
      }
      const std::string label = opsupport::featureLabel(fs, f);
      const std::optional<std::string> name = attr(f, nameField, "name");
      WaterBody b;
      b.row = static_cast<std::uint32_t>(table_.rows.size());
      double width = 0;
      if (area) {
        b.kind = WaterBody::Kind::Area;
        b.depth = s_.depth;
        for (const Polygon& pg : f.geometry.polygons)
          for (const Ring& r : pg.rings) {
            if (r.size() < 3) continue;
            std::vector<std::array<double, 2>> ring;
            for (const Point3& p : r) ring.push_back(local(p));
            b.rings.push_back(std::move(ring));
          }
        if (levelField >= 0)
          if (auto lv = numberOf(f.attributes[std::size_t(levelField)]); lv && std::isfinite(*lv)) b.level = *lv - zUp_;
      } else {
        b.kind = WaterBody::Kind::River;
        b.depth = s_.riverDepth;
        // a culvert (tunnel=culvert, or any tunnel but "no") or a waterway below ground level passes under roads
        const auto tunnel = attr(f, tunnelField, "tunnel");
        const auto layer = attr(f, layerField, "layer");
        const auto layerNumber = layer ? numberOf(AttributeValue(*layer)) : std::nullopt;
        b.culvert = (tunnel && !tunnel->empty() && toLower(*tunnel) != "no") || (layerNumber && *layerNumber < 0);
        std::optional<double> w;
        if (auto v = attr(f, widthField, s_.widthAttribute)) w = numberOf(AttributeValue(*v));
        if (!w || !(*w > 0)) {
          const auto it = s_.widths.find(cls);
          w = it != s_.widths.end() ? it->second : s_.defaultWidth;
        }
        width = *w;
        b.halfWidth = width / 2;
        // a multi-line: its parts in order, joined (OSM ways are single lines)
        for (const auto& part : f.geometry.lines)
          for (const Point3& p : part) {
            const auto q = local(p);
            if (b.line.empty() || std::hypot(q[0] - b.line.back()[0], q[1] - b.line.back()[1]) > 1e-6) b.line.push_back(q);
          }
        if (b.line.size() < 2) {
          warn_.add("short line", label + " (" + cls + ") has fewer than 2 distinct points: skipped", {});
          continue;
        }
      }
      labels.push_back(label + (name ? " '" + *name + "'" : std::string()) + " (" + cls + ")");
      std::vector<AttributeValue> row;
      row.emplace_back(name ? AttributeValue(*name) : AttributeValue());
      row.emplace_back(cls);
      row.emplace_back(std::string(area ? "area" : "river"));
      row.emplace_back(std::int64_t{f.fid});
      row.emplace_back(width > 0 ? AttributeValue(width) : AttributeValue());
      row.emplace_back(b.depth);
      table_.rows.push_back(std::move(row));  // levels appended once carved
      bodies.push_back(std::move(b));
    }
  }

  std::vector<WaterBody> bodies;
  std::vector<std::string> labels;  // per body, for messages
  std::size_t notWater = 0;

 private:
  const Settings& s_;
  const LocalFrame& frame_;
  double zUp_;
  PropertyTable& table_;
  opsupport::WarningSink& warn_;
};

// The crossings of rivers and roads, counted by kind in a note.
void reportCrossings(OpContext& ctx, const std::vector<watercross::Crossing>& crossings, const watercross::RoadMoves& moves) {
  if (crossings.empty()) return;
  std::size_t n[4] = {0, 0, 0, 0};
  for (const auto& c : crossings) ++n[static_cast<int>(c.kind)];
  std::ostringstream clear;  // why a bridge moved nothing: its deck is already high enough
  if (moves.clear > 0) clear << ", " << moves.clear << " positions already clear, the lowest " << std::fixed << std::setprecision(2) << moves.lowestClear << " m above the water";
  ctx.diags.add(Diagnostic{Severity::Note, {}, ctx.node.pointer, ctx.node.id,
                           std::to_string(crossings.size()) + " river/road crossings: " + std::to_string(n[0]) + " bridges, " + std::to_string(n[1]) +
                               " culverts, " + std::to_string(n[2]) + " fords (water passes; " + std::to_string(moves.moved) +
                               " road vertices moved" + clear.str() + "), " + std::to_string(n[3]) + " untagged (the river stops at the road)",
                           {}});
}

const char* kNeeds = "addWaterToMesh needs a model whose terrain was meshed by HeightMapToMesh";

}  // namespace

OperationDef addWaterToMeshOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "addWaterToMesh";
  s.aliases = {"AddWaterToMesh", "addWater"};
  s.description =
      "Lakes and rivers on a terrain: water areas (polygons) get a flat surface at their shore's lowest ground (or a level "
      "attribute), river centrelines (lines, digitised downstream) a surface that never rises downstream; the ground below "
      "is carved to a bed, the shore set to the water level, the terrain re-meshed from the carved raster (found through the "
      "terrain recipe, like conformTerrainToRoads) with no gap at the shore; no water within one cell of a building or an untagged road (under bridge and culvert crossings the water passes, over fords it floods the road); "
      "name, class, level, width and depth per water (glTF EXT_mesh_features + EXT_structural_metadata).";
  s.reference = "paper 1.2, 1.3; thesis 5.2";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("features", OptionType::DataRef, "water polygons and/or centrelines (OSM multipolygons or lines, BGT waterdeel, any OGR layer)").req().kind("features"),
      option("centrelines", OptionType::DataRef, "more water features, e.g. the OSM lines layer when 'features' is its multipolygons").kind("features"),
      option("class_attribute", OptionType::String, "field holding the water class; default: waterway, natural, landuse, water, class (also in OSM other_tags), the first whose value is a water class"),
      option("area_classes", OptionType::String, "comma-separated classes of polygons that are water, \"*\" = every polygon").def("water,reservoir,riverbank,basin,lake,pond,waterloop,watervlakte,zee"),
      option("river_classes", OptionType::String, "comma-separated classes of lines that are rivers, \"*\" = every line").def("river,stream,canal,drain,ditch"),
      option("widths", OptionType::Object, "river width in metres per class, overriding the table: river 20, canal 8, stream 3, drain 2, ditch 1.5"),
      option("width_attribute", OptionType::String, "field holding a river's width in metres (numbers or \"7 m\"); default: width (also in OSM other_tags)"),
      option("default_width", OptionType::Number, "width of a river class the table does not know").def(3.0).range(0.1, 500.0).unit("m"),
      option("level_attribute", OptionType::String, "field holding a water area's surface level in metres (the raster's vertical datum); default: none, the shore's lowest ground"),
      option("depth", OptionType::Number, "the bed of a water area lies this far below its surface").def(1.0).range(0.0, 100.0).unit("m"),
      option("river_depth", OptionType::Number, "the bed of a river lies this far below its surface").def(0.5).range(0.0, 100.0).unit("m"),
      option("bank", OptionType::Number, "ground above the water level within this distance of the shore blends down to it (0 = a step)").def(3.0).range(0.0, 100.0).unit("m"),
      option("bridge_clearance", OptionType::Number, "where a river passes under a bridge or culvert road, the road surface is lifted to at least this far above the water").def(1.0).range(0.0, 50.0).unit("m"),
      option("ford_depth", OptionType::Number, "where a river crosses a ford road (ford=yes), the road is set this far below the water surface (flooded)").def(0.2).range(0.01, 2.0).unit("m"),
      option("uphill_tolerance", OptionType::Number, "a centreline whose ground rises more than this from its start to its end (runs uphill against its digitised direction) is a warning").def(2.0).range(0.0, 1000.0).unit("m"),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto input = ctx.input<Model>(0);
    if (input->terrain.mode.empty() || input->terrain.source.empty())
      ctx.fail(std::string(kNeeds) + "; " + inputOrigin(ctx), "give addWaterToMesh a HeightMapToMesh terrain (with roads, buildings, flattened or conformed)");
    const auto elevation = ctx.data<ElevationRaster>(input->terrain.source, "the elevation of '" + ctx.node.inputs[0] + "'", DataKind::Elevation);
    const bool changed = input->terrain.raster && input->terrain.raster->grid.cells() == elevation->grid.cells();
    const auto raster = changed ? input->terrain.raster : elevation;
    const Settings st = settingsOf(ctx.args);
    const double zUp = input->frame.origin[2] * input->frame.vunit;

    auto table = std::make_shared<PropertyTable>();
    table->name = "water";
    table->fields = {{Field::Type::String, "name"},    {Field::Type::String, "class"},   {Field::Type::String, "kind"},
                     {Field::Type::Integer, "fid"},    {Field::Type::Real, "width_m"},   {Field::Type::Real, "depth_m"},
                     {Field::Type::Real, "level_m"},   {Field::Type::Real, "end_level_m"}};
    opsupport::WarningSink warn(ctx.diags, ctx.node.pointer, ctx.node.id);
    Collector col(st, input->frame, zUp, *table, warn);
    for (const char* key : {"features", "centrelines"})
      if (ctx.args.has(key) && !ctx.args.string(key).empty())
        col.add(*ctx.data<FeatureSet>(ctx.args.string(key), std::string("argument '") + key + "'", DataKind::Features));
    if (col.bodies.empty())
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "no water feature (" + std::to_string(col.notWater) + " features of other classes or kinds): the terrain is kept",
                        "check area_classes, river_classes and class_attribute");

    std::vector<double> E, N;
    cellCentresLocal(*raster, input->frame, E, N);
    std::array<double, 4> box{INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (const WaterBody& b : col.bodies) {
      const double pad = (b.kind == WaterBody::Kind::River ? b.halfWidth : 0.0) + ctx.args.number("bank");
      const auto grow = [&](const std::array<double, 2>& p) {
        box[0] = std::min(box[0], p[0] - pad), box[1] = std::min(box[1], p[1] - pad);
        box[2] = std::max(box[2], p[0] + pad), box[3] = std::max(box[3], p[1] + pad);
      };
      for (const auto& r : b.rings) std::for_each(r.begin(), r.end(), grow);
      std::for_each(b.line.begin(), b.line.end(), grow);
    }
    const double cellSize = raster->grid.width > 1 ? std::hypot(E[1] - E[0], N[1] - N[0]) : 1.0;
    const double cell = raster->grid.width > 1 ? cellSize * 4 + 1 : 5.0;
    box = {box[0] - cell, box[1] - cell, box[2] + cell, box[3] + cell};
    watercross::Covers covers = watercross::coversOf(*input);
    const std::vector<std::uint8_t> blocked = col.bodies.empty() ? std::vector<std::uint8_t>{} : watercross::coverCells(covers, *raster, E, N, box);
    const std::vector<watercross::Crossing> crossings = watercross::findCrossings(covers, col.bodies, col.labels, 0.25 * cellSize, warn);
    WaterOptions wo;
    wo.bank = ctx.args.number("bank");
    wo.fordDepth = st.fordDepth;
    WaterCarve wc = carveWater(*raster, input->frame, E, N, col.bodies, blocked, wo);

    std::size_t dry = 0;
    for (std::size_t b = 0; b < col.bodies.size(); ++b) {
      auto& row = table->rows[col.bodies[b].row];
      const auto abs = [&](double v) { return std::isfinite(v) ? AttributeValue(v + zUp) : AttributeValue(); };
      row.push_back(abs(wc.bodyLevel[b]));
      row.push_back(abs(wc.bodyEndLevel[b]));
      if (wc.waterCells[b] == 0) ++dry;
      if (std::isfinite(wc.rise[b]) && wc.rise[b] > st.uphill) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.1f", wc.rise[b]);
        warn.add("uphill", "river centreline " + col.labels[b] + " runs uphill against its own direction: its ground rises " + buf +
                               " m from its start to its end; its water is held level from the start until the ground is lower",
                 "waterways are digitised downstream (OSM): reverse the line, or check the elevation");
      }
    }
    warn.flush();
    if (dry > 0)
      ctx.diags.warning(ctx.node.pointer, ctx.node.id,
                        std::to_string(dry) + " of " + std::to_string(col.bodies.size()) +
                            " water features cover no raster cell (outside the terrain, narrower than a cell, or next to roads and buildings)", {});

    // re-mesh: water, shore and the input's kept cells (under roads) at full resolution
    std::vector<int> owner(wc.cellKind.size(), -1);
    for (std::size_t i = 0; i < owner.size(); ++i)
      if (wc.cellKind[i] || (i < input->terrain.keepBelow.size() && input->terrain.keepBelow[i])) owner[i] = 0;
    const TerrainMeshSettings ts = meshSettingsOf(ctx, *input);
    const auto terrain = meshFlattened(wc.raster, owner, ts);
    const LocalFrame& a = terrain->frame;
    const LocalFrame& b = input->frame;
    if (a.origin != b.origin || a.unit != b.unit || a.vunit != b.vunit || terrain->meshes.empty())
      ctx.fail(std::string(kNeeds) + "; the re-meshed terrain of '" + ctx.node.inputs[0] + "' is not in its frame");
    auto model = std::make_shared<Model>(*input);
    model->meshes.clear();
    model->meshes.push_back(terrain->meshes[0]);
    bool textured = false;
    std::vector<std::size_t> moved(input->meshes.size(), 0);  // input mesh -> its index in the output
    for (std::size_t mi = 0; mi < input->meshes.size(); ++mi) {
      const Mesh& m = input->meshes[mi];
      if (m.role == MeshRole::Terrain) {
        textured = textured || m.texture != nullptr;
        continue;
      }
      moved[mi] = model->meshes.size();
      model->meshes.push_back(m);
    }
    for (auto& r : covers.roads) r.mesh = moved[r.mesh];
    if (textured)
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "the terrain's texture is not re-draped on the carved terrain", "apply textureMesh after addWaterToMesh");
    Mesh water = waterSurface(model->meshes[0], wc, E, N, col.bodies);
    water.name = ctx.node.id + "_water";
    water.table = table;
    reportCrossings(ctx, crossings, watercross::moveRoads(model->meshes, covers, crossings, water, std::max(3.0, 2 * cellSize), st.clearance, st.fordDepth));
    if (water.triangleCount() > 0) model->meshes.push_back(std::move(water));
    model->terrain.maxError = terrain->terrain.maxError;
    model->terrain.raster = std::make_shared<const ElevationRaster>(std::move(wc.raster));  // tiles re-mesh this one
    return recordStep(model, ctx, ModelStep::Kind::Water);
  };
  return def;
}

}  // namespace tg
