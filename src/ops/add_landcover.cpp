// addLandCover: land cover classes and their simulation properties on the terrain (paper section
// 1.2: "surface elements" such as sea, farmland and forests that cover large parts of the
// terrain; 1.3: metadata such as soil quality and vegetation density). docs/landscape.md
// "Land cover" says why a class raster (glTF: an EXT_structural_metadata property texture)
// rather than a terrain cut along the polygon borders.
//
//   1. the class table (`classes`: class -> {priority, property: value...}) gives each class an
//      index 1..255 (0 = no class) and the typed columns of its property table;
//   2. each polygon feature's class is the first of `class_attributes` with a value (OSM
//      landuse / natural by default; a name missing from the fields is read from OSM
//      other_tags); polygons are taken to the model's frame, cleaned and repaired (GEOS
//      MakeValid) or skipped, with counted warnings; a class missing from the table is one
//      warning naming it and its polygon count;
//   3. the terrain's footprint becomes a grid of `texel_size` metres; each class's polygons are
//      rasterised by GDAL (a texel is a polygon's when its centre is inside), classes in
//      ascending priority, so the highest priority wins an overlap; overlapping classes of equal
//      priority (no priority is 0) are a warning naming both and the overlap's area;
//   4. the raster is one layer (named by `layer`) of the model's land cover: a model that already
//      carries land cover keeps its other layers, all on one common grid (the finest texel size
//      of the layers over the terrain's footprint; a coarser layer resampled at the finer texel
//      centres), at most kMaxLandCoverLayers (glTF: one property texture, layer i in channel i);
//   5. every terrain mesh gets its crop of the class raster and texture coordinates into it
//      (terrain/landcover.hpp).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "core/strings.hpp"
#include "geom/polygon.hpp"
#include "io/rasterize.hpp"
#include "ops/feature_util.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "terrain/landcover.hpp"

namespace tg {
namespace {

using namespace opsupport;

constexpr int kMaxSide = 16384;       // texels per side of the class raster
constexpr double kMinArea = 0.01;     // square metres; smaller polygon parts are dropped

struct ClassDef {
  std::string name;
  double priority = 0;
  bool hasPriority = false;
  std::vector<Polygon> polygons;  // local metres, cleaned
  std::size_t features = 0;
};

// The class table: classes in table order (index = position + 1) and the property table (row 0 "none").
struct ClassTable {
  std::vector<ClassDef> classes;
  std::shared_ptr<PropertyTable> table;
  std::map<std::string, std::size_t> index;  // name -> position
};

// Where the table's errors point: the block's "args" pointer and its id.
struct TablePlace {
  std::string args, id;
};

// A layer name: it names the property table and makes the property texture's property id
// "<layer>_class", which CesiumJS compiles into GLSL: an identifier without "__" or a "gl_" start.
std::string layerProblem(const std::string& name) {
  if (name.empty() || name.size() > 48) return "is empty or longer than 48 characters";
  if (!(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_') ||
      !std::all_of(name.begin(), name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }))
    return "is not an identifier (letters, digits and '_', not starting with a digit)";
  if (name.find("__") != std::string::npos || name.rfind("gl_", 0) == 0) return "holds '__' or starts with 'gl_' (reserved in GLSL, which CesiumJS compiles it into)";
  return {};
}

Error tableError(const TablePlace& ctx, const std::string& sub, const std::string& message, const std::string& hint) {
  return Error(Diagnostic{Severity::Error, {}, ctx.args + "/classes" + sub, ctx.id, message, hint});
}

// Throws tg::Error for a table `build` refuses; `check` runs it too (checkArgs below).
ClassTable parseClasses(const Json& j, const TablePlace& ctx, const std::string& layer) {
  if (!j.is_object() || j.empty())
    throw tableError(ctx, "", "the class table 'classes' is empty", "map each class to its properties, e.g. {\"forest\": {\"priority\": 2, \"trafficability\": 0.3}}");
  if (j.size() > 255)
    throw tableError(ctx, "", "the class table has " + std::to_string(j.size()) + " classes; a texel holds at most 255", "merge classes");
  ClassTable t;
  // property columns: name -> type, in first-seen order
  std::vector<Field> fields;
  auto fieldOf = [&](const std::string& key) -> Field* {
    for (auto& f : fields)
      if (f.name == key) return &f;
    return nullptr;
  };
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string sub = "/" + it.key();
    if (!it.value().is_object())
      throw tableError(ctx, sub, "class '" + it.key() + "' maps to a " + std::string(it.value().type_name()) + ", not an object",
                       "give {\"priority\": n, \"property\": value, ...} (or {} for a class without properties)");
    ClassDef c;
    c.name = it.key();
    for (auto p = it.value().begin(); p != it.value().end(); ++p) {
      const Json& v = p.value();
      if (p.key() == "priority") {
        if (!v.is_number())
          throw tableError(ctx, sub + "/priority", "the priority of class '" + c.name + "' is not a number", "higher numbers win overlaps");
        c.priority = v.get<double>();
        c.hasPriority = true;
        continue;
      }
      if (v.is_null()) continue;
      Field::Type type = Field::Type::String;
      if (v.is_boolean() || v.is_number_integer()) type = Field::Type::Integer;
      else if (v.is_number()) type = Field::Type::Real;
      else if (!v.is_string())
        throw tableError(ctx, sub + "/" + p.key(), "property '" + p.key() + "' of class '" + c.name + "' is a " + v.type_name(),
                         "properties are numbers, booleans (0/1) or strings");
      Field* f = fieldOf(p.key());
      if (!f) {
        fields.push_back({type, p.key()});
        continue;
      }
      if (f->type == type) continue;
      const bool numeric = f->type != Field::Type::String && type != Field::Type::String;
      if (!numeric)
        throw tableError(ctx, sub + "/" + p.key(), "property '" + p.key() + "' of class '" + c.name + "' is a " + v.type_name() +
                                                       " but another class gives it a different type",
                         "give a property the same type (number or string) in every class");
      f->type = Field::Type::Real;  // integers and reals: a real column
    }
    t.index[c.name] = t.classes.size();
    t.classes.push_back(std::move(c));
  }
  t.table = std::make_shared<PropertyTable>();
  t.table->name = layer;
  t.table->fields.push_back({Field::Type::String, "class"});
  for (const auto& f : fields) t.table->fields.push_back(f);
  std::vector<AttributeValue> none(t.table->fields.size());
  none[0] = std::string("none");
  t.table->rows.push_back(std::move(none));
  for (auto it = j.begin(); it != j.end(); ++it) {
    std::vector<AttributeValue> row(t.table->fields.size());
    row[0] = it.key();
    for (std::size_t fi = 0; fi < fields.size(); ++fi) {
      const auto p = it.value().find(fields[fi].name);
      if (p == it.value().end() || p->is_null()) continue;
      if (p->is_boolean()) row[fi + 1] = std::int64_t{p->get<bool>() ? 1 : 0};
      else if (fields[fi].type == Field::Type::Real) row[fi + 1] = p->get<double>();
      else if (fields[fi].type == Field::Type::Integer) row[fi + 1] = p->get<std::int64_t>();
      else row[fi + 1] = p->get<std::string>();
    }
    t.table->rows.push_back(std::move(row));
  }
  return t;
}

// The class of a feature: the first of `names` with a value (a field, else a key of OSM other_tags).
std::string classOf(const FeatureSet& fs, const Feature& f, const std::vector<int>& fields, const std::vector<std::string>& names, int tags) {
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (fields[k] >= 0) {
      const AttributeValue& a = f.attributes[static_cast<std::size_t>(fields[k])];
      if (const auto* s = std::get_if<std::string>(&a)) { if (!s->empty()) return *s; }
      else if (const auto* i = std::get_if<std::int64_t>(&a)) return std::to_string(*i);
      else if (const auto* d = std::get_if<double>(&a)) return Json(*d).dump();
    } else if (tags >= 0) {
      if (const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(tags)]))
        if (auto v = hstoreValue(*s, names[k]); v && !v->empty()) return *v;
    }
  }
  (void)fs;
  return {};
}

struct Counts {
  std::size_t unclassified = 0, notPolygon = 0, repaired = 0, skipped = 0;
  std::map<std::string, std::size_t> missing;  // class not in the table -> polygons
};

// Pass over the features: each classified polygon, cleaned in local metres, to its class.
void collectPolygons(const OpContext& ctx, const std::string& setId, const FeatureSet& fs, const LocalFrame& frame, ClassTable& t, Counts& n) {
  const std::vector<std::string> names = splitList(ctx.args.string("class_attributes"));
  if (names.empty())
    ctx.fail("class_attributes names no attribute", "give the attribute(s) holding the class, e.g. \"landuse,natural\"");
  std::vector<int> fields;
  for (const auto& name : names) fields.push_back(findField(fs, {name}));
  const int tags = findField(fs, {"other_tags"});
  if (tags < 0 && std::all_of(fields.begin(), fields.end(), [](int f) { return f < 0; }))
    throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/class_attributes", ctx.node.id,
                           "none of the class attributes (" + join(names, ", ") + ") is a field of features '" + setId + "'",
                           "fields are: " + join(fieldNames(fs), ", ")});
  std::optional<Transformer> toFrame;
  if (!fs.crs.empty() && !frame.crs.empty() && !fs.crs.equivalentTo(frame.crs)) toFrame.emplace(fs.crs, frame.crs);
  else if (fs.crs.empty() != frame.crs.empty())
    ctx.diags.warning(ctx.node.pointer, ctx.node.id, "the features or the terrain have no CRS: polygons are taken to be in the terrain's coordinates",
                      "declare \"crs\" on the sources");
  WarningSink warn(ctx.diags, ctx.node.pointer + "/args/features", ctx.node.id);
  for (const Feature& f : fs.features) {
    const std::string cls = classOf(fs, f, fields, names, tags);
    if (cls.empty()) { ++n.unclassified; continue; }
    if (f.geometry.type != Geometry::Type::Polygon || f.geometry.polygons.empty()) { ++n.notPolygon; continue; }
    const auto at = t.index.find(cls);
    if (at == t.index.end()) { ++n.missing[cls]; continue; }
    std::vector<geom::Poly2> input;
    for (const Polygon& poly : f.geometry.polygons) {
      geom::Poly2 p;
      for (const Ring& ring : poly.rings) {
        std::vector<double> xs, ys;
        for (const Point3& q : ring) { xs.push_back(q.x); ys.push_back(q.y); }
        if (toFrame) toFrame->transform(xs.data(), ys.data(), nullptr, xs.size());
        geom::Ring2 r;
        for (std::size_t i = 0; i < xs.size(); ++i) {
          const auto l = frame.toLocal(xs[i], ys[i], 0.0);
          if (std::isfinite(l[0]) && std::isfinite(l[1])) r.push_back({l[0], l[1]});
        }
        p.rings.push_back(std::move(r));
      }
      input.push_back(std::move(p));
    }
    const geom::CleanResult clean = geom::cleanPolygons(input, kMinArea);
    const std::string label = featureLabel(fs, f) + " (class '" + cls + "')";
    if (clean.polygons.empty()) {
      ++n.skipped;
      warn.add("invalid polygon (skipped)", label + " has no usable polygon" + (clean.problem.empty() ? "" : ": " + clean.problem) + ": skipped",
               "fix the geometry in the source");
      continue;
    }
    if (clean.repaired) {
      ++n.repaired;
      warn.add("invalid polygon (repaired)", label + " is invalid (" + clean.problem + "): repaired with GEOS MakeValid", "fix the geometry in the source");
    }
    ClassDef& c = t.classes[at->second];
    ++c.features;
    for (const auto& p : clean.polygons) {
      Polygon out;
      for (const auto& ring : p.rings) {
        Ring r;
        for (const auto& q : ring) r.push_back({q[0], q[1]});
        out.rings.push_back(std::move(r));
      }
      c.polygons.push_back(std::move(out));
    }
  }
  warn.flush();
}

void warnMissing(const OpContext& ctx, const Counts& n) {
  for (const auto& [cls, count] : n.missing)
    ctx.diags.warning(ctx.node.pointer + "/args/classes", ctx.node.id,
                      "class '" + cls + "' of " + std::to_string(count) + " polygon(s) is not in the class table: they are left out",
                      "add \"" + cls + "\": {...} to \"classes\"");
}

// The class raster's grid: the terrain meshes' footprint, on a lattice of texel_size metres.
GridGeometry gridOf(const OpContext& ctx, const std::vector<const Mesh*>& ground, double ts) {
  double emin = 1e300, nmin = 1e300, emax = -1e300, nmax = -1e300;
  for (const Mesh* m : ground)
    for (std::size_t v = 0; v < m->vertexCount(); ++v) {
      emin = std::min(emin, double(m->positions[3 * v])); emax = std::max(emax, double(m->positions[3 * v]));
      nmin = std::min(nmin, double(m->positions[3 * v + 1])); nmax = std::max(nmax, double(m->positions[3 * v + 1]));
    }
  GridGeometry g;
  g.dx = ts;
  g.dy = -ts;
  g.x0 = std::floor(emin / ts) * ts;
  g.y0 = std::ceil(nmax / ts) * ts;
  const double w = std::ceil((emax - g.x0) / ts), h = std::ceil((g.y0 - nmin) / ts);
  if (w > kMaxSide || h > kMaxSide) {
    std::ostringstream m;
    m << "the terrain (" << std::lround(emax - emin) << " x " << std::lround(nmax - nmin) << " m) at texel_size " << ts << " m needs a "
      << w << " x " << h << " class raster, over the " << kMaxSide << " texels per side allowed";
    throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/texel_size", ctx.node.id, m.str(),
                           "raise texel_size to at least " + std::to_string(std::lround(std::ceil(std::max(emax - emin, nmax - nmin) / kMaxSide))) + " m"});
  }
  g.width = std::max(1, static_cast<int>(w));
  g.height = std::max(1, static_cast<int>(h));
  return g;
}

// Rasterises the classes in ascending priority (the highest priority is burnt last and wins);
// equal priorities that overlap are warned about.
std::vector<std::uint8_t> rasterizeClasses(const OpContext& ctx, const ClassTable& t, const GridGeometry& g) {
  std::vector<std::size_t> order(t.classes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return t.classes[a].priority < t.classes[b].priority; });
  std::vector<std::uint8_t> out(g.cells(), 0);
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> overlaps;
  for (std::size_t i : order) {
    const ClassDef& c = t.classes[i];
    if (c.polygons.empty()) continue;
    const std::vector<std::uint8_t> mask = io::rasterizePolygons(g, c.polygons);
    const auto k = static_cast<std::uint8_t>(i + 1);
    for (std::size_t cell = 0; cell < mask.size(); ++cell) {
      if (!mask[cell]) continue;
      const std::uint8_t prev = out[cell];
      if (prev != 0 && prev != k && t.classes[prev - 1u].priority == c.priority) ++overlaps[{prev - 1u, i}];
      out[cell] = k;
    }
  }
  for (const auto& [pair, cells] : overlaps) {
    const ClassDef& a = t.classes[pair.first];
    const ClassDef& b = t.classes[pair.second];
    std::ostringstream m;
    m << "classes '" << a.name << "' and '" << b.name << "' overlap on " << cells << " texels (" << double(cells) * g.dx * g.dx
      << " m2) with the same priority (" << a.priority << (a.hasPriority || b.hasPriority ? "" : ", none given")
      << "): '" << b.name << "', later in the class table, is taken there";
    ctx.diags.warning(ctx.node.pointer + "/args/classes", ctx.node.id, m.str(),
                      "give \"priority\" to '" + a.name + "' or '" + b.name + "' (the higher number wins an overlap)");
  }
  return out;
}

// `added` (one layer on its own grid) joined to the layers `existing` already holds (a model that
// had land cover): a layer of the same name is replaced (a warning), the others kept, all on one
// common grid of the finest texel size over the terrain's footprint (docs/landscape.md "Several
// layers"). At most kMaxLandCoverLayers.
std::shared_ptr<const LandCoverRaster> withLayersOf(const OpContext& ctx, const LandCoverRaster* existing, const std::vector<const Mesh*>& ground,
                                                    std::shared_ptr<LandCoverRaster> added) {
  if (!existing || existing->layers.empty()) return added;
  const std::string& name = added->layers[0].table->name;
  std::vector<std::string> names;
  for (const auto& l : existing->layers) names.push_back(l.table ? l.table->name : "?");
  const bool replaces = std::find(names.begin(), names.end(), name) != names.end();
  if (replaces)
    ctx.diags.warning(ctx.node.pointer + "/args/layer", ctx.node.id,
                      "the input already has the land cover layer '" + name + "': it is replaced (layers: " + join(names, ", ") + ")",
                      "give \"layer\" another name (e.g. \"soil\") to keep both");
  else if (existing->layers.size() >= kMaxLandCoverLayers)
    throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/layer", ctx.node.id,
                           "the input already has " + std::to_string(existing->layers.size()) + " land cover layers (" + join(names, ", ") +
                               "); a texel holds at most " + std::to_string(kMaxLandCoverLayers),
                           "give this layer the name of one to replace, or drop one"});
  const double ts = std::min(existing->grid.dx, added->grid.dx);
  const GridGeometry common = ts == added->grid.dx ? added->grid : gridOf(ctx, ground, ts);
  auto on = [&](const LandCoverRaster& r) {
    const bool same = r.grid.dx == common.dx && r.grid.x0 == common.x0 && r.grid.y0 == common.y0 && r.grid.width == common.width &&
                      r.grid.height == common.height;
    return same ? std::shared_ptr<const LandCoverRaster>(std::shared_ptr<const LandCoverRaster>{}, &r) : resampleLandCover(r, common);
  };
  const auto old = on(*existing);
  const auto fresh = on(*added);
  auto out = std::make_shared<LandCoverRaster>();
  out->grid = common;
  for (const auto& l : old->layers)
    out->layers.push_back(l.table && l.table->name == name ? fresh->layers[0] : l);
  if (!replaces) out->layers.push_back(fresh->layers[0]);
  return out;
}

}  // namespace

OperationDef addLandCoverOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "addLandCover";
  s.aliases = {"AddLandCover", "landCover"};
  s.description =
      "Land cover on the terrain: polygons with a class (OSM landuse / natural, or any attribute) rasterised (GDAL) into a "
      "class raster draped on the terrain meshes, each class carrying the simulation properties of the class table "
      "(glTF: an EXT_structural_metadata property texture, nearest-sampled PNG, with the class table as property table; "
      "docs/landscape.md). Overlaps: the higher priority wins; equal priorities are warned about.";
  s.reference = "paper 1.2 (surface elements), 1.3 (metadata: soil quality, vegetation density)";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("features", OptionType::DataRefList, "the land cover polygons (one feature set or several, merged)").req().kind("features"),
      option("classes", OptionType::Object,
             "class table: class name -> {\"priority\": number (higher wins an overlap; default 0), property: number, "
             "boolean (0/1) or string, ...}; the properties become the property table's columns")
          .req(),
      option("class_attributes", OptionType::String,
             "comma-separated attributes giving a polygon's class, the first with a value wins (a name that is not a field is "
             "read from OSM other_tags)")
          .def("landuse,natural"),
      option("texel_size", OptionType::Number, "side of one class texel on the ground").def(2.0).range(0.01, 10000.0).unit("m"),
      option("layer", OptionType::String,
             "name of this land cover layer (its property table; glTF property '<layer>_class'). A model that already has land "
             "cover keeps its other layers (at most 3, on the finest texel size of them); the same name replaces that layer")
          .def("landcover"),
  };
  s.checkArgs = [](const Args& args, const std::string& pointer, const std::string& id, Diagnostics& diags) {
    try {
      if (args.json().contains("classes")) (void)parseClasses(args.json().at("classes"), {pointer, id}, "landcover");
      const auto at = args.json().find("layer");
      const std::string layer = at != args.json().end() && at->is_string() ? at->get<std::string>() : "landcover";
      if (const std::string why = layerProblem(layer); !why.empty())
        diags.error(pointer + "/layer", id, "layer '" + layer + "' " + why, "e.g. \"soil\"");
    } catch (const Error& e) {
      diags.append(e.diagnostics());
    }
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto model = ctx.input<Model>(0);
    const auto ground = terrainMeshes(*model);
    if (ground.empty()) ctx.fail("the model has no terrain mesh to put land cover on", "give a model made by HeightMapToMesh (or derived from one)");
    const std::string layer = ctx.args.string("layer");
    if (const std::string why = layerProblem(layer); !why.empty())
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/layer", ctx.node.id, "layer '" + layer + "' " + why, "e.g. \"soil\""});
    ClassTable t = parseClasses(ctx.args.json().at("classes"), {ctx.node.pointer + "/args", ctx.node.id}, layer);
    Counts n;
    for (const auto& id : ctx.args.strings("features")) {
      const std::size_t before = n.repaired;
      collectPolygons(ctx, id, *ctx.data<FeatureSet>(id, "features", DataKind::Features), model->frame, t, n);
      ctx.eval.noteRepaired(id, ctx.node.id, n.repaired - before);  // a quality measure of the polygons, as for footprints and stands
    }
    warnMissing(ctx, n);
    const double ts = ctx.args.number("texel_size");
    auto raster = std::make_shared<LandCoverRaster>();
    raster->grid = gridOf(ctx, ground, ts);
    raster->layers.push_back({rasterizeClasses(ctx, t, raster->grid), t.table});
    if (std::all_of(raster->layers[0].classes.begin(), raster->layers[0].classes.end(), [](std::uint8_t c) { return c == 0; }))
      ctx.diags.warning(ctx.node.pointer, ctx.node.id, "no classified polygon of the table covers the terrain: every texel is 'none'",
                        "check the features' bbox and class_attributes");
    auto out = std::make_shared<Model>(*model);
    out->landCover = withLayersOf(ctx, model->landCover.get(), ground, std::move(raster));
    for (Mesh& m : out->meshes)
      if (m.role == MeshRole::Terrain && m.triangleCount() > 0) drapeLandCover(m, out->landCover);
    return recordStep(std::move(out), ctx, ModelStep::Kind::LandCover);
  };
  return def;
}

}  // namespace tg
