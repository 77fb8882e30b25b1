// Vector acquisitions through OGR: all layers (or the one named in "layer"), attribute filter
// ("where", OGR SQL), spatial filter by bbox (features intersecting it, OGR's own test in the
// layer's CRS), geometries converted to tg::Geometry (multi-parts flattened, holes and Z kept,
// curves linearised) and reprojected with tg::Transformer; with "clip", geometries cut to the
// bbox (GEOS through OGR's Intersection, in the layer's CRS, against the bbox's outline
// densified and transformed there).
#include <ogrsf_frmts.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "core/strings.hpp"
#include "io/readers.hpp"

namespace tg::io {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Converter {
  bool swap = false;  // data is (northing, easting): swap into GIS order

  Point3 pt(double a, double b, double z) const { return swap ? Point3{b, a, z} : Point3{a, b, z}; }

  std::vector<Point3> line(const OGRSimpleCurve& c, bool is3d) const {
    std::vector<Point3> out;
    out.reserve(static_cast<std::size_t>(c.getNumPoints()));
    for (int i = 0; i < c.getNumPoints(); ++i) out.push_back(pt(c.getX(i), c.getY(i), is3d ? c.getZ(i) : kNaN));
    return out;
  }

  Ring ring(const OGRLinearRing& r, bool is3d) const {
    Ring out = line(r, is3d);
    if (out.size() >= 2 && out.front().x == out.back().x && out.front().y == out.back().y) out.pop_back();
    return out;
  }

  void polygon(const OGRPolygon& p, bool is3d, Geometry& g) const {
    Polygon poly;
    if (const OGRLinearRing* ext = p.getExteriorRing()) {
      Ring r = ring(*ext, is3d);
      if (r.size() < 3) return;
      poly.rings.push_back(std::move(r));
    }
    for (int i = 0; i < p.getNumInteriorRings(); ++i) {
      Ring r = ring(*p.getInteriorRing(i), is3d);
      if (r.size() >= 3) poly.rings.push_back(std::move(r));
    }
    if (!poly.rings.empty()) g.polygons.push_back(std::move(poly));
  }

  void add(const OGRGeometry* geom, Geometry& g) const {
    if (!geom || geom->IsEmpty()) return;
    const bool is3d = geom->Is3D();
    switch (wkbFlatten(geom->getGeometryType())) {
      case wkbPoint: {
        const OGRPoint* p = geom->toPoint();
        g.points.push_back(pt(p->getX(), p->getY(), is3d ? p->getZ() : kNaN));
        return;
      }
      case wkbLineString: g.lines.push_back(line(*geom->toLineString(), is3d)); return;
      case wkbPolygon:
      case wkbTriangle: polygon(*geom->toPolygon(), is3d, g); return;
      case wkbMultiPoint:
      case wkbMultiLineString:
      case wkbMultiPolygon:
      case wkbGeometryCollection:
        for (const OGRGeometry* sub : *geom->toGeometryCollection()) add(sub, g);
        return;
      case wkbPolyhedralSurface:
      case wkbTIN:
        for (const OGRPolygon* sub : *geom->toPolyhedralSurface()) add(sub, g);
        return;
      default:
        if (geom->hasCurveGeometry()) {
          std::unique_ptr<OGRGeometry> lin(geom->getLinearGeometry());
          if (lin && !lin->hasCurveGeometry()) add(lin.get(), g);
        }
        return;
    }
  }
};

template <typename F>
void forEachPoint(Geometry& g, F&& f) {
  for (auto& p : g.points) f(p);
  for (auto& l : g.lines)
    for (auto& p : l) f(p);
  for (auto& poly : g.polygons)
    for (auto& r : poly.rings)
      for (auto& p : r) f(p);
}

Field::Type mapType(OGRFieldType t) {
  switch (t) {
    case OFTInteger:
    case OFTInteger64: return Field::Type::Integer;
    case OFTReal: return Field::Type::Real;
    default: return Field::Type::String;
  }
}

struct LayerState {
  OGRLayer* layer = nullptr;
  std::string name;
  std::unique_ptr<Transformer> toTarget;  // null: no transformation
  Converter conv;
  std::vector<int> fieldMap;  // layer field index -> output field index
  bool skip = false;          // the "where" filter does not apply to this layer
  std::unique_ptr<OGRGeometry> clip;  // "clip": the bbox in the layer's CRS and axis order
};

// Why "where" fits no layer (the last layer that refused it), reported when it fits none.
struct WhereFailure {
  std::string message, hint;
};

// The layers to read: the one named in "layer" (else an error suggesting a name), or all.
std::vector<OGRLayer*> selectLayers(GDALDataset& ds, const ReadRequest& req) {
  std::vector<OGRLayer*> layers;
  if (req.args.has("layer")) {
    const std::string name = req.args.string("layer");
    OGRLayer* l = ds.GetLayerByName(name.c_str());
    if (!l) {
      std::vector<std::string> names;
      for (int i = 0; i < ds.GetLayerCount(); ++i) names.emplace_back(ds.GetLayer(i)->GetName());
      fail(req, "has no layer '" + name + "'", didYouMean(name, names));
    }
    layers.push_back(l);
  } else {
    for (int i = 0; i < ds.GetLayerCount(); ++i) layers.push_back(ds.GetLayer(i));
  }
  return layers;
}

// The output fields: the union over the layers (Integer + Real -> Real, other clashes -> String).
// One state per layer, with its field map.
std::vector<LayerState> unionFields(const std::vector<OGRLayer*>& layers, FeatureSet& out) {
  std::vector<LayerState> states;
  for (OGRLayer* l : layers) {
    LayerState st;
    st.layer = l;
    st.name = l->GetName();
    OGRFeatureDefn* defn = l->GetLayerDefn();
    for (int i = 0; i < defn->GetFieldCount(); ++i) {
      const OGRFieldDefn* fd = defn->GetFieldDefn(i);
      const Field::Type t = mapType(fd->GetType());
      int idx = out.fieldIndex(fd->GetNameRef());
      if (idx < 0) {
        out.fields.push_back(Field{t, fd->GetNameRef()});
        idx = static_cast<int>(out.fields.size()) - 1;
      } else if (out.fields[static_cast<std::size_t>(idx)].type != t) {
        Field& f = out.fields[static_cast<std::size_t>(idx)];
        const bool numeric = f.type != Field::Type::String && t != Field::Type::String;
        f.type = numeric ? Field::Type::Real : Field::Type::String;
      }
      st.fieldMap.push_back(idx);
    }
    states.push_back(std::move(st));
  }
  return states;
}

// The layer's CRS (the source's declared one, else the layer's own), its axis order, and the
// transformation into `target` when they differ.
Crs layerCrs(LayerState& st, const OpenedSource& src, const ReadRequest& req, const Crs& target) {
  const OGRSpatialReference* srs = st.layer->GetSpatialRef();
  Crs crs = src.crs;
  if (!src.crsOverridden && srs) {  // the layer's own CRS wins over a default "crs" (io/source_crs.hpp)
    Crs own;
    try {
      own = crsFromSrs(srs);
    } catch (const Error& e) {
      if (src.crs.empty()) fail(req, "layer '" + st.name + "' has a CRS PROJ cannot read: " + e.what(), "declare \"crs\" on the source");
    }
    if (!own.empty() && !(src.crsDeclared && own.equivalentTo(src.crs))) crs = own;
    if (!own.empty()) st.conv.swap = dataIsNorthFirst(*srs);
  }
  if (!target.empty() && crs.empty())
    fail(req, "layer '" + st.name + "' has no CRS, so it cannot be read in " + target.name(), "declare \"crs\" on the source");
  if (!target.empty() && !crs.equivalentTo(target)) st.toTarget = std::make_unique<Transformer>(crs, target);
  return crs;
}

// Sets "where" (OGR SQL) as the layer's attribute filter, or clears it. False when the layer
// refuses it (`failure` says why): an error when it is the only layer, else the layer is skipped.
bool applyWhere(LayerState& st, const ReadRequest& req, bool onlyLayer, GdalErrorCapture& cap, WhereFailure& failure) {
  OGRLayer* l = st.layer;
  cap.clear();
  if (!req.args.has("where")) {
    l->SetAttributeFilter(nullptr);
    return true;
  }
  const std::string where = req.args.string("where");
  if (l->SetAttributeFilter(where.c_str()) == OGRERR_NONE) return true;
  std::vector<std::string> names;
  for (int i = 0; i < l->GetLayerDefn()->GetFieldCount(); ++i) names.emplace_back(l->GetLayerDefn()->GetFieldDefn(i)->GetNameRef());
  failure.message = "\"where\": '" + where + "' is not a valid OGR SQL filter on layer '" + st.name + "': " + cap.message();
  failure.hint = "e.g. \"highway IS NOT NULL\" or \"type = 'house'\"; fields of '" + st.name + "' are: " + join(names, ", ");
  // Reading every layer: the filter applies to the layers that have its fields.
  if (onlyLayer) fail(req, failure.message, failure.hint);
  st.skip = true;
  return false;
}

// The layer's extent in the output CRS, when the driver knows it cheaply (not OSM) and a bbox
// asks for it; invalid otherwise.
Extent layerExtent(const LayerState& st, GDALDataset& ds, const ReadRequest& req) {
  Extent e;
  if (!req.bbox || !ds.GetDriver() || EQUAL(ds.GetDriver()->GetDescription(), "OSM")) return e;
  OGREnvelope env;
  if (st.layer->GetExtent(&env, TRUE) != OGRERR_NONE) return e;
  e = st.conv.swap ? Extent{env.MinY, env.MinX, env.MaxY, env.MaxX} : Extent{env.MinX, env.MinY, env.MaxX, env.MaxY};
  if (st.toTarget) e = st.toTarget->transformExtent(e);
  return e;
}

// The bbox's outline (32 points per side) in the layer's CRS and axis order, as an OGR polygon.
std::unique_ptr<OGRGeometry> clipPolygon(const LayerState& st, const ReadRequest& req, const Crs& target, const Crs& crs) {
  const Extent& b = *req.bbox;
  constexpr int kPerSide = 32;
  std::vector<double> xs, ys;
  for (int side = 0; side < 4; ++side)
    for (int i = 0; i < kPerSide; ++i) {
      const double t = static_cast<double>(i) / kPerSide;
      const double x = side == 0 ? b.xmin + t * (b.xmax - b.xmin) : side == 1 ? b.xmax : side == 2 ? b.xmax - t * (b.xmax - b.xmin) : b.xmin;
      const double y = side == 0 ? b.ymin : side == 1 ? b.ymin + t * (b.ymax - b.ymin) : side == 2 ? b.ymax : b.ymax - t * (b.ymax - b.ymin);
      xs.push_back(x);
      ys.push_back(y);
    }
  if (st.toTarget && !Transformer(target, crs).transform(xs.data(), ys.data(), nullptr, xs.size()))
    fail(req, "\"clip\": bbox " + b.str() + " cannot be transformed to the CRS of layer '" + st.name + "'");
  auto ring = std::make_unique<OGRLinearRing>();
  for (std::size_t i = 0; i <= xs.size(); ++i) {
    const std::size_t k = i % xs.size();
    if (st.conv.swap) ring->addPoint(ys[k], xs[k]);
    else ring->addPoint(xs[k], ys[k]);
  }
  auto poly = std::make_unique<OGRPolygon>();
  poly->addRingDirectly(ring.release());
  return poly;
}

// The bbox as the layer's spatial filter, in the layer's CRS and axis order (none without a bbox).
void applySpatialFilter(LayerState& st, const ReadRequest& req, const Crs& target, const Crs& crs) {
  OGRLayer* l = st.layer;
  if (!req.bbox) {
    l->SetSpatialFilter(nullptr);
    return;
  }
  Extent f = *req.bbox;
  if (st.toTarget) f = Transformer(target, crs).transformExtent(*req.bbox);
  if (!f.valid()) fail(req, "bbox " + req.bbox->str() + " cannot be transformed to the CRS of layer '" + st.name + "'");
  if (st.conv.swap) l->SetSpatialFilterRect(f.ymin, f.xmin, f.ymax, f.xmax);
  else l->SetSpatialFilterRect(f.xmin, f.ymin, f.xmax, f.ymax);
  if (req.args.has("clip") && req.args.boolean("clip")) st.clip = clipPolygon(st, req, target, crs);
}

// Sets up every layer for reading (CRS, filters, reading reset), layer after layer. Returns the
// layers' extent in the output CRS (invalid when unknown); "where" fitting no layer is an error.
Extent prepareLayers(std::vector<LayerState>& states, const OpenedSource& src, const ReadRequest& req, const Crs& target,
                     GdalErrorCapture& cap) {
  WhereFailure whereFailure;
  Extent layersExtent;
  for (LayerState& st : states) {
    const Crs crs = layerCrs(st, src, req, target);
    if (!applyWhere(st, req, states.size() == 1, cap, whereFailure)) continue;
    layersExtent.expand(layerExtent(st, *src.ds, req));
    applySpatialFilter(st, req, target, crs);
    st.layer->ResetReading();
  }
  if (std::all_of(states.begin(), states.end(), [](const LayerState& st) { return st.skip; }))
    fail(req, whereFailure.message, whereFailure.hint);
  return layersExtent;
}

// A bbox outside the features' known extent is an error naming both.
void requireOverlap(const ReadRequest& req, const Crs& target, const Extent& layersExtent) {
  if (req.bbox && layersExtent.valid() && !layersExtent.intersects(*req.bbox))
    fail(req, "bbox " + req.bbox->str() + " (" + (target.empty() ? std::string("unknown CRS") : target.epsgCode().value_or(target.name())) +
                  ") does not intersect the features' extent " + layersExtent.str(),
         "give a bbox inside the features' extent, in the acquisition's CRS");
}

// Moves every point of `g` into the target CRS; false when one cannot be (outside the target
// CRS). `xs` and `ys` are scratch buffers.
bool reproject(const Transformer& t, Geometry& g, std::vector<double>& xs, std::vector<double>& ys) {
  xs.clear();
  ys.clear();
  forEachPoint(g, [&](Point3& p) { xs.push_back(p.x); ys.push_back(p.y); });
  if (!t.transform(xs.data(), ys.data(), nullptr, xs.size())) return false;
  std::size_t i = 0;
  forEachPoint(g, [&](Point3& p) { p.x = xs[i]; p.y = ys[i]; ++i; });
  return true;
}

Geometry::Type geometryType(const Geometry& g) {
  return !g.polygons.empty() ? Geometry::Type::Polygon
         : !g.lines.empty()  ? Geometry::Type::Line
         : !g.points.empty() ? Geometry::Type::Point
                             : Geometry::Type::None;
}

// The feature's set fields as the output fields' types (null and unset fields stay monostate).
void copyAttributes(OGRFeature& f, const LayerState& st, const std::vector<Field>& fields, std::vector<AttributeValue>& out) {
  out.assign(fields.size(), std::monostate{});
  for (std::size_t i = 0; i < st.fieldMap.size(); ++i) {
    const int fi = static_cast<int>(i);
    if (!f.IsFieldSetAndNotNull(fi)) continue;
    const auto oi = static_cast<std::size_t>(st.fieldMap[i]);
    switch (fields[oi].type) {
      case Field::Type::Integer: out[oi] = static_cast<std::int64_t>(f.GetFieldAsInteger64(fi)); break;
      case Field::Type::Real: out[oi] = f.GetFieldAsDouble(fi); break;
      case Field::Type::String: out[oi] = std::string(f.GetFieldAsString(fi)); break;
    }
  }
}

// Whether every line or polygon geometry of `f` is valid in the OGC sense (OGR IsValid, through
// GEOS): rings that do not self-intersect, holes inside their shell, lines of 2 points or more.
// Points are always valid.
bool geometryValid(OGRFeature& f) {
  for (int gi = 0; gi < f.GetGeomFieldCount(); ++gi) {
    const OGRGeometry* g = f.GetGeomFieldRef(gi);
    if (!g || g->IsEmpty()) continue;
    const OGRwkbGeometryType t = wkbFlatten(g->getGeometryType());
    if (t == wkbPoint || t == wkbMultiPoint) continue;
    if (!g->IsValid()) return false;
  }
  return true;
}

// Converts OGR features into the output set: geometry (reprojected), attributes, "_layer".
class FeatureSink {
 public:
  FeatureSink(FeatureSet& out, const ReadRequest& req, int layerField) : out_(out), req_(req), layerField_(layerField) {}

  void take(const LayerState& st, OGRFeature& f) {
    Feature feat;
    feat.fid = f.GetFID() == OGRNullFID ? static_cast<std::int64_t>(out_.features.size()) : f.GetFID();
    bool any = false;
    for (int gi = 0; gi < f.GetGeomFieldCount(); ++gi) {
      const OGRGeometry* g = f.GetGeomFieldRef(gi);
      any = any || (g && !g->IsEmpty());
      addGeometry(st, g, feat);
    }
    if (feat.geometry.empty() && any && st.clip) {  // wholly outside the bbox once cut
      return;
    }
    if (feat.geometry.empty()) {  // no (or an empty, or an unparsable CSV) geometry: dropped, counted
      if (noGeometry_++ < 5) noGeometryFids_.push_back(feat.fid);
      return;
    }
    if (st.toTarget && !reproject(*st.toTarget, feat.geometry, xs_, ys_)) {  // outside the target CRS
      ++untransformable_;
      return;
    }
    Extent env;
    forEachPoint(feat.geometry, [&](Point3& p) { env.expand(p.x, p.y); });
    // OGR filtered in the layer's CRS with the bbox's transformed envelope: keep only what still
    // touches the bbox in the target CRS.
    if (req_.bbox && st.toTarget && !env.intersects(*req_.bbox)) return;
    feat.geometry.type = geometryType(feat.geometry);
    if (out_.validityChecked) feat.invalidAsRead = !geometryValid(f);
    copyAttributes(f, st, out_.fields, feat.attributes);
    if (layerField_ >= 0) feat.attributes[static_cast<std::size_t>(layerField_)] = st.name;
    out_.extent.expand(env);
    out_.features.push_back(std::move(feat));
  }

  // The geometry (cut to the bbox with "clip"): a geometry GEOS cannot cut (invalid) is kept
  // whole and counted; one wholly outside leaves nothing.
  void addGeometry(const LayerState& st, const OGRGeometry* g, Feature& feat) {
    if (!st.clip || !g || g->IsEmpty()) {
      st.conv.add(g, feat.geometry);
      return;
    }
    if (st.clip->Contains(g)) {
      st.conv.add(g, feat.geometry);
      return;
    }
    CPLPushErrorHandler(CPLQuietErrorHandler);
    std::unique_ptr<OGRGeometry> cut(g->Intersection(st.clip.get()));
    CPLPopErrorHandler();
    if (!cut) {
      if (unclipped_++ < 5) unclippedFids_.push_back(feat.fid);
      st.conv.add(g, feat.geometry);
      return;
    }
    ++clipped_;
    // Keep only parts of the geometry's own dimension (a line touching the bbox's edge would
    // leave a point; a polygon sharing an edge with it, a line).
    Geometry part;
    st.conv.add(cut.get(), part);
    const int dim = g->getDimension();
    if (dim >= 1) part.points.clear();
    if (dim >= 2) part.lines.clear();
    for (auto& p : part.points) feat.geometry.points.push_back(p);
    for (auto& l : part.lines) feat.geometry.lines.push_back(std::move(l));
    for (auto& p : part.polygons) feat.geometry.polygons.push_back(std::move(p));
  }

  // The dropped features as warnings (Features.NoGeometry, Features.NotTransformable).
  void warnDropped() const {
    const std::size_t seen = out_.features.size() + noGeometry_ + untransformable_;
    if (noGeometry_ > 0) {
      std::string fids;
      for (std::int64_t f : noGeometryFids_) fids += (fids.empty() ? "" : ", ") + std::to_string(f);
      warn(req_, "Features.NoGeometry: " + std::to_string(noGeometry_) + " of " + std::to_string(seen) +
                     " features have no geometry (or one that cannot be read) and were dropped (feature ids " + fids +
                     (noGeometry_ > noGeometryFids_.size() ? ", ..." : "") + ")",
           "check the file: a CSV needs a WKT column or X/Y columns GDAL recognises on every row");
    }
    if (unclipped_ > 0) {
      std::string fids;
      for (std::int64_t f : unclippedFids_) fids += (fids.empty() ? "" : ", ") + std::to_string(f);
      warn(req_, "Features.NotClipped: " + std::to_string(unclipped_) + " of " + std::to_string(clipped_ + unclipped_) +
                     " features crossing the bbox could not be cut to it (invalid geometries) and are kept whole (feature ids " + fids +
                     (unclipped_ > unclippedFids_.size() ? ", ..." : "") + ")",
           "repair them first (ogr2ogr -makevalid), or read without \"clip\"");
    }
    if (untransformable_ > 0)
      warn(req_, "Features.NotTransformable: " + std::to_string(untransformable_) + " of " + std::to_string(seen) +
                     " features cannot be transformed to " + req_.target.name() + " and were dropped",
           "check the source's CRS, or read it in a CRS that covers it");
  }

 private:
  FeatureSet& out_;
  const ReadRequest& req_;
  int layerField_;
  std::vector<double> xs_, ys_;
  std::size_t noGeometry_ = 0, untransformable_ = 0, clipped_ = 0, unclipped_ = 0;
  std::vector<std::int64_t> noGeometryFids_, unclippedFids_;  // the first 5
};

// Feeds the features of the layers not skipped to `sink`, in the order the driver gives them.
void readLayers(GDALDataset& ds, const std::vector<LayerState>& states, FeatureSink& sink) {
  if (ds.TestCapability(ODsCRandomLayerRead)) {
    // Drivers such as OSM produce the features of all layers in one pass over the file.
    ds.ResetReading();
    while (true) {
      OGRLayer* from = nullptr;
      OGRFeatureUniquePtr f(ds.GetNextFeature(&from, nullptr, nullptr, nullptr));
      if (!f) break;
      for (const LayerState& st : states)
        if (st.layer == from) {
          if (!st.skip) sink.take(st, *f);
          break;
        }
    }
    return;
  }
  for (const LayerState& st : states) {
    if (st.skip) continue;
    while (OGRFeatureUniquePtr f{st.layer->GetNextFeature()}) sink.take(st, *f);
  }
}

}  // namespace

FeatureSet readFeatures(OpenedSource& src, const ReadRequest& req) {
  GDALDataset& ds = *src.ds;
  const std::vector<OGRLayer*> layers = selectLayers(ds, req);
  FeatureSet out;
  out.crs = req.target;
  out.layer = layers.size() == 1 ? std::string(layers[0]->GetName()) : std::filesystem::path(src.path).stem().string();
  std::vector<LayerState> states = unionFields(layers, out);
  int layerField = -1;  // several layers: a string field names each feature's layer
  if (layers.size() > 1) {
    out.fields.push_back(Field{Field::Type::String, "_layer"});
    layerField = static_cast<int>(out.fields.size()) - 1;
  }

  GdalErrorCapture cap;
  const Extent layersExtent = prepareLayers(states, src, req, out.crs, cap);
  requireOverlap(req, out.crs, layersExtent);

  cap.clear();
  out.validityChecked = OGRGeometryFactory::haveGEOS();  // GDAL without GEOS: the structural checks of quality alone
  FeatureSink sink(out, req, layerField);
  readLayers(ds, states, sink);
  if (!cap.errors().empty() && out.features.empty())
    fail(req, "reading features failed: " + cap.errors(), "check the file is complete and valid");
  sink.warnDropped();
  return out;
}

}  // namespace tg::io
