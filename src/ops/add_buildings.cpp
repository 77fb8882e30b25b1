// addBuildingsToMesh: LoD1 building blocks on a terrain (paper section 4.1 step "b": the
// operation "takes a Mesh as source data and a vectorial feature list as argument"; the
// implementation "checks if the data used are of an expected format and issues an error").
//
// Per footprint (a feature with polygon geometry, multipolygons and holes kept):
//   - the footprint is taken to the terrain's LocalFrame (reprojected first when the feature
//     set's CRS differs from the frame's), cleaned and repaired (src/geom, GEOSMakeValid);
//   - ground: the exact lowest and highest terrain heights under it (terrain clipped along every
//     ring edge, plus every terrain vertex inside: the extremes of a piecewise-linear surface over
//     a polygon are at those points, so no wall floats or stops short, also on slopes);
//   - height (metres): an attribute (height / HAUTEUR / building:height, "12 m" strings; or
//     levels x storey height), a robust percentile of building-class LiDAR points inside minus
//     the ground, or a percentile of DSM cells inside minus the ground, or the default;
//   - geometry: base = lowest ground - 0.1 m (a foundation, so the block never shows a gap even
//     after float rounding), roof = HIGHEST ground + height (an LoD1 convention: the block
//     rises at least `height` above every point of the ground it stands on), flat roof
//     triangulated with its holes, walls for the outer ring and every hole ring, a floor facing
//     down (a closed block); flat shading: every wall quad has its own 4 vertices.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <sstream>

#include "core/strings.hpp"
#include "geom/polygon.hpp"
#include "ops/buildings.hpp"
#include "ops/feature_util.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"
#include "terrain/sampler.hpp"

namespace tg {
namespace {

constexpr double kFoundation = 0.1;   // metres of wall below the lowest ground
constexpr double kMinArea = 0.1;      // square metres; smaller footprints are skipped
constexpr double kMaxHeight = 1000.0;  // metres; taller values are nonsense (tallest building: 828 m)

using namespace opsupport;

bool plausibleHeight(double h) { return std::isfinite(h) && h > 0 && h <= kMaxHeight; }

struct Bbox {
  double emin = 1e300, nmin = 1e300, emax = -1e300, nmax = -1e300;
  void add(const geom::Pt& p) {
    emin = std::min(emin, p[0]); emax = std::max(emax, p[0]);
    nmin = std::min(nmin, p[1]); nmax = std::max(nmax, p[1]);
  }
};

bool containsAny(const std::vector<geom::Poly2>& polys, double e, double n) {
  for (const auto& p : polys)
    if (geom::contains(p, e, n)) return true;
  return false;
}

}  // namespace

BuildingOptions buildingOptionsFromArgs(const Args& args) {
  BuildingOptions o;
  if (args.has("height_attribute")) o.heightAttribute = args.string("height_attribute");
  if (args.has("levels_attribute")) o.levelsAttribute = args.string("levels_attribute");
  if (args.has("storey_height")) o.storeyHeight = args.number("storey_height");
  if (args.has("default_height")) o.defaultHeight = args.number("default_height");
  if (args.has("height_source")) o.heightSource = args.string("height_source");
  if (args.has("percentile")) o.percentile = args.number("percentile");
  return o;
}

std::shared_ptr<Model> addBuildings(const Model& terrain, const FeatureSet& footprints, const BuildingOptions& options,
                                    const PointCloud* cloud, const ElevationRaster* surface, Diagnostics& diags,
                                    const std::string& pointer, const std::string& id) {
  const std::string argPtr = pointer + "/args";
  const LocalFrame& frame = terrain.frame;
  std::vector<const Mesh*> ground;
  for (const auto& m : terrain.meshes)
    if (m.role == MeshRole::Terrain && m.triangleCount() > 0) ground.push_back(&m);
  if (ground.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer, id, "the input model has no terrain mesh to put the buildings on",
                           "give addBuildingsToMesh a terrain, e.g. the result of HeightMapToMesh"});
  if (options.heightSource == "pointcloud" && !cloud)
    throw Error(Diagnostic{Severity::Error, {}, argPtr + "/height_source", id, "height_source is \"pointcloud\" but no point cloud is given",
                           "set \"pointcloud\" to the id of an acquired LAS file"});
  if (options.heightSource == "surface" && !surface)
    throw Error(Diagnostic{Severity::Error, {}, argPtr + "/height_source", id, "height_source is \"surface\" but no surface is given",
                           "set \"surface\" to the id of an acquired DSM raster"});

  // Attribute fields.
  const bool useAttr = options.heightSource == "auto" || options.heightSource == "attribute";
  int heightField = -1, levelsField = -1;
  if (!options.heightAttribute.empty()) {
    heightField = footprints.fieldIndex(options.heightAttribute);
    if (heightField < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr + "/height_attribute", id,
                             "the features have no field '" + options.heightAttribute + "'",
                             didYouMean(options.heightAttribute, fieldNames(footprints))});
  } else {
    heightField = findField(footprints, {"height", "hauteur", "building:height", "building_height"});
  }
  if (!options.levelsAttribute.empty()) {
    levelsField = footprints.fieldIndex(options.levelsAttribute);
    if (levelsField < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr + "/levels_attribute", id,
                             "the features have no field '" + options.levelsAttribute + "'",
                             didYouMean(options.levelsAttribute, fieldNames(footprints))});
  } else {
    levelsField = findField(footprints, {"building:levels", "levels", "nb_etages", "building_levels"});
  }
  const int tagsField = findField(footprints, {"other_tags"});

  // Footprints to the frame.
  std::optional<Transformer> toFrame;
  if (!footprints.crs.empty() && !frame.crs.empty() && !footprints.crs.equivalentTo(frame.crs))
    toFrame.emplace(footprints.crs, frame.crs);
  else if (footprints.crs.empty() != frame.crs.empty())
    diags.warning(pointer, id, std::string("the ") + (footprints.crs.empty() ? "features have" : "terrain has") +
                                   " no CRS: footprints are taken to be in the terrain's coordinates",
                  "declare \"crs\" on the sources");

  // Point cloud: building-class points in the frame.
  PointIndex roofPoints;
  if (cloud && cloud->size() > 0) {
    std::optional<Transformer> cloudToFrame;
    if (!cloud->crs.empty() && !frame.crs.empty() && !cloud->crs.equivalentTo(frame.crs)) cloudToFrame.emplace(cloud->crs, frame.crs);
    bool anyBuilding = false;
    for (std::uint8_t c : cloud->classification) anyBuilding |= c == 6;
    if (!anyBuilding)
      diags.warning(argPtr + "/pointcloud", id, "the point cloud has no building-class (6) points: every non-ground point is used",
                    "classify the point cloud for better heights");
    std::vector<double> x, y, z;
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      const std::uint8_t c = i < cloud->classification.size() ? cloud->classification[i] : 1;
      const bool keep = anyBuilding ? c == 6 : (c != 2 && c != 7 && c != 9 && c != 18);
      if (!keep || !std::isfinite(cloud->z[i])) continue;
      x.push_back(cloud->x[i]);
      y.push_back(cloud->y[i]);
      z.push_back(cloud->z[i]);
    }
    if (cloudToFrame) cloudToFrame->transform(x.data(), y.data(), nullptr, x.size());
    std::vector<std::array<double, 3>> pts;
    pts.reserve(x.size());
    for (std::size_t i = 0; i < x.size(); ++i)
      if (std::isfinite(x[i]) && std::isfinite(y[i])) pts.push_back(frame.toLocal(x[i], y[i], z[i]));
    roofPoints.build(std::move(pts), 4.0);
  }
  std::optional<Transformer> frameToSurface, surfaceToFrame;
  if (surface && !surface->crs.empty() && !frame.crs.empty() && !surface->crs.equivalentTo(frame.crs)) {
    frameToSurface.emplace(frame.crs, surface->crs);
    surfaceToFrame.emplace(surface->crs, frame.crs);
  }

  WarningSink warn(diags, pointer, id);

  auto table = std::make_shared<PropertyTable>();
  table->name = "building";
  table->fields = footprints.fields;
  auto computedName = [&](const std::string& n) { return footprints.fieldIndex(n) >= 0 ? "tg_" + n : n; };
  table->fields.push_back({Field::Type::Integer, computedName("fid")});
  table->fields.push_back({Field::Type::Real, computedName("height_m")});
  table->fields.push_back({Field::Type::String, computedName("height_source")});
  table->fields.push_back({Field::Type::Real, computedName("ground_m")});
  table->fields.push_back({Field::Type::Real, computedName("roof_m")});

  Mesh mesh;
  mesh.name = id;
  mesh.role = MeshRole::Buildings;
  const double zUp = frame.origin[2] * frame.vunit;  // local up -> absolute metres
  auto vertex = [&](double e, double n, double u, float nx, float ny, float nz, std::uint32_t fidRow) {
    mesh.positions.insert(mesh.positions.end(), {static_cast<float>(e), static_cast<float>(n), static_cast<float>(u)});
    mesh.normals.insert(mesh.normals.end(), {nx, ny, nz});
    mesh.featureIds.push_back(fidRow);
    return static_cast<std::uint32_t>(mesh.vertexCount() - 1);
  };

  // Pass 1: footprints to local metres, cleaned; their extent limits the terrain index.
  struct Prepared {
    const Feature* feature;
    std::string label;
    std::vector<geom::Poly2> polygons;
  };
  std::vector<Prepared> prepared;
  Bbox all;
  for (const Feature& f : footprints.features) {
    const std::string label = featureLabel(footprints, f);
    if (f.geometry.type != Geometry::Type::Polygon || f.geometry.polygons.empty()) {
      warn.add("no polygon geometry (skipped)", label + " has no polygon geometry: skipped",
               f.geometry.type == Geometry::Type::None ? "the feature has no geometry" : "addBuildingsToMesh takes building footprints (polygons)");
      continue;
    }
    // To local metres.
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
          r.push_back({l[0], l[1]});
        }
        p.rings.push_back(std::move(r));
      }
      input.push_back(std::move(p));
    }
    geom::CleanResult clean = geom::cleanPolygons(input, kMinArea);
    if (clean.polygons.empty()) {
      warn.add("invalid footprint (skipped)", label + " has an unusable footprint (" + clean.problem + "): skipped",
               "fix the geometry in the source (at least 3 distinct points and " + std::to_string(kMinArea) + " m² of area)");
      continue;
    }
    if (clean.repaired)
      warn.add("invalid footprint (repaired)", label + " has an invalid footprint" + (clean.problem.empty() ? std::string() : " (" + clean.problem + ")") +
                                                   ": repaired with GEOSMakeValid", "check the building's shape in the output");
    for (const auto& p : clean.polygons)
      for (const auto& q : p.rings[0]) all.add(q);
    prepared.push_back({&f, label, std::move(clean.polygons)});
  }
  std::optional<std::array<double, 4>> area;
  if (!prepared.empty()) area = std::array<double, 4>{all.emin - 1.0, all.nmin - 1.0, all.emax + 1.0, all.nmax + 1.0};
  const TerrainSampler sampler(ground, area);

  // Pass 2: ground, height, geometry.
  for (Prepared& item : prepared) {
    const Feature& f = *item.feature;
    const std::string& label = item.label;
    struct {
      std::vector<geom::Poly2> polygons;
    } clean{std::move(item.polygons)};

    // Ground under the footprint.
    TerrainSampler::Range g;
    Bbox box;
    for (const auto& p : clean.polygons)
      for (const auto& ring : p.rings)
        for (std::size_t i = 0; i < ring.size(); ++i) {
          const auto& a = ring[i];
          const auto& b = ring[(i + 1) % ring.size()];
          g.add(sampler.rangeAlong(a[0], a[1], b[0], b[1]));
          box.add(a);
        }
    sampler.forEachVertexIn(box.emin, box.nmin, box.emax, box.nmax, [&](double e, double n, double u) {
      if (containsAny(clean.polygons, e, n)) g.add(u);
    });
    if (g.empty) {
      warn.add("outside the terrain (skipped)", label + " is outside the terrain: skipped", "acquire the elevation over the buildings' bbox");
      continue;
    }

    // Height.
    std::optional<double> height;
    std::string source;
    std::string rejected;
    if (useAttr) {
      std::optional<AttributeValue> hv, lv;
      if (heightField >= 0) hv = f.attributes[static_cast<std::size_t>(heightField)];
      if (levelsField >= 0) lv = f.attributes[static_cast<std::size_t>(levelsField)];
      if (tagsField >= 0)
        if (const auto* tags = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(tagsField)])) {
          if (!hv || std::holds_alternative<std::monostate>(*hv)) {
            if (auto t = hstoreValue(*tags, "building:height")) hv = *t;
            else if (auto t2 = hstoreValue(*tags, "height")) hv = *t2;
          }
          if (!lv || std::holds_alternative<std::monostate>(*lv)) {
            if (auto t = hstoreValue(*tags, "building:levels")) lv = *t;
          }
        }
      if (hv && !std::holds_alternative<std::monostate>(*hv)) {
        const auto h = numberOf(*hv);
        if (h && plausibleHeight(*h)) { height = *h; source = "attribute"; }
        else rejected = "height value " + (std::holds_alternative<std::string>(*hv) ? "'" + std::get<std::string>(*hv) + "'" : (h ? std::to_string(*h) : std::string("?")));
      }
      if (!height && lv && !std::holds_alternative<std::monostate>(*lv)) {
        const auto n = numberOf(*lv);
        if (n && std::isfinite(*n) && *n > 0 && *n * options.storeyHeight <= kMaxHeight) { height = *n * options.storeyHeight; source = "levels"; }
        else if (rejected.empty()) rejected = "levels value " + (n ? std::to_string(*n) : std::string("?"));
      }
    }
    const double plausibleLow = g.min - 5.0, plausibleHigh = g.max + kMaxHeight;
    if (!height && (options.heightSource == "auto" || options.heightSource == "pointcloud") && !roofPoints.empty()) {
      std::vector<double> zs;
      roofPoints.forEachIn(box.emin, box.nmin, box.emax, box.nmax, [&](const std::array<double, 3>& p) {
        if (p[2] >= plausibleLow && p[2] <= plausibleHigh && containsAny(clean.polygons, p[0], p[1])) zs.push_back(p[2]);
      });
      if (zs.size() >= 3) {
        const double h = percentileOf(zs, options.percentile) - g.max;
        if (plausibleHeight(h)) { height = h; source = "pointcloud"; }
      }
    }
    if (!height && (options.heightSource == "auto" || options.heightSource == "surface") && surface) {
      std::vector<double> zs;
      const GridGeometry& sg = surface->grid;
      Extent ext;
      const auto lo = frame.toMap(box.emin, box.nmin, 0), hi = frame.toMap(box.emax, box.nmax, 0);
      ext.expand(lo[0], lo[1]);
      ext.expand(hi[0], hi[1]);
      if (frameToSurface) ext = frameToSurface->transformExtent(ext);
      const auto colOf = [&](double x) { return (x - sg.x0) / sg.dx - 0.5; };
      const auto rowOf = [&](double y) { return (y - sg.y0) / sg.dy - 0.5; };
      const int c0 = std::max(0, static_cast<int>(std::floor(std::min(colOf(ext.xmin), colOf(ext.xmax)))));
      const int c1 = std::min(sg.width - 1, static_cast<int>(std::ceil(std::max(colOf(ext.xmin), colOf(ext.xmax)))));
      const int r0 = std::max(0, static_cast<int>(std::floor(std::min(rowOf(ext.ymin), rowOf(ext.ymax)))));
      const int r1 = std::min(sg.height - 1, static_cast<int>(std::ceil(std::max(rowOf(ext.ymin), rowOf(ext.ymax)))));
      const double vu = surface->verticalUnit > 0 ? surface->verticalUnit : 1.0;
      auto cellValue = [&](int c, int r, bool test) {
        if (!surface->valid(c, r)) return;
        double x = sg.cellX(c), y = sg.cellY(r);
        if (surfaceToFrame) { const auto t = surfaceToFrame->transform(x, y); x = t[0]; y = t[1]; }
        const auto l = frame.toLocal(x, y, 0.0);
        if (test && !containsAny(clean.polygons, l[0], l[1])) return;
        const double z = surface->at(c, r) * vu - zUp;
        if (z >= plausibleLow && z <= plausibleHigh) zs.push_back(z);
      };
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c) cellValue(c, r, true);
      if (zs.empty()) {  // footprint smaller than a cell: the cell under an interior point
        const auto ip = geom::interiorPoint(clean.polygons.front());
        auto m = frame.toMap(ip[0], ip[1], 0);
        if (frameToSurface) m = frameToSurface->transform(m[0], m[1]);
        const int c = static_cast<int>(std::floor((m[0] - sg.x0) / sg.dx)), r = static_cast<int>(std::floor((m[1] - sg.y0) / sg.dy));
        if (c >= 0 && r >= 0 && c < sg.width && r < sg.height) cellValue(c, r, false);
      }
      if (!zs.empty()) {
        const double h = percentileOf(zs, options.percentile) - g.max;
        if (plausibleHeight(h)) { height = h; source = "surface"; }
      }
    }
    if (!height) {
      height = options.defaultHeight;
      source = "default";
    }
    if (!rejected.empty() && source != "attribute" && source != "levels")
      warn.add("unusable height attribute", label + " has an unusable " + rejected + ": height from " + source + " (" +
                                                std::to_string(*height) + " m)", "heights must be positive metres, at most 1000");

    // Geometry.
    const auto row = static_cast<std::uint32_t>(table->rows.size());
    const double base = g.min - kFoundation, roof = g.max + *height;
    for (const auto& p : clean.polygons) {
      // Roof and floor.
      std::map<std::pair<double, double>, std::uint32_t> roofIdx, floorIdx;
      auto at = [&](std::map<std::pair<double, double>, std::uint32_t>& idx, const geom::Pt& q, double u, float nz) {
        auto [it, fresh] = idx.try_emplace({q[0], q[1]}, 0);
        if (fresh) it->second = vertex(q[0], q[1], u, 0.f, 0.f, nz, row);
        return it->second;
      };
      for (const auto& t : geom::triangulate(p)) {
        const std::uint32_t a = at(roofIdx, t[0], roof, 1.f), b = at(roofIdx, t[1], roof, 1.f), c = at(roofIdx, t[2], roof, 1.f);
        mesh.indices.insert(mesh.indices.end(), {a, b, c});
        const std::uint32_t fa = at(floorIdx, t[0], base, -1.f), fb = at(floorIdx, t[1], base, -1.f), fc = at(floorIdx, t[2], base, -1.f);
        mesh.indices.insert(mesh.indices.end(), {fa, fc, fb});
      }
      // Walls: outer ring counter-clockwise, holes clockwise, so the outside is always on the
      // right of a -> b and the outward normal is (dn, -de).
      for (const auto& ring : p.rings)
        for (std::size_t i = 0; i < ring.size(); ++i) {
          const auto& a = ring[i];
          const auto& b = ring[(i + 1) % ring.size()];
          const double de = b[0] - a[0], dn = b[1] - a[1], len = std::hypot(de, dn);
          if (!(len > 0)) continue;
          const auto nx = static_cast<float>(dn / len), ny = static_cast<float>(-de / len);
          const std::uint32_t v0 = vertex(a[0], a[1], base, nx, ny, 0.f, row), v1 = vertex(b[0], b[1], base, nx, ny, 0.f, row);
          const std::uint32_t v2 = vertex(b[0], b[1], roof, nx, ny, 0.f, row), v3 = vertex(a[0], a[1], roof, nx, ny, 0.f, row);
          mesh.indices.insert(mesh.indices.end(), {v0, v1, v2, v0, v2, v3});
        }
    }
    std::vector<AttributeValue> values = f.attributes;
    values.resize(footprints.fields.size());
    values.emplace_back(std::int64_t{f.fid});
    values.emplace_back(*height);
    values.emplace_back(source);
    values.emplace_back(g.max + zUp);
    values.emplace_back(roof + zUp);
    table->rows.push_back(std::move(values));
  }
  warn.flush();

  auto model = std::make_shared<Model>(terrain);
  if (table->rows.empty()) {
    diags.warning(pointer, id, "no building could be made from the " + std::to_string(footprints.features.size()) + " features",
                  "check that the features are building footprints over the terrain");
    return model;
  }
  mesh.table = std::move(table);
  model->meshes.push_back(std::move(mesh));
  return model;
}

OperationDef addBuildingsToMeshOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "addBuildingsToMesh";
  s.aliases = {"AddBuildingsToMesh"};
  s.description =
      "LoD1 buildings on a terrain: each footprint extruded from the lowest ground under it to (highest ground + height), "
      "holes kept, one feature id and the source attributes per building (glTF EXT_mesh_features + EXT_structural_metadata).";
  s.reference = "paper 4.1 step b";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {
      option("features", OptionType::DataRef, "building footprints (polygons), in any CRS").req().kind("features"),
      option("pointcloud", OptionType::DataRef, "LiDAR: roof heights from building-class (6) points inside each footprint").kind("pointcloud"),
      option("surface", OptionType::DataRef, "elevation raster of the surface (DSM): roof heights from its cells inside each footprint").kind("elevation"),
      option("height_attribute", OptionType::String, "field holding the height in metres (numbers or strings like \"12 m\"); default: height, HAUTEUR, building:height (also in OSM other_tags)"),
      option("levels_attribute", OptionType::String, "field holding the storey count; default: building:levels, levels, NB_ETAGES"),
      option("storey_height", OptionType::Number, "metres per storey, for levels").def(3.0).range(0.5, 20.0).unit("m"),
      option("default_height", OptionType::Number, "height when nothing else is known").def(10.0).range(0.5, 1000.0).unit("m"),
      enumOption("height_source", {"auto", "attribute", "pointcloud", "surface"},
                 "where heights come from; auto: the attribute, else the point cloud, else the surface, else default_height").def("auto"),
      option("percentile", OptionType::Number, "percentile of the roof points / surface cells inside a footprint taken as its roof").def(90.0).range(50.0, 100.0),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto terrain = ctx.input<Model>(0);
    const std::string op = ctx.node.operation;
    // Data named by an argument, of the kind it must be, or an error naming the argument.
    auto argData = [&ctx, &op](const std::string& name, DataKind want) -> DataValue {
      if (!ctx.args.has(name)) return {};
      const std::string ref = ctx.args.string(name);
      if (ref.empty()) return {};
      DataValue v = ctx.get(ref);
      if (kindOf(v) != want)
        throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/" + name, ctx.node.id,
                               "argument '" + name + "' of " + op + " is '" + ref + "', a " + toString(kindOf(v)) + ", not a " + toString(want),
                               "give '" + name + "' the id of a " + std::string(toString(want))});
      return v;
    };
    const DataValue fv = argData("features", DataKind::Features);
    const DataValue pv = argData("pointcloud", DataKind::PointCloud);
    const DataValue sv = argData("surface", DataKind::Elevation);
    const auto* features = std::get_if<std::shared_ptr<const FeatureSet>>(&fv);
    if (!features || !*features) ctx.fail("argument 'features' is required");
    const auto* cloud = std::get_if<std::shared_ptr<const PointCloud>>(&pv);
    const auto* surface = std::get_if<std::shared_ptr<const ElevationRaster>>(&sv);
    return recordStep(addBuildings(*terrain, **features, buildingOptionsFromArgs(ctx.args), cloud ? cloud->get() : nullptr,
                                   surface ? surface->get() : nullptr, ctx.diags, ctx.node.pointer, ctx.node.id),
                      ctx, ModelStep::Kind::Buildings);
  };
  return def;
}

}  // namespace tg
