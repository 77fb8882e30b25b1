#pragma once
// Internal to tg_scene: the keys of each block of the language and their aliases (paper
// Listing 1 spellings), shared by the parser, the validator and the JSON Schema generator.
#include <string>
#include <vector>

namespace tg::scene_keys {

struct Key {
  std::string name;                  // canonical
  std::vector<std::string> aliases;  // accepted spellings
  std::string description;           // for the JSON Schema
};

inline const std::vector<std::string>& blockNames() {
  static const std::vector<std::string> v = {"Variables", "Sources", "Populate", "Build", "Outputs"};
  return v;
}

inline const std::vector<Key>& sourceKeys() {
  static const std::vector<Key> v = {
      {"id", {}, "unique id of the source"},
      {"type", {}, "localAccess (file) or geoserver (OGC web service)"},
      {"path", {"address"}, "local file, relative to the description's folder"},
      {"format", {}, "file format (GDAL driver or common name: GTiff, XYZ, Shapefile, GML, GPKG, PNG...)"},
      {"crs", {}, "CRS of the data when the file has none (EPSG:3946, WKT, PROJ string); a file's own CRS wins over it, "
                  "with a warning when they differ; geoserver: the CRS to ask for"},
      {"override_crs", {}, "local files: CRS forced over the file's own (a file whose CRS is wrong), without a warning"},
      {"url", {}, "geoserver: service URL"},
      {"protocol", {}, "geoserver: WMS, WFS, WCS or WPS"},
      {"args", {}, "free-form extra arguments"},
      {"trusted", {}, "true: its acquisitions are references that rmse_vs:<id> and the other *_vs measures compare with"},
  };
  return v;
}

inline const std::vector<Key>& acquisitionKeys() {
  static const std::vector<Key> v = {
      {"source", {}, "id of a declared source"},
      {"id", {"newData_id"}, "new data id"},
      {"bbox", {}, "[xmin, ymin, xmax, ymax] in crs (or the source's CRS)"},
      {"crs", {}, "CRS of bbox and of the acquired data; empty = the source's"},
      {"args", {}, "acquisition arguments"},
      {"trusted", {}, "true: a reference that rmse_vs:<id> and the other *_vs measures compare with"},
  };
  return v;
}

inline const std::vector<Key>& operationKeys() {
  static const std::vector<Key> v = {
      {"operation", {}, "internal operation name (O1)"},
      {"process", {"pAdress", "pAddress"}, "external command line (O2)"},
      {"input", {"origData_id"}, "data id or array of data ids declared earlier"},
      {"id", {"newData_id"}, "new data id"},
      {"result", {"pResult"}, "process: file the command writes, relative to the description's folder"},
      {"format", {}, "process: format of the result file"},
      {"args", {}, "operation arguments"},
      {"then", {}, "nested operations taking this block's data as first input"},
      {"when", {}, "condition over variables and quality measures; false: the block (and what only it feeds) is skipped"},
  };
  return v;
}

inline const std::vector<Key>& outputKeys() {
  static const std::vector<Key> v = {
      {"format", {}, "output format (GLTF...)"},
      {"data", {}, "data id or array of data ids to export"},
      {"file", {"filename"}, "output file, relative to the output folder"},
      {"constraints", {}, "format constraints"},
      {"when", {}, "condition over variables and quality measures; false: the output is not written"},
  };
  return v;
}

// The spelling of `canonical` among `keys` including aliases.
inline std::vector<std::string> spellings(const std::vector<Key>& keys, const std::string& canonical) {
  for (const auto& k : keys)
    if (k.name == canonical) {
      std::vector<std::string> out = {k.name};
      out.insert(out.end(), k.aliases.begin(), k.aliases.end());
      return out;
    }
  return {canonical};
}

inline const std::vector<std::string>& localTypeNames() {
  static const std::vector<std::string> v = {"localAccess", "local", "file"};
  return v;
}
inline const std::vector<std::string>& geoserverTypeNames() {
  static const std::vector<std::string> v = {"geoserver", "remote"};
  return v;
}
inline const std::vector<std::string>& protocols() {
  static const std::vector<std::string> v = {"WMS", "WFS", "WCS", "WPS"};
  return v;
}

}  // namespace tg::scene_keys
