// Output format OBJ: a Wavefront .obj of the listed models with its .mtl and texture files beside
// it (export/obj.hpp), in the glTF's local frame (x = east, y = up, z = -north, metres around the
// origin), the georeference in `<name>.prj` and `<name>.obj.geo.json` (outputs/georef_sidecars.hpp).
#include <chrono>

#include "export/obj.hpp"
#include "outputs/georef_sidecars.hpp"
#include "outputs/output.hpp"
#include "outputs/scene_input.hpp"
#include "terrain/drape.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr const char* kObjAxes = "x=east, y=up, z=-north (metres)";

OutputSignature objSignature() {
  OutputSignature s = modelFormatSignature("OBJ");
  s.aliases = {"obj", "Wavefront", "WavefrontOBJ"};
  s.description =
      "Wavefront OBJ (.obj + .mtl + texture files beside it) for modelling and game tools: x=east y=up z=-north metres around an origin, "
      "objects terrain, buildings, roads (a group per mesh); the origin and CRS in <name>.<ext>.geo.json and <name>.prj";
  s.extensions = {".obj"};
  s.constraints.push_back(option("line_lift", OptionType::Number, "height of feature lines (OBJ `l` statements) draped on the terrain above it")
                              .def(0.5).range(0.0, std::nullopt).unit("m"));
  return s;
}

OutputReport writeObjOutput(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  const SceneInput in = prepareScene(c, rep, true);
  const Model& model = *in.model;
  const TextureEncoding te = textureEncoding(model, c.constraints, c.decl.constraints, false);
  ObjOptions o;
  o.textures = textureFiles(te);
  o.publish = Publish::WithBuild;
  const auto placement = placeFrame(c, model.frame, rep);
  const LocalFrame& f = model.frame;
  o.header = {"theatergen", std::string("axes: ") + kObjAxes + " around the origin",
              "origin: " + std::to_string(f.origin[0]) + " " + std::to_string(f.origin[1]) + " " + std::to_string(f.origin[2]) +
                  (f.crs.empty() ? std::string(" (no CRS)") : " in " + f.crs.epsgCode().value_or(f.crs.name())),
              "georeference: " + c.file.filename().string() + ".geo.json and " + fs::path(c.file).replace_extension(".prj").filename().string()};
  const auto tw = std::chrono::steady_clock::now();
  const ObjReport r = writeObj(model, c.file, o);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  std::vector<fs::path> files = {r.obj, r.mtl};
  for (const auto& t : r.textures) files.push_back(t.path);
  finishModelOutput(c, rep, in, files, placement, kObjAxes);
  return rep;
}

}  // namespace

OutputFormatDef objOutput() { return {objSignature(), writeObjOutput}; }

}  // namespace tg
