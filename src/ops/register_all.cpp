#include "ops/registry.hpp"

namespace tg {

void registerAllOperations(OperationRegistry& registry) {
  registry.add(heightMapToMeshOperation());
  registry.add(flattenTerrainOperation());
  registry.add(addBuildingsToMeshOperation());
  registry.add(textureMeshOperation());
  registry.add(pointCloudToDemOperation());
  registry.add(addRoadsToMeshOperation());
  registry.add(conformTerrainToRoadsOperation());
  registry.add(extractRoadsFromLidarOperation());
  registry.add(fuseElevationOperation());
  registry.add(addWaterToMeshOperation());
  registry.add(addVegetationOperation());
  registry.add(addLandCoverOperation());
  registry.add(chooseOperation());
}

}  // namespace tg
