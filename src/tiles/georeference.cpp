// The georeference of tiled and single-file outputs for extras and reports (tiles/tiles.hpp).
#include "tiles/tiles.hpp"

namespace tg {

Json georeferenceJson(const OperationInfo& op) {
  return {{"operation", op.name.empty() ? std::string("none (identity)") : op.name},
          {"accuracy_m", op.accuracy >= 0 && !op.ballpark ? Json(op.accuracy) : Json()},
          {"accuracy", op.accuracyText()},
          {"ballpark", op.ballpark},
          {"to", "EPSG:4979 (WGS 84 geographic 3D), then exactly to ECEF (EPSG:4978)"}};
}

std::string georeferenceWarning(const OperationInfo& op, const Crs& crs) {
  if (!op.worseThan(1.0)) return {};
  return "Georeference.InaccurateOperation: the most accurate operation PROJ has from " + crs.name() +
         " to WGS 84 for this area is '" + op.name + "' (accuracy " + op.accuracyText() +
         "): the output is placed on the globe only that well (every position goes through it, so parts agree with each other)";
}

}  // namespace tg
