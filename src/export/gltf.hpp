#pragma once
// glTF 2.0 output (.glb binary or .gltf with an embedded base64 buffer). The binary data is
// streamed from the meshes (no model-sized copies, but for compression below; see gltf.cpp for
// why not tinygltf).
//
// Axes follow the 3D Tiles convention: glTF x = east, y = up, z = -north, metres, relative to
// the model's frame origin. asset.extras carries the georeference so the model can be placed:
//   { "crs": "EPSG:3946", "crs_wkt": "...", "origin": [x, y, z] (CRS units),
//     "unit_metres": 1, "bbox": [xmin, ymin, xmax, ymax] (CRS units),
//     "axes": "x=east, y=up, z=-north (metres)" , "generator": "theatergen" }
// When the frame's CRS is empty, "crs" and "crs_wkt" are omitted; when it has no EPSG code,
// "crs" is the user's definition. Meshes become one node each (named after Mesh.name, or
// "mesh_<i>"), all in one scene; indices are uint16 below 65536 vertices, else uint32. A mesh
// with a texture and uvs gets TEXCOORD_0 and a baseColorTexture (sampler: clamp-to-edge,
// magFilter LINEAR, minFilter LINEAR_MIPMAP_LINEAR); every material is PBR metallic 0,
// roughness 1. A PNG texture with transparency sets the material's alphaMode: "MASK" (alphaCutoff
// 0.5) when its alpha is only 0 or 255 (e.g. NoData cut out), "BLEND" when some alpha lies between;
// fully opaque textures (and every JPEG: it has no alpha) leave the default OPAQUE. With
// GltfOptions::unlitTerrain the textured Terrain meshes' materials get KHR_materials_unlit (in
// extensionsUsed, not required: viewers without it fall back to the PBR material).
// Mesh::lines become a second primitive of mode LINES (1) on the same attributes; a mesh with
// lines only (e.g. contours draped on a terrain) has just POSITION and that primitive. Lines use
// one material named "lines" (light red).
// Meshes with role Buildings (and no texture) get a light grey material of their own.
// Per-feature metadata: a mesh with `featureIds` gets the vertex attribute `_FEATURE_ID_0`
// (UNSIGNED_BYTE / UNSIGNED_SHORT in 4-byte slots, FLOAT above 65535 ids, exact to 2^24) and
// EXT_mesh_features { featureIds: [{ featureCount, attribute: 0, propertyTable }] }; its `table`
// becomes one class (id sanitised from PropertyTable.name) and one propertyTable of
// EXT_structural_metadata (schema id "theatergen"; property ids are the field names with every
// character outside [A-Za-z0-9_] replaced by '_', the original kept as the property's "name";
// Integer -> INT32 or INT64, Real -> FLOAT64, String -> STRING with UINT32 offsets; missing
// values -> noData). Both go to extensionsUsed (not required). With metadata, buffer views of the
// tables and the GLB chunks are 8-byte aligned, as that extension requires. The Khronos
// validator does not check these two extensions (it reports them as unsupported, info only);
// tests decode them against the spec.
// Compression (GltfOptions::compress; export/gltf_compress.hpp has the scheme, docs/tiles.md the
// measurements): KHR_mesh_quantization and EXT_meshopt_compression, both in extensionsRequired.
// Every mesh's node carries its dequantization: POSITION is SHORT (not normalized, 8-byte stride)
// on a grid of `positionStep` metres whose origin is the frame origin, shared by every mesh of the
// file (and, when the caller gives the step, by every file: the tiles of a tileset), node scale =
// the step (uniform: normals keep their direction) and node translation = a whole number of steps
// (so a vertex decodes to exactly round(p / step) * step, the same in every tile that holds it);
// a mesh wider than 65535 steps keeps FLOAT positions (the node has no transform), rounded to
// the grid all the same (so borders still match: a tall cliff in a small tile). NORMAL is BYTE
// normalized (octahedral, 8 bits, the OCTAHEDRAL filter), TEXCOORD_0 UNSIGNED_SHORT normalized
// when every uv lies in [0, 1] (else FLOAT), `_FEATURE_ID_0` as without compression (exact
// integers, as EXT_mesh_features requires). Vertex and index views are encoded with meshoptimizer
// (ATTRIBUTES, TRIANGLES for triangles, INDICES for lines) after reordering the triangles for the
// vertex cache and the vertices in the order the triangles use them; their uncompressed layout is
// a fallback buffer without data (buffer 1, "fallback": true). Images and the property tables
// of EXT_structural_metadata stay uncompressed in buffer 0. Unlike the uncompressed writer, this
// holds the file's quantized streams and reordered indices until they are encoded (a 4 M-vertex
// grid GLB peaked at 536 MiB instead of 270: about 70 bytes more per vertex).
// WebP (textureFormat "webp"): the image is encoded with libwebp (lossy at jpegQuality, alpha kept
// lossless) and referenced through EXT_texture_webp; with webpFallback the JPEG (PNG when the
// image has alpha) is embedded too as the texture's source and the extension is used, not
// required; without, the texture has no source and EXT_texture_webp is required.
// Instances (Model::instances, data/instances.hpp): one node per prototype that has instances,
// named after the prototype, whose mesh holds the prototype's parts at GltfOptions::instanceDetail
// (FLOAT positions and normals also with compression, one material per part colour), with
// EXT_mesh_gpu_instancing (TRANSLATION in the glTF axes, ROTATION a unit quaternion about y = up,
// SCALE with x, y, z = the prototype's east, up, north, all FLOAT) and EXT_instance_features (the
// instancing attribute _FEATURE_ID_0, FLOAT: the instance's row in the set's property table of
// EXT_structural_metadata, written as the meshes' tables are). Both extensions are used, not
// required (a viewer without them draws one copy at the origin).
// Writes atomically: the file appears only when complete. Throws tg::Error (naming the file and
// the mesh) for an empty model, a mesh without triangles, out-of-range indices, non-finite
// positions or mismatched normal/uv counts: no invalid glTF is ever written.
#include <filesystem>
#include <string>

#include "core/atomic_file.hpp"
#include "core/options.hpp"
#include "data/instances.hpp"
#include "data/mesh.hpp"

namespace tg {

struct GltfOptions {
  bool binary = true;      // GLB; false writes .gltf JSON with a data: URI buffer
  Json extras = Json::object();  // merged into asset.extras (e.g. lineage, source ids); its keys win
  // Encoding of Mesh.texture (embedded in the buffer): "png" (lossless, default, keeps alpha),
  // "jpeg" (much smaller for RGB photos; alpha is dropped) or "webp" (EXT_texture_webp: smaller
  // than JPEG at the same quality, keeps alpha; at most 16383 pixels a side, larger textures are
  // downsampled to that).
  std::string textureFormat = "png";
  int jpegQuality = 90;    // 1..100, used when textureFormat is "jpeg" or "webp"
  // With "webp": also embed the JPEG (PNG for images with alpha) as the fallback for viewers
  // without EXT_texture_webp (larger files); false = WebP alone, EXT_texture_webp required.
  bool webpFallback = true;
  // Textures larger than this (pixels, either side) are downsampled by area averaging, keeping
  // the aspect ratio; 0 = never. Power-of-two sizes are not required (glTF 2.0 allows any size).
  int maxTextureSize = 8192;
  // KHR_materials_unlit on the material of every textured Terrain mesh: an orthophoto draped on
  // the ground already holds the sun's light and shadows, so viewers show its own colours instead
  // of lighting it a second time. Buildings, roads, lines and untextured meshes stay lit.
  bool unlitTerrain = false;
  // Quantized, meshopt-compressed geometry (see above); false = FLOAT attributes, no required extension.
  bool compress = false;
  // The position grid's step, metres (a power of two is exact: use tilePositionStep); 0 = the
  // finest power of two for which the widest mesh of the file spans at most 65535 steps.
  double positionStep = 0;
  // When the file takes its name (core/atomic_file.hpp): outputs of a build use WithBuild (a
  // single GLB, the GLBs of a split) or InPlace (tiles).
  Publish publish = Publish::Now;
  // Which version of the Model::instances prototypes is drawn (data/instances.hpp).
  InstanceDetail instanceDetail = InstanceDetail::Fine;
};

void writeGltf(const Model& model, const std::filesystem::path& path, const GltfOptions& options = {});

// The position step for files whose meshes span about `sideMetres` (a tile's side): the finest
// power of two s with sideMetres <= 32768 s, so a mesh may span twice the side (relief, skirts,
// buildings over the border) in the 65536 steps of a SHORT. E.g. 256 m -> 2^-7 m (7.8 mm: a
// vertex moves at most 3.9 mm). sideMetres <= 0 gives 0 (the writer's choice per file).
double tilePositionStep(double sideMetres);

}  // namespace tg
