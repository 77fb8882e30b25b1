#pragma once
// The assembled application: operation registry, output formats, source probing, and the
// check / build / graph pipeline the CLI (and end-to-end tests) call.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "graph/graph.hpp"
#include "io/sources.hpp"
#include "plugin/loader.hpp"
#include "scene/catalog.hpp"
#include "scene/scene.hpp"
#include "outputs/output.hpp"

namespace tg {

using Variables = std::map<std::string, std::string>;

class App {
 public:
  App();  // registers every operation and output format
  [[nodiscard]] const OperationRegistry& operations() const { return ops_; }
  [[nodiscard]] const OutputRegistry& outputs() const { return outputs_; }
  // Adds an output format (outputs/output.hpp) beside the built-in ones: validation, help, docs
  // and the schema then know it, and build() dispatches to it. Call before check/build.
  void addOutputFormat(OutputFormatDef def);
  [[nodiscard]] const Catalog& catalog() const { return catalog_; }

  // Parses and validates; all problems go to `diags`. probe=false skips reading source metadata.
  // External process blocks are checked too (cli/process.hpp): a program that is missing or not
  // allowed is a warning here and an error in build().
  Scene check(const std::filesystem::path& file, const Variables& vars, Diagnostics& diags, bool probe = true) const;

  // External processes: allowed for every program (`--allow-exec`), else only those in the user
  // configuration's "allow_exec" list (read at check/build time). Default: not allowed.
  void setAllowExec(bool allow) { allowExec_ = allow; }

  // Adds the operations of the plugins in `dirs` (plugin/loader.hpp; refusals are warnings in
  // `diags`). Call before check/build; `theatergen ops` and --help then list them with their file.
  void loadPlugins(const std::vector<std::filesystem::path>& dirs, const std::vector<std::filesystem::path>& explicitDirs,
                   Diagnostics& diags);
  [[nodiscard]] const std::vector<LoadedPlugin>& plugins() const { return plugins_; }
  // The plugin file that added `operation` (empty for built-in operations).
  [[nodiscard]] std::filesystem::path pluginOf(const std::string& operation) const;

  using OutputReport = tg::OutputReport;  // outputs/output.hpp
  // Incremental builds: what happened to each data node the outputs depend on.
  struct NodeReport {
    std::string id;
    // "rebuilt" (computed in this build), "reused" (read from the cache, or, with read = false,
    // its cache entry is current and no rewritten output needed it), "not needed" (every output
    // using it was up to date and it has no cache entry).
    std::string status;
    bool read = false;      // reused: its value was read from the cache
    std::string key;        // its cache key (graph/node_cache.hpp; entry <cacheDir>/nodes/<key>.tgc)
    double seconds = 0.0;   // rebuilt: computing time
    std::string reason;     // "skipped": why (its condition, or the skipped data it is made from)
    Json quality;           // its quality measures (graph/quality.hpp); null when it has none or was not needed
    Json decision;          // a `choose` node: {chosen, criterion, goal, candidates: [{id, value, measures}]}
  };
  // An output not written because its condition is false or every data it lists is skipped.
  struct SkippedOutput {
    std::filesystem::path file;
    std::string pointer, reason;
  };
  struct BuildReport {
    std::vector<OutputReport> outputs;
    std::vector<Evaluator::Timing> timings;
    std::vector<NodeReport> nodes;       // every node the outputs depend on, in declaration order
    std::vector<SkippedOutput> skipped;  // outputs not written (conditions, docs/language.md)
    std::filesystem::path cacheDir;      // empty when the build cache was off
    double seconds = 0.0;
    long peakRssKiB = 0;
    [[nodiscard]] Json toJson() const;
    [[nodiscard]] std::string toText() const;
  };
  // Checks, then evaluates what the outputs need and writes them under `outDir` (relative output
  // files resolve against it; default: the description's folder). Throws tg::Error (with every
  // diagnostic) when the description is invalid or a step fails; warnings go to `diags`.
  BuildReport build(const std::filesystem::path& file, const std::filesystem::path& outDir, const Variables& vars,
                    Diagnostics& diags) const;
  // What a build may do beyond the description: how geoserver sources reach their servers
  // (download cache folder, --offline; io/sources.hpp RemoteOptions).
  struct BuildOptions {
    RemoteOptions remote;
    // Incremental build (graph/node_cache.hpp, docs/incremental.md): reuse cached nodes and keep
    // up-to-date outputs. Off by default here (benchmarks and tests measure real work); the CLI
    // turns it on unless --no-cache.
    bool incremental = false;
    std::filesystem::path cacheDir;  // empty: <output folder>/.theatergen-cache
    int threads = 0;  // tiled outputs: worker threads (0 = every core)
    // The most the data values of one build may hold, bytes (graph/memory.hpp: each node is
    // estimated before it is read or computed); 0 = no limit. The CLI's default: defaultMaxMemory().
    std::uint64_t maxMemory = 0;
    // Tiled outputs: called after each tile (output file as written in the description).
    std::function<void(const std::string& output, const TileProgress&)> progress;
    // A share of a build spread over processes or machines (docs/cluster.md): with shards > 1,
    // only the 3DTILES outputs are written, and of them the tiles of share `shard` (0-based);
    // a build without shards then reuses those tiles and writes everything else.
    int shard = 0, shards = 1;
  };
  BuildReport build(const std::filesystem::path& file, const std::filesystem::path& outDir, const Variables& vars,
                    Diagnostics& diags, const BuildOptions& options) const;
  // 3/4 of the machine's memory: physical RAM, or the cgroup's limit (memory.max) when lower.
  static std::uint64_t defaultMaxMemory();
  // Checks the description and evaluates data `id` alone (what the simulation queries ask of a
  // theater: its full-resolution terrain), through the build cache of `options` when
  // incremental (a built output folder answers from its cache). `id` empty: the description's
  // only elevation data (an error naming the candidates when there are several). Sets
  // *chosen to the id evaluated. Throws tg::Error like build.
  DataValue evaluate(const std::filesystem::path& file, const std::string& id, const Variables& vars, Diagnostics& diags,
                     const BuildOptions& options, std::string* chosen = nullptr) const;

  // The data ids the Outputs name (each once, in their order) that carry buildings, roads or water:
  // made by addBuildingsToMesh, addRoadsToMesh or addWaterToMesh, or derived from one (what the simulation queries
  // take as the theater's model by default). Checks the description; throws tg::Error like build.
  std::vector<std::string> featureModels(const std::filesystem::path& file, const Variables& vars, Diagnostics& diags) const;

  // `theatergen graph --quality`: checks the description and measures every data that has
  // quality measures (not images or models), through the build cache of `options` when
  // incremental: {"nodes": [{id, status ("measured" or "skipped"), reason, quality, decision}]}.
  Json measure(const std::filesystem::path& file, const Variables& vars, Diagnostics& diags, const BuildOptions& options) const;

  // Text for `theatergen ops [NAME]` and docs/operations.md, generated from the declarations.
  [[nodiscard]] std::string operationsHelp(const std::string& name = {}) const;
  [[nodiscard]] std::string operationsMarkdown() const;

 private:
  Scene checkScene(const std::filesystem::path& file, const Variables& vars, Diagnostics& diags, bool probe, bool strictProcesses) const;
  // What writing the outputs of one build shares.
  struct OutputJob {
    const Scene& scene;
    const DataGraph& graph;
    Evaluator& eval;
    Diagnostics& diags;
    const BuildOptions& options;
    NodeCache* cache;                       // null without the build cache
    const std::string& code;                // the code identity (cache keys)
    const std::filesystem::path& description;
    const std::filesystem::path& base;      // the output folder relative files resolve against
  };
  OutputReport writeOutput(const OutputJob& job, const OutputDecl& out) const;
  // What evaluating the data of one checked description takes (build, evaluate, measure): its
  // evaluator (acquisitions through io, processes under the exec policy, effective source
  // CRSs), the memory budget of `options` and, when `cacheDir` is not empty, the build cache
  // there (with `code`, the code identity of its keys). Defined in app.cpp.
  struct Evaluation;
  [[nodiscard]] std::unique_ptr<Evaluation> startEvaluation(const Scene& scene, const DataGraph& graph, Diagnostics& diags,
                                                            const BuildOptions& options, const std::filesystem::path& cacheDir) const;
  OperationRegistry ops_;
  OutputRegistry outputs_;
  Catalog catalog_;
  bool allowExec_ = false;
  std::vector<LoadedPlugin> plugins_;
};

}  // namespace tg
