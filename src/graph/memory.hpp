#pragma once
// Memory estimates of data nodes before anything is read (issue 11: "a memory estimate for every
// node before it reads data, against --max-memory").
//
// The evaluator keeps every value it computed until the build ends, so what a build holds when it
// is about to compute a node is the values it already holds plus that node's own lineage that is
// not held yet. Before a node is computed (and before its inputs are), the evaluator adds up the
// estimates of those values and refuses the node when the sum passes the limit, naming the node,
// the estimate and what it is made of, with the ways out (a tiled output reads the elevation
// window by window and is never counted whole; a smaller bbox; a coarser resolution).
//
// Estimates are upper bounds of the values' own arrays, not of a process's total footprint:
// - acquisitions: given by the reader from headers alone (io/sources.hpp estimateAcquisition): raster cells of the
//   bbox window x 4 bytes (elevation, float) or x 4 (image, RGBA 8-bit), LAS points in the bbox
//   (the header's count times the bbox's share of its extent) x 33 bytes;
// - an operation making a terrain model from an elevation raster: the grid mesh of that raster,
//   kGridMeshBytesPerCell per cell (a vertex and two triangles per cell: position, normal, uv and
//   indices), kAdaptiveMeshBytesPerCell for adaptive meshing (its working arrays per cell);
// - any other operation or process: the sum of its inputs (a transform keeps their size).
// Unknown sizes (features, WFS answers, a plugin's reader) count 0 and are named as unknown.
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "core/size_estimate.hpp"
#include "scene/scene.hpp"

namespace tg {

struct DataNode;
class DataGraph;
class OperationRegistry;

// Estimates an acquisition from its source's headers (no data read). Provided by the io layer.
using AcquisitionEstimateFn = std::function<SizeEstimate(const AcquisitionDecl&, const SourceDecl&)>;

inline constexpr std::uint64_t kGridMeshBytesPerCell = 56;
inline constexpr std::uint64_t kAdaptiveMeshBytesPerCell = 24;

class MemoryBudget {
 public:
  // limitBytes: the most the values of one build may hold; 0 = no limit (nothing is estimated).
  MemoryBudget(const DataGraph& graph, const OperationRegistry& ops, AcquisitionEstimateFn estimate, std::uint64_t limitBytes);

  [[nodiscard]] std::uint64_t limit() const { return limit_; }
  // The estimate of one node's value (memoised).
  const SizeEstimate& estimate(const std::string& id);
  // Throws tg::Error (the node's pointer and id) when the values held plus `id` and its lineage
  // not held yet would pass the limit. `held(id)` says whether a value is already held.
  void check(const std::string& id, const std::function<bool(const std::string&)>& held);

 private:
  SizeEstimate estimateOperation(const DataNode& n);

  const DataGraph& graph_;
  const OperationRegistry& ops_;
  AcquisitionEstimateFn acquisition_;
  std::uint64_t limit_ = 0;
  std::map<std::string, SizeEstimate> memo_;
};

// "1.5 GiB", "300 MiB", "12 KiB", "512 bytes".
std::string formatBytes(std::uint64_t bytes);

}  // namespace tg
