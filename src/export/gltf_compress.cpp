// The compressed encoding of a mesh (export/gltf_compress.hpp; the bitstreams of
// EXT_meshopt_compression, KhronosGroup/glTF extensions/2.0/Vendor/EXT_meshopt_compression,
// written by meshoptimizer; storage types of KHR_mesh_quantization).
#include "export/gltf_compress.hpp"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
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

template <class T> Attribute attribute(const char* semantic, const std::vector<T>& values, std::size_t count, Json accessor,
                                      const char* filter = nullptr) {
  Attribute a;
  a.semantic = semantic;
  a.count = count;
  a.stride = values.size() * sizeof(T) / std::max<std::size_t>(count, 1);
  a.filter = filter;
  a.bytes.resize(values.size() * sizeof(T));
  std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
  accessor["count"] = count;
  a.accessor = std::move(accessor);
  return a;
}

// `src` reordered: triangles for the vertex cache, vertices by first use (unused ones after, in
// their order). Texture, table and everything else shared.
Mesh reordered(const Mesh& src) {
  const std::size_t nv = src.vertexCount();
  std::vector<std::uint32_t> tri(src.indices.size());
  if (!tri.empty()) meshopt_optimizeVertexCache(tri.data(), src.indices.data(), tri.size(), nv);
  std::vector<std::uint32_t> remap(nv, ~0u);
  std::size_t next = tri.empty() ? 0 : meshopt_optimizeVertexFetchRemap(remap.data(), tri.data(), tri.size(), nv);
  for (auto& r : remap)
    if (r == ~0u) r = static_cast<std::uint32_t>(next++);
  Mesh m;
  m.name = src.name;
  m.role = src.role;
  m.texture = src.texture;
  m.table = src.table;
  auto permute = [&](const auto& in, auto& out, std::size_t per) {
    out.resize(in.size());
    if (in.empty()) return;
    for (std::size_t v = 0; v < nv; ++v)
      for (std::size_t k = 0; k < per; ++k) out[per * remap[v] + k] = in[per * v + k];
  };
  permute(src.positions, m.positions, 3);
  permute(src.normals, m.normals, 3);
  permute(src.uvs, m.uvs, 2);
  permute(src.featureIds, m.featureIds, 1);
  m.indices.resize(tri.size());
  for (std::size_t i = 0; i < tri.size(); ++i) m.indices[i] = remap[tri[i]];
  m.lines.resize(src.lines.size());
  for (std::size_t i = 0; i < src.lines.size(); ++i) m.lines[i] = remap[src.lines[i]];
  return m;
}

// floor(a / 2) for any sign.
long long floorHalf(long long a) { return a >= 0 ? a / 2 : -((1 - a) / 2); }

// POSITION on the grid: SHORT x, y, z (+ a zero pad) from a whole-step offset; false when the
// mesh spans more than 65535 steps on an axis.
bool quantizedPositions(const Mesh& m, double step, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  std::vector<long long> q(3 * nv);
  std::array<long long, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<long long>::max());
  hi.fill(std::numeric_limits<long long>::min());
  for (std::size_t v = 0; v < nv; ++v) {
    const auto g = gltfAxes(&m.positions[3 * v]);
    for (std::size_t k = 0; k < 3; ++k) {
      const double x = static_cast<double>(g[k]) / step;
      if (!(std::fabs(x) < 4e18)) return false;
      q[3 * v + k] = std::llround(x);
      lo[k] = std::min(lo[k], q[3 * v + k]);
      hi[k] = std::max(hi[k], q[3 * v + k]);
    }
  }
  std::array<long long, 3> offset{};
  for (std::size_t k = 0; k < 3; ++k) {
    if (hi[k] - lo[k] > 65535) return false;
    offset[k] = floorHalf(lo[k] + hi[k] + 1);  // hi - offset <= 32767, lo - offset >= -32768
  }
  std::vector<std::int16_t> xyzw(4 * nv, 0);
  for (std::size_t v = 0; v < nv; ++v)
    for (std::size_t k = 0; k < 3; ++k) xyzw[4 * v + k] = static_cast<std::int16_t>(q[3 * v + k] - offset[k]);
  Json acc = {{"componentType", kShort}, {"type", "VEC3"}};
  acc["min"] = {lo[0] - offset[0], lo[1] - offset[1], lo[2] - offset[2]};
  acc["max"] = {hi[0] - offset[0], hi[1] - offset[1], hi[2] - offset[2]};
  out.attributes.push_back(attribute("POSITION", xyzw, nv, std::move(acc)));
  // whole steps times a power of two: exact doubles, so q * step + translation is round(p / step) * step
  out.translation = {static_cast<double>(offset[0]) * step, static_cast<double>(offset[1]) * step, static_cast<double>(offset[2]) * step};
  out.scale = {step, step, step};
  out.quantized = true;
  return true;
}

// POSITION as FLOAT (a mesh too wide for the grid), still on the grid: a vertex it shares with a
// quantized mesh (a neighbouring tile's border) decodes to the same value, round(p / step) * step,
// exact in a float below 2^24 steps from the origin (beyond, the float as it is).
void floatPositions(const Mesh& m, double step, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  std::vector<float> xyz(3 * nv);
  std::array<float, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (std::size_t v = 0; v < nv; ++v) {
    const auto g = gltfAxes(&m.positions[3 * v]);
    for (std::size_t k = 0; k < 3; ++k) {
      const double q = std::round(static_cast<double>(g[k]) / step);
      const float f = std::fabs(q) < 16777216.0 ? static_cast<float>(q * step) : g[k];
      xyz[3 * v + k] = f;
      lo[k] = std::min(lo[k], f);
      hi[k] = std::max(hi[k], f);
    }
  }
  Json acc = {{"componentType", kFloat}, {"type", "VEC3"}};
  acc["min"] = {lo[0], lo[1], lo[2]};
  acc["max"] = {hi[0], hi[1], hi[2]};
  out.attributes.push_back(attribute("POSITION", xyz, nv, std::move(acc)));
}

// NORMAL: 8-bit octahedral in BYTE normalized x, y, z (+ w) slots.
void octahedralNormals(const Mesh& m, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  std::vector<float> xyzw(4 * nv, 0.0f);
  for (std::size_t v = 0; v < nv; ++v) {
    const auto n = gltfNormal(&m.normals[3 * v]);
    std::copy(n.begin(), n.end(), xyzw.begin() + static_cast<std::ptrdiff_t>(4 * v));
  }
  std::vector<std::int8_t> oct(4 * nv);
  meshopt_encodeFilterOct(oct.data(), nv, 4, 8, xyzw.data());
  out.attributes.push_back(attribute("NORMAL", oct, nv, {{"componentType", kByte}, {"normalized", true}, {"type", "VEC3"}}, "OCTAHEDRAL"));
  out.quantized = true;
}

// TEXCOORD_0: UNSIGNED_SHORT normalized when every uv is in [0, 1], else FLOAT.
void texcoords(const Mesh& m, QuantizedMesh& out) {
  const std::size_t nv = m.vertexCount();
  const bool unit = std::all_of(m.uvs.begin(), m.uvs.end(), [](float t) { return t >= 0.0f && t <= 1.0f; });
  if (!unit) {
    out.attributes.push_back(attribute("TEXCOORD_0", m.uvs, nv, {{"componentType", kFloat}, {"type", "VEC2"}}));
    return;
  }
  std::vector<std::uint16_t> uv(2 * nv);
  for (std::size_t i = 0; i < uv.size(); ++i) uv[i] = static_cast<std::uint16_t>(std::lround(static_cast<double>(m.uvs[i]) * 65535.0));
  out.attributes.push_back(attribute("TEXCOORD_0", uv, nv, {{"componentType", kUnsignedShort}, {"normalized", true}, {"type", "VEC2"}}));
  out.quantized = true;
}

void featureIds(const Mesh& m, QuantizedMesh& out) {
  const int type = featureIdType(m);
  std::vector<std::uint32_t> slots(m.featureIds.size());
  for (std::size_t i = 0; i < slots.size(); ++i) slots[i] = featureIdSlot(m.featureIds[i], type);
  out.attributes.push_back(attribute("_FEATURE_ID_0", slots, slots.size(), {{"componentType", type}, {"type", "SCALAR"}}));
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

int featureIdType(const Mesh& mesh) {
  const std::uint32_t top = mesh.featureIds.empty() ? 0 : *std::max_element(mesh.featureIds.begin(), mesh.featureIds.end());
  return top < 256 ? kUnsignedByte : top < 65536 ? kUnsignedShort : kFloat;
}

std::uint32_t featureIdSlot(std::uint32_t id, int type) {
  if (type != kFloat) return id;  // little-endian: the low byte / short first, zero padding after
  const auto f32 = static_cast<float>(id);
  std::uint32_t bits = 0;
  std::memcpy(&bits, &f32, 4);
  return bits;
}

QuantizedMesh quantizeMesh(const Mesh& mesh, double step) {
  if (!(step > 0)) throw Error("glTF compression needs a position step > 0, got " + std::to_string(step));
  Mesh m = reordered(mesh);
  QuantizedMesh out;
  out.vertexCount = m.vertexCount();
  if (!quantizedPositions(m, step, out)) floatPositions(m, step, out);
  if (!m.indices.empty()) {  // a lines-only mesh has POSITION alone
    if (!m.normals.empty()) octahedralNormals(m, out);
    if (!m.uvs.empty()) texcoords(m, out);
    if (!m.featureIds.empty()) featureIds(m, out);
  }
  out.indexType = out.vertexCount < 65536 ? kUnsignedShort : kUnsignedInt;
  out.triangles = std::move(m.indices);
  out.lines = std::move(m.lines);
  return out;
}

MeshoptStreams::Stream& MeshoptStreams::find(std::size_t stride, const char* filter, const char* mode) {
  auto same = [](const char* a, const char* b) { return a == b || (a && b && std::strcmp(a, b) == 0); };
  for (Stream& s : streams_)
    if (s.stride == stride && same(s.filter, filter) && same(s.mode, mode)) return s;
  streams_.push_back({stride, filter, mode, {}, {}, 0, 0});
  return streams_.back();
}

MeshoptStreams::Place MeshoptStreams::add(const Attribute& a) {
  Stream& s = find(a.stride, a.filter, nullptr);
  const Place at{static_cast<std::size_t>(&s - streams_.data()), s.bytes.size()};
  s.bytes.insert(s.bytes.end(), a.bytes.begin(), a.bytes.end());
  s.count += a.count;
  return at;
}

MeshoptStreams::Place MeshoptStreams::addIndices(const std::vector<std::uint32_t>& indices, std::size_t indexSize, bool triangles) {
  Stream& s = find(indexSize, nullptr, triangles ? "TRIANGLES" : "INDICES");
  const Place at{static_cast<std::size_t>(&s - streams_.data()), s.count * indexSize};
  s.indices.insert(s.indices.end(), indices.begin(), indices.end());
  s.count += indices.size();
  for (std::uint32_t i : indices) s.top = std::max(s.top, i + 1);
  return at;
}

MeshoptView MeshoptStreams::encode(std::size_t stream) {
  useExtensionVersions();
  Stream& s = streams_[stream];
  MeshoptView v;
  v.count = s.count;
  v.stride = s.stride;
  v.filter = s.filter;
  std::size_t n = 0;
  if (!s.mode) {
    v.bytes.resize(meshopt_encodeVertexBufferBound(s.count, s.stride));
    n = meshopt_encodeVertexBuffer(v.bytes.data(), v.bytes.size(), s.bytes.data(), s.count, s.stride);
  } else if (std::strcmp(s.mode, "TRIANGLES") == 0) {
    v.mode = "TRIANGLES";
    v.bytes.resize(meshopt_encodeIndexBufferBound(s.count, s.top));
    n = meshopt_encodeIndexBuffer(v.bytes.data(), v.bytes.size(), s.indices.data(), s.count);
  } else {
    v.mode = "INDICES";
    v.bytes.resize(meshopt_encodeIndexSequenceBound(s.count, s.top));
    n = meshopt_encodeIndexSequence(v.bytes.data(), v.bytes.size(), s.indices.data(), s.count);
  }
  if (n == 0) throw Error("meshoptimizer could not encode a stream of " + std::to_string(s.count) + " elements");
  v.bytes.resize(n);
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
