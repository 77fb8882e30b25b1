#pragma once
// The compressed encoding of a mesh for the glTF writer (export/gltf.hpp, "Compression"):
// KHR_mesh_quantization storage and EXT_meshopt_compression bitstreams made with Debian's
// libmeshoptimizer (0.18: vertex codec version 0 and index codec version 1, the versions
// EXT_meshopt_compression specifies). Internal to src/export: gltf.cpp places the views in its
// buffers and writes the JSON around them.
//
// Why these choices (the bench and the tests measure them, docs/tiles.md):
//  - POSITION: SHORT, not normalized, on one grid per file (or per tileset: the caller's step),
//    so that a vertex shared by two files decodes to the same bits in both (tile borders);
//    normalized storage would tie the grid to each mesh's bounds. The step is uniform across the
//    axes, as KHR_mesh_quantization recommends (a non-uniform node scale would bend normals).
//  - NORMAL: 8-bit octahedral (meshopt's OCTAHEDRAL filter) in a 4-byte BYTE normalized slot:
//    a direction within about 0.8 degrees, half the bytes of 16 bits, and it compresses better
//    than 8-bit x, y, z.
//  - TEXCOORD_0: UNSIGNED_SHORT normalized (1/65535 of the texture: 0.125 px of a 8192 px one),
//    FLOAT when some uv lies outside [0, 1] (KHR_mesh_quantization would need a texture transform).
//  - `_FEATURE_ID_0`: the uncompressed writer's slots (UNSIGNED_BYTE / UNSIGNED_SHORT in 4 bytes,
//    FLOAT above 65535): EXT_mesh_features takes those types, the ATTRIBUTES codec is lossless.
//  - Triangles are reordered for the vertex cache and vertices by first use (meshoptimizer's
//    optimizeVertexFetchRemap): the codecs need that locality (see the extension's "Compressing
//    geometry data"). Meshes of 4096 triangles or more are ordered by optimizeVertexCache, smaller
//    ones by its FIFO variant (16 entries), as measured: the FIFO order made the bench's 64 km²
//    tileset (tiles of ~220 triangles) 1.6 % smaller, and its 16-file split (~9000 triangles a
//    file) 5 % larger. Vertices no triangle uses (lines only) follow in their order.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/options.hpp"
#include "data/mesh.hpp"

namespace tg::gltfz {

constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123, kUnsignedInt = 5125, kFloat = 5126;

// (east, north, up) -> glTF (east, up, -north): a rotation, so orientations are kept.
inline std::array<float, 3> gltfAxes(const float* enu) { return {enu[0], enu[2], -enu[1]}; }
// A normal in glTF axes, unit length; a degenerate one (zero, NaN) points up.
std::array<float, 3> gltfNormal(const float* enu);

// Feature ids: the component type of a mesh's `_FEATURE_ID_0` (largest id < 256: UNSIGNED_BYTE,
// < 65536: UNSIGNED_SHORT, else FLOAT, exact below 2^24) and one id in its 4-byte slot.
int featureIdType(const Mesh& mesh);
int featureIdTypeFor(std::uint32_t largestId);
std::uint32_t featureIdSlot(std::uint32_t id, int type);

// One buffer view encoded for EXT_meshopt_compression: decoded, `count` elements of `stride` bytes.
struct MeshoptView {
  std::vector<std::uint8_t> bytes;  // the compressed bitstream
  std::size_t count = 0, stride = 0;
  const char* mode = "ATTRIBUTES";  // "ATTRIBUTES", "TRIANGLES" or "INDICES"
  const char* filter = nullptr;     // nullptr = "NONE", or "OCTAHEDRAL"
};

// A vertex attribute of a quantized mesh: `count` elements of `stride` bytes as the ATTRIBUTES
// codec takes them (with a filter: the filter's encoding, which decodes to the accessor's values),
// and its accessor without "bufferView" and "byteOffset".
struct Attribute {
  const char* semantic = "";
  std::vector<std::uint8_t> bytes;
  std::size_t count = 0, stride = 0;
  const char* filter = nullptr;  // nullptr = "NONE", or "OCTAHEDRAL"
  Json accessor;
};

// A mesh in the storage above, reordered: its attributes, triangles (empty for a lines-only
// mesh: POSITION alone), lines, and the node's dequantization.
struct QuantizedMesh {
  std::vector<Attribute> attributes;
  std::vector<std::uint32_t> triangles, lines;
  std::size_t vertexCount = 0;
  int indexType = kUnsignedShort;  // UNSIGNED_SHORT below 65536 vertices, else UNSIGNED_INT
  // Node "scale" and "translation" of quantized positions (null when POSITION stayed FLOAT).
  Json scale, translation;
  bool quantized = false;  // some attribute uses a type KHR_mesh_quantization adds
};

// The mesh with POSITION on the grid of `step` metres (> 0) whose origin is the mesh's frame
// origin: SHORT, or FLOAT values on the grid when the mesh spans more than 65535 steps. Throws
// tg::Error for a step <= 0. `landCoverUvs` (one pair per vertex; null: none) are written as
// TEXCOORD_<landCoverSet> (the file's land cover set: gltf_metadata.hpp FileLandCover). With
// `mergedIdBase` >= 0 the feature ids are also written as `_FEATURE_ID_1`, each plus that base
// (the file's merged feature table: gltf_feature_table.hpp).
QuantizedMesh quantizeMesh(const Mesh& mesh, double step, const std::vector<float>* landCoverUvs = nullptr, int landCoverSet = 0,
                           std::int64_t mergedIdBase = -1);

// The compressed views of a file: the meshes' attributes and indices appended to one stream per
// kind (layout, filter, index size), each stream one meshopt-encoded buffer view: a tile's terrain
// and skirt share their views, which saves the codec's per-stream overhead and the JSON of the
// views (about 200 bytes each). Holds the file's quantized data until encoded.
class MeshoptStreams {
 public:
  struct Place {
    std::size_t stream = 0, byteOffset = 0;
  };
  Place add(Attribute&& a);
  // Triangles (mode TRIANGLES) or line segments (INDICES), decoded as `indexSize` (2 or 4) bytes.
  Place addIndices(std::vector<std::uint32_t>&& indices, std::size_t indexSize, bool triangles);
  [[nodiscard]] std::size_t size() const { return streams_.size(); }
  [[nodiscard]] bool isIndices(std::size_t stream) const { return streams_[stream].mode != nullptr; }
  // Encodes stream `stream` and frees its data. Throws tg::Error if meshoptimizer fails.
  MeshoptView encode(std::size_t stream);

 private:
  struct Stream {
    std::size_t stride = 0;
    const char* filter = nullptr;
    const char* mode = nullptr;  // null: ATTRIBUTES
    std::vector<std::uint8_t> bytes;
    std::vector<std::uint32_t> indices;
    std::size_t count = 0;
    std::uint32_t top = 0;  // largest index + 1
  };
  Stream& find(std::size_t stride, const char* filter, const char* mode);
  std::vector<Stream> streams_;
};

// The finest power-of-two step (metres) for which each mesh of `model` spans at most 65535 steps
// on every axis; 1 m for a model of single points.
double modelPositionStep(const Model& model);

}  // namespace tg::gltfz
