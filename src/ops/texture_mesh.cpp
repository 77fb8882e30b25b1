// textureMesh: drapes a georeferenced image on the terrain of a model.
// Paper section 4.1 step "c" (Listing: "textureMesh" with "image"); the uvs come from
// georeferencing, not from the 0..1 stretching of thesis 5.1 (see terrain/drape.hpp).
#include "terrain/drape.hpp"
#include "ops/rederive.hpp"
#include "ops/registry.hpp"

namespace tg {

OperationDef textureMeshOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "textureMesh";
  s.aliases = {"TextureMesh", "addTexture"};
  s.description =
      "Drapes a georeferenced image on the model's terrain meshes: uvs from each vertex's ground position through PROJ and "
      "the image geotransform (any CRS, any extent); the image is cropped to the terrain footprint; terrain outside the "
      "image becomes a separate untextured mesh.";
  s.reference = "paper 4.1 step c; thesis 5.1 (texturing, here by georeference instead of 0..1 stretching)";
  s.inputs = {DataKind::Model};
  s.output = DataKind::Model;
  s.options = {option("image", OptionType::DataRefList, "the image to drape (one data id; the paper writes it as a one-element list)").req().kind("image")};
  for (auto& o : textureOptionSpecs()) s.options.push_back(std::move(o));
  def.run = [](OpContext& ctx) -> DataValue {
    const auto model = ctx.input<Model>(0);
    const auto ids = ctx.args.strings("image");
    if (ids.size() != 1)
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/image", ctx.node.id,
                             "textureMesh drapes one image, got " + std::to_string(ids.size()),
                             "give one image id (mosaic several images first, or chain one textureMesh per model)"});
    const DataValue v = ctx.get(ids[0]);
    const auto* img = std::get_if<std::shared_ptr<const Image>>(&v);
    if (!img)
      throw Error(Diagnostic{Severity::Error, {}, ctx.node.pointer + "/args/image", ctx.node.id,
                             "argument 'image' of textureMesh: '" + ids[0] + "' is a " + toString(kindOf(v)) + ", not an image",
                             "name an image acquisition (an orthophoto GeoTIFF, a PNG/JPEG with world file, a WMS layer)"});
    DrapeOptions opt;
    opt.maxSize = static_cast<int>(ctx.args.integer("texture_max_size"));
    opt.format = ctx.args.string("texture_format");
    opt.quality = static_cast<int>(ctx.args.integer("texture_quality"));
    DrapeStats stats;
    std::shared_ptr<Model> out;
    try {
      out = drapeImage(*model, **img, opt, &stats);
    } catch (const Error& e) {
      throw drapeError(e, "textureMesh: cannot drape '" + ids[0] + "' on '" + ctx.node.inputs.front() + "'", ctx.node.pointer, ctx.node.id);
    }
    drapeWarnings(stats, ids[0], ctx.node.pointer, ctx.node.id, ctx.diags);
    return recordStep(std::move(out), ctx, ModelStep::Kind::Texture);
  };
  return def;
}

}  // namespace tg
