// OpenFlight through OpenSceneGraph, and OSG's read-back (osg/osg_scene.hpp).
//
// OSG's OpenFlight writer (plugin osgdb_openflight, FltExportVisitor) writes every georeference
// field of the header record as zero; the fields are patched afterwards at their offsets in the
// OpenFlight 16.1 header (big-endian).
#include "osg/osg_scene.hpp"

#include <osg/ComputeBoundsVisitor>
#include <osg/Geode>
#include <osg/Geometry>
#include <osg/Group>
#include <osg/Image>
#include <osg/LOD>
#include <osg/Material>
#include <osg/NodeVisitor>
#include <osg/ProxyNode>
#include <osg/Texture2D>
#include <osg/TriangleFunctor>
#include <osgDB/ReadFile>
#include <osgDB/Registry>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "core/diagnostics.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

// The OpenFlight 16.1 header record: opcode 1, 324 bytes; offsets of the georeference fields.
constexpr std::size_t kFltHeaderLength = 324;
constexpr std::size_t kProjection = 92, kSwX = 132, kSwY = 140, kDeltaX = 148, kDeltaY = 156, kSwLat = 188, kSwLon = 196,
                      kNeLat = 204, kNeLon = 212, kOriginLat = 220, kOriginLon = 228, kEllipsoid = 268, kUtmZone = 276,
                      kDeltaZ = 284, kMajor = 308, kMinor = 316;

template <class T> void putBig(std::vector<char>& h, std::size_t at, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) h[at + i] = static_cast<char>(b[sizeof(T) - 1 - i]);  // little-endian host
}
template <class T> T getBig(const std::vector<char>& h, std::size_t at) {
  unsigned char b[sizeof(T)];
  for (std::size_t i = 0; i < sizeof(T); ++i) b[sizeof(T) - 1 - i] = static_cast<unsigned char>(h[at + i]);
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}
static_assert(std::endian::native == std::endian::little, "the OpenFlight header patch assumes a little-endian host");

std::vector<char> readHeader(std::fstream& f, const fs::path& path) {
  std::vector<char> h(kFltHeaderLength);
  f.read(h.data(), static_cast<std::streamsize>(h.size()));
  if (!f || getBig<std::int16_t>(h, 0) != 1 || getBig<std::uint16_t>(h, 2) != kFltHeaderLength)
    throw Error("'" + path.string() + "' does not start with an OpenFlight 16.1 header record");
  return h;
}

// OSG's writer names each texture in the palette by the image's file name; with its option
// stripTextureFilePath it also writes the `.attr` file under that stripped name, that is in the
// process's working folder. So the images keep their full scratch paths (the .attr files go
// beside them) and the palette's names are cut to the file name here: texture palette records
// (opcode 64, 216 bytes, the name in 200 bytes from byte 4) come before the first push (10).
// The names are cut to 200 bytes in the record: a name that was cut is matched to the texture
// file (of `textures`, full paths) it starts.
void patchTexturePalette(const fs::path& path, const std::vector<std::string>& textures) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  std::vector<char> rec(4);
  std::streamoff at = 0;
  while (f.seekg(at), f.read(rec.data(), 4)) {
    const auto opcode = getBig<std::int16_t>(rec, 0);
    const auto length = getBig<std::uint16_t>(rec, 2);
    if (opcode == 10 || length < 4) break;
    if (opcode == 64 && length >= 204) {
      std::vector<char> name(200);
      f.read(name.data(), 200);
      const std::string full(name.data(), strnlen(name.data(), 200));
      std::string file = fs::path(full).filename().string();
      for (const std::string& t : textures)
        if (t.size() > full.size() && t.compare(0, full.size(), full) == 0) file = fs::path(t).filename().string();
      std::fill(name.begin(), name.end(), '\0');
      std::copy_n(file.begin(), std::min<std::size_t>(file.size(), 199), name.begin());
      f.seekp(at + 4);
      f.write(name.data(), 200);
    }
    at += length;
  }
  f.clear();
  f.flush();
  if (!f) throw Error("cannot write the OpenFlight texture palette of '" + path.string() + "'");
}

void patchFltHeader(const fs::path& path, const FltGeoreference& g) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  std::vector<char> h = readHeader(f, path);
  putBig<std::int32_t>(h, kProjection, g.projection);
  putBig(h, kSwX, g.swX);
  putBig(h, kSwY, g.swY);
  putBig(h, kDeltaX, g.deltaX);
  putBig(h, kDeltaY, g.deltaY);
  putBig(h, kSwLat, g.swLatitude);
  putBig(h, kSwLon, g.swLongitude);
  putBig(h, kNeLat, g.neLatitude);
  putBig(h, kNeLon, g.neLongitude);
  putBig(h, kOriginLat, g.originLatitude);
  putBig(h, kOriginLon, g.originLongitude);
  putBig<std::int32_t>(h, kEllipsoid, g.ellipsoid);
  putBig<std::int16_t>(h, kUtmZone, static_cast<std::int16_t>(g.utmZone));
  putBig(h, kDeltaZ, g.deltaZ);
  putBig(h, kMajor, g.majorAxis);
  putBig(h, kMinor, g.minorAxis);
  f.seekp(0);
  f.write(h.data(), static_cast<std::streamsize>(h.size()));
  f.flush();
  if (!f) throw Error("cannot write the OpenFlight header of '" + path.string() + "'");
}

osg::ref_ptr<osg::Geometry> geometryOf(const Mesh& m, const osg::ref_ptr<osg::Texture2D>& texture) {
  osg::ref_ptr<osg::Geometry> g = new osg::Geometry;
  const std::size_t nv = m.vertexCount();
  osg::ref_ptr<osg::Vec3Array> v = new osg::Vec3Array(static_cast<unsigned>(nv));
  for (std::size_t i = 0; i < nv; ++i) (*v)[static_cast<unsigned>(i)].set(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
  g->setVertexArray(v.get());
  if (!m.normals.empty()) {
    osg::ref_ptr<osg::Vec3Array> n = new osg::Vec3Array(static_cast<unsigned>(nv));
    for (std::size_t i = 0; i < nv; ++i) (*n)[static_cast<unsigned>(i)].set(m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]);
    g->setNormalArray(n.get(), osg::Array::BIND_PER_VERTEX);
  }
  const Rgb c = texture ? Rgb{} : roleColour(m.role);
  osg::ref_ptr<osg::Vec4Array> colour = new osg::Vec4Array(1);
  (*colour)[0].set(c.r, c.g, c.b, 1.0f);
  g->setColorArray(colour.get(), osg::Array::BIND_OVERALL);
  if (texture) {
    osg::ref_ptr<osg::Vec2Array> t = new osg::Vec2Array(static_cast<unsigned>(nv));
    for (std::size_t i = 0; i < nv; ++i) (*t)[static_cast<unsigned>(i)].set(m.uvs[2 * i], 1.0f - m.uvs[2 * i + 1]);
    g->setTexCoordArray(0, t.get(), osg::Array::BIND_PER_VERTEX);
  }
  if (!m.indices.empty()) g->addPrimitiveSet(new osg::DrawElementsUInt(GL_TRIANGLES, m.indices.begin(), m.indices.end()));
  if (!m.lines.empty()) g->addPrimitiveSet(new osg::DrawElementsUInt(GL_LINES, m.lines.begin(), m.lines.end()));
  osg::StateSet* ss = g->getOrCreateStateSet();
  osg::ref_ptr<osg::Material> mat = new osg::Material;
  mat->setDiffuse(osg::Material::FRONT_AND_BACK, osg::Vec4(c.r, c.g, c.b, 1.0f));
  mat->setAmbient(osg::Material::FRONT_AND_BACK, osg::Vec4(c.r, c.g, c.b, 1.0f));
  mat->setSpecular(osg::Material::FRONT_AND_BACK, osg::Vec4(0, 0, 0, 1));
  ss->setAttribute(mat.get());
  if (texture) ss->setTextureAttributeAndModes(0, texture.get(), osg::StateAttribute::ON);
  return g;
}

// An image OSG only needs the name and size of (the writers reference the file; its pixels are
// in the file already).
osg::ref_ptr<osg::Texture2D> textureFor(const TextureFile& f) {
  osg::ref_ptr<osg::Image> img = new osg::Image;
  img->setImage(f.width, f.height, 1, GL_RGB, GL_RGB, GL_UNSIGNED_BYTE, nullptr, osg::Image::NO_DELETE);
  img->setFileName(f.path.string());
  osg::ref_ptr<osg::Texture2D> t = new osg::Texture2D(img.get());
  t->setWrap(osg::Texture::WRAP_S, osg::Texture::CLAMP_TO_EDGE);
  t->setWrap(osg::Texture::WRAP_T, osg::Texture::CLAMP_TO_EDGE);
  t->setFilter(osg::Texture::MIN_FILTER, osg::Texture::LINEAR_MIPMAP_LINEAR);
  t->setFilter(osg::Texture::MAG_FILTER, osg::Texture::LINEAR);
  return t;
}

osg::ref_ptr<osg::Group> sceneOf(const Model& model, const std::string& rootName, const std::vector<int>& textureOf,
                                 const std::vector<TextureFile>& files) {
  osg::ref_ptr<osg::Group> root = new osg::Group;
  root->setName(rootName);
  std::vector<osg::ref_ptr<osg::Texture2D>> textures;
  for (const auto& f : files) textures.push_back(textureFor(f));
  std::vector<std::pair<std::string, osg::ref_ptr<osg::Group>>> groups;
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const Mesh& m = model.meshes[i];
    const std::string gname = groupName(m.role);
    auto it = std::find_if(groups.begin(), groups.end(), [&](const auto& p) { return p.first == gname; });
    if (it == groups.end()) {
      osg::ref_ptr<osg::Group> g = new osg::Group;
      g->setName(gname);
      root->addChild(g.get());
      groups.emplace_back(gname, g);
      it = groups.end() - 1;
    }
    osg::ref_ptr<osg::Geode> geode = new osg::Geode;
    geode->setName(safeName(m.name.empty() ? gname + "_" + std::to_string(i) : m.name));
    geode->addDrawable(geometryOf(m, textureOf[i] >= 0 ? textures[static_cast<std::size_t>(textureOf[i])] : nullptr).get());
    it->second->addChild(geode.get());
  }
  return root;
}

// Removes the scratch folder (and whatever is left in it) unless released.
struct ScratchFolder {
  fs::path dir;
  ~ScratchFolder() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

}  // namespace

namespace {

osgDB::ReaderWriter& fltPlugin(const std::string& what) {
  osgDB::ReaderWriter* rw = osgDB::Registry::instance()->getReaderWriterForExtension("flt");
  if (!rw)
    throw Error("cannot write " + what + ": OpenSceneGraph has no 'flt' plugin",
                "install the Debian packages libopenscenegraph-dev and openscenegraph (osgPlugins-3.6.5/osgdb_openflight.so)");
  return *rw;
}

// Writes `root` as scratch/<file name of path> with OSG's writer, patches it, then moves every
// file made in the scratch folder next to `path`, each committed to its name: the paths, `path`
// first.
std::vector<fs::path> writeAndCommit(const osg::Node& root, const fs::path& path, const ScratchFolder& scratch,
                                     const std::optional<FltGeoreference>& georef, Publish publish, const std::string& what,
                                     const std::vector<std::string>& textures = {}) {
  const fs::path file = fs::absolute(scratch.dir / path.filename());
  // tempDir first: a quoted value last leaves an empty token the plugin warns about. No
  // stripTextureFilePath (see patchTexturePalette).
  const std::string opts = "tempDir=\"" + fs::absolute(scratch.dir).string() + "\" version=16.1 units=METERS";
  osg::ref_ptr<osgDB::Options> o = new osgDB::Options(opts);
  const osgDB::ReaderWriter::WriteResult r = fltPlugin(what).writeNode(root, file.string(), o.get());
  if (!r.success()) throw Error("cannot write " + what + ": OpenSceneGraph: " + (r.message().empty() ? "write failed" : r.message()));
  patchTexturePalette(file, textures);
  if (georef) patchFltHeader(file, *georef);
  std::vector<fs::path> made = {file};
  for (const auto& e : fs::directory_iterator(scratch.dir))
    if (e.is_regular_file() && e.path().filename() != file.filename() && e.path().filename() != "ofw_temp_records") made.push_back(e.path());
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::vector<fs::path> out;
  for (const auto& m : made) {
    const fs::path target = folder / m.filename();
    const fs::path temp = tempPathFor(target);
    fs::rename(m, temp);
    commitTempFile(temp, target, publish);
    out.push_back(target);
  }
  return out;
}

// The folder of `path` made, and a scratch folder beside it.
ScratchFolder scratchFor(const fs::path& path) {
  requireRegularTarget(path);
  fs::create_directories(path.parent_path().empty() ? fs::path(".") : path.parent_path());
  const fs::path dir = tempPathFor(path);
  fs::create_directories(dir);
  return ScratchFolder{dir};  // a prvalue: never copied (a copy's destructor would remove the folder)
}

}  // namespace

OpenFlightReport writeOpenFlight(const Model& model, const fs::path& path, const OpenFlightOptions& options) {
  const std::string what = "OpenFlight '" + path.string() + "'";
  if (model.meshes.empty()) throw Error("cannot write " + what + ": the model has no mesh");
  for (std::size_t i = 0; i < model.meshes.size(); ++i) checkWritableMesh(model.meshes[i], i, what);
  fltPlugin(what);
  const ScratchFolder scratch = scratchFor(path);
  TextureFileOptions to = options.textures;
  to.publish = Publish::Now;
  std::vector<TextureFile> files;
  const std::vector<int> textureOf = writeTextureFiles(model, fs::absolute(scratch.dir), path.stem().string(), to, files);
  osg::ref_ptr<osg::Group> root = sceneOf(model, safeName(path.stem().string()), textureOf, files);
  OpenFlightReport rep;
  rep.file = path;
  std::vector<std::string> textureNames;
  for (const auto& f : files) textureNames.push_back(f.path.string());
  rep.files = writeAndCommit(*root, path, scratch, options.georef, options.publish, what, textureNames);
  for (const auto& m : model.meshes) {
    rep.triangles += m.triangleCount();
    rep.vertices += m.vertexCount();
  }
  return rep;
}

namespace {

// The LOD node of `p` and, below it, its children's (FltExportVisitor writes one LOD record per
// child of an osg::LOD, each with that child's range and the node's centre).
osg::ref_ptr<osg::LOD> lodOf(const FltPage& p, const std::string& what) {
  if (!(p.range > 0)) throw Error("cannot write " + what + ": page '" + p.name + "' has no switch-in range");
  if (p.children.empty() == (p.split > 0)) throw Error("cannot write " + what + ": page '" + p.name + "' has a split distance without children or children without one");
  if (p.file.empty() && p.children.empty()) throw Error("cannot write " + what + ": page '" + p.name + "' has neither a file nor children");
  osg::ref_ptr<osg::LOD> lod = new osg::LOD;
  lod->setName(safeName(p.name));
  lod->setCenterMode(osg::LOD::USER_DEFINED_CENTER);
  lod->setCenter(osg::Vec3(static_cast<float>(p.centre[0]), static_cast<float>(p.centre[1]), static_cast<float>(p.centre[2])));
  if (!p.file.empty()) {
    osg::ref_ptr<osg::ProxyNode> proxy = new osg::ProxyNode;
    proxy->setFileName(0, p.file);
    proxy->setName(safeName(fs::path(p.file).stem().string()));
    lod->addChild(proxy.get(), static_cast<float>(p.split), static_cast<float>(p.range));
  }
  if (!p.children.empty()) {
    osg::ref_ptr<osg::Group> g = new osg::Group;
    g->setName(safeName(p.name + "_children"));
    for (const FltPage& c : p.children) g->addChild(lodOf(c, what).get());
    lod->addChild(g.get(), 0.0f, static_cast<float>(p.split));
  }
  return lod;
}

}  // namespace

OpenFlightReport writeOpenFlightMaster(const std::vector<FltPage>& pages, const fs::path& path, const std::optional<FltGeoreference>& georef,
                                       Publish publish) {
  const std::string what = "OpenFlight master '" + path.string() + "'";
  if (pages.empty()) throw Error("cannot write " + what + ": no page");
  fltPlugin(what);
  const ScratchFolder scratch = scratchFor(path);
  osg::ref_ptr<osg::Group> root = new osg::Group;
  root->setName(safeName(path.stem().string()));
  for (const FltPage& p : pages) root->addChild(lodOf(p, what).get());
  OpenFlightReport rep;
  rep.file = path;
  rep.files = writeAndCommit(*root, path, scratch, georef, publish, what);
  return rep;
}

namespace {

struct TriangleCount {
  std::size_t n = 0;
  void operator()(const osg::Vec3&, const osg::Vec3&, const osg::Vec3&) { ++n; }
  void operator()(const osg::Vec3&, const osg::Vec3&, const osg::Vec3&, bool) { ++n; }
};

struct TerrainTriangles {
  double area = 0;
  std::vector<std::array<double, 9>>* keep = nullptr;
  void operator()(const osg::Vec3& a, const osg::Vec3& b, const osg::Vec3& c) {
    area += 0.5 * std::abs((double(b.x()) - a.x()) * (double(c.y()) - a.y()) - (double(c.x()) - a.x()) * (double(b.y()) - a.y()));
    if (keep) keep->push_back({a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()});
  }
  void operator()(const osg::Vec3& a, const osg::Vec3& b, const osg::Vec3& c, bool) { (*this)(a, b, c); }
};

class SummaryVisitor : public osg::NodeVisitor {
 public:
  explicit SummaryVisitor(const OsgView& view)
      : osg::NodeVisitor(view.eye ? TRAVERSE_ACTIVE_CHILDREN : TRAVERSE_ALL_CHILDREN), view_(view) {}
  OsgSceneSummary s;
  // the eye's distance, for osg::LOD::traverse (the base class's is 0)
  float getDistanceToViewPoint(const osg::Vec3& pos, bool) const override { return distance(pos); }
  float getDistanceToEyePoint(const osg::Vec3& pos, bool) const override { return distance(pos); }
  void apply(osg::Node& node) override {
    state(node.getStateSet());
    traverse(node);
  }
  void apply(osg::Group& node) override {
    s.names.push_back(node.getName());
    state(node.getStateSet());
    const bool was = terrain_;
    terrain_ = terrain_ || node.getName() == "terrain";
    traverse(node);
    terrain_ = was;
  }
  void apply(osg::LOD& node) override {
    s.names.push_back(node.getName());
    OsgLod l;
    l.name = node.getName();
    l.centre = {node.getCenter().x(), node.getCenter().y(), node.getCenter().z()};
    if (node.getNumRanges() > 0) {
      l.minRange = node.getMinRange(0);
      l.maxRange = node.getMaxRange(0);
    }
    l.depth = depth_;
    for (unsigned i = 0; i < node.getNumChildren(); ++i) namesBelow(*node.getChild(i), l.children);
    s.lods.push_back(std::move(l));
    state(node.getStateSet());
    ++depth_;
    traverse(node);
    --depth_;
  }
  void apply(osg::Geode& node) override {
    s.names.push_back(node.getName());
    state(node.getStateSet());
    for (unsigned i = 0; i < node.getNumDrawables(); ++i) {
      osg::Drawable* d = node.getDrawable(i);
      state(d->getStateSet());
      osg::TriangleFunctor<TriangleCount> tf;
      d->accept(tf);
      s.triangles += tf.n;
      if (terrain_) {
        osg::TriangleFunctor<TerrainTriangles> tt;
        tt.keep = view_.terrainTriangles ? &s.terrainTriangles : nullptr;
        d->accept(tt);
        s.terrainArea += tt.area;
      }
    }
  }

 private:
  const OsgView& view_;
  bool terrain_ = false;
  int depth_ = 0;
  // The names of the nodes below an LOD node: through the unnamed groups and the "LOD child<i>"
  // groups OSG's OpenFlight reader puts there (an external reference is an unnamed group holding
  // the file's root group, named after the file).
  static void namesBelow(const osg::Node& n, std::vector<std::string>& out) {
    const osg::Group* g = n.asGroup();
    if (g && (n.getName().empty() || n.getName().rfind("LOD child", 0) == 0)) {
      for (unsigned j = 0; j < g->getNumChildren(); ++j) namesBelow(*g->getChild(j), out);
      return;
    }
    out.push_back(n.getName());
  }
  [[nodiscard]] float distance(const osg::Vec3& pos) const {
    if (!view_.eye) return 0.0f;
    const auto& e = *view_.eye;
    return static_cast<float>(std::hypot(double(pos.x()) - e[0], double(pos.y()) - e[1], double(pos.z()) - e[2]));
  }
  // every texture unit: OSG's COLLADA reader puts the diffuse texture on unit 1
  void state(const osg::StateSet* ss) {
    if (!ss) return;
    for (unsigned unit = 0; unit < ss->getTextureAttributeList().size(); ++unit) {
      const auto* t = dynamic_cast<const osg::Texture2D*>(ss->getTextureAttribute(unit, osg::StateAttribute::TEXTURE));
      if (!t || !t->getImage()) continue;
      const osg::Image* img = t->getImage();
      s.textures.push_back(fs::path(img->getFileName()).filename().string());
      if (img->data() && img->s() > 0 && img->t() > 0) {
        ++s.texturesLoaded;
        s.texturePixels += std::size_t(img->s()) * std::size_t(img->t());
      }
    }
  }
};

}  // namespace

OsgSceneSummary readOsgScene(const fs::path& path, const OsgView& view) {
  osg::ref_ptr<osg::Node> node = osgDB::readRefNodeFile(path.string());
  if (!node) throw Error("OpenSceneGraph cannot read '" + path.string() + "'");
  SummaryVisitor v(view);
  node->accept(v);
  osg::ComputeBoundsVisitor cb;
  node->accept(cb);
  const osg::BoundingBox& b = cb.getBoundingBox();
  v.s.box = {b.xMin(), b.yMin(), b.zMin(), b.xMax(), b.yMax(), b.zMax()};
  return v.s;
}

FltGeoreference readFltGeoreference(const fs::path& path) {
  std::fstream f(path, std::ios::in | std::ios::binary);
  const std::vector<char> h = readHeader(f, path);
  FltGeoreference g;
  g.projection = getBig<std::int32_t>(h, kProjection);
  g.swX = getBig<double>(h, kSwX);
  g.swY = getBig<double>(h, kSwY);
  g.deltaX = getBig<double>(h, kDeltaX);
  g.deltaY = getBig<double>(h, kDeltaY);
  g.swLatitude = getBig<double>(h, kSwLat);
  g.swLongitude = getBig<double>(h, kSwLon);
  g.neLatitude = getBig<double>(h, kNeLat);
  g.neLongitude = getBig<double>(h, kNeLon);
  g.originLatitude = getBig<double>(h, kOriginLat);
  g.originLongitude = getBig<double>(h, kOriginLon);
  g.ellipsoid = getBig<std::int32_t>(h, kEllipsoid);
  g.utmZone = getBig<std::int16_t>(h, kUtmZone);
  g.deltaZ = getBig<double>(h, kDeltaZ);
  g.majorAxis = getBig<double>(h, kMajor);
  g.minorAxis = getBig<double>(h, kMinor);
  return g;
}

}  // namespace tg
