#pragma once
// Every internal operation, registered by one explicit line each in register_all.cpp.
#include "graph/graph.hpp"

namespace tg {

void registerAllOperations(OperationRegistry& registry);

// One declaration per operation file (name, description, typed options, implementation).
OperationDef heightMapToMeshOperation();
OperationDef flattenTerrainOperation();
OperationDef addBuildingsToMeshOperation();
OperationDef textureMeshOperation();
OperationDef pointCloudToDemOperation();
OperationDef addRoadsToMeshOperation();
OperationDef conformTerrainToRoadsOperation();
OperationDef extractRoadsFromLidarOperation();
OperationDef fuseElevationOperation();
OperationDef addWaterToMeshOperation();
OperationDef addVegetationOperation();
OperationDef addLandCoverOperation();
OperationDef chooseOperation();

}  // namespace tg
