#pragma once
// Writing data to GIS files (used by the synthetic region generator and by external processes
// that need their input on disk). All writes are atomic (temporary file next to the target,
// then rename): on any failure no file appears at the target path, and the call throws
// tg::Error naming the file and what GDAL (or the OS) said.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "data/features.hpp"
#include "data/point_cloud.hpp"
#include "data/raster.hpp"

namespace tg {

// Float32 GeoTIFF, NaN written as NoData (-9999 declared), tiled 256x256 + DEFLATE compressed
// (floating-point predictor). `metadata` (name, value) items go into the file's default GDAL
// metadata domain (the GDAL_METADATA TIFF tag: `gdalinfo` lists them), e.g. the output's lineage.
void writeElevationGeoTiff(const ElevationRaster& raster, const std::filesystem::path& path,
                           const std::vector<std::pair<std::string, std::string>>& metadata = {});
// Byte GeoTIFF (.tif/.tiff: grey, RGB or RGBA; RGB is JPEG-compressed in YCbCr at quality 90,
// other channel counts DEFLATE), or PNG/JPEG (.png/.jpg/.jpeg) with a world file (.pgw/.jgw)
// and the CRS in a .aux.xml sidecar when the image is georeferenced.
void writeImage(const Image& image, const std::filesystem::path& path);
// Vector file through OGR; the driver comes from the extension (.gpkg, .geojson/.json, .shp,
// .gml, .fgb). One layer named FeatureSet::layer (or the file stem); fields typed as declared
// (Integer -> Integer64, Real, String); polygons keep their holes; 3D when any z is set; the
// CRS is written. GeoPackage timestamps are fixed (OGR_CURRENT_DATE, unless the user set it)
// so the same features give the same bytes.
void writeFeatures(const FeatureSet& features, const std::filesystem::path& path);
// LAS 1.2, point format 3 (with RGB and GPS time 0). LAS 1.2 has no WKT global-encoding bit,
// so the CRS goes in a GeoTIFF GeoKeyDirectory VLR (record 34735: model type, raster type,
// ProjectedCSTypeGeoKey or GeographicTypeGeoKey = EPSG code, linear units metre) when the CRS
// has an EPSG code, else in an OGC WKT VLR (record 2112, WKT1) that most readers accept.
// Scale: 0.001 (mm) for x/y/z in metres when the extent spans < 1000 km, else 0.01;
// geographic x/y use 1e-7 degrees. Offsets: the extent minimum rounded down to 1000 units
// (1 degree when geographic). Missing classification = 1 (unclassified), intensity 0, RGB 0.
// Creation day/year are 0 so that output is reproducible.
void writeLas(const PointCloud& cloud, const std::filesystem::path& path);

// Streaming GeoTIFF: rows are written top to bottom in any number of calls, so a raster far
// larger than memory can be produced strip by strip. Same encoding as writeElevationGeoTiff /
// writeImage (.tif). The file appears at `path` only on commit(); destroying the writer
// without commit() removes the temporary.
class GeoTiffStreamWriter {
 public:
  // Float32 elevation, NaN -> NoData -9999.
  static GeoTiffStreamWriter elevation(const GridGeometry& grid, const Crs& crs, const std::filesystem::path& path);
  // 8-bit image with `channels` 1..4 (3 = RGB, JPEG-compressed).
  static GeoTiffStreamWriter image(const GridGeometry& grid, const Crs& crs, int channels,
                                   const std::filesystem::path& path);
  ~GeoTiffStreamWriter();
  GeoTiffStreamWriter(GeoTiffStreamWriter&&) noexcept;
  GeoTiffStreamWriter& operator=(GeoTiffStreamWriter&&) noexcept;

  // `rows` full rows starting at `firstRow` (row 0 = north), row-major; rows must come in order
  // (firstRow == rowsWritten()). Elevation writers take floats, image writers interleaved bytes.
  void writeRows(int firstRow, int rows, const float* data);
  void writeRows(int firstRow, int rows, const std::uint8_t* data);
  [[nodiscard]] int rowsWritten() const;
  // A (name, value) item of the default GDAL metadata domain, kept in the GDAL_METADATA TIFF tag;
  // before commit().
  void setMetadata(const std::string& name, const std::string& value);
  // Flushes and moves the file into place; all rows must have been written. Throws tg::Error.
  void commit();

  struct Impl;

 private:
  explicit GeoTiffStreamWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Streaming LAS 1.2 writer (format 3, encoding as writeLas). Scale and offsets are fixed at open
// from `expected`, an extent the points should fall in (points outside it are still written
// when they fit the 32-bit range; otherwise append() throws). Header counts and bounds are
// computed from the points appended and written on commit().
class LasStreamWriter {
 public:
  LasStreamWriter(const std::filesystem::path& path, const Crs& crs, const Extent& expected);
  ~LasStreamWriter();
  LasStreamWriter(const LasStreamWriter&) = delete;
  LasStreamWriter& operator=(const LasStreamWriter&) = delete;

  // Appends points [first, first + count) of `points` (count 0 = to the end).
  void append(const PointCloud& points, std::size_t first = 0, std::size_t count = 0);
  [[nodiscard]] std::uint64_t pointCount() const;
  void commit();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tg
