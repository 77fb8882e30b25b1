#pragma once
// The data model (paper section 2): a DAG of named data with lineage.
//
// Every data id of a description is a DataNode recording how it is made (acquisition, internal
// operation or external process), its arguments, its parents and, through them, the source
// files and bounding box it comes from. Nothing is read or computed when the graph is built;
// the Evaluator computes a node only when something asks for it, once.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "data/value.hpp"
#include "graph/memory.hpp"
#include "scene/catalog.hpp"
#include "scene/scene.hpp"

namespace tg {

struct DataNode {
  enum class Origin { Acquisition, Operation, Process };
  std::string id;
  Origin origin = Origin::Operation;
  std::string operation;               // operation name, process command line, or source id
  Json args = Json::object();          // validated arguments, defaults filled
  std::vector<std::string> inputs;     // positional inputs (data ids)
  std::vector<std::string> parents;    // inputs + data ids named in arguments
  std::vector<std::filesystem::path> sourceFiles;  // files its lineage reads (deduplicated)
  std::optional<Extent> bbox;          // the acquisition bbox its lineage was cut to
  std::string bboxCrs;
  DataKind kind = DataKind::Any;       // expected kind (from the declaration)
  std::string pointer;                 // where it is declared
  const AcquisitionDecl* acquisition = nullptr;
  const OperationDecl* declaration = nullptr;
};

class DataGraph {
 public:
  // Builds the graph of a validated scene (call validateScene first).
  static DataGraph fromScene(const Scene& scene, const Catalog& catalog);

  [[nodiscard]] const DataNode* find(const std::string& id) const;
  [[nodiscard]] const std::vector<DataNode>& nodes() const { return nodes_; }
  [[nodiscard]] const Scene& scene() const { return *scene_; }
  // All ancestors of `id`, nearest first (breadth-first), each once.
  [[nodiscard]] std::vector<std::string> ancestors(const std::string& id) const;
  // The nearest ancestor (or `id` itself) whose expected kind is `kind`.
  [[nodiscard]] std::optional<std::string> findInLineage(const std::string& id, DataKind kind) const;


  [[nodiscard]] std::string toText() const;  // indented tree per output
  [[nodiscard]] std::string toDot() const;   // Graphviz

 private:
  const Scene* scene_ = nullptr;
  std::vector<DataNode> nodes_;
  std::map<std::string, std::size_t> index_;
};

class Evaluator;
class NodeCache;

// What an operation implementation sees.
struct OpContext {
  const DataNode& node;
  Args args;
  std::vector<DataValue> inputs;  // evaluated positional inputs
  Evaluator& eval;
  Diagnostics& diags;             // warnings; errors are thrown as tg::Error

  [[nodiscard]] const DataGraph& graph() const;
  DataValue get(const std::string& id) const;  // evaluates another node
  // The first positional input as T, or a tg::Error naming the operation, the input and its kind.
  template <class T> std::shared_ptr<const T> input(std::size_t i) const;
  // Data `id` (evaluated) as T, or a tg::Error calling it `what` and naming its kind and `kind`.
  template <class T> std::shared_ptr<const T> data(const std::string& id, const std::string& what, DataKind kind) const;
  [[noreturn]] void fail(const std::string& message, const std::string& hint = {}) const;
};

using OperationFn = std::function<DataValue(OpContext&)>;

struct OperationDef {
  OperationSignature signature;
  OperationFn run;
  // Operations whose output is a terrain meshed from their first input and nothing else
  // (HeightMapToMesh): the terrain recipe (data/mesh.hpp TerrainInfo: source id, settings with
  // defaults applied; no measured error) the model will carry, known from the node before it
  // runs, so tiled outputs can read the elevation window by window instead of meshing the whole
  // area first. Null for every other operation.
  std::function<TerrainInfo(const DataNode&)> plannedTerrain = nullptr;
};

class OperationRegistry {
 public:
  void add(OperationDef def);
  [[nodiscard]] const OperationDef* find(const std::string& name) const;  // name or alias
  [[nodiscard]] const std::vector<OperationDef>& all() const { return defs_; }
  [[nodiscard]] std::vector<OperationSignature> signatures() const;

 private:
  std::vector<OperationDef> defs_;
};

// Reads an acquisition (source + bbox + crs) into data. Provided by the io layer.
using AcquireFn = std::function<DataValue(const AcquisitionDecl&, const SourceDecl&)>;
// Runs an external process node (O2, paper 3.1.3 formula 8) on its evaluated positional inputs
// and reads its result. Provided by the application (cli/process.hpp), so that this layer knows
// nothing of files, GDAL or spawning; without one, process nodes are refused.
using ProcessFn = std::function<DataValue(const DataNode&, const std::vector<DataValue>& inputs)>;

class Evaluator {
 public:
  Evaluator(const DataGraph& graph, const OperationRegistry& ops, AcquireFn acquire, ProcessFn process = nullptr);
  // Computes (once) and returns the data `id`. Throws tg::Error with the node's pointer and id.
  DataValue get(const std::string& id);
  [[nodiscard]] const DataGraph& graph() const { return graph_; }
  // The terrain recipe of `id` when its operation declares one (OperationDef::plannedTerrain),
  // without evaluating anything; nullopt otherwise.
  [[nodiscard]] std::optional<TerrainInfo> plannedTerrain(const std::string& id) const;
  [[nodiscard]] Diagnostics& diagnostics() { return diags_; }
  struct Timing { std::string id; double seconds; };
  // Nodes computed here, in completion order (not those read from the cache).
  [[nodiscard]] const std::vector<Timing>& timings() const { return timings_; }

  // Incremental builds (graph/node_cache.hpp): with a cache, get() first looks the node's key
  // up and returns the stored value without evaluating its inputs; computed values are stored.
  // A damaged entry is a warning and the node is recomputed; failing to store is a warning.
  // The cache must outlive the evaluator; null (the default) disables it.
  void setCache(NodeCache* cache);
  [[nodiscard]] NodeCache* cache() const { return nodeCache_; }
  // Memory limit (graph/memory.hpp): before a node is computed or read from the cache, and before
  // its inputs are, the estimate of what the build would then hold is checked against the budget's
  // limit; passing it is a tg::Error naming the node. Null (the default): no limit. The budget
  // must outlive the evaluator.
  void setMemoryBudget(MemoryBudget* budget) { budget_ = budget; }
  // Ids of the nodes whose value came from the cache (in the order they were read).
  [[nodiscard]] const std::vector<std::string>& reused() const { return reused_; }
  // Whether data `id` has been evaluated (or read from the cache) in this evaluator.
  [[nodiscard]] bool evaluated(const std::string& id) const { return cache_.count(id) > 0; }

  // Quality measures (graph/quality.hpp, graph/decisions.cpp): the measures of data `id`,
  // evaluating it (and the data marked "trusted" it is compared with) when not done yet;
  // memoised; null for images and models. `sourceCrs` tells the effective CRS of a source (the
  // file's own, io/source_crs.hpp) for the crs_accuracy of reprojecting acquisitions; without
  // one, only the CRS written in the source block is known.
  void setSourceCrs(std::function<std::string(const SourceDecl&)> sourceCrs) { sourceCrs_ = std::move(sourceCrs); }
  const Json& quality(const std::string& id);
  // One measure ("nodata_share", "rmse_vs:T"...); NaN when not available.
  double measure(const std::string& id, const std::string& measure);
  // Repairs, a quality measure of feature sets: operation `by` repaired `n` invalid geometries of
  // feature set `features` (GEOS MakeValid). Reported in the features' measures as "repaired"
  // (the sum over the operations made from it) and "repaired_by" {by: n}; stored beside `by`'s
  // build-cache entry, so a build that reuses `by` reports them too.
  void noteRepaired(const std::string& features, const std::string& by, std::size_t n);
  // The data ids marked "trusted" (their Populate block or its source), in declaration order.
  [[nodiscard]] std::vector<std::string> trustedIds() const;

  // Decisions (`choose`: an operation whose signature has a criterionArg): the candidates (its
  // positional inputs that are not skipped), each with the criterion's value, and the one
  // chosen (the least, or with "goal": "maximise" the greatest; NaN never wins unless every
  // value is NaN; ties: the first). Null when `id` is no decision. Memoised.
  struct Decision {
    std::string chosen;
    std::string criterion, goal;
    std::vector<std::pair<std::string, double>> values;  // candidate -> criterion value
  };
  const Decision* decision(const std::string& id);
  // Conditions ("when", scene/expr.hpp): why data `id` is skipped (its condition is false, or a
  // data it is made from is skipped), nullopt when it is not. Memoised.
  std::optional<std::string> skipped(const std::string& id);
  // Evaluates a condition of the block at `pointer` (`id` for messages); "" = true.
  bool condition(const std::string& when, const std::string& pointer, const std::string& id, std::string* why = nullptr);

 private:
  const DataGraph& graph_;
  const OperationRegistry& ops_;
  AcquireFn acquire_;
  ProcessFn process_;
  std::map<std::string, DataValue> cache_;
  std::vector<std::string> inProgress_;
  Diagnostics diags_;
  std::vector<Timing> timings_;
  NodeCache* nodeCache_ = nullptr;
  MemoryBudget* budget_ = nullptr;
  std::vector<std::string> reused_;
  std::function<std::string(const SourceDecl&)> sourceCrs_;
  std::map<std::string, Json> quality_;
  std::map<std::string, Decision> decisions_;
  std::map<std::string, std::optional<std::string>> skipped_;
  std::vector<std::string> measuring_;
  std::map<std::string, std::map<std::string, std::size_t>> repairsBy_;  // operation -> features -> repaired
  void addRepairs(const std::string& features, Json& q);
};

template <class T> std::shared_ptr<const T> OpContext::input(std::size_t i) const {
  if (i < inputs.size())
    if (auto p = std::get_if<std::shared_ptr<const T>>(&inputs[i])) return *p;
  const std::string got = i < inputs.size() ? toString(kindOf(inputs[i])) : "nothing";
  const std::string name = i < node.inputs.size() ? node.inputs[i] : std::string("#") + std::to_string(i);
  fail("input '" + name + "' is " + got + ", not the expected kind",
       "give this operation data of the kind it takes (see `theatergen ops " + node.operation + "`)");
}

template <class T>
std::shared_ptr<const T> OpContext::data(const std::string& id, const std::string& what, DataKind kind) const {
  const DataValue v = get(id);
  if (auto p = std::get_if<std::shared_ptr<const T>>(&v)) return *p;
  fail(what + " '" + id + "' is a " + toString(kindOf(v)) + ", not a " + toString(kind),
       node.operation + " needs " + toString(kind) + " there");
}

// How a node was made, for messages: "HeightMapToMesh", "an acquisition from source 'S'", ...
std::string madeBy(const DataNode& n);

}  // namespace tg
