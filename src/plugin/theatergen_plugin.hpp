#pragma once
// theatergen plugin API (paper section 5, "a plugin system to allow GIS or simulation
// communities to add any sources needed from data or operations"). See docs/plugins.md.
//
// A plugin is a shared library (CMake MODULE) in a plugin folder (`--plugins DIR`,
// $THEATERGEN_PLUGIN_PATH, default <exe dir>/../lib/theatergen/plugins). It exports ONE C
// function, found with dlsym, that returns a description of itself:
//
//   #include "plugin/theatergen_plugin.hpp"
//   static void registerAll(tg::PluginRegistrar& r) { r.addOperation(myOperation()); }
//   THEATERGEN_PLUGIN("example", "1.0", registerAll)
//
// theatergen reads the plugin's API version (and sizeof(OperationDef)) from the ELF section
// THEATERGEN_PLUGIN_SECTION of its file, which THEATERGEN_PLUGIN fills, BEFORE dlopen: a plugin
// built for another API version, or without that section, is refused (naming the file and both
// versions) without being loaded, so none of its code runs, not even its static constructors.
// Operations are declared exactly like built-in ones (src/ops/heightmap_to_mesh.cpp is the
// model): an OperationSignature (name, aliases, description, reference, input kinds, output
// kind, typed options) and a run function taking an OpContext. Their arguments are validated,
// documented (`theatergen ops`) and put in the JSON Schema like built-in ones.
//
// Linking: a plugin links the theatergen static libraries it uses (tg_graph and what it pulls:
// tg_scene, tg_data, tg_geo, tg_core; built with -fPIC) with -Wl,--exclude-libs,ALL, so its copy
// of that code stays private to it. The theatergen executable exports nothing. This works
// because nothing in those libraries is a process-wide singleton that the plugin would need to
// share: the registry is handed to the plugin by reference (through PluginRegistrar), data
// travels as std::shared_ptr of plain structs, errors as tg::Error (matched by type name across
// the boundary). The plugin must be built with the same compiler and standard library as
// theatergen (same headers: the API version guards the rest). Plugins are never unloaded.
#include <cstddef>
#include <cstdint>

#include "graph/graph.hpp"

// Bump when anything a plugin sees changes layout or meaning: OperationDef, OperationSignature,
// OptionSpec, OpContext, DataValue and the data structs, this header.
// 2: Model gained instances and landCover, Mesh landCover and its UVs, MeshRole::Water, ModelStep
// Water and LandCover, OperationSignature checkArgs, outputKindOfInputs and criterionArg.
// 3: LandCoverRaster holds layers (LandCoverLayer: classes and table) on its grid.
#define THEATERGEN_PLUGIN_API_VERSION 3

namespace tg {

// What a plugin may add. Implemented by theatergen (virtual: calls land in the host's code).
class PluginRegistrar {
 public:
  virtual ~PluginRegistrar() = default;
  // Adds an operation. A name or alias already taken (built-in or by another plugin) is refused
  // with a tg::Error naming both.
  virtual void addOperation(OperationDef def) = 0;
};

}  // namespace tg

extern "C" {
struct TheatergenPluginInfo {
  int apiVersion;                  // THEATERGEN_PLUGIN_API_VERSION the plugin was built with
  std::size_t operationDefSize;    // sizeof(tg::OperationDef) in the plugin (ABI guard)
  const char* name;                // short name, e.g. "example"
  const char* version;             // the plugin's own version (free text)
  void (*registerAll)(tg::PluginRegistrar&);  // adds the plugin's operations
};
}

// The API note: the content of the plugin file's ELF section THEATERGEN_PLUGIN_SECTION, read
// from the file before it is loaded (src/plugin/loader.cpp). Native byte order.
#define THEATERGEN_PLUGIN_SECTION ".theatergen_api"
#define THEATERGEN_PLUGIN_MAGIC "theatergen-api"
extern "C" {
struct TheatergenPluginApiNote {
  char magic[16];                  // THEATERGEN_PLUGIN_MAGIC, NUL-padded
  std::uint32_t apiVersion;        // THEATERGEN_PLUGIN_API_VERSION the plugin was built with
  std::uint32_t operationDefSize;  // sizeof(tg::OperationDef) in the plugin
};
}

// The exported entry's name (dlsym).
#define THEATERGEN_PLUGIN_ENTRY "theatergen_plugin"

// Defines the API note and the entry: THEATERGEN_PLUGIN("name", "version", register).
#define THEATERGEN_PLUGIN(NAME, VERSION, REGISTER) THEATERGEN_PLUGIN_FOR_API(NAME, VERSION, REGISTER, THEATERGEN_PLUGIN_API_VERSION)

// The same for a given API version (tests make plugins of another version with it).
#define THEATERGEN_PLUGIN_FOR_API(NAME, VERSION, REGISTER, API)                                                     \
  extern "C" __attribute__((visibility("default"), used, section(THEATERGEN_PLUGIN_SECTION)))                       \
  const TheatergenPluginApiNote theatergen_plugin_api = {THEATERGEN_PLUGIN_MAGIC, (API), sizeof(tg::OperationDef)}; \
  extern "C" __attribute__((visibility("default"))) const TheatergenPluginInfo* theatergen_plugin() {                \
    static const TheatergenPluginInfo info{(API), sizeof(tg::OperationDef), NAME, VERSION, REGISTER};               \
    return &info;                                                                                                   \
  }
