// The single-file model outputs' input phases (outputs/scene_input.hpp), shared by GLTF, OBJ,
// OPENFLIGHT and COLLADA.
#include "outputs/scene_input.hpp"
#include "data/instances.hpp"

#include <algorithm>
#include <utility>

#include "terrain/drape.hpp"
#include "terrain/feature_lines.hpp"
#include "terrain/terrain_mesh.hpp"
#include "tiles/tiles.hpp"

namespace tg {

namespace {

// The listed data, by kind: models (their ids beside), one image, feature sets to drape as lines.
struct Listed {
  std::vector<std::shared_ptr<const Model>> models;
  std::vector<std::string> modelIds;
  std::vector<std::pair<std::size_t, std::shared_ptr<const Image>>> images;            // index in data, image
  std::vector<std::pair<std::size_t, std::shared_ptr<const FeatureSet>>> featureSets;  // draped as lines
};

Listed readListed(const OutputContext& c, bool lines) {
  Listed l;
  const auto& data = c.decl.data;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const std::string& id = data[i];
    const DataValue v = c.eval.get(id);
    if (const auto* image = std::get_if<std::shared_ptr<const Image>>(&v)) {
      l.images.emplace_back(i, *image);
      continue;
    }
    if (const auto* fs = std::get_if<std::shared_ptr<const FeatureSet>>(&v)) {
      if (!lines)
        c.fail("/data/" + std::to_string(i), id, c.what() + " does not drape feature sets as lines; '" + id + "' is a feature set",
               "drop it here, or write it with a GLTF or OBJ output");
      l.featureSets.emplace_back(i, *fs);
      continue;
    }
    const auto* model = std::get_if<std::shared_ptr<const Model>>(&v);
    if (!model)
      c.fail("/data/" + std::to_string(i), id,
             c.what() + " takes mesh models (and images and feature sets to drape on their terrain); '" + id + "' is a " + toString(kindOf(v)),
             "mesh it first, e.g. with HeightMapToMesh");
    l.models.push_back(*model);
    l.modelIds.push_back(id);
  }
  if (!l.images.empty() && l.models.empty())
    c.fail("/data", data[l.images.front().first], c.what() + " has an image but no mesh model to drape it on",
           "list the terrain with it, e.g. \"data\": [\"TerrainMesh\", \"" + data[l.images.front().first] + "\"]");
  if (l.images.size() > 1)
    c.fail("/data/" + std::to_string(l.images[1].first), data[l.images[1].first],
           c.what() + " drapes one image on its terrain, got " + std::to_string(l.images.size()),
           "keep one image here; drape others on their own models with textureMesh");
  return l;
}

// A model that is its terrain alone, as meshed (its history is the meshing step that made this
// very data id): the output may re-mesh it from its recipe without losing anything.
bool isBareTerrain(const Model& m, const std::string& id) {
  return m.steps.size() == 1 && m.steps.front().kind == ModelStep::Kind::Meshed && m.steps.front().id == id && !m.terrain.source.empty();
}

// Constraints: re-mesh bare terrains adaptively from their recipe to fit the budget / error bound.
void fitConstraints(const OutputContext& c, Listed& l, OutputReport& rep) {
  const std::size_t budget = static_cast<std::size_t>(c.constraints.integer("max_triangles"));
  const double maxError = c.constraints.number("max_error");
  std::size_t total = 0;
  for (const auto& m : l.models) total += m->triangleCount();
  for (std::size_t i = 0; i < l.models.size(); ++i) {
    const Model& m = *l.models[i];
    const bool overBudget = budget > 0 && total > budget;
    const bool overError = maxError > 0 && m.terrain.mode == "adaptive" && m.terrain.maxError > maxError;
    if (!overBudget && !overError) continue;
    if (!isBareTerrain(m, l.modelIds[i])) continue;
    const std::string& id = l.modelIds[i];
    const auto raster = std::get<std::shared_ptr<const ElevationRaster>>(c.eval.get(m.terrain.source));
    TerrainMeshSettings s;
    s.mode = "adaptive";
    s.name = id;
    s.maxError = maxError;
    const std::size_t others = total - m.triangleCount();
    if (budget > 0) s.maxTriangles = budget > others ? budget - others : 1;
    auto remeshed = meshTerrain(*raster, s);
    rep.note += "'" + id + "' re-meshed adaptively (" + std::to_string(m.triangleCount()) + " -> " + std::to_string(remeshed->triangleCount()) +
                " triangles, measured error " + std::to_string(remeshed->terrain.maxError) + " m). ";
    if (maxError > 0 && remeshed->terrain.maxError > maxError + 1e-9)
      c.fail("/constraints", id,
             "cannot meet max_error " + std::to_string(maxError) + " m within max_triangles " + std::to_string(budget) + " (best: " +
                 std::to_string(remeshed->terrain.maxError) + " m)",
             "raise max_triangles or max_error");
    total = others + remeshed->triangleCount();
    l.models[i] = std::move(remeshed);
  }
  if (budget > 0 && total > budget)
    c.fail("/constraints/max_triangles", {},
           "the exported data have " + std::to_string(total) + " triangles, over max_triangles " + std::to_string(budget),
           "only terrains made by HeightMapToMesh can be re-meshed to fit; raise the limit");
}

bool hasTerrain(const Model& m) {
  return std::any_of(m.meshes.begin(), m.meshes.end(), [](const Mesh& x) { return x.role == MeshRole::Terrain; });
}

// Texturing at export: the image is draped on the Terrain meshes of every model listed.
void drapeListedImage(const OutputContext& c, Listed& l, OutputReport& rep) {
  if (l.images.empty()) return;
  const auto& [index, image] = l.images.front();
  const std::string& imageId = c.decl.data[index];
  const std::string where = "/data/" + std::to_string(index);
  DrapeOptions opt;
  opt.maxSize = static_cast<int>(c.constraints.integer("texture_max_size"));
  opt.format = c.constraints.string("texture_format");
  opt.quality = static_cast<int>(c.constraints.integer("texture_quality"));
  for (std::size_t i = 0; i < l.models.size(); ++i) {
    if (!hasTerrain(*l.models[i])) continue;
    DrapeStats stats;
    try {
      l.models[i] = drapeImage(*l.models[i], *image, opt, &stats);
    } catch (const Error& e) {
      throw drapeError(e, c.what() + ": cannot drape '" + imageId + "' on '" + l.modelIds[i] + "'", c.decl.pointer + where, imageId);
    }
    drapeWarnings(stats, imageId, c.decl.pointer + where, imageId, c.diags);
    rep.note += drapeNote(stats, imageId, l.modelIds[i]);
  }
  if (rep.note.find("draped") == std::string::npos)
    c.fail("/data", imageId, c.what() + ": none of the models listed has a terrain mesh to drape '" + imageId + "' on",
           "list a terrain made by HeightMapToMesh (or derived from one)");
}

// Feature sets: their lines and polygon outlines draped on the first model with a terrain.
void drapeListedLines(const OutputContext& c, Listed& l, OutputReport& rep) {
  for (const auto& [index, features] : l.featureSets) {
    const std::string& fid = c.decl.data[index];
    const std::string where = "/data/" + std::to_string(index);
    auto target = std::find_if(l.models.begin(), l.models.end(), [](const auto& m) { return hasTerrain(*m); });
    if (target == l.models.end())
      c.fail(where, fid, c.what() + " has feature set '" + fid + "' but no terrain model to drape it on",
             "list the terrain with it, e.g. \"data\": [\"TerrainMesh\", \"" + fid + "\"]");
    LineDrapeOptions lo;
    lo.lift = c.constraints.number("line_lift");
    LineDrapeStats ls;
    auto withLines = std::make_shared<Model>(**target);
    try {
      withLines->meshes.push_back(drapeFeatureLines(*withLines, *features, fid, lo, &ls));
    } catch (const Error& e) {
      throw drapeError(e, c.what() + ": cannot drape '" + fid + "' as lines", c.decl.pointer + where, fid);
    }
    if (ls.offTerrain > 0)
      c.diags.warning(c.decl.pointer + where, fid, std::to_string(ls.offTerrain) + " vertices of '" + fid + "' lie outside the terrain and were dropped");
    rep.note += "'" + fid + "' draped as " + std::to_string(ls.segments) + " line segments (" + std::to_string(ls.lines) + " lines). ";
    *target = std::move(withLines);
  }
}

// Brings every model into the frame of the first (same CRS required; origins may differ).
// A single model is passed through without a copy.
std::shared_ptr<const Model> mergeModels(const OutputContext& c, const Listed& l) {
  const auto& models = l.models;
  const auto& ids = l.modelIds;
  if (models.size() == 1) return models.front();
  auto result = std::make_shared<Model>(*models.front());
  Model& merged = *result;
  for (std::size_t i = 1; i < models.size(); ++i) {
    const Model& m = *models[i];
    if (!m.frame.crs.equivalentTo(merged.frame.crs))
      c.fail("/data", ids[i], "'" + ids[i] + "' is in " + m.frame.crs.name() + " but '" + ids[0] + "' is in " + merged.frame.crs.name(),
             "acquire both in the same CRS (set \"crs\" on the Populate blocks)");
    const double dx = (m.frame.origin[0] - merged.frame.origin[0]) * merged.frame.unit;
    const double dy = (m.frame.origin[1] - merged.frame.origin[1]) * merged.frame.unit;
    const double dz = (m.frame.origin[2] - merged.frame.origin[2]) * merged.frame.vunit;
    for (Mesh mesh : m.meshes) {
      for (std::size_t v = 0; v + 2 < mesh.positions.size(); v += 3) {
        mesh.positions[v] = static_cast<float>(mesh.positions[v] + dx);
        mesh.positions[v + 1] = static_cast<float>(mesh.positions[v + 1] + dy);
        mesh.positions[v + 2] = static_cast<float>(mesh.positions[v + 2] + dz);
      }
      merged.meshes.push_back(std::move(mesh));
    }
    for (const auto& set : m.instances) {  // instanced trees... moved to the first model's frame as the meshes are
      auto moved = std::make_shared<InstanceSet>(*set);
      for (Instance& in : moved->instances) in.position = {in.position[0] + dx, in.position[1] + dy, in.position[2] + dz};
      merged.instances.push_back(std::move(moved));
    }
    merged.frame.extent.expand(m.frame.extent);
  }
  return result;
}


// For formats without instancing or per-texel metadata: instances drawn as geometry (the
// "instances" constraint: the coarse or fine prototypes, or none), land cover left out with a
// warning. The model is copied only when it has either.
std::shared_ptr<const Model> flattenForPlainFormat(const OutputContext& c, std::shared_ptr<const Model> model, OutputReport& rep) {
  const bool landCover = std::any_of(model->meshes.begin(), model->meshes.end(), [](const Mesh& m) { return m.landCover != nullptr; });
  if (model->instances.empty() && !landCover) return model;
  auto out = std::make_shared<Model>(*model);
  if (landCover) {
    for (Mesh& m : out->meshes) {
      m.landCover = nullptr;
      m.landCoverUvs.clear();
    }
    c.diags.warning(c.decl.pointer, {}, c.what() + ": the land cover (addLandCover) is left out: " + c.signature.format + " has no per-texel metadata",
                    "write it as GLTF or 3DTILES (EXT_structural_metadata property texture)");
  }
  const std::string how = c.constraints.string("instances");
  std::size_t count = 0, triangles = 0;
  for (const auto& set : model->instances) {
    count += set->instances.size();
    if (how == "none") continue;
    for (Mesh& m : expandInstances(*set, how == "fine" ? InstanceDetail::Fine : InstanceDetail::Coarse)) {
      triangles += m.triangleCount();
      out->meshes.push_back(std::move(m));
    }
  }
  out->instances.clear();
  if (count == 0) return out;
  if (how == "none")
    rep.note += std::to_string(count) + " instances (trees) left out (\"instances\": \"none\"). ";
  else
    rep.note += std::to_string(count) + " instances (trees) drawn as geometry with their " + how + " models (" + std::to_string(triangles) + " triangles). ";
  const auto maxTriangles = static_cast<std::size_t>(c.constraints.integer("max_triangles"));
  if (maxTriangles > 0 && out->triangleCount() > maxTriangles)
    c.diags.warning(c.decl.pointer + "/constraints/max_triangles", {},
                    c.what() + ": the trees drawn as geometry (" + std::to_string(triangles) + " triangles) take the file to " +
                        std::to_string(out->triangleCount()) + " triangles, over max_triangles " + std::to_string(maxTriangles),
                    "set \"instances\" to \"coarse\" or \"none\", or raise max_triangles");
  return out;
}

}  // namespace

SceneInput prepareScene(const OutputContext& c, OutputReport& rep, bool lines, bool instancing) {
  Listed l = readListed(c, lines);
  fitConstraints(c, l, rep);
  drapeListedImage(c, l, rep);
  drapeListedLines(c, l, rep);
  SceneInput s;
  s.model = mergeModels(c, l);
  if (!instancing) s.model = flattenForPlainFormat(c, s.model, rep);
  s.models = std::move(l.models);
  return s;
}

std::vector<OptionSpec> sceneFitOptionSpecs() {
  return {
      option("max_triangles", OptionType::Integer, "largest triangle count of the file; terrains are re-meshed adaptively to fit (0 = unlimited)").def(0).range(0.0, 4.0e9),
      option("max_error", OptionType::Number, "bound of the terrains this output re-meshes from their elevation raster: an adaptive terrain measured above it is re-meshed to it (0 = no bound: terrains are re-meshed only to meet max_triangles)").def(0.0).range(0.0, std::nullopt).unit("m"),
  };
}

TextureEncoding textureEncoding(const Model& model, const Args& constraints, const Json& given, bool webp) {
  TextureEncoding e;
  e.maxSize = static_cast<int>(constraints.integer("texture_max_size"));
  e.quality = static_cast<int>(constraints.integer("texture_quality"));
  const std::string format = constraints.string("texture_format");
  const bool qualityGiven = given.is_object() && given.contains("texture_quality");
  if (format != "auto") {
    e.format = format;
    return e;
  }
  bool anyPng = false, anyWebp = false, any = false;
  int quality = 0;
  for (const Mesh& m : model.meshes) {
    if (!m.texture || m.uvs.empty()) continue;
    any = true;
    std::string wanted = resolveTextureFormat(m.texture->encoding.empty() ? "auto" : m.texture->encoding, *m.texture);
    if (wanted == "webp" && !webp) wanted = resolveTextureFormat("auto", *m.texture);
    anyPng = anyPng || wanted == "png";
    anyWebp = anyWebp || wanted == "webp";
    if (quality == 0 && m.texture->encodingQuality > 0) quality = m.texture->encodingQuality;
  }
  if (!any) return e;
  e.format = anyWebp ? "webp" : anyPng ? "png" : "jpeg";
  if (!qualityGiven && quality > 0) e.quality = quality;
  return e;
}

OutputSignature modelFormatSignature(const std::string& format) {
  OutputSignature s;
  s.format = format;
  s.constraints = sceneFitOptionSpecs();
  for (auto& o : textureOptionSpecs()) s.constraints.push_back(std::move(o));
  s.constraints.push_back(enumOption("instances", {"coarse", "fine", "none"},
                                     "instanced models (addVegetation's trees), which this format cannot instance: drawn as geometry, "
                                     "each copy of the coarse (8 triangles) or fine (100-150 triangles) model, or left out")
                              .def("coarse"));
  s.checkConstraints = [format](const Args& a, const std::string& pointer, const std::string& id, Diagnostics& d) {
    if (a.string("texture_format") == "webp")
      d.error(pointer + "/texture_format", id, "output " + format + " cannot hold WebP textures (its readers take PNG and JPEG)",
              "use \"png\", \"jpeg\" or \"auto\"");
  };
  return s;
}

TextureFileOptions textureFiles(const TextureEncoding& te) {
  TextureFileOptions t;
  t.format = te.format;
  t.jpegQuality = te.quality;
  t.maxSize = te.maxSize;
  t.publish = Publish::WithBuild;
  return t;
}

std::optional<GlobePlacement> placeFrame(const OutputContext& c, const LocalFrame& f, OutputReport& rep) {
  if (f.crs.empty()) return std::nullopt;
  GlobePlacement p;
  try {
    p = placeOnGlobe(f.crs, f.origin, f.unit, f.extent);
  } catch (const Error&) {
    return std::nullopt;
  }
  rep.note += "Georeference: '" + p.operation.name + "', accuracy " + p.operation.accuracyText() + ". ";
  if (const std::string w = georeferenceWarning(p.operation, f.crs); !w.empty()) c.diags.warning(c.decl.pointer, {}, w, kGeoreferenceHint);
  return p;
}

}  // namespace tg
