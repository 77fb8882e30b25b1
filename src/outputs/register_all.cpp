#include "outputs/output.hpp"

namespace tg {

// Every built-in output format, one line each; a new format is one file and one line here.
void registerAllOutputs(OutputRegistry& registry) {
  registry.add(gltfOutput());
  registry.add(tilesetOutput());
  registry.add(objOutput());
  registry.add(openflightOutput());
  registry.add(colladaOutput());
  registry.add(quantizedMeshOutput());
  registry.add(opendriveOutput());
  registry.add(geotiffOutput());
}

}  // namespace tg
