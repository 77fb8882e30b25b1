#pragma once
// EXT_structural_metadata for the glTF writer (internal to src/export): property tables from mesh
// tables (3D Metadata Specification, "Binary Table Format"), and land cover as a property
// texture (docs/landscape.md "Land cover"): an enum of the classes (UINT8, value k = row k of
// the class table), a class "landcover_texel" with one ENUM property "class" read from channel
// 0 of a nearest-sampled single-channel PNG, and the class table as a property table whose row
// k holds the properties of class value k.
#include <deque>
#include <functional>
#include <map>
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

// What a land cover class table became: its texel class id and its property table index.
struct LandCoverTexture {
  std::string texelClass;
  int propertyTable = -1;
};

struct MetadataWriter {
  Json classes = Json::object();
  Json enums = Json::object();
  Json tables = Json::array();
  Json propertyTextures = Json::array();
  std::set<std::string> classIds;
  std::deque<std::vector<std::uint8_t>> blobs;  // alive until streamed

  // One class and one property table per mesh table: INT32 when every value fits, else INT64;
  // reals FLOAT64; missing values are the property's noData. Returns the table's index.
  int add(const PropertyTable& t, const ViewFn& addView);
  // The enum, texel class and property table of a land cover class table (once per table).
  LandCoverTexture addLandCover(const LandCoverRaster& raster, const ViewFn& addView);
  // A property texture of `texelClass` reading texture `textureIndex` through TEXCOORD_<texCoord>; returns its index.
  int addPropertyTexture(const std::string& texelClass, int textureIndex, int texCoord);
  // The schema (moves the classes and enums out).
  Json schema();
  [[nodiscard]] bool empty() const { return tables.empty() && propertyTextures.empty(); }

 private:
  std::map<const PropertyTable*, LandCoverTexture> landCoverClasses_;
};

// The class raster as a single-channel 8-bit PNG (lossless: a texel's value is its class).
std::vector<std::uint8_t> landCoverPng(const LandCoverRaster& raster);

}  // namespace tg::gltfmeta
