#pragma once
// EXT_structural_metadata for the glTF writer (internal to src/export): property tables from mesh
// tables (3D Metadata Specification, "Binary Table Format"), and land cover as a property
// texture (docs/landscape.md "Land cover"): per layer an enum of its classes (UINT8, value k =
// row k of the class table) and its class table as a property table whose row k holds the
// properties of class value k; a class "landcover_texel" with one UINT8 property per layer,
// "<layer>_class", read from channel i of one nearest-sampled PNG.
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/mesh.hpp"

namespace tg::gltfmeta {

using Json = nlohmann::json;
// Adds a buffer view of `bytes` (8-byte aligned, kept alive by the writer until streamed); returns its index.
using ViewFn = std::function<int(const std::vector<std::uint8_t>& bytes)>;

// A metadata identifier (class or property id): ^[a-zA-Z_][a-zA-Z0-9_]*$, unique in `taken`.
std::string metadataId(const std::string& name, std::set<std::string>& taken);

// What a land cover raster became: its texel class id and, per layer, its property id and the
// index of its class table's property table.
struct LandCoverTexture {
  std::string texelClass;
  std::vector<std::string> properties;
  std::vector<int> propertyTables;
};

struct MetadataWriter {
  Json classes = Json::object();
  Json enums = Json::object();
  Json tables = Json::array();
  Json propertyTextures = Json::array();
  std::set<std::string> classIds;
  std::deque<std::vector<std::uint8_t>> blobs;  // alive until streamed

  // One class and one property table per mesh table: INT32 when every value fits, else INT64;
  // reals FLOAT64; strings with UINT32 offsets; missing values are the property's noData.
  // `compact` (the merged feature table, gltf_feature_table.hpp, mostly noData): integers and
  // whole reals in the narrowest integer type (INT8 ... INT64), other reals FLOAT32 when each is
  // a float exactly, strings with few distinct values as an enum (UINT8/UINT16, "(none)" for a
  // missing one), other strings with UINT16 offsets when they fit. Returns the table's index.
  int add(const PropertyTable& t, const ViewFn& addView, bool compact = false);
  // The texel class of a land cover raster (one per call: one per property texture) with one
  // UINT8 property per layer, "<layer>_class" (unique in the file), and each layer's enum and
  // property table (once per class table).
  LandCoverTexture addLandCover(const LandCoverRaster& raster, const ViewFn& addView);
  // A property texture of `lc` reading texture `textureIndex` through TEXCOORD_<texCoord>, layer i
  // from channel i; returns its index.
  int addPropertyTexture(const LandCoverTexture& lc, int textureIndex, int texCoord);
  // The schema (moves the classes and enums out).
  Json schema();
  [[nodiscard]] bool empty() const { return tables.empty() && propertyTextures.empty(); }

 private:
  std::map<const PropertyTable*, std::pair<std::string, int>> landCoverTables_;  // class table -> its enum id, property table
  std::set<std::string> textureProperties_;  // property ids of the property textures (unique in the file)
};

// True for a terrain mesh carrying land cover (data/mesh.hpp) that can be written: a class table,
// a raster with its classes and one uv pair per vertex, triangles.
bool hasLandCover(const Mesh& m);

// The land cover of one glTF file. CesiumJS (1.140; CesiumGS/cesium#11977) compiles every
// property texture of a glTF into the shader of every primitive, whatever the primitive lists:
// each primitive needs the texture coordinate set every property texture reads, and two property
// textures of one class declare the same shader field twice. So a file has one texture
// coordinate set for land cover, `set` (1 when a land cover mesh also has an orthophoto's
// TEXCOORD_0, else 0), and the crops of one class raster its meshes carry (a terrain cut by the
// orthophoto's border, each part with its own crop) are merged into one raster (aligned texels:
// exact), the meshes' uvs remapped into it. Per mesh `raster` (null: no land cover) and `uvs`.
struct FileLandCover {
  int set = -1;  // -1: no land cover in the file
  std::vector<std::shared_ptr<const LandCoverRaster>> raster;
  std::vector<std::vector<float>> uvs;  // empty: the mesh's own landCoverUvs
  [[nodiscard]] const std::vector<float>& uvsOf(const Mesh& m, std::size_t i) const { return uvs[i].empty() ? m.landCoverUvs : uvs[i]; }
};
FileLandCover fileLandCover(const std::vector<Mesh>& meshes);

// The class raster as an 8-bit PNG (lossless: a texel's value is its class): single-channel for
// one layer, else RGB with layer i in channel i.
std::vector<std::uint8_t> landCoverPng(const LandCoverRaster& raster);

}  // namespace tg::gltfmeta
