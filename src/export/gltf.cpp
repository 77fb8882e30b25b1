// glTF 2.0 writer (Khronos glTF 2.0 specification, sections 3.6 "Binary data storage" and 4.4
// "GLB file format"; georeference in asset.extras as documented in gltf.hpp; axes as in the
// 3D Tiles convention: x = east, y = up, z = -north).
//
// Why not tinygltf (Debian libtinygltf-dev, tried first): its writer needs the whole binary
// payload in tinygltf::Model::buffers and copies it once more into a second vector inside
// WriteGltfSceneToStream. On the paper's Table 1 row "a" (1418x1418 grid: 2.0M vertices, 4.0M
// triangles, 96 MB of positions + normals + uint32 indices) that measured 0.66-0.80 s on this
// machine, 60 % of it page-faulting and copying the two 96 MB buffers, over the 0.5 s budget.
// This writer builds the JSON with nlohmann::json and streams the binary chunk straight from the
// mesh arrays (converted in small blocks), so nothing the size of the model is allocated:
// the same model writes in about 0.2 s. The GLB container is simple (12-byte header, JSON chunk
// padded with spaces, BIN chunk padded with zeros, all 4-byte aligned); the .gltf variant streams
// the same bytes as base64 into a data: URI. Output is checked by the Khronos validator in tests.
#include "export/gltf.hpp"
#include "export/scene_files.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"
#include "data/instances.hpp"
#include "export/gltf_compress.hpp"
#include "export/gltf_instances.hpp"
#include "export/gltf_feature_table.hpp"
#include "export/gltf_metadata.hpp"
#include "export/gltf_sink.hpp"
#include "export/image_encode.hpp"

#ifndef TG_VERSION
#define TG_VERSION "unknown"
#endif

namespace tg {
namespace {

using gltfsink::Sink;
using gltfz::kFloat;
constexpr int kUint16 = gltfz::kUnsignedShort, kUint32 = gltfz::kUnsignedInt;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
using gltfmeta::MetadataWriter;

// The binary payload as a list of views, each produced on demand into the sink.
struct View {
  std::size_t offset = 0, length = 0;  // in buffer 0 (the GLB BIN chunk)
  int target = 0;  // 0: none (images)
  std::function<void(Sink&)> produce;
  std::size_t byteStride = 0;  // 0: none
  // EXT_meshopt_compression: the bytes above are its bitstream, decoded into `decoded` (its count,
  // stride, mode, filter) at `fallbackOffset` of the fallback buffer (buffer 1, no data).
  const gltfz::MeshoptView* decoded = nullptr;
  std::size_t fallbackOffset = 0;
};

struct Layout {
  std::vector<View> views;
  std::size_t size = 0;
  std::size_t endAlign = 4;  // padding of the whole buffer (8 with EXT_structural_metadata)
  std::size_t fallbackSize = 0;  // of buffer 1: the decoded compressed views
  std::deque<gltfz::MeshoptView> compressed;  // alive until streamed
  // `align`: byte alignment of the view's offset (4, or 8 for metadata tables).
  int add(std::size_t length, int target, std::function<void(Sink&)> produce, std::size_t align = 4, std::size_t byteStride = 0) {
    size = (size + align - 1) / align * align;
    views.push_back({size, length, target, std::move(produce), byteStride});
    size += length;
    return static_cast<int>(views.size() - 1);
  }
  // A compressed view; vertex attributes (ARRAY_BUFFER) get their byteStride.
  int addCompressed(gltfz::MeshoptView v, int target) {
    compressed.push_back(std::move(v));
    const gltfz::MeshoptView* c = &compressed.back();
    const int id = add(c->bytes.size(), target, [c](Sink& s) { s.write(c->bytes.data(), c->bytes.size()); }, 4,
                       target == kArrayBuffer ? c->stride : 0);
    views.back().decoded = c;
    views.back().fallbackOffset = fallbackSize;
    fallbackSize += (c->count * c->stride + 3) / 4 * 4;
    return id;
  }
  void stream(Sink& sink) const {
    static const std::uint8_t zeros[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::size_t at = 0;
    for (const auto& v : views) {
      if (v.offset > at) sink.write(zeros, v.offset - at);
      v.produce(sink);
      at = v.offset + v.length;
    }
    if (paddedSize() > size) sink.write(zeros, paddedSize() - size);
  }
  [[nodiscard]] std::size_t paddedSize() const { return (size + endAlign - 1) / endAlign * endAlign; }
};

// Converts `count` items in blocks of 64k through `fn(first, n, out)` and writes them.
template <class T>
void streamConverted(Sink& sink, std::size_t count, std::size_t perItem,
                     const std::function<void(std::size_t, std::size_t, T*)>& fn) {
  constexpr std::size_t block = 65536;
  std::vector<T> buf(std::min(count, block) * perItem);
  for (std::size_t first = 0; first < count; first += block) {
    const std::size_t n = std::min(block, count - first);
    fn(first, n, buf.data());
    sink.write(buf.data(), n * perItem * sizeof(T));
  }
}

std::string meshLabel(const Mesh& mesh, std::size_t i) {
  return mesh.name.empty() ? "mesh_" + std::to_string(i) : mesh.name;
}

void checkMesh(const Mesh& mesh, std::size_t i, const std::filesystem::path& path) {
  checkWritableMesh(mesh, i, "glTF '" + path.string() + "'");
  const std::string where = "cannot write glTF '" + path.string() + "': mesh '" + meshLabel(mesh, i) + "' ";
  const std::size_t nv = mesh.vertexCount();
  if (nv > std::numeric_limits<std::uint32_t>::max()) throw Error(where + "has more than 2^32 vertices");
  if (!mesh.featureIds.empty()) {
    if (mesh.featureIds.size() != nv)
      throw Error(where + "has " + std::to_string(mesh.featureIds.size()) + " feature ids for " + std::to_string(nv) + " vertices",
                  "featureIds must be empty or one per vertex");
    const std::uint32_t top = *std::max_element(mesh.featureIds.begin(), mesh.featureIds.end());
    if (top >= (1u << 24)) throw Error(where + "has feature id " + std::to_string(top) + ", over the 2^24 a glTF float attribute holds exactly");
    if (mesh.table && top >= mesh.table->rows.size())
      throw Error(where + "has feature id " + std::to_string(top) + " but its property table has " +
                  std::to_string(mesh.table->rows.size()) + " rows");
  }
}

// The image encodings of GltfOptions::textureFormat.
enum class TextureEncoding { Png, Jpeg, Webp };

// The glTF document of a model, built mesh by mesh: the JSON arrays and the layout of the binary
// buffer (views are added in the order their bytes are streamed; compressed views when the
// document is made, from the streams the meshes filled).

class GltfBuilder {
 public:
  // `step`: the position grid of compressed geometry (0 without compression).
  // `landCover`: the file's land cover (gltf_metadata.hpp), per mesh of the model.
  GltfBuilder(const std::filesystem::path& path, const GltfOptions& options, TextureEncoding encoding, double step,
              const gltfmeta::FileLandCover& landCover, const gltfmeta::FeatureMerge* merge)
      : path_(path), options_(options), encoding_(encoding), step_(step), lc_(landCover), merge_(merge) {}

  // One mesh: positions (east, north, up -> east, up, -north), then either a lines-only mesh
  // or normals, uvs, indices, its material, feature ids and its lines.
  void addMesh(const Mesh& mesh, std::size_t mi, const LocalFrame& f) {
    growBbox(mesh, f);
    if (options_.compress) {
      addCompressedMesh(mesh, mi);
      return;
    }
    Json attributes = Json::object();
    attributes["POSITION"] = positions(mesh);
    if (mesh.indices.empty()) {  // lines only (e.g. contours draped on a terrain): positions and one LINES primitive
      addNode(meshLabel(mesh, mi), Json::array({linePrimitive(indexAccessor(mesh.lines, mesh.vertexCount()), attributes)}));
      return;
    }
    const std::size_t nv = mesh.vertexCount();
    if (!mesh.normals.empty()) attributes["NORMAL"] = normals(mesh);
    if (!mesh.uvs.empty()) {
      const float* uv = mesh.uvs.data();
      const int view = layout_.add(nv * 8, kArrayBuffer, [uv, nv](Sink& s) { s.write(uv, nv * 8); });
      attributes["TEXCOORD_0"] = accessor(view, kFloat, nv, "VEC2");
    }
    if (lc_.raster[mi]) {  // the file's land cover set (after the orthophoto's when a land cover mesh has one)
      const float* uv = lc_.uvsOf(mesh, mi).data();
      const int view = layout_.add(nv * 8, kArrayBuffer, [uv, nv](Sink& s) { s.write(uv, nv * 8); });
      attributes[lc_.set == 0 ? "TEXCOORD_0" : "TEXCOORD_1"] = accessor(view, kFloat, nv, "VEC2");
    }
    const int indices = indexAccessor(mesh.indices, nv);
    const int material = materialOf(mesh, mi);
    if (!mesh.featureIds.empty()) attributes["_FEATURE_ID_0"] = featureIds(mesh, 0);
    if (const std::int64_t base = mergedBase(mesh); base >= 0) attributes["_FEATURE_ID_1"] = featureIds(mesh, static_cast<std::uint32_t>(base));
    Json primitives = Json::array({trianglePrimitive(mesh, mi, attributes, indices, material)});
    if (!mesh.lines.empty()) primitives.push_back(linePrimitive(indexAccessor(mesh.lines, nv), attributes));
    addNode(meshLabel(mesh, mi), std::move(primitives));
  }

  // One node per prototype of `set` that has instances (export/gltf_instances.hpp): its parts at
  // `detail` as FLOAT primitives (one material per colour), EXT_mesh_gpu_instancing and
  // EXT_instance_features naming the set's property table.
  void addInstances(const InstanceSet& set, InstanceDetail detail) {
    const int table = set.table ? tableIndex(*set.table) : -1;
    const std::int64_t merged = merge_ && set.table ? merge_->baseOf(set.table.get()) : -1;
    for (gltfi::PrototypeInstances& p : gltfi::groupInstances(set, detail)) {
      if (merged >= 0) {  // _FEATURE_ID_1: the rows in the file's merged table
        std::vector<float> ids = p.attributes.back().values;  // _FEATURE_ID_0, the set's rows
        for (float& v : ids) v = static_cast<float>(static_cast<std::int64_t>(v) + merged);
        p.attributes.push_back({"_FEATURE_ID_1", "SCALAR", std::move(ids)});
      }
      Json primitives = Json::array();
      for (const InstancePart* part : p.parts) {
        const Json attributes = {{"POSITION", positions(part->mesh)}, {"NORMAL", normals(part->mesh)}};
        primitives.push_back({{"attributes", attributes}, {"indices", indexAccessor(part->mesh.indices, part->mesh.vertexCount())},
                              {"material", colorMaterial(part->color)}, {"mode", 4}});
      }
      addNode(p.name, std::move(primitives));
      Json attributes = Json::object();
      for (gltfi::InstanceAttribute& a : p.attributes) {
        const auto* b = &instanceData_.emplace_back(std::move(a.values));
        const int view = layout_.add(b->size() * 4, 0, [b](Sink& sk) { sk.write(b->data(), b->size() * 4); });
        attributes[a.semantic] = accessor(view, kFloat, p.count, a.type);
      }
      Json fid = {{"featureCount", p.count}, {"attribute", 0}};
      if (table >= 0) fid["propertyTable"] = table;
      Json sets = Json::array({fid});
      if (merged >= 0)  // the file's merged table first: CesiumJS picks through the first set
        sets.insert(sets.begin(), Json{{"featureCount", p.count}, {"attribute", 1}, {"propertyTable", tableIndex(*merge_->table)}});
      nodes_.back()["extensions"] = {{"EXT_mesh_gpu_instancing", {{"attributes", attributes}}},
                                     {"EXT_instance_features", {{"featureIds", std::move(sets)}}}};
      anyInstances_ = true;
    }
  }

  // The whole document, with `extras` as asset.extras and the buffer (a placeholder uri for .gltf).
  Json document(const Json& extras) {
    fillTexcoords();
    flushStreams();
    Json gltf = {{"asset", {{"version", "2.0"}, {"generator", std::string("theatergen ") + TG_VERSION}, {"extras", extras}}},
                 {"scene", 0},
                 {"scenes", Json::array({{{"nodes", sceneNodes_}}})},
                 {"nodes", nodes_},
                 {"meshes", meshes_},
                 {"materials", materials_},
                 {"accessors", accessors_}};
    const bool structural = !metadata_.empty();
    declareExtensions(gltf, structural);
    if (structural) {
      Json ext = {{"schema", metadata_.schema()}};
      if (!metadata_.tables.empty()) ext["propertyTables"] = std::move(metadata_.tables);
      if (!metadata_.propertyTextures.empty()) ext["propertyTextures"] = std::move(metadata_.propertyTextures);
      gltf["extensions"]["EXT_structural_metadata"] = std::move(ext);
      layout_.endAlign = 8;  // EXT_structural_metadata: BIN (and JSON) chunks padded to 8 bytes
    }
    gltf["bufferViews"] = bufferViews();
    if (!images_.empty()) {
      gltf["images"] = std::move(images_);
      gltf["textures"] = std::move(textures_);
      // LINEAR magnification, LINEAR_MIPMAP_LINEAR minification: a terrain seen at a grazing
      // angle or from afar samples the mipmaps the viewer builds (no shimmering, no aliasing).
      gltf["samplers"] = Json::array({{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 33071}, {"wrapT", 33071}}});
      // sampler 1, NEAREST: land cover class textures (a class index is not interpolated)
      if (!landCoverTextures_.empty()) gltf["samplers"].push_back({{"magFilter", 9728}, {"minFilter", 9728}, {"wrapS", 33071}, {"wrapT", 33071}});
    }
    // With 8-byte padding the padding is part of the buffer (so the BIN chunk is not "too big").
    const std::size_t bufferLength = structural ? layout_.paddedSize() : layout_.size;
    if (options_.binary) {
      gltf["buffers"] = Json::array({{{"byteLength", bufferLength}}});
    } else {
      gltf["buffers"] = Json::array({{{"byteLength", bufferLength}, {"uri", kPlaceholder}}});
    }
    // EXT_meshopt_compression: the decoded views' buffer, without data (so the extension is required)
    if (layout_.fallbackSize > 0)
      gltf["buffers"].push_back({{"byteLength", layout_.fallbackSize}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
    return gltf;
  }

  [[nodiscard]] const Extent& bbox() const { return bbox_; }
  Layout& layout() { return layout_; }

  static constexpr const char* kPlaceholder = "@@theatergen-buffer-data@@";

 private:
  // extensionsUsed and extensionsRequired.
  void declareExtensions(Json& gltf, bool structural) const {
    Json used = Json::array(), required = Json::array();
    if (anyFeatureIds_) used.push_back("EXT_mesh_features");
    if (anyInstances_) used.insert(used.end(), {"EXT_mesh_gpu_instancing", "EXT_instance_features"});
    if (((anyFeatureIds_ || anyInstances_) && structural) || !landCoverTextures_.empty()) used.push_back("EXT_structural_metadata");
    if (anyUnlit_) used.push_back("KHR_materials_unlit");  // not required: the PBR fallback (metallic 0, roughness 1) is close
    if (anyQuantized_) required.push_back("KHR_mesh_quantization");
    if (layout_.fallbackSize > 0) required.push_back("EXT_meshopt_compression");
    if (anyWebp_) (options_.webpFallback ? used : required).push_back("EXT_texture_webp");
    for (const auto& r : required) used.push_back(r);
    if (!used.empty()) gltf["extensionsUsed"] = std::move(used);
    if (!required.empty()) gltf["extensionsRequired"] = std::move(required);
  }

  int accessor(int view, int componentType, std::size_t count, const char* type) {
    accessors_.push_back({{"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}});
    return static_cast<int>(accessors_.size() - 1);
  }

  // The node of a mesh; `transform`: its "scale" and "translation" (dequantization), or null.
  void addNode(const std::string& name, Json primitives, const gltfz::QuantizedMesh* transform = nullptr) {
    meshes_.push_back({{"name", name}, {"primitives", std::move(primitives)}});
    Json node = {{"name", name}, {"mesh", meshes_.size() - 1}};
    if (transform && !transform->scale.is_null()) {
      node["scale"] = transform->scale;
      node["translation"] = transform->translation;
    }
    nodes_.push_back(std::move(node));
    sceneNodes_.push_back(nodes_.size() - 1);
  }

  // The triangle primitive, with its feature ids' extensions (their property table goes to the buffer here).
  Json trianglePrimitive(const Mesh& mesh, std::size_t mi, const Json& attributes, int indices, int material) {
    Json primitive = {{"attributes", attributes}, {"indices", indices}, {"material", material}, {"mode", 4}};
    if (!mesh.featureIds.empty()) primitive["extensions"] = featureExtension(mesh);
    if (lc_.raster[mi]) primitive["extensions"]["EXT_structural_metadata"]["propertyTextures"] = {landCoverTexture(*lc_.raster[mi], mesh, mi)};
    return primitive;
  }

  // The property texture of a land cover raster (its PNG, NEAREST sampler 1, the class table once
  // per table), read through the file's land cover set; one per raster.
  int landCoverTexture(const LandCoverRaster& raster, const Mesh& mesh, std::size_t mi) {
    if (auto it = landCoverTextures_.find(&raster); it != landCoverTextures_.end()) return it->second;
    const auto lc = metadata_.addLandCover(raster, metadataView());
    const int img = image(gltfmeta::landCoverPng(raster), "image/png", meshLabel(mesh, mi) + "_landcover");
    textures_.push_back({{"sampler", 1}, {"source", img}});
    const int pt = metadata_.addPropertyTexture(lc, static_cast<int>(textures_.size() - 1), lc_.set);
    landCoverTextures_[&raster] = pt;
    return pt;
  }

  // With land cover, every primitive of the file gets the texture coordinate sets 0..set its
  // property texture reads (gltf_metadata.hpp FileLandCover: CesiumJS compiles it into the shader
  // of every primitive, CesiumGS/cesium#11977): those it lacks (roads, water, buildings, trees, an
  // untextured terrain's TEXCOORD_0 before its land cover's TEXCOORD_1) as zeros, every such
  // accessor in one shared block as long as the largest primitive: FLOAT, or with compression
  // UNSIGNED_SHORT normalized in the meshopt streams (a few bytes). Not as accessors without a
  // buffer view (zeros by glTF 2.0 3.6.2.4, no bytes at all): CesiumJS 1.140 fails to draw a VEC2
  // attribute of constant value ("value.slice is not a function"). Those primitives do not list the
  // property texture: by the specification no engine reads land cover from them.
  void fillTexcoords() {
    if (landCoverTextures_.empty() || lc_.set < 0) return;
    std::vector<std::pair<Json*, std::string>> missing;  // attributes, semantic
    std::size_t top = 0;
    for (auto& mesh : meshes_)
      for (auto& p : mesh["primitives"])
        for (int k = 0; k <= lc_.set; ++k) {
          Json& attributes = p["attributes"];
          const std::string semantic = "TEXCOORD_" + std::to_string(k);
          if (attributes.contains(semantic)) continue;
          missing.emplace_back(&attributes, semantic);
          top = std::max(top, accessors_[attributes["POSITION"].get<std::size_t>()]["count"].get<std::size_t>());
        }
    if (missing.empty()) return;
    std::map<std::size_t, int> byCount;  // vertex count -> its accessor
    std::function<int(std::size_t)> make;
    if (options_.compress) {
      gltfz::Attribute a;
      a.semantic = "TEXCOORD_0";
      a.bytes.assign(top * 4, 0);
      a.count = top;
      a.stride = 4;
      const auto at = streams_.add(std::move(a));
      anyQuantized_ = true;
      make = [this, at](std::size_t n) {
        return streamAccessor(at, {{"componentType", gltfz::kUnsignedShort}, {"normalized", true}, {"count", n}, {"type", "VEC2"}});
      };
    } else {
      const int view = layout_.add(top * 8, kArrayBuffer, [top](Sink& s) {
        streamConverted<float>(s, top, 2, [](std::size_t, std::size_t n, float* o) { std::fill(o, o + 2 * n, 0.0f); });
      }, 4, 8);  // byteStride: the view is shared by accessors
      make = [this, view](std::size_t n) { return accessor(view, kFloat, n, "VEC2"); };
    }
    for (auto& [attributes, semantic] : missing) {
      const std::size_t n = accessors_[(*attributes)["POSITION"].get<std::size_t>()]["count"].get<std::size_t>();
      auto it = byCount.find(n);
      if (it == byCount.end()) it = byCount.emplace(n, make(n)).first;
      (*attributes)[semantic] = it->second;
    }
  }

  // Metadata bytes as 8-byte aligned buffer views (the bytes stay in the metadata writer).
  gltfmeta::ViewFn metadataView() {
    return [this](const std::vector<std::uint8_t>& b) {
      return layout_.add(b.size(), 0, [&b](Sink& s) { s.write(b.data(), b.size()); }, 8);
    };
  }

  // A mesh quantized (export/gltf_compress.hpp): its data appended to the file's streams (encoded
  // by flushStreams), its accessors and node (with the dequantization).
  void addCompressedMesh(const Mesh& mesh, std::size_t mi) {
    gltfz::QuantizedMesh q = gltfz::quantizeMesh(mesh, step_, lc_.raster[mi] ? &lc_.uvsOf(mesh, mi) : nullptr, lc_.set, mergedBase(mesh));
    anyQuantized_ = anyQuantized_ || q.quantized;
    Json attributes = Json::object();
    for (auto& a : q.attributes) {
      const char* semantic = a.semantic;
      Json acc = std::move(a.accessor);
      attributes[semantic] = streamAccessor(streams_.add(std::move(a)), std::move(acc));
    }
    const std::size_t indexSize = q.indexType == kUint16 ? 2 : 4;
    auto indices = [&](std::vector<std::uint32_t>& idx, bool triangles) {
      const Json acc = {{"componentType", q.indexType}, {"count", idx.size()}, {"type", "SCALAR"}};
      return streamAccessor(streams_.addIndices(std::move(idx), indexSize, triangles), acc);
    };
    Json primitives = Json::array();
    if (!q.triangles.empty()) {
      const int tri = indices(q.triangles, true);
      primitives.push_back(trianglePrimitive(mesh, mi, attributes, tri, materialOf(mesh, mi)));
    }
    if (!q.lines.empty()) primitives.push_back(linePrimitive(indices(q.lines, false), attributes));
    addNode(meshLabel(mesh, mi), std::move(primitives), &q);
  }

  // An accessor of data in stream `at.stream` (its view is known once flushStreams made it).
  int streamAccessor(gltfz::MeshoptStreams::Place at, Json acc) {
    if (at.byteOffset > 0) acc["byteOffset"] = at.byteOffset;
    accessors_.push_back(std::move(acc));
    streamOf_.emplace_back(accessors_.size() - 1, at.stream);
    return static_cast<int>(accessors_.size() - 1);
  }

  // Every stream meshopt-encoded into its view; their accessors get it.
  void flushStreams() {
    std::vector<int> view(streams_.size());
    for (std::size_t k = 0; k < streams_.size(); ++k)
      view[k] = layout_.addCompressed(streams_.encode(k), streams_.isIndices(k) ? kElementArrayBuffer : kArrayBuffer);
    for (const auto& [acc, stream] : streamOf_) accessors_[acc]["bufferView"] = view[stream];
    streamOf_.clear();
  }

  // asset.extras bbox (CRS units) grows by the mesh's footprint.
  void growBbox(const Mesh& mesh, const LocalFrame& f) {
    double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    double hi[2] = {-lo[0], -lo[1]};
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v)
      for (std::size_t k = 0; k < 2; ++k) {
        lo[k] = std::min(lo[k], static_cast<double>(mesh.positions[3 * v + k]));
        hi[k] = std::max(hi[k], static_cast<double>(mesh.positions[3 * v + k]));
      }
    bbox_.expand(lo[0] / f.unit + f.origin[0], lo[1] / f.unit + f.origin[1]);
    bbox_.expand(hi[0] / f.unit + f.origin[0], hi[1] / f.unit + f.origin[1]);
  }

  // Positions: (east, north, up) -> (east, up, -north). This is a rotation (determinant +1),
  // so counter-clockwise triangles stay counter-clockwise seen from outside.
  int positions(const Mesh& mesh) {
    const std::size_t nv = mesh.vertexCount();
    std::array<float, 3> mn{}, mx{};
    mn.fill(std::numeric_limits<float>::infinity());
    mx.fill(-std::numeric_limits<float>::infinity());
    const float* p = mesh.positions.data();
    for (std::size_t v = 0; v < nv; ++v) {
      const auto c = gltfz::gltfAxes(p + 3 * v);
      for (std::size_t k = 0; k < 3; ++k) { mn[k] = std::min(mn[k], c[k]); mx[k] = std::max(mx[k], c[k]); }
    }
    const int view = layout_.add(nv * 12, kArrayBuffer, [p, nv](Sink& s) {
      streamConverted<float>(s, nv, 3, [p](std::size_t first, std::size_t n, float* o) {
        for (std::size_t v = first; v < first + n; ++v, o += 3) {
          const auto c = gltfz::gltfAxes(p + 3 * v);
          std::copy(c.begin(), c.end(), o);
        }
      });
    });
    const int acc = accessor(view, kFloat, nv, "VEC3");
    accessors_.back()["min"] = {mn[0], mn[1], mn[2]};
    accessors_.back()["max"] = {mx[0], mx[1], mx[2]};
    return acc;
  }

  // Normals, rotated as positions, unit length (degenerate ones point up).
  int normals(const Mesh& mesh) {
    const std::size_t nv = mesh.vertexCount();
    const float* q = mesh.normals.data();
    const int view = layout_.add(nv * 12, kArrayBuffer, [q, nv](Sink& s) {
      streamConverted<float>(s, nv, 3, [q](std::size_t first, std::size_t n, float* o) {
        for (std::size_t v = first; v < first + n; ++v, o += 3) {
          const auto c = gltfz::gltfNormal(q + 3 * v);
          std::copy(c.begin(), c.end(), o);
        }
      });
    });
    return accessor(view, kFloat, nv, "VEC3");
  }

  // Triangle or line indices: uint16 below 65536 vertices, else uint32.
  int indexAccessor(const std::vector<std::uint32_t>& idx, std::size_t nv) {
    const std::uint32_t* ix = idx.data();
    const std::size_t ni = idx.size();
    if (nv < 65536) {
      const int view = layout_.add(ni * 2, kElementArrayBuffer, [ix, ni](Sink& s) {
        streamConverted<std::uint16_t>(s, ni, 1, [ix](std::size_t first, std::size_t n, std::uint16_t* o) {
          for (std::size_t i = 0; i < n; ++i) o[i] = static_cast<std::uint16_t>(ix[first + i]);
        });
      });
      return accessor(view, kUint16, ni, "SCALAR");
    }
    return accessor(layout_.add(ni * 4, kElementArrayBuffer, [ix, ni](Sink& s) { s.write(ix, ni * 4); }), kUint32, ni, "SCALAR");
  }

  // Mesh::lines (accessor `acc`): a LINES primitive (mode 1) on the mesh's attributes, one light-red material.
  Json linePrimitive(int acc, const Json& attributes) {
    if (linesMaterial_ < 0) {
      Json mat = plainMaterial();
      mat["name"] = "lines";
      mat["pbrMetallicRoughness"]["baseColorFactor"] = {0.9, 0.2, 0.1, 1.0};
      materials_.push_back(std::move(mat));
      linesMaterial_ = static_cast<int>(materials_.size() - 1);
    }
    return Json{{"attributes", attributes}, {"indices", acc}, {"material", linesMaterial_}, {"mode", 1}};
  }

  static Json plainMaterial() {
    return {{"name", "default"},
            {"pbrMetallicRoughness", {{"baseColorFactor", {1.0, 1.0, 1.0, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}};
  }

  // The texture of the mesh's image, encoded here: PNG, JPEG, or WebP (EXT_texture_webp) with or
  // without a PNG / JPEG fallback source. `alpha`: how the material uses its alpha (JPEG drops it:
  // only a PNG or WebP texture can be transparent).
  int texture(const Mesh& mesh, std::size_t mi, AlphaUse& alpha) {
    const std::string label = meshLabel(mesh, mi);
    const bool webp = encoding_ == TextureEncoding::Webp;
    Json tex = {{"sampler", 0}};
    try {
      const int maxSide = options_.maxTextureSize;
      const Image img = downsampleToFit(*mesh.texture, webp && (maxSide <= 0 || maxSide > kWebpMaxSide) ? kWebpMaxSide : maxSide);
      const bool png = encoding_ == TextureEncoding::Png || (webp && img.channels % 2 == 0);  // a WebP's fallback keeps its alpha
      alpha = encoding_ == TextureEncoding::Jpeg ? AlphaUse::Opaque : alphaUse(img);
      if (!webp || options_.webpFallback)
        tex["source"] = image(png ? encodePng(img) : encodeJpeg(img, options_.jpegQuality), png ? "image/png" : "image/jpeg", label + "_texture");
      if (webp) tex["extensions"]["EXT_texture_webp"]["source"] = image(encodeWebp(img, options_.jpegQuality), "image/webp", label + "_texture_webp");
    } catch (const Error& e) {
      throw Error("cannot write glTF '" + path_.string() + "': texture of mesh '" + label + "': " + e.what());
    }
    anyWebp_ = anyWebp_ || webp;
    textures_.push_back(std::move(tex));
    return static_cast<int>(textures_.size() - 1);
  }

  // An image in the buffer (its bytes kept until streamed); returns its index.
  int image(std::vector<std::uint8_t> bytes, const char* mimeType, const std::string& name) {
    encoded_.push_back(std::move(bytes));
    const auto* b = &encoded_.back();
    const int view = layout_.add(b->size(), 0, [b](Sink& s) { s.write(b->data(), b->size()); });
    images_.push_back({{"name", name}, {"mimeType", mimeType}, {"bufferView", view}});
    return static_cast<int>(images_.size() - 1);
  }

  // The material of an instanced part's colour (one per colour).
  int colorMaterial(const std::array<float, 4>& c) {
    if (const auto it = colorMaterials_.find(c); it != colorMaterials_.end()) return it->second;
    Json mat = plainMaterial();
    mat["name"] = "instances_" + std::to_string(colorMaterials_.size());
    mat["pbrMetallicRoughness"]["baseColorFactor"] = {c[0], c[1], c[2], c[3]};
    materials_.push_back(std::move(mat));
    return colorMaterials_[c] = static_cast<int>(materials_.size() - 1);
  }

  // The mesh's material: its texture (encoded here), the buildings' light grey, or the default.
  int materialOf(const Mesh& mesh, std::size_t mi) {
    if (mesh.texture && !mesh.uvs.empty()) {
      // meshes sharing an image (a tile's terrain and its skirt) share its texture and the first
      // one's material (a tile's terrain comes first: its skirt is unlit with it)
      if (auto it = textureMaterials_.find(mesh.texture.get()); it != textureMaterials_.end()) return it->second;
      AlphaUse alpha = AlphaUse::Opaque;
      const int tex = texture(mesh, mi, alpha);
      Json mat = plainMaterial();
      mat["name"] = meshLabel(mesh, mi) + "_material";
      mat["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", tex}};
      if (alpha == AlphaUse::Mask) {
        mat["alphaMode"] = "MASK";
        mat["alphaCutoff"] = 0.5;
      } else if (alpha == AlphaUse::Blend) {
        mat["alphaMode"] = "BLEND";
      }
      if (options_.unlitTerrain && mesh.role == MeshRole::Terrain) {
        mat["extensions"]["KHR_materials_unlit"] = Json::object();
        anyUnlit_ = true;
      }
      materials_.push_back(std::move(mat));
      textureMaterials_[mesh.texture.get()] = static_cast<int>(materials_.size() - 1);
      return static_cast<int>(materials_.size() - 1);
    }
    if (mesh.role == MeshRole::Buildings) {
      if (buildingsIndex_ < 0) {
        Json mat = plainMaterial();
        mat["name"] = "buildings";
        mat["pbrMetallicRoughness"]["baseColorFactor"] = {0.8, 0.8, 0.78, 1.0};  // light grey
        materials_.push_back(std::move(mat));
        buildingsIndex_ = static_cast<int>(materials_.size() - 1);
      }
      return buildingsIndex_;
    }
    if (mesh.role == MeshRole::Water) {  // opaque (alphaMode OPAQUE): see docs/landscape.md, "Water"
      if (waterIndex_ < 0) {
        Json mat = plainMaterial();
        mat["name"] = "water";
        mat["pbrMetallicRoughness"]["baseColorFactor"] = {0.12, 0.35, 0.55, 1.0};
        mat["pbrMetallicRoughness"]["roughnessFactor"] = 0.15;
        materials_.push_back(std::move(mat));
        waterIndex_ = static_cast<int>(materials_.size() - 1);
      }
      return waterIndex_;
    }
    if (plainIndex_ < 0) {
      materials_.push_back(plainMaterial());
      plainIndex_ = static_cast<int>(materials_.size() - 1);
    }
    return plainIndex_;
  }

  // Feature ids (EXT_mesh_features): `_FEATURE_ID_0`, UNSIGNED_BYTE / UNSIGNED_SHORT (4-byte
  // stride: vertex attributes are 4-byte aligned) or FLOAT above 65535, exact up to 2^24.
  // `base` is added to every id (the merged table's rows: `_FEATURE_ID_1`).
  int featureIds(const Mesh& mesh, std::uint32_t base) {
    const std::size_t nv = mesh.vertexCount();
    const std::uint32_t* fid = mesh.featureIds.data();
    const int type = gltfz::featureIdTypeFor(*std::max_element(mesh.featureIds.begin(), mesh.featureIds.end()) + base);
    const int view = layout_.add(nv * 4, kArrayBuffer, [fid, nv, type, base](Sink& s) {
      streamConverted<std::uint32_t>(s, nv, 1, [fid, type, base](std::size_t first, std::size_t n, std::uint32_t* o) {
        for (std::size_t i = 0; i < n; ++i) o[i] = gltfz::featureIdSlot(fid[first + i] + base, type);
      });
    }, 4, 4);
    return accessor(view, type, nv, "SCALAR");
  }

  // The property table of `t`, written once however many primitives and instance sets use it.
  int tableIndex(const PropertyTable& t) {
    const auto it = tableIndex_.find(&t);
    const bool compact = merge_ && &t == merge_->table.get();  // mostly noData: the compact encoding
    return it != tableIndex_.end() ? it->second : tableIndex_[&t] = metadata_.add(t, metadataView(), compact);
  }

  // The primitive's extensions for its feature ids: EXT_mesh_features, the property table through
  // EXT_structural_metadata.
  Json featureExtension(const Mesh& mesh) {
    const std::set<std::uint32_t> distinct(mesh.featureIds.begin(), mesh.featureIds.end());
    Json fidDef = {{"featureCount", distinct.size()}, {"attribute", 0}};
    if (mesh.table) fidDef["propertyTable"] = tableIndex(*mesh.table);
    anyFeatureIds_ = true;
    Json sets = Json::array({fidDef});
    if (mergedBase(mesh) >= 0)  // the file's merged table first: CesiumJS picks through the first set
      sets.insert(sets.begin(), Json{{"featureCount", distinct.size()}, {"attribute", 1}, {"propertyTable", tableIndex(*merge_->table)}});
    return {{"EXT_mesh_features", {{"featureIds", std::move(sets)}}}};
  }

  // The merged table's row of `mesh`'s feature id 0 (gltf_feature_table.hpp), -1 when none.
  [[nodiscard]] std::int64_t mergedBase(const Mesh& mesh) const {
    return merge_ && !mesh.featureIds.empty() ? merge_->baseOf(mesh.table.get()) : -1;
  }

  Json bufferViews() const {
    Json views = Json::array();
    for (const auto& v : layout_.views) {
      Json jv = {{"buffer", 0}, {"byteOffset", v.offset}, {"byteLength", v.length}};
      if (v.target) jv["target"] = v.target;
      if (v.byteStride) jv["byteStride"] = v.byteStride;
      if (v.decoded) {  // the fallback layout in buffer 1; the bitstream in buffer 0
        const gltfz::MeshoptView& d = *v.decoded;
        Json ext = {{"buffer", 0}, {"byteOffset", v.offset}, {"byteLength", v.length}, {"byteStride", d.stride},
                    {"count", d.count}, {"mode", d.mode}};
        if (d.filter) ext["filter"] = d.filter;
        jv["buffer"] = 1;
        jv["byteOffset"] = v.fallbackOffset;
        jv["byteLength"] = d.count * d.stride;
        jv["extensions"]["EXT_meshopt_compression"] = std::move(ext);
      }
      views.push_back(std::move(jv));
    }
    return views;
  }

  const std::filesystem::path& path_;
  const GltfOptions& options_;
  const TextureEncoding encoding_;
  const double step_;
  const gltfmeta::FileLandCover& lc_;
  Json accessors_ = Json::array(), meshes_ = Json::array(), nodes_ = Json::array(), materials_ = Json::array();
  Json images_ = Json::array(), textures_ = Json::array(), sceneNodes_ = Json::array();
  std::map<const Image*, int> textureMaterials_;  // image -> its material
  std::map<std::array<float, 4>, int> colorMaterials_;  // colour of instanced parts -> its material
  std::deque<std::vector<float>> instanceData_;          // instance attributes, alive until streamed
  std::map<const LandCoverRaster*, int> landCoverTextures_;  // class raster -> its property texture
  Layout layout_;
  std::deque<std::vector<std::uint8_t>> encoded_;  // image bytes, alive (and in place) until streamed
  int plainIndex_ = -1, buildingsIndex_ = -1, linesMaterial_ = -1;
  int waterIndex_ = -1;
  MetadataWriter metadata_;
  std::map<const PropertyTable*, int> tableIndex_;  // property tables written (tableIndex)
  const gltfmeta::FeatureMerge* merge_ = nullptr;    // the file's merged feature table (null: one table or none)
  gltfz::MeshoptStreams streams_;                          // compressed data, until flushStreams
  std::vector<std::pair<std::size_t, std::size_t>> streamOf_;  // accessor -> its stream
  bool anyFeatureIds_ = false, anyInstances_ = false, anyUnlit_ = false, anyQuantized_ = false, anyWebp_ = false;
  Extent bbox_;
};

// asset.extras: the georeference (CRS, origin, unit, bbox in CRS units), axes, then options.extras.
Json assetExtras(const LocalFrame& f, const Extent& bbox, const GltfOptions& options) {
  Json extras = Json::object();
  if (!f.crs.empty()) {
    const auto code = f.crs.epsgCode();
    extras["crs"] = code ? *code : f.crs.definition();
    extras["crs_wkt"] = f.crs.wktWithHeights();  // compound (with the heights' datum) when there is one
    if (!f.crs.verticalName().empty()) extras["vertical_crs"] = f.crs.verticalName();
  }
  extras["origin"] = {f.origin[0], f.origin[1], f.origin[2]};
  extras["unit_metres"] = f.unit;
  if (f.vunit != 1.0) extras["vertical_unit_metres"] = f.vunit;  // heights in feet, say
  extras["bbox"] = {bbox.xmin, bbox.ymin, bbox.xmax, bbox.ymax};
  extras["axes"] = "x=east, y=up, z=-north (metres)";
  extras["generator"] = "theatergen";
  if (options.extras.is_object())
    for (auto it = options.extras.begin(); it != options.extras.end(); ++it) extras[it.key()] = it.value();
  return extras;
}

// GLB: 12-byte header, the JSON chunk padded with spaces, the BIN chunk streamed from the meshes.
void writeGlb(std::ostream& out, const Json& gltf, Layout& layout, const std::filesystem::path& path) {
  std::string json = gltf.dump();
  while (json.size() % layout.endAlign) json.push_back(' ');
  const std::size_t bin = layout.paddedSize();
  const std::size_t total = 12 + 8 + json.size() + 8 + bin;
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw Error("cannot write glTF '" + path.string() + "': the model needs " + std::to_string(total / 1000000) +
                " MB, over the 4 GB limit of GLB", "split the model, or use coarser terrain");
  auto u32 = [&](std::size_t v) {
    const auto x = static_cast<std::uint32_t>(v);
    out.write(reinterpret_cast<const char*>(&x), 4);  // GLB is little-endian, as is every target
  };
  out.write("glTF", 4);
  u32(2);
  u32(total);
  u32(json.size());
  u32(0x4E4F534Au);  // "JSON"
  out.write(json.data(), static_cast<std::streamsize>(json.size()));
  u32(bin);
  u32(0x004E4942u);  // "BIN\0"
  Sink sink(out, false);
  layout.stream(sink);
}

// .gltf: the JSON with the buffer streamed as base64 into a data: URI where the placeholder is.
void writeGltfJson(std::ostream& out, const Json& gltf, Layout& layout) {
  const std::string placeholder = GltfBuilder::kPlaceholder;
  const std::string json = gltf.dump(1);
  const std::size_t at = json.find(placeholder);
  out.write(json.data(), static_cast<std::streamsize>(at));
  out << "data:application/octet-stream;base64,";
  Sink sink(out, true);
  layout.stream(sink);
  sink.finish();
  out.write(json.data() + at + placeholder.size(), static_cast<std::streamsize>(json.size() - at - placeholder.size()));
}

}  // namespace

void writeGltf(const Model& model, const std::filesystem::path& path, const GltfOptions& options) {
  if (model.meshes.empty())
    throw Error("cannot write glTF '" + path.string() + "': the model has no meshes",
                "check the steps that produce the model");
  for (std::size_t i = 0; i < model.meshes.size(); ++i) checkMesh(model.meshes[i], i, path);
  const std::string& format = options.textureFormat;
  const TextureEncoding encoding = format == "jpeg" || format == "jpg" ? TextureEncoding::Jpeg
                                   : format == "webp"                  ? TextureEncoding::Webp
                                                                       : TextureEncoding::Png;
  if (encoding == TextureEncoding::Png && format != "png")
    throw Error("cannot write glTF '" + path.string() + "': unknown textureFormat '" + format + "'", "use \"png\", \"jpeg\" or \"webp\"");
  const double step = !options.compress ? 0.0 : options.positionStep > 0 ? options.positionStep : gltfz::modelPositionStep(model);
  const gltfmeta::FileLandCover landCover = gltfmeta::fileLandCover(model.meshes);
  // several feature tables (buildings, roads, trees): also one of all, so that CesiumJS picks the right rows
  const std::optional<gltfmeta::FeatureMerge> merge = gltfmeta::featureMerge(model);
  GltfBuilder builder(path, options, encoding, step, landCover, merge ? &*merge : nullptr);
  for (std::size_t mi = 0; mi < model.meshes.size(); ++mi) builder.addMesh(model.meshes[mi], mi, model.frame);
  for (const auto& set : model.instances) builder.addInstances(*gltfi::checkedInstances(*set, path), options.instanceDetail);
  const Json gltf = builder.document(assetExtras(model.frame, builder.bbox(), options));
  AtomicFile file(path, options.publish);
  if (options.binary)
    writeGlb(file.stream(), gltf, builder.layout(), path);
  else
    writeGltfJson(file.stream(), gltf, builder.layout());
  file.commit();
}

}  // namespace tg
