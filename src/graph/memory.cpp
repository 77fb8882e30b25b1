// Memory estimates of data nodes (graph/memory.hpp).
#include "graph/memory.hpp"

#include <cstdio>
#include <set>

#include "graph/graph.hpp"

namespace tg {

std::string formatBytes(std::uint64_t bytes) {
  const char* units[] = {"bytes", "KiB", "MiB", "GiB", "TiB", "PiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024.0 && u < 5) {
    v /= 1024.0;
    ++u;
  }
  char buf[48];
  if (u == 0) std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
  else std::snprintf(buf, sizeof buf, v < 10 ? "%.2f %s" : (v < 100 ? "%.1f %s" : "%.0f %s"), v, units[u]);
  return buf;
}

MemoryBudget::MemoryBudget(const DataGraph& graph, const OperationRegistry& ops, AcquisitionEstimateFn estimate, std::uint64_t limitBytes)
    : graph_(graph), ops_(ops), acquisition_(std::move(estimate)), limit_(limitBytes) {}

const SizeEstimate& MemoryBudget::estimate(const std::string& id) {
  if (auto it = memo_.find(id); it != memo_.end()) return it->second;
  memo_[id] = SizeEstimate{};  // a cycle (refused by the evaluator) counts 0 here
  SizeEstimate e;
  if (const DataNode* n = graph_.find(id)) {
    if (n->origin == DataNode::Origin::Acquisition) {
      const SourceDecl* src = nullptr;
      for (const auto& s : graph_.scene().sources)
        if (s.id == n->acquisition->source) src = &s;
      if (src && acquisition_) {
        try {
          e = acquisition_(*n->acquisition, *src);
        } catch (const Error&) {
          e = SizeEstimate{};  // the acquisition itself will say what is wrong
        }
      }
      if (!e.known) e.basis = "size unknown before it is read";
    } else {
      e = estimateOperation(*n);
    }
  }
  return memo_[id] = e;
}

SizeEstimate MemoryBudget::estimateOperation(const DataNode& n) {
  SizeEstimate e;
  e.kind = n.kind;
  e.known = true;
  const OperationDef* def = n.origin == DataNode::Origin::Operation ? ops_.find(n.operation) : nullptr;
  const bool meshes = n.kind == DataKind::Model;
  for (const auto& in : n.inputs) {
    const SizeEstimate& p = estimate(in);
    e.known = e.known && p.known;
    if (meshes && p.kind == DataKind::Elevation) {
      // a terrain meshed from this raster: the grid mesh of its cells (or the adaptive working set)
      const bool adaptive = def && def->plannedTerrain && def->plannedTerrain(n).settings.mode == "adaptive";
      const std::uint64_t perCell = adaptive ? kAdaptiveMeshBytesPerCell : kGridMeshBytesPerCell;
      const std::uint64_t cells = p.bytes / 4;
      e.bytes += cells * perCell;
      e.basis = "the " + std::string(adaptive ? "adaptive" : "grid") + " terrain of '" + in + "': " + std::to_string(cells) + " cells at " +
                std::to_string(perCell) + " bytes each";
    } else {
      e.bytes += p.bytes;
    }
  }
  if (e.basis.empty()) e.basis = "about the size of its inputs";
  return e;
}

void MemoryBudget::check(const std::string& id, const std::function<bool(const std::string&)>& held) {
  if (limit_ == 0) return;
  // This node, its lineage not held yet, and everything held.
  std::set<std::string> counted;
  std::uint64_t total = estimate(id).bytes;
  std::uint64_t heldBytes = 0;
  counted.insert(id);
  for (const auto& a : graph_.ancestors(id))
    if (!held(a) && counted.insert(a).second) total += estimate(a).bytes;
  for (const auto& n : graph_.nodes())
    if (!counted.count(n.id) && held(n.id)) heldBytes += estimate(n.id).bytes;
  if (total + heldBytes <= limit_) return;

  const DataNode* node = graph_.find(id);
  const SizeEstimate& own = estimate(id);
  std::string message = "'" + id + "' would hold about " + formatBytes(own.bytes) + " (" + own.basis + ")";
  if (total > own.bytes) message += ", " + formatBytes(total) + " with the data it is made from";
  if (heldBytes > 0) message += ", " + formatBytes(total + heldBytes) + " with what the build already holds";
  message += ": more than --max-memory " + formatBytes(limit_);
  // The acquisitions it reads, for the hint.
  std::string reads;
  for (const auto& a : graph_.ancestors(id))
    if (const DataNode* an = graph_.find(a); an && an->origin == DataNode::Origin::Acquisition) reads += (reads.empty() ? "'" : ", '") + a + "'";
  if (node && node->origin == DataNode::Origin::Acquisition) reads = "'" + id + "'";
  std::string hint = "use a tiled output (3DTILES, or GLTF with \"tiles\"), which reads the elevation window by window";
  if (!reads.empty()) hint += ", or a smaller bbox or a coarser \"resolution\" on " + reads;
  hint += "; or raise --max-memory if the machine has the memory";
  Diagnostic d{Severity::Error, {}, node ? node->pointer : std::string(), id, message, hint};
  throw Error(d);
}

}  // namespace tg
