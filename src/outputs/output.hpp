#pragma once
// Output formats (paper section 3.1.4, the E blocks): each format is declared once, in its own
// file, and registered by one line in register_all.cpp, as operations are in src/ops.
//
// A declaration gives the format's name, aliases, file extensions and typed constraints (the
// same OptionSpec declarations as operation arguments: validation, `theatergen ops`,
// docs/operations.md and the JSON Schema all come from them) and its `write` entry point. The
// application (src/cli) only dispatches: it validates the constraints, resolves the file, checks
// the build cache and calls `write` with an OutputContext. Formats bind the language to the
// writers below them (export: glTF; tiles: 3D Tiles and GLB splits), the way GDAL's gdalalg_*
// bind arguments to the algorithms in alg/: writers take the data model and know nothing of
// descriptions, graphs or caches.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "data/height_sampler.hpp"
#include "graph/graph.hpp"
#include "scene/catalog.hpp"
#include "tiles/tiles.hpp"

namespace tg {

// What writing one output did (the build report's "outputs" rows).
struct OutputReport {
  std::filesystem::path file;
  std::string format;
  std::size_t triangles = 0, vertices = 0;
  std::uintmax_t bytes = 0;
  double maxError = 0.0;  // metres, measured (0 for full grids)
  std::string note;       // e.g. "re-meshed adaptively to meet max_triangles"
  double seconds = 0.0;   // writing the file (computing the data is in the build report's timings)
  bool reused = false;    // incremental build: the file on disk was up to date and not rewritten
  // Incremental build: the file may be kept whole next time when nothing it is made of changed.
  // False for outputs that resume their own work piece by piece instead (tiled outputs: tiles).
  bool recordable = true;
  std::string cacheKey;  // the output's build-cache key (set by the application; empty without the cache)
  // The other files of a recordable output (textures, sidecars): the build cache keeps the
  // output only while each is as written (size and mtime; `file` itself is hashed).
  std::vector<std::filesystem::path> otherFiles;
};

// An elevation data read window by window (io/sources.hpp openElevationSampler), or why not.
struct ElevationWindows {
  std::shared_ptr<HeightSampler> sampler;  // null: read it whole instead
  std::string whyNot;                      // when null, for the report
};

// Everything a format's write entry point sees.
struct OutputContext {
  const OutputSignature& signature;         // the format's declaration (its name, not the alias written)
  const OutputDecl& decl;                   // the E block (pointer, data ids, file as written, constraints as given)
  const Args& constraints;                  // validated against the format's declaration, defaults filled
  std::filesystem::path file;               // the output file, resolved against the output folder
  std::filesystem::path description;        // absolute path of the description (asset.extras write portablePath of it)
  const DataGraph& graph;                   // lineage of the listed data
  Evaluator& eval;                          // evaluates listed data (and plannedTerrain without evaluating)
  Diagnostics& diags;                       // warnings; errors are thrown as tg::Error
  int threads = 0;                          // tiled outputs: worker threads (0 = every core)
  std::function<void(const TileProgress&)> progress;  // tiled outputs: after each tile (may be empty)
  // What the output is made of (its build-cache key; empty without the cache): tiled outputs
  // resume an interrupted build only when it matches.
  std::string identity;
  // Opens elevation data `id` window by window when it is an acquisition that can be read so.
  std::function<ElevationWindows(const std::string& id)> openElevation;
  // A share of a sharded build (App::BuildOptions::shard): 3DTILES builds share `shard` of
  // `shards` of its tiles only (TilesetOptions::shard); 1 share = the whole output.
  int shard = 0, shards = 1;

  // "output GLTF" (the declared name), for messages.
  [[nodiscard]] std::string what() const;
  // Fails with the E block's pointer + `where` (e.g. "/data/1"), a data id, a message and a hint.
  [[noreturn]] void fail(const std::string& where, const std::string& id, const std::string& message, const std::string& hint) const;
  // {id: {lineage: [id, ancestors nearest first...], source_files: [...]}} for every listed data id
  // (source files as portablePath: no absolute path of this machine goes into a file), and
  // "quality": {id: measures} of every elevation, feature set or point cloud in the lineage
  // (graph/quality.hpp; evaluated, or read from the build cache's quality records).
  [[nodiscard]] Json lineage() const;
  // `p` as written into outputs: relative to the output file's folder when it lies inside it,
  // else its file name alone; URLs and relative paths as they are.
  [[nodiscard]] std::string portablePath(const std::filesystem::path& p) const;
};

using OutputWriteFn = std::function<OutputReport(const OutputContext&)>;

struct OutputFormatDef {
  OutputSignature signature;
  OutputWriteFn write;
};

class OutputRegistry {
 public:
  void add(OutputFormatDef def);
  // By the format's declared name (aliases are resolved by Catalog::findOutput). nullptr when unknown.
  [[nodiscard]] const OutputFormatDef* find(const std::string& format) const;
  [[nodiscard]] const std::vector<OutputFormatDef>& all() const { return defs_; }
  [[nodiscard]] std::vector<OutputSignature> signatures() const;

 private:
  std::vector<OutputFormatDef> defs_;
};

// Every built-in format, one line each (register_all.cpp).
void registerAllOutputs(OutputRegistry& registry);

// The "unlit" constraint of the formats that drape images (GLTF, 3DTILES): KHR_materials_unlit
// on the textured terrain (export/gltf.hpp GltfOptions::unlitTerrain). Default true.
OptionSpec unlitOption();

// The "compress" constraint of the formats that write glTF (export/gltf.hpp GltfOptions::compress:
// KHR_mesh_quantization + EXT_meshopt_compression, both required). On by default for 3DTILES (made
// for streaming viewers, which decode both: CesiumJS is tested, docs/tiles.md), off for GLTF (an
// interchange file: a required extension an importer lacks makes the whole file unreadable to it).
OptionSpec compressOption(bool byDefault);

// The "texture_fallback" constraint: with texture_format "webp", also embed the JPEG (PNG with
// alpha) for viewers without EXT_texture_webp (GltfOptions::webpFallback). Default true.
OptionSpec textureFallbackOption();

// One declaration per format file.
OutputFormatDef gltfOutput();     // gltf_output.cpp: GLB / .gltf, optionally split into N x M files
OutputFormatDef tilesetOutput();  // tileset_output.cpp: OGC 3D Tiles 1.1
OutputFormatDef objOutput();         // obj_output.cpp: Wavefront OBJ + MTL + textures
OutputFormatDef openflightOutput();  // openflight_output.cpp: OpenFlight 16.1 (OpenSceneGraph)
OutputFormatDef colladaOutput();     // collada_output.cpp: COLLADA 1.4.1
OutputFormatDef quantizedMeshOutput();  // quantized_mesh_output.cpp: quantized-mesh-1.0 terrain + image pyramid
OutputFormatDef geotiffOutput();    // geotiff_output.cpp: one elevation raster as a GeoTIFF
OutputFormatDef opendriveOutput();   // opendrive_output.cpp: ASAM OpenDRIVE 1.6 road networks

}  // namespace tg
