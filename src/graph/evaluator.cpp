#include "graph/graph.hpp"

#include <algorithm>
#include <chrono>

#include "graph/node_cache.hpp"

namespace tg {

const DataGraph& OpContext::graph() const { return eval.graph(); }
DataValue OpContext::get(const std::string& id) const { return eval.get(id); }

void OpContext::fail(const std::string& message, const std::string& hint) const {
  Diagnostic d;
  d.pointer = node.pointer;
  d.id = node.id;
  d.message = "operation " + node.operation + ": " + message;
  d.hint = hint;
  throw Error(d);
}

Evaluator::Evaluator(const DataGraph& graph, const OperationRegistry& ops, AcquireFn acquire, ProcessFn process)
    : graph_(graph), ops_(ops), acquire_(std::move(acquire)), process_(std::move(process)) {}

namespace {
// Adds the node's location to errors that do not have one, so every failure names its block.
Error locate(const Error& e, const DataNode& n) {
  Diagnostics out;
  for (Diagnostic d : e.diagnostics().items()) {
    if (d.pointer.empty()) d.pointer = n.pointer;
    if (d.id.empty()) d.id = n.id;
    out.add(d);
  }
  return Error(out);
}
}  // namespace

void Evaluator::setCache(NodeCache* cache) {
  nodeCache_ = cache;
  if (cache)
    cache->setDecider([this](const std::string& id) {
      const Decision* d = decision(id);
      return d ? d->chosen : std::string();
    });
}

std::optional<TerrainInfo> Evaluator::plannedTerrain(const std::string& id) const {
  const DataNode* n = graph_.find(id);
  if (!n || n->origin != DataNode::Origin::Operation) return std::nullopt;
  const OperationDef* def = ops_.find(n->operation);
  if (!def || !def->plannedTerrain) return std::nullopt;
  return def->plannedTerrain(*n);
}

DataValue Evaluator::get(const std::string& id) {
  if (auto it = cache_.find(id); it != cache_.end()) return it->second;
  const DataNode* node = graph_.find(id);
  if (!node) throw Error("data '" + id + "' is not declared", "declare it in Populate or Build before using it");
  if (std::find(inProgress_.begin(), inProgress_.end(), id) != inProgress_.end())
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, "data '" + id + "' depends on itself", {}});
  inProgress_.push_back(id);
  struct Pop {
    std::vector<std::string>& v;
    ~Pop() { v.pop_back(); }
  } pop{inProgress_};

  const OperationDef* opDef = node->origin == DataNode::Origin::Operation ? ops_.find(node->operation) : nullptr;
  if (opDef && !opDef->signature.criterionArg.empty()) {
    // A decision (`choose`): the chosen candidate's value, never cached under its own key (the
    // candidate's entry is the value; its key is what depends on the decision).
    DataValue chosen;
    try {
      if (auto why = skipped(id)) throw Error("'" + id + "' is skipped: " + *why, "an output should not list data that is skipped");
      const Decision* d = decision(id);
      if (!d || d->chosen.empty()) throw Error("no candidate to choose from");
      chosen = get(d->chosen);
    } catch (const Error& e) {
      throw locate(e, *node);
    }
    cache_[id] = chosen;
    return chosen;
  }
  if (auto why = skipped(id))
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, "'" + id + "' is skipped: " + *why,
                           "an output or operation should not use data that is skipped"});

  DataValue value;
  std::string cacheKey;
  try {
    if (budget_) budget_->check(id, [this](const std::string& x) { return cache_.count(x) > 0; });
    if (nodeCache_) {
      cacheKey = nodeCache_->key(id);
      std::string problem;
      if (auto hit = nodeCache_->load(cacheKey, &problem)) {
        reused_.push_back(id);
        cache_[id] = *hit;
        return *hit;
      }
      if (!problem.empty()) diags_.warning(node->pointer, id, problem + "; it was removed and '" + id + "' recomputed");
    }
    // Inputs first, so this node's own time excludes theirs.
    std::vector<DataValue> inputs;
    for (const auto& in : node->inputs) inputs.push_back(get(in));
    for (const auto& p : node->parents) get(p);
    const auto t0 = std::chrono::steady_clock::now();
    switch (node->origin) {
      case DataNode::Origin::Acquisition: {
        const SourceDecl* src = nullptr;
        for (const auto& s : graph_.scene().sources)
          if (s.id == node->acquisition->source) src = &s;
        if (!src) throw Error("source '" + node->acquisition->source + "' is not declared");
        value = acquire_(*node->acquisition, *src);
        break;
      }
      case DataNode::Origin::Operation: {
        const OperationDef* def = ops_.find(node->operation);
        if (!def) throw Error("unknown operation '" + node->operation + "'", "run `theatergen ops` for the list");
        OpContext ctx{*node, Args(node->args), std::move(inputs), *this, diags_};
        if (def->signature.inputs.size() > ctx.inputs.size())
          ctx.fail("needs " + std::to_string(def->signature.inputs.size()) + " input(s), got " + std::to_string(ctx.inputs.size()));
        for (std::size_t i = 0; i < def->signature.inputs.size(); ++i) {
          const DataKind want = def->signature.inputs[i];
          const DataKind got = kindOf(ctx.inputs[i]);
          if (want != DataKind::Any && want != got)
            ctx.fail("input '" + node->inputs[i] + "' is a " + toString(got) + ", expected a " + toString(want),
                     "give it data of the expected kind (see `theatergen ops " + def->signature.name + "`)");
        }
        value = def->run(ctx);
        break;
      }
      case DataNode::Origin::Process:
        if (!process_)
          throw Error(Diagnostic{Severity::Error, {}, node->pointer, id,
                                 "external process `" + node->operation + "` cannot run: no process runner was given to the evaluator",
                                 "build with `theatergen build`, which runs processes when allowed"});
        value = process_(*node, inputs);
        break;
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    timings_.push_back({id, dt});
  } catch (const Error& e) {
    throw locate(e, *node);
  } catch (const std::bad_alloc&) {
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, "out of memory while computing '" + id + "'",
                           "use a smaller bbox, a coarser resolution or adaptive meshing"});
  } catch (const std::exception& e) {
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, std::string("internal error: ") + e.what(), {}});
  }
  if (std::holds_alternative<std::monostate>(value))
    throw Error(Diagnostic{Severity::Error, {}, node->pointer, id, "produced no data", {}});
  if (nodeCache_) {
    try {
      nodeCache_->store(cacheKey, value);
    } catch (const std::exception& e) {
      diags_.warning(node->pointer, id, std::string("could not store '") + id + "' in the build cache: " + e.what(),
                     "check that the cache folder is writable, or build with --no-cache");
    }
  }
  cache_[id] = value;
  return value;
}

}  // namespace tg
