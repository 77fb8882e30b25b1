// Output format GLTF: one glTF 2.0 file (.glb or .gltf) of the listed models, with an image draped
// on their terrain (paper 4.1 step "c", declared together at the output) and feature sets draped
// as lines (paper 4.2, figure 5); or, with the "tiles" constraint, the terrain split into N x M
// GLB files (paper Table 1, "Full zone split into 16 tiles"; tiles/tiles.hpp writeGlbSplit).
//
// The single file is made in the named phases of outputs/scene_input.hpp (read the listed data,
// fit the constraints, drape the image, drape the lines, merge the models), then written by the
// glTF writer.
#include <algorithm>
#include <chrono>
#include <utility>
#include <vector>

#include "core/strings.hpp"
#include "export/gltf.hpp"
#include "geo/globe_placement.hpp"
#include "outputs/output.hpp"
#include "outputs/scene_input.hpp"
#include "outputs/tiled_input.hpp"
#include "terrain/drape.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

OptionSpec gltfTilesOption() {
  return option("tiles", OptionType::IntegerList,
                "split the terrain into [columns, rows] files <name>_<col>_<row>.glb plus <name>_index.json (one number: square; empty = one file)")
      .range(1.0, 1024.0);
}

std::string tilesTakeTwo(std::size_t n) { return "\"tiles\" takes [columns, rows], got " + std::to_string(n) + " numbers"; }

OutputSignature gltfSignature() {
  OutputSignature gltf;
  gltf.format = "GLTF";
  gltf.aliases = {"GLB", "glTF", "gltf", "glb"};
  gltf.description = "glTF 2.0 scene (.glb binary or .gltf JSON), x=east y=up z=-north metres around an origin, georeference in asset.extras";
  gltf.extensions = {".glb", ".gltf"};
  gltf.constraints = sceneFitOptionSpecs();
  // Images listed in "data" are draped on the terrain of the models listed with them (paper 4.1 c).
  for (auto& o : textureOptionSpecs()) gltf.constraints.push_back(std::move(o));
  gltf.constraints.push_back(unlitOption());
  gltf.constraints.push_back(textureFallbackOption());
  gltf.constraints.push_back(compressOption(false));
  // Feature sets listed in "data" (lines, polygon outlines: e.g. contours) are draped on the terrain as glTF LINES.
  gltf.constraints.push_back(option("line_lift", OptionType::Number, "height of feature lines draped on the terrain above it")
                                 .def(0.5).range(0.0, std::nullopt).unit("m"));
  gltf.constraints.push_back(gltfTilesOption());
  gltf.checkConstraints = [](const Args& a, const std::string& pointer, const std::string& id, Diagnostics& d) {
    const auto t = a.integers("tiles");
    if (t.size() > 2) d.error(pointer + "/tiles", id, tilesTakeTwo(t.size()), "give two numbers");
  };
  gltf.tilesTerrain = [](const Args& a) { return !a.integers("tiles").empty(); };
  return gltf;
}

// One file: the phases of outputs/scene_input.hpp, then the glTF writer with the lineage in asset.extras.
OutputReport writeSingleFile(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  const SceneInput in = prepareScene(c, rep, true, true);
  const Model& merged = *in.model;
  GltfOptions go;
  go.binary = toLower(c.decl.file.extension().string()) != ".gltf";
  const TextureEncoding te = textureEncoding(merged, c.constraints, c.decl.constraints);
  go.textureFormat = te.format;
  go.jpegQuality = te.quality;
  go.maxTextureSize = te.maxSize;
  go.unlitTerrain = c.constraints.boolean("unlit");
  go.compress = c.constraints.boolean("compress");
  go.webpFallback = c.constraints.boolean("texture_fallback");
  go.extras["theatergen"] = {{"description", c.portablePath(c.description)}, {"data", c.lineage()}};
  if (const auto p = placeFrame(c, merged.frame, rep)) {
    Json g = georeferenceJson(p->operation);
    g["origin_lon_lat"] = {p->longitude, p->latitude};
    go.extras["georeference"] = g;
  }
  go.publish = Publish::WithBuild;
  const auto tw = std::chrono::steady_clock::now();
  writeGltf(merged, rep.file, go);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = merged.triangleCount();
  for (const auto& mesh : merged.meshes) rep.vertices += mesh.vertexCount();
  for (const auto& m : in.models) rep.maxError = std::max(rep.maxError, m->terrain.maxError);
  std::error_code ec;
  rep.bytes = fs::file_size(stagedPath(rep.file), ec);
  return rep;
}

// The terrain split into cols x rows GLB files with an index (tiles/tiles.hpp writeGlbSplit).
OutputReport writeSplit(const OutputContext& c, const std::vector<long long>& t) {
  const auto t0 = std::chrono::steady_clock::now();
  OutputReport rep;
  rep.format = c.signature.format;
  rep.recordable = false;  // the tiles resume themselves (records beside them)
  const TiledInput in = prepareTiled(c, false);
  rep.note = in.note;
  if (in.model && !in.model->instances.empty())
    c.diags.warning(c.decl.pointer + "/constraints/tiles", {}, c.what() + ": the instanced trees (addVegetation) are left out of the GLB split",
                    "write the model as one GLTF file or as 3DTILES, which carry them");
  if (t.size() > 2) c.fail("/constraints/tiles", {}, tilesTakeTwo(t.size()), "give two numbers");
  GlbSplitOptions o;
  static_cast<TilingCommon&>(o) = in.common;
  o.cols = static_cast<int>(t[0]);
  o.rows = static_cast<int>(t.size() > 1 ? t[1] : t[0]);
  o.maxError = in.leafBound;
  o.gltf.binary = toLower(c.file.extension().string()) != ".gltf";
  o.gltf.publish = Publish::WithBuild;  // no resume: every file of the split with the build
  const GlbSplitReport r = writeGlbSplit(*in.dem, o, c.file);
  rep.file = r.index;
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  rep.bytes = r.bytes;
  rep.maxError = r.maxError;
  rep.note += std::to_string(o.cols) + " x " + std::to_string(o.rows) + " files, index " + r.index.filename().string() + ". ";
  if (r.placed) {
    rep.note += "Georeference: '" + r.georef.name + "', accuracy " + r.georef.accuracyText() + ". ";
    if (const std::string w = georeferenceWarning(r.georef, in.dem->crs()); !w.empty()) c.diags.warning(c.decl.pointer, {}, w, kGeoreferenceHint);
  }
  if (in.common.image) rep.note += "'" + in.imageId + "' draped per tile. ";
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

OutputReport writeGltfOutput(const OutputContext& c) {
  const std::vector<long long> split = c.constraints.integers("tiles");
  const bool oneFile = split.empty() || (split.size() <= 2 && split.front() == 1 && split.back() == 1);
  return oneFile ? writeSingleFile(c) : writeSplit(c, split);
}

}  // namespace

OutputFormatDef gltfOutput() { return {gltfSignature(), writeGltfOutput}; }

}  // namespace tg
