// Output format QUANTIZED_MESH: quantized-mesh-1.0 terrain (layer.json + .terrain tiles, the
// octvertexnormals and watermask extensions) of the listed terrain model, and the listed image as
// a matching image pyramid, for CesiumJS's CesiumTerrainProvider and osgEarth (issue 16 item 3;
// tiles/quantized_mesh.hpp writes it, docs/quantized_mesh.md describes it).
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/atomic_file.hpp"
#include "outputs/output.hpp"
#include "outputs/tiled_input.hpp"
#include "tiles/quantized_mesh.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr double kNoWater = -1e4;  // "water_level" default: no water

OutputSignature quantizedMeshSignature() {
  OutputSignature s;
  s.format = "QUANTIZED_MESH";
  s.aliases = {"quantized-mesh", "QuantizedMesh", "quantized_mesh", "CesiumTerrain"};
  s.description =
      "quantized-mesh-1.0 terrain for CesiumJS (CesiumTerrainProvider) and osgEarth: layer.json (TileJSON 2.1.0, TMS, EPSG:4326) and "
      "<z>/<x>/<y>.terrain tiles of the geographic tiling scheme, gzip-compressed, with the octvertexnormals and watermask extensions; "
      "WGS 84 ellipsoidal heights; an image listed in \"data\" as a matching 256 x 256 image pyramid (imagery/<z>/<x>/<y>.png, TMS). "
      "\"file\" is the layer.json path; tiles go to the folder holding it. The terrain alone: buildings and roads are left out";
  s.extensions = {".json"};
  s.holds = {DataKind::Model, DataKind::Image};
  s.needs = DataKind::Model;
  s.constraints = {
      option("max_error", OptionType::Number,
             "largest vertical error of the deepest level's meshes vs their lattice (0 = every sample a vertex); a coarser level L is "
             "meshed within the larger of this and CesiumJS's level error, 77067 m / 2^L")
          .def(0.5)
          .range(0.0, std::nullopt)
          .unit("m"),
      option("tile_samples", OptionType::Integer, "lattice intervals per tile side (a tile has (n+1)^2 samples at most, 16-bit indices)")
          .def(64)
          .range(8.0, 250.0),
      option("max_level", OptionType::Integer, "deepest level (0 = the first whose lattice step is at most the DEM's cell)").def(0).range(0.0, 24.0),
      option("gzip", OptionType::Bool,
             "gzip-compress the .terrain files (serve them with Content-Encoding: gzip); false for servers that cannot set the header")
          .def(true),
      option("water_level", OptionType::Number, "DEM heights at or below it are water in the water mask (default -10000: all land)")
          .def(kNoWater)
          .unit("m"),
      option("image_max_level", OptionType::Integer, "deepest image level (0 = the first whose pixels are at most the image's)").def(0).range(0.0, 24.0),
      enumOption("image_format", {"png", "jpeg"}, "image tiles: png (transparent off the image) or jpeg (black there)").def("png"),
      option("image_quality", OptionType::Integer, "JPEG quality of the image tiles").def(90).range(1.0, 100.0),
  };
  s.tilesTerrain = [](const Args&) { return true; };
  return s;
}

OutputReport writeQuantizedMeshOutput(const OutputContext& c) {
  const auto t0 = std::chrono::steady_clock::now();
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  rep.recordable = false;  // thousands of tiles: written again by every build
  const std::string fmt = c.what();
  const TiledInput in = prepareGround(c, fmt, [&](const TerrainInfo&) { return c.constraints.number("max_error"); });
  rep.note = in.note;
  if (in.model)
    for (const auto& m : in.model->meshes)
      if (m.role != MeshRole::Terrain && !m.indices.empty()) {
        c.diags.warning(c.decl.pointer, in.modelId,
                        fmt + " holds the terrain alone: '" + m.name + "' (buildings, roads) of '" + in.modelId + "' is left out",
                        "write them as 3DTILES beside it (CesiumJS draws both)");
        break;
      }
  QuantizedMeshOptions o;
  o.maxError = c.constraints.number("max_error");
  o.tileSamples = static_cast<int>(c.constraints.integer("tile_samples"));
  o.maxLevel = static_cast<int>(c.constraints.integer("max_level"));
  o.gzip = c.constraints.boolean("gzip");
  const double water = c.constraints.number("water_level");
  o.waterLevel = water <= kNoWater ? std::numeric_limits<double>::quiet_NaN() : water;
  o.image = in.common.image;
  o.imageMaxLevel = static_cast<int>(c.constraints.integer("image_max_level"));
  o.imageFormat = c.constraints.string("image_format");
  o.imageQuality = static_cast<int>(c.constraints.integer("image_quality"));
  o.threads = c.threads;
  o.progress = c.progress;
  o.name = in.modelId;
  const QuantizedMeshReport r = writeQuantizedMesh(*in.dem, o, c.file.parent_path());
  if (!r.warning.empty())
    c.diags.warning(c.decl.pointer, in.modelId, r.warning, "install the grid (PROJ's projsync, or a package with it) or give the heights above the ellipsoid");
  if (const std::string w = georeferenceWarning(r.georef, in.dem->crs()); !w.empty()) c.diags.warning(c.decl.pointer, in.modelId, w, kGeoreferenceHint);
  copyToAskedName(c, r.layer);  // layer.json in its folder, and the name the description asked for
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  rep.bytes = r.bytes + r.imageBytes;
  rep.maxError = r.levels.empty() ? 0 : r.levels.back().measured;
  std::ostringstream note;
  note.setf(std::ios::fixed);
  note.precision(2);
  note << r.tiles << " terrain tiles in levels 0 to " << r.levels.size() - 1 << " (" << r.bytes << " bytes"
       << (o.gzip ? ", gzip" : "") << "), deepest level " << r.levels.back().tiles << " tiles within " << r.levels.back().bound
       << " m (measured " << r.levels.back().measured << " m); heights " << r.minHeight << " to " << r.maxHeight
       << " m above the WGS 84 ellipsoid. Georeference: '" << r.georef.name << "', accuracy " << r.georef.accuracyText() << ". ";
  if (o.image) note << "'" << in.imageId << "' as " << r.imageTiles << " image tiles in levels 0 to " << r.imageLevels - 1 << " (" << r.imageBytes << " bytes). ";
  rep.note += note.str();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace

OutputFormatDef quantizedMeshOutput() { return {quantizedMeshSignature(), writeQuantizedMeshOutput}; }

}  // namespace tg
