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

namespace {

// The attribute fields a footprint's height may come from (-1: none).
struct HeightFields {
  bool use = false;  // height_source "auto" or "attribute"
  int height = -1, levels = -1, tags = -1;
};

// A footprint in local metres, cleaned and repaired (pass 1).
struct Prepared {
  const Feature* feature;
  std::string label;
  std::vector<geom::Poly2> polygons;
};

// A building's height (metres), where it came from, and an unusable attribute value met on the way.
struct HeightChoice {
  std::optional<double> height;
  std::string source;
  std::string rejected;
};

// One addBuildings call: its inputs, the transforms and the roof-point index made from them, and
// the mesh and property table being built. The driver addBuildings runs the phases in order.
class BuildingsRun {
 public:
  BuildingsRun(const Model& terrain, const FeatureSet& footprints, const BuildingOptions& options, const PointCloud* cloud,
               const ElevationRaster* surface, Diagnostics& diags, const std::string& pointer, const std::string& id)
      : terrain_(terrain), footprints_(footprints), options_(options), cloud_(cloud), surface_(surface), diags_(diags),
        pointer_(pointer), id_(id), argPtr_(pointer + "/args"), frame_(terrain.frame), zUp_(frame_.origin[2] * frame_.vunit),
        warn_(diags, pointer, id),
        table_(featureTable(footprints, "building",
                            {{Field::Type::Real, "height_m"}, {Field::Type::String, "height_source"},
                             {Field::Type::Real, "ground_m"}, {Field::Type::Real, "roof_m"}})) {
    mesh_.name = id;
    mesh_.role = MeshRole::Buildings;
  }

  // The terrain meshes of the input model; throws when there is none or a height source is missing.
  [[nodiscard]] std::vector<const Mesh*> checkInputs() const;
  // The height, levels and OSM tags fields (explicit ones must exist); sets fields_.
  void findHeightFields();
  // The footprints' transform to the frame (toFrame_), or a warning when only one side has a CRS.
  void footprintTransform();
  // Building-class points of the cloud in local metres (roofPoints_), or a warning when none is classified.
  void indexRoofPoints();
  // The frame <-> surface transforms when the surface has another CRS.
  void surfaceTransforms();
  // Pass 1: the polygon footprints in local metres, cleaned or skipped with a warning; `all` grows by their outer rings.
  [[nodiscard]] std::vector<Prepared> prepareFootprints(Bbox& all);
  // Pass 2 for one footprint: ground under it, height, the block in the mesh and its table row.
  void addBuilding(const TerrainSampler& sampler, const Prepared& item);
  // The output model: the terrain plus the buildings mesh, or with a warning the terrain alone.
  [[nodiscard]] std::shared_ptr<Model> finish();
  [[nodiscard]] std::size_t repaired() const { return repaired_; }

 private:
  // The footprint of `f` in local metres (rings as they are, reprojected when toFrame_).
  [[nodiscard]] std::vector<geom::Poly2> toLocal(const Feature& f) const;
  // Height from the attributes (height, else levels x storey height; OSM other_tags too): sets
  // c.height and c.source, or c.rejected for a value that is there but unusable.
  void attributeHeight(const Feature& f, HeightChoice& c) const;
  // Percentile of the roof points inside the footprint minus the highest ground, when plausible.
  [[nodiscard]] std::optional<double> roofPointsHeight(const std::vector<geom::Poly2>& polygons, const Bbox& box,
                                                       const TerrainSampler::Range& g) const;
  // Percentile of the surface cells inside the footprint (or the cell under an interior point)
  // minus the highest ground, when plausible.
  [[nodiscard]] std::optional<double> surfaceHeight(const std::vector<geom::Poly2>& polygons, const Bbox& box,
                                                    const TerrainSampler::Range& g) const;
  // The first source that knows the height, in options_.heightSource's order, else the default
  // (with a warning naming an unusable attribute value).
  [[nodiscard]] HeightChoice chooseHeight(const Prepared& item, const Bbox& box, const TerrainSampler::Range& g);
  // Roof, floor and walls of one block from `base` to `roof` (local up), feature id `row`.
  void extrude(const std::vector<geom::Poly2>& polygons, double base, double roof, std::uint32_t row);
  std::uint32_t vertex(double e, double n, double u, float nx, float ny, float nz, std::uint32_t fidRow);

  const Model& terrain_;
  const FeatureSet& footprints_;
  const BuildingOptions& options_;
  const PointCloud* cloud_;
  const ElevationRaster* surface_;
  Diagnostics& diags_;
  const std::string& pointer_;
  const std::string& id_;
  const std::string argPtr_;
  const LocalFrame& frame_;
  const double zUp_;  // local up -> absolute metres
  HeightFields fields_;
  std::optional<Transformer> toFrame_, frameToSurface_, surfaceToFrame_;
  PointIndex roofPoints_;
  WarningSink warn_;
  std::size_t pastTerrain_ = 0, pastVertices_ = 0;  // built footprints with vertices over no terrain
  std::size_t repaired_ = 0;                         // footprints repaired (GEOS MakeValid)
  std::vector<std::string> pastLabels_;              // the first 3
  std::shared_ptr<PropertyTable> table_;
  Mesh mesh_;
};

std::vector<const Mesh*> BuildingsRun::checkInputs() const {
  std::vector<const Mesh*> ground = terrainMeshes(terrain_);
  if (ground.empty())
    throw Error(Diagnostic{Severity::Error, {}, pointer_, id_, "the input model has no terrain mesh to put the buildings on",
                           "give addBuildingsToMesh a terrain, e.g. the result of HeightMapToMesh"});
  if (options_.heightSource == "pointcloud" && !cloud_)
    throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/height_source", id_, "height_source is \"pointcloud\" but no point cloud is given",
                           "set \"pointcloud\" to the id of an acquired LAS file"});
  if (options_.heightSource == "surface" && !surface_)
    throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/height_source", id_, "height_source is \"surface\" but no surface is given",
                           "set \"surface\" to the id of an acquired DSM raster"});
  return ground;
}

void BuildingsRun::findHeightFields() {
  fields_.use = options_.heightSource == "auto" || options_.heightSource == "attribute";
  if (!options_.heightAttribute.empty()) {
    fields_.height = footprints_.fieldIndex(options_.heightAttribute);
    if (fields_.height < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/height_attribute", id_,
                             "the features have no field '" + options_.heightAttribute + "'",
                             didYouMean(options_.heightAttribute, fieldNames(footprints_))});
  } else {
    fields_.height = findField(footprints_, {"height", "hauteur", "building:height", "building_height"});
  }
  if (!options_.levelsAttribute.empty()) {
    fields_.levels = footprints_.fieldIndex(options_.levelsAttribute);
    if (fields_.levels < 0)
      throw Error(Diagnostic{Severity::Error, {}, argPtr_ + "/levels_attribute", id_,
                             "the features have no field '" + options_.levelsAttribute + "'",
                             didYouMean(options_.levelsAttribute, fieldNames(footprints_))});
  } else {
    fields_.levels = findField(footprints_, {"building:levels", "levels", "nb_etages", "building_levels"});
  }
  fields_.tags = findField(footprints_, {"other_tags"});
}

void BuildingsRun::footprintTransform() {
  if (!footprints_.crs.empty() && !frame_.crs.empty() && !footprints_.crs.equivalentTo(frame_.crs))
    toFrame_.emplace(footprints_.crs, frame_.crs);
  else if (footprints_.crs.empty() != frame_.crs.empty())
    diags_.warning(pointer_, id_, std::string("the ") + (footprints_.crs.empty() ? "features have" : "terrain has") +
                                      " no CRS: footprints are taken to be in the terrain's coordinates",
                   "declare \"crs\" on the sources");
}

void BuildingsRun::indexRoofPoints() {
  if (!cloud_ || cloud_->size() == 0) return;
  const PointCloud& cloud = *cloud_;
  std::optional<Transformer> cloudToFrame;
  if (!cloud.crs.empty() && !frame_.crs.empty() && !cloud.crs.equivalentTo(frame_.crs)) cloudToFrame.emplace(cloud.crs, frame_.crs);
  bool anyBuilding = false;
  for (std::uint8_t c : cloud.classification) anyBuilding |= c == 6;
  if (!anyBuilding)
    diags_.warning(argPtr_ + "/pointcloud", id_, "the point cloud has no building-class (6) points: every non-ground point is used",
                   "classify the point cloud for better heights");
  std::vector<double> x, y, z;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint8_t c = i < cloud.classification.size() ? cloud.classification[i] : 1;
    const bool keep = anyBuilding ? c == 6 : (c != 2 && c != 7 && c != 9 && c != 18);
    if (!keep || !std::isfinite(cloud.z[i])) continue;
    x.push_back(cloud.x[i]);
    y.push_back(cloud.y[i]);
    z.push_back(cloud.z[i]);
  }
  if (cloudToFrame) cloudToFrame->transform(x.data(), y.data(), nullptr, x.size());
  std::vector<std::array<double, 3>> pts;
  pts.reserve(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) pts.push_back(frame_.toLocal(x[i], y[i], z[i]));
  roofPoints_.build(std::move(pts), 4.0);
}

void BuildingsRun::surfaceTransforms() {
  if (surface_ && !surface_->crs.empty() && !frame_.crs.empty() && !surface_->crs.equivalentTo(frame_.crs)) {
    frameToSurface_.emplace(frame_.crs, surface_->crs);
    surfaceToFrame_.emplace(surface_->crs, frame_.crs);
  }
}

std::vector<geom::Poly2> BuildingsRun::toLocal(const Feature& f) const {
  std::vector<geom::Poly2> input;
  for (const Polygon& poly : f.geometry.polygons) {
    geom::Poly2 p;
    for (const Ring& ring : poly.rings) {
      std::vector<double> xs, ys;
      for (const Point3& q : ring) { xs.push_back(q.x); ys.push_back(q.y); }
      if (toFrame_) toFrame_->transform(xs.data(), ys.data(), nullptr, xs.size());
      geom::Ring2 r;
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const auto l = frame_.toLocal(xs[i], ys[i], 0.0);
        r.push_back({l[0], l[1]});
      }
      p.rings.push_back(std::move(r));
    }
    input.push_back(std::move(p));
  }
  return input;
}

std::vector<Prepared> BuildingsRun::prepareFootprints(Bbox& all) {
  std::vector<Prepared> prepared;
  for (const Feature& f : footprints_.features) {
    const std::string label = featureLabel(footprints_, f);
    if (f.geometry.type != Geometry::Type::Polygon || f.geometry.polygons.empty()) {
      warn_.add("no polygon geometry (skipped)", label + " has no polygon geometry: skipped",
                f.geometry.type == Geometry::Type::None ? "the feature has no geometry" : "addBuildingsToMesh takes building footprints (polygons)");
      continue;
    }
    geom::CleanResult clean = geom::cleanPolygons(toLocal(f), kMinArea);
    if (clean.polygons.empty()) {
      warn_.add("invalid footprint (skipped)", label + " has an unusable footprint (" + clean.problem + "): skipped",
                "fix the geometry in the source (at least 3 distinct points and " + std::to_string(kMinArea) + " m² of area)");
      continue;
    }
    if (clean.repaired) ++repaired_;
    if (clean.repaired)
      warn_.add("invalid footprint (repaired)", label + " has an invalid footprint" + (clean.problem.empty() ? std::string() : " (" + clean.problem + ")") +
                                                    ": repaired with GEOSMakeValid", "check the building's shape in the output");
    for (const auto& p : clean.polygons)
      for (const auto& q : p.rings[0]) all.add(q);
    prepared.push_back({&f, label, std::move(clean.polygons)});
  }
  return prepared;
}

void BuildingsRun::attributeHeight(const Feature& f, HeightChoice& c) const {
  std::optional<AttributeValue> hv, lv;
  if (fields_.height >= 0) hv = f.attributes[static_cast<std::size_t>(fields_.height)];
  if (fields_.levels >= 0) lv = f.attributes[static_cast<std::size_t>(fields_.levels)];
  if (fields_.tags >= 0)
    if (const auto* tags = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(fields_.tags)])) {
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
    if (h && plausibleHeight(*h)) { c.height = *h; c.source = "attribute"; }
    else c.rejected = "height value " + (std::holds_alternative<std::string>(*hv) ? "'" + std::get<std::string>(*hv) + "'" : (h ? std::to_string(*h) : std::string("?")));
  }
  if (!c.height && lv && !std::holds_alternative<std::monostate>(*lv)) {
    const auto n = numberOf(*lv);
    if (n && std::isfinite(*n) && *n > 0 && *n * options_.storeyHeight <= kMaxHeight) { c.height = *n * options_.storeyHeight; c.source = "levels"; }
    else if (c.rejected.empty()) c.rejected = "levels value " + (n ? std::to_string(*n) : std::string("?"));
  }
}

std::optional<double> BuildingsRun::roofPointsHeight(const std::vector<geom::Poly2>& polygons, const Bbox& box,
                                                     const TerrainSampler::Range& g) const {
  const double plausibleLow = g.min - 5.0, plausibleHigh = g.max + kMaxHeight;
  std::vector<double> zs;
  roofPoints_.forEachIn(box.emin, box.nmin, box.emax, box.nmax, [&](const std::array<double, 3>& p) {
    if (p[2] >= plausibleLow && p[2] <= plausibleHigh && containsAny(polygons, p[0], p[1])) zs.push_back(p[2]);
  });
  if (zs.size() >= 3) {
    const double h = percentileOf(zs, options_.percentile) - g.max;
    if (plausibleHeight(h)) return h;
  }
  return std::nullopt;
}

std::optional<double> BuildingsRun::surfaceHeight(const std::vector<geom::Poly2>& polygons, const Bbox& box,
                                                  const TerrainSampler::Range& g) const {
  const double plausibleLow = g.min - 5.0, plausibleHigh = g.max + kMaxHeight;
  const ElevationRaster& surface = *surface_;
  std::vector<double> zs;
  const GridGeometry& sg = surface.grid;
  Extent ext;
  const auto lo = frame_.toMap(box.emin, box.nmin, 0), hi = frame_.toMap(box.emax, box.nmax, 0);
  ext.expand(lo[0], lo[1]);
  ext.expand(hi[0], hi[1]);
  if (frameToSurface_) ext = frameToSurface_->transformExtent(ext);
  const auto colOf = [&](double x) { return (x - sg.x0) / sg.dx - 0.5; };
  const auto rowOf = [&](double y) { return (y - sg.y0) / sg.dy - 0.5; };
  const int c0 = std::max(0, static_cast<int>(std::floor(std::min(colOf(ext.xmin), colOf(ext.xmax)))));
  const int c1 = std::min(sg.width - 1, static_cast<int>(std::ceil(std::max(colOf(ext.xmin), colOf(ext.xmax)))));
  const int r0 = std::max(0, static_cast<int>(std::floor(std::min(rowOf(ext.ymin), rowOf(ext.ymax)))));
  const int r1 = std::min(sg.height - 1, static_cast<int>(std::ceil(std::max(rowOf(ext.ymin), rowOf(ext.ymax)))));
  const double vu = surface.verticalUnit > 0 ? surface.verticalUnit : 1.0;
  auto cellValue = [&](int c, int r, bool test) {
    if (!surface.valid(c, r)) return;
    double x = sg.cellX(c), y = sg.cellY(r);
    if (surfaceToFrame_) { const auto t = surfaceToFrame_->transform(x, y); x = t[0]; y = t[1]; }
    const auto l = frame_.toLocal(x, y, 0.0);
    if (test && !containsAny(polygons, l[0], l[1])) return;
    const double z = surface.at(c, r) * vu - zUp_;
    if (z >= plausibleLow && z <= plausibleHigh) zs.push_back(z);
  };
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) cellValue(c, r, true);
  if (zs.empty()) {  // footprint smaller than a cell: the cell under an interior point
    const auto ip = geom::interiorPoint(polygons.front());
    auto m = frame_.toMap(ip[0], ip[1], 0);
    if (frameToSurface_) m = frameToSurface_->transform(m[0], m[1]);
    const int c = static_cast<int>(std::floor((m[0] - sg.x0) / sg.dx)), r = static_cast<int>(std::floor((m[1] - sg.y0) / sg.dy));
    if (c >= 0 && r >= 0 && c < sg.width && r < sg.height) cellValue(c, r, false);
  }
  if (!zs.empty()) {
    const double h = percentileOf(zs, options_.percentile) - g.max;
    if (plausibleHeight(h)) return h;
  }
  return std::nullopt;
}

HeightChoice BuildingsRun::chooseHeight(const Prepared& item, const Bbox& box, const TerrainSampler::Range& g) {
  HeightChoice c;
  if (fields_.use) attributeHeight(*item.feature, c);
  if (!c.height && (options_.heightSource == "auto" || options_.heightSource == "pointcloud") && !roofPoints_.empty())
    if (const auto h = roofPointsHeight(item.polygons, box, g)) { c.height = h; c.source = "pointcloud"; }
  if (!c.height && (options_.heightSource == "auto" || options_.heightSource == "surface") && surface_)
    if (const auto h = surfaceHeight(item.polygons, box, g)) { c.height = h; c.source = "surface"; }
  if (!c.height) {
    c.height = options_.defaultHeight;
    c.source = "default";
  }
  if (!c.rejected.empty() && c.source != "attribute" && c.source != "levels")
    warn_.add("unusable height attribute", item.label + " has an unusable " + c.rejected + ": height from " + c.source + " (" +
                                               std::to_string(*c.height) + " m)", "heights must be positive metres, at most 1000");
  return c;
}

std::uint32_t BuildingsRun::vertex(double e, double n, double u, float nx, float ny, float nz, std::uint32_t fidRow) {
  mesh_.positions.insert(mesh_.positions.end(), {static_cast<float>(e), static_cast<float>(n), static_cast<float>(u)});
  mesh_.normals.insert(mesh_.normals.end(), {nx, ny, nz});
  mesh_.featureIds.push_back(fidRow);
  return static_cast<std::uint32_t>(mesh_.vertexCount() - 1);
}

void BuildingsRun::extrude(const std::vector<geom::Poly2>& polygons, double base, double roof, std::uint32_t row) {
  for (const auto& p : polygons) {
    // Roof and floor.
    std::map<std::pair<double, double>, std::uint32_t> roofIdx, floorIdx;
    auto at = [&](std::map<std::pair<double, double>, std::uint32_t>& idx, const geom::Pt& q, double u, float nz) {
      auto [it, fresh] = idx.try_emplace({q[0], q[1]}, 0);
      if (fresh) it->second = vertex(q[0], q[1], u, 0.f, 0.f, nz, row);
      return it->second;
    };
    for (const auto& t : geom::triangulate(p)) {
      const std::uint32_t a = at(roofIdx, t[0], roof, 1.f), b = at(roofIdx, t[1], roof, 1.f), c = at(roofIdx, t[2], roof, 1.f);
      mesh_.indices.insert(mesh_.indices.end(), {a, b, c});
      const std::uint32_t fa = at(floorIdx, t[0], base, -1.f), fb = at(floorIdx, t[1], base, -1.f), fc = at(floorIdx, t[2], base, -1.f);
      mesh_.indices.insert(mesh_.indices.end(), {fa, fc, fb});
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
        mesh_.indices.insert(mesh_.indices.end(), {v0, v1, v2, v0, v2, v3});
      }
  }
}

void BuildingsRun::addBuilding(const TerrainSampler& sampler, const Prepared& item) {
  // Ground under the footprint.
  TerrainSampler::Range g;
  Bbox box;
  for (const auto& p : item.polygons)
    for (const auto& ring : p.rings)
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const auto& a = ring[i];
        const auto& b = ring[(i + 1) % ring.size()];
        g.add(sampler.rangeAlong(a[0], a[1], b[0], b[1]));
        box.add(a);
      }
  sampler.forEachVertexIn(box.emin, box.nmin, box.emax, box.nmax, [&](double e, double n, double u) {
    if (containsAny(item.polygons, e, n)) g.add(u);
  });
  if (g.empty) {
    warn_.add("outside the terrain (skipped)", item.label + " is outside the terrain: skipped", "acquire the elevation over the buildings' bbox");
    return;
  }
  std::size_t off = 0;  // vertices over no terrain: the block stands partly over the void
  for (const auto& p : item.polygons)
    for (const auto& ring : p.rings)
      for (const auto& v : ring) off += std::isnan(sampler.heightAt(v[0], v[1])) ? 1 : 0;
  if (off > 0) {
    if (++pastTerrain_ <= 3) pastLabels_.push_back(item.label);
    pastVertices_ += off;
  }
  const HeightChoice h = chooseHeight(item, box, g);
  const auto row = static_cast<std::uint32_t>(table_->rows.size());
  const double base = g.min - kFoundation, roof = g.max + *h.height;
  extrude(item.polygons, base, roof, row);
  addFeatureRow(*table_, footprints_, *item.feature, {*h.height, h.source, g.max + zUp_, roof + zUp_});
}

std::shared_ptr<Model> BuildingsRun::finish() {
  warn_.flush();
  if (pastTerrain_ > 0)
    diags_.warning(pointer_, id_,
                   "Buildings.PastTheTerrain: " + std::to_string(pastTerrain_) + " of " + std::to_string(footprints_.features.size()) +
                       " footprints reach past the terrain (" + std::to_string(pastVertices_) +
                       " of their vertices over no terrain): extruded from the ground under their part over it (" + join(pastLabels_, ", ") +
                       (pastTerrain_ > pastLabels_.size() ? ", ..." : "") + ")",
                   "acquire the elevation over the buildings' bbox, with a margin");
  auto model = std::make_shared<Model>(terrain_);
  if (table_->rows.empty()) {
    diags_.warning(pointer_, id_, "no building could be made from the " + std::to_string(footprints_.features.size()) + " features",
                   "check that the features are building footprints over the terrain");
    return model;
  }
  mesh_.table = std::move(table_);
  model->meshes.push_back(std::move(mesh_));
  return model;
}

}  // namespace

std::shared_ptr<Model> addBuildings(const Model& terrain, const FeatureSet& footprints, const BuildingOptions& options,
                                    const PointCloud* cloud, const ElevationRaster* surface, Diagnostics& diags,
                                    const std::string& pointer, const std::string& id, std::size_t* repaired) {
  BuildingsRun run(terrain, footprints, options, cloud, surface, diags, pointer, id);
  const std::vector<const Mesh*> ground = run.checkInputs();
  run.findHeightFields();
  run.footprintTransform();
  run.indexRoofPoints();
  run.surfaceTransforms();

  // Pass 1: footprints to local metres, cleaned; their extent limits the terrain index.
  Bbox all;
  const std::vector<Prepared> prepared = run.prepareFootprints(all);
  std::optional<std::array<double, 4>> area;
  if (!prepared.empty()) area = std::array<double, 4>{all.emin - 1.0, all.nmin - 1.0, all.emax + 1.0, all.nmax + 1.0};
  const TerrainSampler sampler(ground, area);

  // Pass 2: ground, height, geometry.
  for (const Prepared& item : prepared) run.addBuilding(sampler, item);
  if (repaired) *repaired = run.repaired();
  return run.finish();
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
    std::size_t repaired = 0;
    auto model = addBuildings(*terrain, **features, buildingOptionsFromArgs(ctx.args), cloud ? cloud->get() : nullptr,
                              surface ? surface->get() : nullptr, ctx.diags, ctx.node.pointer, ctx.node.id, &repaired);
    ctx.eval.noteRepaired(ctx.args.string("features"), ctx.node.id, repaired);  // a quality measure of the footprints
    return recordStep(std::move(model), ctx, ModelStep::Kind::Buildings);
  };
  return def;
}

}  // namespace tg
