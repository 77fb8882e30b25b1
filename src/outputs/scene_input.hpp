#pragma once
// What the single-file model outputs (GLTF as one file, OBJ, OPENFLIGHT, COLLADA) take from a
// description, in named phases: read the listed data (mesh models, at most one image, feature
// sets), fit the constraints (re-mesh a bare terrain from its recipe to max_triangles /
// max_error), drape the image on every listed terrain, drape the feature sets as lines (formats
// that hold lines), merge the models into the first one's frame. Writers then convert the merged
// model (east, north, up metres around its frame origin) to their own axes.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "export/scene_files.hpp"
#include "geo/globe_placement.hpp"
#include "outputs/output.hpp"

namespace tg {

struct SceneInput {
  std::shared_ptr<const Model> model;                 // merged, in the first listed model's frame
  std::vector<std::shared_ptr<const Model>> models;   // each listed model as fitted and draped
};

// The phases above. `lines`: feature sets listed in "data" are draped as lines on the first
// terrain (needs the "line_lift" constraint); without, a feature set is refused naming /data/<i>.
// Without `instancing` (formats that cannot instance: OBJ, OPENFLIGHT, COLLADA) the merged model's
// instances are drawn as geometry (meshes of role Vegetation) as the "instances" constraint says
// (modelFormatSignature declares it), and its land cover is left out with a warning.
// Notes what it did in `rep.note`; fails (tg::Error with the block's pointer) on data the output
// cannot take.
SceneInput prepareScene(const OutputContext& c, OutputReport& rep, bool lines, bool instancing = false);

// The constraints every single-file model format has: max_triangles and max_error.
std::vector<OptionSpec> sceneFitOptionSpecs();

// How the file's textures are encoded when the writer takes one encoding for all:
// texture_format and texture_quality when the output states them, else what the textures ask
// for (their `encoding`, set when they were draped): WebP as soon as one wants WebP (it keeps
// alpha too), else PNG as soon as one wants PNG, else JPEG. Without `webp` (formats whose readers
// take no WebP: OBJ, OPENFLIGHT, COLLADA) a texture that wants WebP counts as what "auto" gives it.
struct TextureEncoding {
  std::string format = "png";  // "png", "jpeg" or "webp"
  int quality = 90;            // JPEG / WebP quality 1..100
  int maxSize = 8192;          // pixels, either side (0 = never downsample)
};
TextureEncoding textureEncoding(const Model& model, const Args& constraints, const Json& given, bool webp = true);

// The signature the single-file model formats without WebP share (OBJ, OPENFLIGHT, COLLADA):
// `format`, the fit and texture constraints, "instances", and a check that makes texture_format "webp" an
// error at its pointer. The format adds its aliases, description, extensions and own constraints.
OutputSignature modelFormatSignature(const std::string& format);

// The texture files of a model format as `te` encodes them, published with the build.
TextureFileOptions textureFiles(const TextureEncoding& te);

// The origin of `f` on the globe (geo/globe_placement.hpp), noted in `rep.note`, with a warning
// when the operation is worse than 1 m; nullopt for a frame PROJ cannot place (no CRS, an
// engineering CRS).
std::optional<GlobePlacement> placeFrame(const OutputContext& c, const LocalFrame& f, OutputReport& rep);

}  // namespace tg
