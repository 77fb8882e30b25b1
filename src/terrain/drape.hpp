#pragma once
// Draping a georeferenced image on the terrain meshes of a model (paper section 4.1 step "c":
// the orthophoto "declared together" with the terrain at the GLTF output, or the explicit
// textureMesh operation). Used by both.
//
// Unlike thesis 5.1, which stretches the image over the mesh with uv in 0..1 whatever the
// image's extent, the uvs come from georeferencing: each vertex's map position
// (frame.toMap(east, north)) is transformed with PROJ into the image's CRS (when it differs from
// the frame's: a UTM image on a geographic DEM, EPSG:3857 imagery...), then into a pixel
// position with the image's geotransform, then into uv. So the texture lands where it belongs
// whether the image is larger than the terrain, smaller, shifted or in another CRS.
//
// Outside the image: the terrain is clipped at the image border (in pixel space, exactly along
// the border, new vertices interpolated on the original triangles so the surface is unchanged)
// into a textured part and an untextured part (the neutral default material), rather than
// stretching the edge pixels over the uncovered ground — a simulation user sees where imagery
// is missing instead of smeared streaks. The untextured part is a separate Terrain mesh named
// "<mesh>_untextured". Pixels inside the image that are NoData (alpha 0) stay in the texture
// (with their alpha); the material is opaque.
//
// The image is cropped to the textured part's footprint plus one pixel on each side before
// it is embedded (a 2 km terrain does not carry a 50 km image), uvs are relative to the crop,
// and the crop is downsampled by area averaging when its longest side exceeds maxSize.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "data/mesh.hpp"
#include "data/raster.hpp"

namespace tg {

struct DrapeOptions {
  int maxSize = 8192;           // longest side of each texture, pixels (0 = no limit)
  std::string format = "auto";  // "auto" (JPEG for grey/RGB, PNG when the image has alpha), "png", "jpeg", "webp"
  int quality = 90;             // JPEG / WebP quality 1..100
};

struct DrapeStats {
  std::size_t terrainMeshes = 0;      // Terrain-role meshes found
  std::size_t texturedTriangles = 0;  // after clipping at the image border
  std::size_t untexturedTriangles = 0;
  double texturedArea = 0;            // m^2 (horizontal), textured part
  double untexturedArea = 0;          // m^2 (horizontal), outside the image
  // Per textured mesh: the crop window in source pixels and the embedded size.
  struct Crop { std::string mesh; int col0 = 0, row0 = 0, width = 0, height = 0, textureWidth = 0, textureHeight = 0; };
  std::vector<Crop> crops;
  bool crsAssumed = false;  // image or model without CRS: coordinates taken as the same
};

// A copy of `model` whose Terrain-role meshes carry `image` as texture (other meshes are
// unchanged). The image must be georeferenced; when the image or the model has no CRS, both
// are taken to be in the same coordinates (stats->crsAssumed). The texture's `encoding` is
// set from options.format ("auto" resolved by channel count) and options.quality.
// Throws tg::Error (message only: the caller adds where) when the model has no Terrain mesh,
// the image is not georeferenced, a CRS transformation fails, or no terrain lies on the image.
std::shared_ptr<Model> drapeImage(const Model& model, const Image& image, const DrapeOptions& options,
                                  DrapeStats* stats = nullptr);

// The texture options of textureMesh and of the GLTF output's constraints (same names):
// texture_max_size (px, default 8192), texture_format (auto|png|jpeg|webp), texture_quality (1..100, 90).
std::vector<OptionSpec> textureOptionSpecs();
// One line for a build report: crops, texture sizes, uncovered share.
std::string drapeNote(const DrapeStats& stats, const std::string& image, const std::string& target);
// Warnings for an assumed CRS and for terrain left untextured (outside the image).
void drapeWarnings(const DrapeStats& stats, const std::string& image, const std::string& pointer, const std::string& id,
                   Diagnostics& diags);
// `e` (from drapeImage) with `what` prefixed to each message and the location filled in.
Error drapeError(const Error& e, const std::string& what, const std::string& pointer, const std::string& id);

// "auto" resolved for an image: "png" when it has alpha (2 or 4 channels), else "jpeg"; "png",
// "jpeg" ("jpg") and "webp" as they are.
std::string resolveTextureFormat(const std::string& format, const Image& image);

}  // namespace tg
