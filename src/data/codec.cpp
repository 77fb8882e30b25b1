#include "data/codec.hpp"
#include "data/instances.hpp"

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <type_traits>

namespace tg {
namespace {

// ---- writing ---------------------------------------------------------------------------
struct Writer {
  std::string& out;
  template <class T> void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void u64(std::uint64_t v) { pod(v); }
  void str(const std::string& s) {
    u64(s.size());
    out.append(s);
  }
  template <class T> void vec(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    u64(v.size());
    if (!v.empty()) out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void crs(const Crs& c) { str(c.empty() ? std::string() : c.definition()); }
  void extent(const Extent& e) {
    pod(e.xmin), pod(e.ymin), pod(e.xmax), pod(e.ymax);
  }
  void grid(const GridGeometry& g) {
    pod(g.width), pod(g.height), pod(g.x0), pod(g.y0), pod(g.dx), pod(g.dy);
  }
  void point(const Point3& p) { pod(p.x), pod(p.y), pod(p.z); }
  void points(const std::vector<Point3>& ps) {
    u64(ps.size());
    for (const auto& p : ps) point(p);
  }
  void raster(const ElevationRaster& r) {
    grid(r.grid);
    crs(r.crs);
    pod(r.verticalUnit);
    vec(r.z);
  }
  void image(const Image& im) {
    grid(im.grid);
    pod(static_cast<std::uint8_t>(im.georeferenced));
    crs(im.crs);
    pod(im.channels);
    vec(im.pixels);
    str(im.encoding);
    pod(im.encodingQuality);
  }
  void fields(const std::vector<Field>& fs) {
    u64(fs.size());
    for (const auto& f : fs) {
      pod(static_cast<std::uint8_t>(f.type));
      str(f.name);
    }
  }
  void attribute(const AttributeValue& a) {
    pod(static_cast<std::uint8_t>(a.index()));
    if (const auto* i = std::get_if<std::int64_t>(&a)) pod(*i);
    else if (const auto* d = std::get_if<double>(&a)) pod(*d);
    else if (const auto* s = std::get_if<std::string>(&a)) str(*s);
  }
  void features(const FeatureSet& fs) {
    str(fs.layer);
    crs(fs.crs);
    fields(fs.fields);
    extent(fs.extent);
    u64(fs.features.size());
    for (const auto& f : fs.features) {
      pod(f.fid);
      pod(static_cast<std::uint8_t>(f.geometry.type));
      points(f.geometry.points);
      u64(f.geometry.lines.size());
      for (const auto& l : f.geometry.lines) points(l);
      u64(f.geometry.polygons.size());
      for (const auto& p : f.geometry.polygons) {
        u64(p.rings.size());
        for (const auto& r : p.rings) points(r);
      }
      u64(f.attributes.size());
      for (const auto& a : f.attributes) attribute(a);
      pod(static_cast<std::uint8_t>(f.invalidAsRead));
    }
    pod(static_cast<std::uint8_t>(fs.validityChecked));
  }
  void table(const PropertyTable* t) {
    pod(static_cast<std::uint8_t>(t != nullptr));
    if (!t) return;
    str(t->name);
    fields(t->fields);
    u64(t->rows.size());
    for (const auto& row : t->rows) {
      u64(row.size());
      for (const auto& a : row) attribute(a);
    }
  }
  void instances(const InstanceSet& set) {
    str(set.name);
    u64(set.prototypes.size());
    for (const InstancePrototype& p : set.prototypes) {
      str(p.name);
      for (const auto* parts : {&p.fine, &p.coarse}) {
        u64(parts->size());
        for (const InstancePart& part : *parts) mesh(part.mesh), pod(part.color);
      }
    }
    vec(set.instances);
    table(set.table.get());
  }
  void mesh(const Mesh& m) {
    str(m.name);
    pod(static_cast<std::uint8_t>(m.role));
    vec(m.positions), vec(m.normals), vec(m.uvs), vec(m.indices), vec(m.lines), vec(m.featureIds);
    pod(static_cast<std::uint8_t>(m.texture != nullptr));
    if (m.texture) image(*m.texture);
    table(m.table.get());
    pod(static_cast<std::uint8_t>(m.roadNetwork != nullptr));
    if (m.roadNetwork) {
      pod(m.roadNetwork->spacing);
      u64(m.roadNetwork->roads.size());
      for (const RoadCentreline& r : m.roadNetwork->roads) {
        pod(r.feature), str(r.name), str(r.roadClass), pod(r.halfWidth), pod(r.priority);
        vec(r.pts), vec(r.s), vec(r.z), vec(r.tilt);
      }
    }
  }
};

// ---- reading (bounds-checked) ------------------------------------------------------------
struct Reader {
  const char* p;
  const char* end;
  [[noreturn]] static void bad(const char* what) { throw std::runtime_error(std::string("malformed cache data: ") + what); }
  void need(std::size_t n) {
    if (static_cast<std::size_t>(end - p) < n) bad("truncated");
  }
  template <class T> T pod() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    T v;
    std::memcpy(&v, p, sizeof v);
    p += sizeof v;
    return v;
  }
  std::uint64_t u64() { return pod<std::uint64_t>(); }
  std::size_t count(std::size_t minBytesEach) {  // a count that cannot exceed the bytes left
    const std::uint64_t n = u64();
    if (minBytesEach > 0 && n > static_cast<std::uint64_t>(end - p) / minBytesEach) bad("count larger than the data");
    return static_cast<std::size_t>(n);
  }
  std::uint8_t u8(std::uint8_t maxValue) {
    const auto v = pod<std::uint8_t>();
    if (v > maxValue) bad("enum out of range");
    return v;
  }
  std::string str() {
    const std::size_t n = count(1);
    std::string s(p, n);
    p += n;
    return s;
  }
  template <class T> std::vector<T> vec() {
    const std::size_t n = count(sizeof(T));
    std::vector<T> v(n);
    if (n) std::memcpy(v.data(), p, n * sizeof(T));
    p += n * sizeof(T);
    return v;
  }
  Crs crs() {
    const std::string d = str();
    return d.empty() ? Crs() : Crs::fromUser(d);
  }
  Extent extent() {
    Extent e;
    e.xmin = pod<double>(), e.ymin = pod<double>(), e.xmax = pod<double>(), e.ymax = pod<double>();
    return e;
  }
  GridGeometry grid() {
    GridGeometry g;
    g.width = pod<int>(), g.height = pod<int>();
    g.x0 = pod<double>(), g.y0 = pod<double>(), g.dx = pod<double>(), g.dy = pod<double>();
    return g;
  }
  Point3 point() {
    Point3 q;
    q.x = pod<double>(), q.y = pod<double>(), q.z = pod<double>();
    return q;
  }
  std::vector<Point3> points() {
    std::vector<Point3> v(count(24));
    for (auto& q : v) q = point();
    return v;
  }
  std::shared_ptr<ElevationRaster> raster() {
    auto e = std::make_shared<ElevationRaster>();
    e->grid = grid();
    e->crs = crs();
    e->verticalUnit = pod<double>();
    e->z = vec<float>();
    if (e->z.size() != e->grid.cells()) bad("raster size");
    return e;
  }
  std::shared_ptr<Image> image() {
    auto im = std::make_shared<Image>();
    im->grid = grid();
    im->georeferenced = u8(1) != 0;
    im->crs = crs();
    im->channels = pod<int>();
    im->pixels = vec<std::uint8_t>();
    im->encoding = str();
    im->encodingQuality = pod<int>();
    return im;
  }
  std::vector<Field> fields() {
    std::vector<Field> fs(count(9));
    for (auto& f : fs) {
      f.type = static_cast<Field::Type>(u8(2));
      f.name = str();
    }
    return fs;
  }
  AttributeValue attribute() {
    switch (u8(3)) {
      case 1: return pod<std::int64_t>();
      case 2: return pod<double>();
      case 3: return str();
      default: return std::monostate{};
    }
  }
  std::shared_ptr<FeatureSet> features() {
    auto fs = std::make_shared<FeatureSet>();
    fs->layer = str();
    fs->crs = crs();
    fs->fields = fields();
    fs->extent = extent();
    fs->features.resize(count(8 + 1 + 8 * 4));
    for (auto& f : fs->features) {
      f.fid = pod<std::int64_t>();
      f.geometry.type = static_cast<Geometry::Type>(u8(3));
      f.geometry.points = points();
      f.geometry.lines.resize(count(8));
      for (auto& l : f.geometry.lines) l = points();
      f.geometry.polygons.resize(count(8));
      for (auto& poly : f.geometry.polygons) {
        poly.rings.resize(count(8));
        for (auto& r : poly.rings) r = points();
      }
      f.attributes.resize(count(1));
      for (auto& a : f.attributes) a = attribute();
      f.invalidAsRead = u8(1) != 0;
    }
    fs->validityChecked = u8(1) != 0;
    return fs;
  }
  std::shared_ptr<PropertyTable> table() {
    if (!u8(1)) return nullptr;
    auto t = std::make_shared<PropertyTable>();
    t->name = str();
    t->fields = fields();
    t->rows.resize(count(8));
    for (auto& row : t->rows) {
      row.resize(count(1));
      for (auto& a : row) a = attribute();
    }
    return t;
  }
  std::shared_ptr<InstanceSet> instances() {
    auto set = std::make_shared<InstanceSet>();
    set->name = str();
    set->prototypes.resize(count(8 * 3));
    for (InstancePrototype& proto : set->prototypes) {
      proto.name = str();
      for (auto* parts : {&proto.fine, &proto.coarse}) {
        parts->resize(count(16));
        for (InstancePart& part : *parts) part.mesh = mesh(), part.color = pod<std::array<float, 4>>();
      }
    }
    set->instances = vec<Instance>();
    for (const Instance& i : set->instances)
      if (i.prototype >= set->prototypes.size()) bad("instance prototype");
    set->table = table();
    return set;
  }
  Mesh mesh() {
    Mesh m;
    m.name = str();
    m.role = static_cast<MeshRole>(u8(static_cast<std::uint8_t>(MeshRole::Vegetation)));
    m.positions = vec<float>(), m.normals = vec<float>(), m.uvs = vec<float>();
    m.indices = vec<std::uint32_t>(), m.lines = vec<std::uint32_t>(), m.featureIds = vec<std::uint32_t>();
    if (u8(1)) m.texture = image();
    m.table = table();
    if (u8(1)) {
      auto net = std::make_shared<RoadNetworkData>();
      net->spacing = pod<double>();
      net->roads.resize(count(4 + 8 + 8 + 8 + 4 + 4 * 8));
      for (RoadCentreline& r : net->roads) {
        r.feature = pod<std::uint32_t>();
        r.name = str();
        r.roadClass = str();
        r.halfWidth = pod<double>();
        r.priority = pod<int>();
        r.pts = vec<std::array<double, 2>>();
        r.s = vec<double>(), r.z = vec<double>(), r.tilt = vec<double>();
        if (r.s.size() != r.pts.size() || r.z.size() != r.pts.size() || r.tilt.size() != r.pts.size()) bad("road profile sizes");
      }
      m.roadNetwork = std::move(net);
    }
    return m;
  }
};

}  // namespace

void encodeValue(const DataValue& value, std::string& out) {
  Writer w{out};
  w.pod(static_cast<std::uint8_t>(value.index()));
  if (const auto* r = std::get_if<std::shared_ptr<const ElevationRaster>>(&value)) {
    w.raster(**r);
  } else if (const auto* im = std::get_if<std::shared_ptr<const Image>>(&value)) {
    w.image(**im);
  } else if (const auto* fs = std::get_if<std::shared_ptr<const FeatureSet>>(&value)) {
    w.features(**fs);
  } else if (const auto* pc = std::get_if<std::shared_ptr<const PointCloud>>(&value)) {
    const PointCloud& c = **pc;
    w.crs(c.crs);
    w.vec(c.x), w.vec(c.y), w.vec(c.z), w.vec(c.classification), w.vec(c.intensity), w.vec(c.r), w.vec(c.g), w.vec(c.b);
    w.extent(c.extent);
    w.pod(c.verticalUnit);
  } else if (const auto* mo = std::get_if<std::shared_ptr<const Model>>(&value)) {
    const Model& m = **mo;
    w.crs(m.frame.crs);
    w.pod(m.frame.origin), w.pod(m.frame.unit), w.pod(m.frame.vunit);
    w.extent(m.frame.extent);
    w.u64(m.meshes.size());
    for (const auto& mesh : m.meshes) w.mesh(mesh);
    w.str(m.terrain.mode);
    w.pod(m.terrain.maxError);
    w.pod(static_cast<std::uint8_t>(m.terrain.raster != nullptr));
    if (m.terrain.raster) w.raster(*m.terrain.raster);
    w.vec(m.terrain.keepBelow);
    w.str(m.terrain.source);
    w.str(m.terrain.settings.mode);
    w.pod(m.terrain.settings.maxError);
    w.u64(m.terrain.settings.maxTriangles);
    w.str(m.terrain.settings.name);
    w.u64(m.steps.size());
    for (const auto& st : m.steps) {
      w.pod(static_cast<std::uint8_t>(st.kind));
      w.str(st.id);
      w.str(st.operation);
    }
    w.u64(m.instances.size());
    for (const auto& set : m.instances) w.instances(*set);
  } else {
    throw std::invalid_argument("encodeValue: no data");
  }
}

DataValue decodeValue(const char* data, std::size_t size) {
  Reader r{data, data + size};
  DataValue v;
  switch (r.u8(5)) {
    case 1: v = std::shared_ptr<const ElevationRaster>(r.raster()); break;
    case 2: v = std::shared_ptr<const Image>(r.image()); break;
    case 3: v = std::shared_ptr<const FeatureSet>(r.features()); break;
    case 4: {
      auto c = std::make_shared<PointCloud>();
      c->crs = r.crs();
      c->x = r.vec<double>(), c->y = r.vec<double>(), c->z = r.vec<double>();
      c->classification = r.vec<std::uint8_t>(), c->intensity = r.vec<std::uint16_t>();
      c->r = r.vec<std::uint16_t>(), c->g = r.vec<std::uint16_t>(), c->b = r.vec<std::uint16_t>();
      c->extent = r.extent();
      c->verticalUnit = r.pod<double>();
      v = std::shared_ptr<const PointCloud>(std::move(c));
      break;
    }
    case 5: {
      auto m = std::make_shared<Model>();
      m->frame.crs = r.crs();
      m->frame.origin = r.pod<std::array<double, 3>>();
      m->frame.unit = r.pod<double>(), m->frame.vunit = r.pod<double>();
      m->frame.extent = r.extent();
      m->meshes.resize(r.count(8));
      for (auto& mesh : m->meshes) mesh = r.mesh();
      m->terrain.mode = r.str();
      m->terrain.maxError = r.pod<double>();
      if (r.u8(1) != 0) m->terrain.raster = r.raster();
      m->terrain.keepBelow = r.vec<std::uint8_t>();
      if (!m->terrain.keepBelow.empty() && (!m->terrain.raster || m->terrain.keepBelow.size() != m->terrain.raster->grid.cells()))
        Reader::bad("terrain mask size");
      m->terrain.source = r.str();
      m->terrain.settings.mode = r.str();
      m->terrain.settings.maxError = r.pod<double>();
      m->terrain.settings.maxTriangles = static_cast<std::size_t>(r.u64());
      m->terrain.settings.name = r.str();
      m->steps.resize(r.count(17));
      for (auto& st : m->steps) {
        st.kind = static_cast<ModelStep::Kind>(r.u8(static_cast<std::uint8_t>(ModelStep::Kind::Water)));
        st.id = r.str();
        st.operation = r.str();
      }
      m->instances.resize(r.count(8));
      for (auto& set : m->instances) set = r.instances();
      v = std::shared_ptr<const Model>(std::move(m));
      break;
    }
    default: Reader::bad("no data kind");
  }
  if (r.p != r.end) Reader::bad("trailing bytes");
  return v;
}

}  // namespace tg
