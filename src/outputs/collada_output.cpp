// Output format COLLADA: a COLLADA 1.4.1 document (.dae) of the listed models for modelling and
// game tools (Blender, SketchUp, Trian3D, RoadRunner, CityEngine; export/collada.hpp): nodes
// terrain, buildings, roads; textures beside it, linked by relative URIs; the georeference in
// <name>.prj / <name>.<ext>.geo.json (outputs/georef_sidecars.hpp).
#include <chrono>

#include "export/collada.hpp"
#include "outputs/georef_sidecars.hpp"
#include "outputs/scene_input.hpp"
#include "terrain/drape.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr const char* kDaeAxes = "x=east, y=north, z=up (metres)";

OutputSignature colladaSignature() {
  OutputSignature s = modelFormatSignature("COLLADA");
  s.aliases = {"Collada", "collada", "DAE", "dae"};
  s.description =
      "COLLADA 1.4.1 document (.dae): x=east y=north z=up (Z_UP) metres around an origin, nodes terrain, buildings, roads, texture files "
      "beside it; the origin and CRS in <name>.<ext>.geo.json and <name>.prj";
  s.extensions = {".dae"};
  return s;
}

OutputReport writeColladaOutput(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  const SceneInput in = prepareScene(c, rep, false);
  const Model& model = *in.model;
  const TextureEncoding te = textureEncoding(model, c.constraints, c.decl.constraints, false);
  ColladaOptions o;
  o.textures = textureFiles(te);
  o.publish = Publish::WithBuild;
  const auto placement = placeFrame(c, model.frame, rep);
  const auto tw = std::chrono::steady_clock::now();
  const ColladaReport r = writeCollada(model, c.file, o);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  std::vector<fs::path> files = {r.file};
  for (const auto& t : r.textures) files.push_back(t.path);
  finishModelOutput(c, rep, in, files, placement, kDaeAxes);
  return rep;
}

}  // namespace

OutputFormatDef colladaOutput() { return {colladaSignature(), writeColladaOutput}; }

}  // namespace tg
