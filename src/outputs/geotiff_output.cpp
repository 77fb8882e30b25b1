// Output format GEOTIFF: one elevation raster as a Float32 GeoTIFF (io/writers.hpp
// writeElevationGeoTiff: NaN as NoData -9999, tiled, DEFLATE), its grid and CRS as they are. For
// the rasters a description computes (fuseElevation's heights and its source-id raster, a
// chosen source...), to be read back by GIS tools. The lineage a GLB keeps in asset.extras
// ({"description", "data"}, the keys of gltf_output.cpp's extras.theatergen) is the file's
// GDAL metadata item THEATERGEN (JSON; `gdalinfo` shows it), TIFFTAG_SOFTWARE says theatergen.
#include <chrono>
#include <system_error>

#include "core/atomic_file.hpp"
#include "io/writers.hpp"
#include "outputs/output.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

OutputSignature geotiffSignature() {
  OutputSignature s;
  s.format = "GEOTIFF";
  s.aliases = {"GTiff", "GeoTIFF", "raster"};
  s.description =
      "one elevation raster (e.g. fuseElevation's heights or its source-id raster) as a Float32 GeoTIFF on its own grid and CRS, "
      "NoData -9999, tiled and DEFLATE-compressed";
  s.extensions = {".tif", ".tiff"};
  s.holds = {DataKind::Elevation};
  s.maxData = 1;
  return s;
}

OutputReport writeGeotiffOutput(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  if (c.decl.data.size() != 1) c.fail("/data", {}, "output GEOTIFF writes one elevation raster, got " + std::to_string(c.decl.data.size()), "list one");
  const std::string& id = c.decl.data.front();
  const DataValue v = c.eval.get(id);
  const auto* r = std::get_if<std::shared_ptr<const ElevationRaster>>(&v);
  if (!r || !*r) c.fail("/data/0", id, "output GEOTIFF writes an elevation raster; '" + id + "' is " + std::string(toString(kindOf(v))), "list an elevation raster");
  const auto t0 = std::chrono::steady_clock::now();
  // Written complete beside the target, then published with the build's other outputs.
  const fs::path part = fs::path(c.file.string() + ".tg-part.tif");
  const Json lineage = {{"description", c.portablePath(c.description)}, {"data", c.lineage()}};
  writeElevationGeoTiff(**r, part, {{"TIFFTAG_SOFTWARE", "theatergen"}, {"THEATERGEN", lineage.dump()}});
  commitTempFile(part, c.file, Publish::WithBuild);
  std::error_code ec;
  if (const fs::path aux(part.string() + ".aux.xml"); fs::exists(aux, ec))  // a CRS the GeoTIFF keys cannot hold
    commitTempFile(aux, fs::path(c.file.string() + ".aux.xml"), Publish::WithBuild);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto bytes = fs::file_size(stagedPath(c.file), ec);
  if (!ec) rep.bytes = bytes;
  rep.note = std::to_string((*r)->grid.width) + " x " + std::to_string((*r)->grid.height) + " cells of '" + id + "'. ";
  return rep;
}

}  // namespace

OutputFormatDef geotiffOutput() { return {geotiffSignature(), writeGeotiffOutput}; }

}  // namespace tg
