// The compressed encoding of a mesh (export/gltf_compress.hpp; the bitstreams of
// EXT_meshopt_compression, KhronosGroup/glTF extensions/2.0/Vendor/EXT_meshopt_compression,
// written by meshoptimizer; storage types of KHR_mesh_quantization).
#include "export/gltf_compress.hpp"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "core/diagnostics.hpp"
#include "export/gltf.hpp"

namespace tg {

namespace {

// The smallest power of two >= x (x > 0).
double powerOfTwoAtLeast(double x) {
  double s = std::ldexp(1.0, static_cast<int>(std::ceil(std::log2(x))));
  while (s < x) s *= 2;
  while (s / 2 >= x) s /= 2;
  return s;
}

}  // namespace

double tilePositionStep(double sideMetres) { return sideMetres > 0 ? powerOfTwoAtLeast(sideMetres / 32768.0) : 0.0; }

namespace gltfz {

namespace {

// The codec versions EXT_meshopt_compression specifies (0.18's defaults; set once, not per call:
// the setters write a global).
void useExtensionVersions() {
  static std::once_flag once;
  std::call_once(once, [] {
    meshopt_encodeVertexVersion(0);
    meshopt_encodeIndexVersion(1);
  });
}

// An attribute of `count` elements of `stride` bytes, zero-filled (padding stays 0), its bytes
// written through put().
Attribute attribute(const char* semantic, std::size_t count, std::size_t stride, Json accessor, const char* filter = nullptr) {
  Attribute a;
  a.semantic = semantic;
  a.count = count;
  a.stride = stride;
  a.filter = filter;
  a.bytes.resize(count * stride);
  accessor["count"] = count;
  a.accessor = std::move(accessor);
  return a;
}
template <class T> void put(Attribute& a, std::size_t at, T v) { std::memcpy(a.bytes.data() + at, &v, sizeof v); }

// Triangles from which a mesh is ordered by optimizeVertexCache rather than its FIFO variant.
constexpr std::size_t kLargeMesh = 4096;

// The mesh's new order: vertex n of the file is vertex old[n] of the mesh; triangles reordered
// for the vertex cache, vertices by first use (unused ones after, in their order); triangles and
// lines in the new numbering. The mesh itself is read through `old` (no copy of its arrays).
struct Order {
  std::vector<std::uint32_t> old, triangles, lines;
};

Order reorder(const Mesh& src) {
  const std::size_t nv = src.vertexCount();
  Order o;
  o.triangles.resize(src.indices.size());
  const std::size_t ni = o.triangles.size();
  if (ni >= 3 * kLargeMesh) meshopt_optimizeVertexCache(o.triangles.data(), src.indices.data(), ni, nv);
  else if (ni > 0) meshopt_optimizeVertexCacheFifo(o.triangles.data(), src.indices.data(), ni, nv, 16);
  std::vector<std::uint32_t> remap(nv, ~0u);
  std::size_t next = o.triangles.empty() ? 0 : meshopt_optimizeVertexFetchRemap(remap.data(), o.triangles.data(), o.triangles.size(), nv);
  for (auto& r : remap)
    if (r == ~0u) r = static_cast<std::uint32_t>(next++);
  o.old.resize(nv);
  for (std::size_t v = 0; v < nv; ++v) o.old[remap[v]] = static_cast<std::uint32_t>(v);
  for (auto& i : o.triangles) i = remap[i];
  o.lines.resize(src.lines.size());
  for (std::size_t i = 0; i < src.lines.size(); ++i) o.lines[i] = remap[src.lines[i]];
  return o;
}

// floor(a / 2) for any sign.
long long floorHalf(long long a) { return a >= 0 ? a / 2 : -((1 - a) / 2); }

// POSITION on the grid: SHORT x, y, z (+ a zero pad) from a whole-step offset; false when the
// mesh spans more than 65535 steps on an axis.
bool quantizedPositions(const Mesh& m, const Order& o, double step, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  // two passes (the range, then the values) rather than a model-sized array of steps
  const auto steps = [&](std::size_t v, std::size_t k) { return std::llround(static_cast<double>(gltfAxes(&m.positions[3 * v])[k]) / step); };
  std::array<long long, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<long long>::max());
  hi.fill(std::numeric_limits<long long>::min());
  for (std::size_t v = 0; v < nv; ++v)
    for (std::size_t k = 0; k < 3; ++k) {
      if (!(std::fabs(static_cast<double>(m.positions[3 * v + k]) / step) < 4e18)) return false;
      lo[k] = std::min(lo[k], steps(v, k));
      hi[k] = std::max(hi[k], steps(v, k));
    }
  std::array<long long, 3> offset{};
  for (std::size_t k = 0; k < 3; ++k) {
    if (hi[k] - lo[k] > 65535) return false;
    offset[k] = floorHalf(lo[k] + hi[k] + 1);  // hi - offset <= 32767, lo - offset >= -32768
  }
  Json acc = {{"componentType", kShort}, {"type", "VEC3"}};
  acc["min"] = {lo[0] - offset[0], lo[1] - offset[1], lo[2] - offset[2]};
  acc["max"] = {hi[0] - offset[0], hi[1] - offset[1], hi[2] - offset[2]};
  Attribute a = attribute("POSITION", nv, 8, std::move(acc));
  for (std::size_t n = 0; n < nv; ++n)
    for (std::size_t k = 0; k < 3; ++k) put(a, 8 * n + 2 * k, static_cast<std::int16_t>(steps(o.old[n], k) - offset[k]));
  out.attributes.push_back(std::move(a));
  // whole steps times a power of two: exact doubles, so q * step + translation is round(p / step) * step
  out.translation = {static_cast<double>(offset[0]) * step, static_cast<double>(offset[1]) * step, static_cast<double>(offset[2]) * step};
  out.scale = {step, step, step};
  out.quantized = true;
  return true;
}

// POSITION as FLOAT (a mesh too wide for the grid), still on the grid: a vertex it shares with a
// quantized mesh (a neighbouring tile's border) decodes to the same value, round(p / step) * step,
// exact in a float below 2^24 steps from the origin (beyond, the float as it is).
void floatPositions(const Mesh& m, const Order& o, double step, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  Attribute a = attribute("POSITION", nv, 12, {{"componentType", kFloat}, {"type", "VEC3"}});
  std::array<float, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (std::size_t n = 0; n < nv; ++n) {
    const auto g = gltfAxes(&m.positions[3 * o.old[n]]);
    for (std::size_t k = 0; k < 3; ++k) {
      const double q = std::round(static_cast<double>(g[k]) / step);
      const float f = std::fabs(q) < 16777216.0 ? static_cast<float>(q * step) : g[k];
      put(a, 12 * n + 4 * k, f);
      lo[k] = std::min(lo[k], f);
      hi[k] = std::max(hi[k], f);
    }
  }
  a.accessor["min"] = {lo[0], lo[1], lo[2]};
  a.accessor["max"] = {hi[0], hi[1], hi[2]};
  out.attributes.push_back(std::move(a));
}

// NORMAL: 8-bit octahedral in BYTE normalized x, y, z (+ w) slots, filtered in blocks.
void octahedralNormals(const Mesh& m, const Order& o, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  Attribute a = attribute("NORMAL", nv, 4, {{"componentType", kByte}, {"normalized", true}, {"type", "VEC3"}}, "OCTAHEDRAL");
  constexpr std::size_t block = 65536;
  std::vector<float> xyzw(4 * std::min(nv, block), 0.0f);
  for (std::size_t first = 0; first < nv; first += block) {
    const std::size_t n = std::min(block, nv - first);
    for (std::size_t i = 0; i < n; ++i) {
      const auto c = gltfNormal(&m.normals[3 * o.old[first + i]]);
      std::copy(c.begin(), c.end(), xyzw.begin() + static_cast<std::ptrdiff_t>(4 * i));
    }
    meshopt_encodeFilterOct(a.bytes.data() + 4 * first, n, 4, 8, xyzw.data());
  }
  out.attributes.push_back(std::move(a));
  out.quantized = true;
}

// TEXCOORD_n (`semantic`) from `uvs`: UNSIGNED_SHORT normalized when every uv is in [0, 1], else FLOAT.
void texcoords(const Mesh& m, const std::vector<float>& uvs, const char* semantic, const Order& o, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  const bool unit = std::all_of(uvs.begin(), uvs.end(), [](float t) { return t >= 0.0f && t <= 1.0f; });
  Attribute a = unit ? attribute(semantic, nv, 4, {{"componentType", kUnsignedShort}, {"normalized", true}, {"type", "VEC2"}})
                     : attribute(semantic, nv, 8, {{"componentType", kFloat}, {"type", "VEC2"}});
  for (std::size_t n = 0; n < nv; ++n)
    for (std::size_t k = 0; k < 2; ++k) {
      const float t = uvs[2 * o.old[n] + k];
      if (unit) put(a, 4 * n + 2 * k, static_cast<std::uint16_t>(std::lround(static_cast<double>(t) * 65535.0)));
      else put(a, 8 * n + 4 * k, t);
    }
  out.quantized = out.quantized || unit;
  out.attributes.push_back(std::move(a));
}

void featureIds(const Mesh& m, const Order& o, QuantizedMesh& out, const char* semantic, std::uint32_t base) {
  const std::uint32_t top = *std::max_element(m.featureIds.begin(), m.featureIds.end()) + base;
  const int type = featureIdTypeFor(top);
  const std::size_t nv = m.vertexCount();
  Attribute a = attribute(semantic, nv, 4, {{"componentType", type}, {"type", "SCALAR"}});
  for (std::size_t n = 0; n < nv; ++n) put(a, 4 * n, featureIdSlot(m.featureIds[o.old[n]] + base, type));
  out.attributes.push_back(std::move(a));
}

}  // namespace

std::array<float, 3> gltfNormal(const float* enu) {
  std::array<float, 3> c = gltfAxes(enu);
  const float len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  if (!(len > 1e-12f) || !std::isfinite(len)) return {0.0f, 1.0f, 0.0f};
  if (std::fabs(len - 1.0f) > 1e-4f)
    for (float& x : c) x /= len;
  return c;
}

int featureIdTypeFor(std::uint32_t top) { return top < 256 ? kUnsignedByte : top < 65536 ? kUnsignedShort : kFloat; }

int featureIdType(const Mesh& mesh) {
  return featureIdTypeFor(mesh.featureIds.empty() ? 0 : *std::max_element(mesh.featureIds.begin(), mesh.featureIds.end()));
}

std::uint32_t featureIdSlot(std::uint32_t id, int type) {
  if (type != kFloat) return id;  // little-endian: the low byte / short first, zero padding after
  const auto f32 = static_cast<float>(id);
  std::uint32_t bits = 0;
  std::memcpy(&bits, &f32, 4);
  return bits;
}

QuantizedMesh quantizeMesh(const Mesh& mesh, double step, const std::vector<float>* landCoverUvs, int landCoverSet, std::int64_t mergedIdBase) {
  if (!(step > 0)) throw Error("glTF compression needs a position step > 0, got " + std::to_string(step));
  Order o = reorder(mesh);
  QuantizedMesh out;
  out.vertexCount = mesh.vertexCount();
  if (!quantizedPositions(mesh, o, step, out)) floatPositions(mesh, o, step, out);
  if (!mesh.indices.empty()) {  // a lines-only mesh has POSITION alone
    if (!mesh.normals.empty()) octahedralNormals(mesh, o, out);
    if (!mesh.uvs.empty()) texcoords(mesh, mesh.uvs, "TEXCOORD_0", o, out);
    // land cover (data/mesh.hpp): the file's land cover set, after the orthophoto's
    if (landCoverUvs && landCoverUvs->size() == 2 * mesh.vertexCount())
      texcoords(mesh, *landCoverUvs, landCoverSet == 0 ? "TEXCOORD_0" : "TEXCOORD_1", o, out);
    if (!mesh.featureIds.empty()) featureIds(mesh, o, out, "_FEATURE_ID_0", 0);
    if (!mesh.featureIds.empty() && mergedIdBase >= 0) featureIds(mesh, o, out, "_FEATURE_ID_1", static_cast<std::uint32_t>(mergedIdBase));
  }
  out.indexType = out.vertexCount < 65536 ? kUnsignedShort : kUnsignedInt;
  out.triangles = std::move(o.triangles);
  out.lines = std::move(o.lines);
  return out;
}

MeshoptStreams::Stream& MeshoptStreams::find(std::size_t stride, const char* filter, const char* mode) {
  auto same = [](const char* a, const char* b) { return a == b || (a && b && std::strcmp(a, b) == 0); };
  for (Stream& s : streams_)
    if (s.stride == stride && same(s.filter, filter) && same(s.mode, mode)) return s;
  streams_.push_back({stride, filter, mode, {}, {}, 0, 0});
  return streams_.back();
}

// Appends `from` to `to`, taking it whole into an empty stream (no copy of a single mesh's data).
template <class T> void append(std::vector<T>& to, std::vector<T>&& from) {
  if (to.empty()) to = std::move(from);
  else to.insert(to.end(), from.begin(), from.end());
}

MeshoptStreams::Place MeshoptStreams::add(Attribute&& a) {
  Stream& s = find(a.stride, a.filter, nullptr);
  const Place at{static_cast<std::size_t>(&s - streams_.data()), s.bytes.size()};
  append(s.bytes, std::move(a.bytes));
  s.count += a.count;
  return at;
}

MeshoptStreams::Place MeshoptStreams::addIndices(std::vector<std::uint32_t>&& indices, std::size_t indexSize, bool triangles) {
  Stream& s = find(indexSize, nullptr, triangles ? "TRIANGLES" : "INDICES");
  const Place at{static_cast<std::size_t>(&s - streams_.data()), s.count * indexSize};
  for (std::uint32_t i : indices) s.top = std::max(s.top, i + 1);
  s.count += indices.size();
  append(s.indices, std::move(indices));
  return at;
}

MeshoptView MeshoptStreams::encode(std::size_t stream) {
  useExtensionVersions();
  Stream& s = streams_[stream];
  MeshoptView v;
  v.count = s.count;
  v.stride = s.stride;
  v.filter = s.filter;
  const bool triangles = s.mode && std::strcmp(s.mode, "TRIANGLES") == 0;
  if (s.mode) v.mode = triangles ? "TRIANGLES" : "INDICES";
  const std::size_t bound = !s.mode   ? meshopt_encodeVertexBufferBound(s.count, s.stride)
                            : triangles ? meshopt_encodeIndexBufferBound(s.count, s.top)
                                        : meshopt_encodeIndexSequenceBound(s.count, s.top);
  // the bound is several times the result: not zero-filled (the pages the encoder never writes are never touched)
  const std::unique_ptr<unsigned char[]> buf(new unsigned char[bound]);
  const std::size_t n = !s.mode   ? meshopt_encodeVertexBuffer(buf.get(), bound, s.bytes.data(), s.count, s.stride)
                        : triangles ? meshopt_encodeIndexBuffer(buf.get(), bound, s.indices.data(), s.count)
                                    : meshopt_encodeIndexSequence(buf.get(), bound, s.indices.data(), s.count);
  if (n == 0) throw Error("meshoptimizer could not encode a stream of " + std::to_string(s.count) + " elements");
  v.bytes.assign(buf.get(), buf.get() + n);
  s.bytes = {};
  s.indices = {};
  return v;
}

double modelPositionStep(const Model& model) {
  double span = 1e-3;
  for (const Mesh& m : model.meshes) {
    std::array<float, 3> lo{}, hi{};
    lo.fill(std::numeric_limits<float>::infinity());
    hi.fill(-std::numeric_limits<float>::infinity());
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
      lo[i % 3] = std::min(lo[i % 3], m.positions[i]);
      hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
    }
    for (std::size_t k = 0; k < 3 && !m.positions.empty(); ++k) span = std::max(span, static_cast<double>(hi[k]) - lo[k]);
  }
  // round(max / s) - round(min / s) <= span / s + 1 <= 65535
  return powerOfTwoAtLeast(span / 65534.0);
}

}  // namespace gltfz
}  // namespace tg
