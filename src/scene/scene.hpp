#pragma once
// The description language (paper, section 3.1):  D = S+ A [A ∪ O]* E+
//
// A Scene is a parsed description: Sources (S), Populate acquisitions (A), Build operations (O,
// with nested `then` blocks flattened in declaration order) and Outputs (E). Every block keeps
// the JSON pointer it came from so diagnostics can point at it. Canonical key names and the
// Listing 1 aliases are documented in docs/language.md.
#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tg {

using Json = nlohmann::json;

struct SourceDecl {
  std::string id;
  enum class Type { Local, Geoserver } type = Type::Local;
  std::filesystem::path path;  // Local: resolved against the description's folder
  std::string format;          // GDAL driver short name or a common name ("GTiff", "XYZ", "Shapefile")
  std::string crs;             // as written: the default when the file has no CRS (io/source_crs.hpp)
  std::string url;             // Geoserver
  std::string protocol;        // Geoserver: WMS, WFS, WCS, WPS
  Json args = Json::object();
  std::string pointer;         // "/Sources/0"
  std::string overrideCrs;     // "override_crs" as written: forced over the file's own; empty = none
  bool trusted = false;        // "trusted": true: every acquisition of it is a reference for rmse_vs & co
};

struct AcquisitionDecl {
  std::string source;
  std::string id;
  std::optional<std::array<double, 4>> bbox;  // xmin, ymin, xmax, ymax in `crs` (or the source's)
  std::string crs;                            // empty = the source's CRS
  Json args = Json::object();
  std::string pointer;                        // "/Populate/0"
  bool trusted = false;                       // "trusted": true (or its source's): a reference for rmse_vs & co
};

struct OperationDecl {
  std::string id;
  std::string operation;            // internal operation name (O1); empty for external processes
  std::string process;              // external command line (O2); empty for internal operations
  std::vector<std::string> inputs;  // data ids; for nested blocks the parent's id comes first
  std::string result;               // O2: file the process writes
  std::string format;               // O2: format of `result`
  Json args = Json::object();
  std::string parent;               // id of the enclosing block for nested `then` operations
  std::string pointer;              // "/Build/0/then/1"
  std::string when = {};            // condition (scene/expr.hpp); empty = always; inherited by `then` blocks
  [[nodiscard]] bool external() const { return !process.empty(); }
};

struct OutputDecl {
  std::string format;               // "GLTF" (GLB or .gltf chosen by the file extension)
  std::vector<std::string> data;    // data ids to export together
  std::filesystem::path file;       // resolved against the output folder
  Json constraints = Json::object();
  std::string pointer;              // "/Outputs/0"
  std::string when = {};            // condition (scene/expr.hpp); empty = always
};

struct Scene {
  std::filesystem::path file;       // the description file (may be empty for in-memory text)
  std::filesystem::path baseDir;    // relative paths resolve against this
  std::vector<SourceDecl> sources;
  std::vector<AcquisitionDecl> acquisitions;
  std::vector<OperationDecl> operations;  // in declaration order, nested blocks after their parent
  std::vector<OutputDecl> outputs;
  // Variables after resolution (Variables block, then THEATERGEN_VAR_<name>, then overrides).
  std::map<std::string, std::string> variables;
  Json json;                        // the document as parsed, with ${name} substituted
};

}  // namespace tg
