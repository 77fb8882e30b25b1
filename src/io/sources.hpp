#pragma once
// Local sources through GDAL/OGR (the only place GDAL headers are included).
//
// Which reader runs is decided from the file: vector drivers give a FeatureSet; rasters with
// 3 or 4 byte bands, or PNG/JPEG, give an Image; other single-band rasters give an elevation
// raster. A source's "args": {"kind": "elevation"|"image"|"features"} overrides the guess.
#include <filesystem>
#include <memory>
#include <string>

#include "core/data_kind.hpp"
#include "core/size_estimate.hpp"
#include "data/height_sampler.hpp"
#include "data/value.hpp"
#include "scene/catalog.hpp"
#include "scene/scene.hpp"

namespace tg {

// Opens the source's metadata only (no pixels, no features). Throws tg::Error naming the
// source id and file. `crs` is the declared one when given, else the file's ("EPSG:n" when
// GDAL identifies it, WKT2 otherwise, empty when the file has none, e.g. XYZ or a world-file
// image); `extent` is in that CRS (OSM: only when the file has a <bounds> element).
// `.las` files: kind PointCloud, extent and CRS (OGC WKT or GeoTIFF-key VLR) from the header.
SourceInfo probeSource(const SourceDecl& source);

// The elevation raster `acquisition` would read, as a windowed sampler reading only what is
// asked (tiled outputs): the same cells, geotransform, NoData and scale as acquire(). nullptr
// (reason in `whyNot`) for geoserver and LAS sources, reprojecting acquisitions, rotated rasters
// and rasters with mask bands: callers then acquire() the raster and use a MemoryHeightSampler.
// Warnings of opening it (the NoData sentinels of the window, counted in one pass) go to `warnings`.
std::shared_ptr<HeightSampler> openElevationSampler(const AcquisitionDecl& acquisition, const SourceDecl& source, std::string* whyNot,
                                                    Diagnostics* warnings = nullptr);

// Reads one acquisition: only the window covering the bbox (plus one cell of margin), and
// reprojected when the acquisition's `crs` differs from the source's. Throws tg::Error.
//
// Rasters, same CRS: the source cells touched by the bbox, snapped outward, plus `margin` cells
// (default 1) on each side, clamped to the raster: the result's geotransform is the source's
// and every value is a source cell. Other CRS (bbox in the acquisition CRS): warped with GDAL
// (bilinear for elevation, cubic for images, "resampling" overrides) onto square cells of the
// same area as one source cell at the bbox centre ("resolution" overrides), aligned to
// multiples of the cell size, covering bbox ∩ source extent. No bbox: the whole source.
// Elevation: band 1 (or "band"); NoData (or "nodata") and masked cells -> NaN; the common NoData
// sentinels (-9999, -32768, |v| >= 1e38, NaN, ±Inf; io/nodata_sentinels.hpp) -> NaN with a
// warning counting them, unless "sentinels": "heights"; band scale/offset applied; verticalUnit from the band unit type ("ft", "US survey foot"...).
// Images: 8-bit, 1-4 channels (16-bit and float bands stretched min..max to 0..255, palettes
// expanded); NoData on every colour band (and area outside a warped source) -> alpha 0.
// Vectors: all layers (then a string field "_layer" names each feature's layer) or "layer";
// "where" is an OGR SQL attribute filter; with a bbox, the features intersecting it; multi-
// geometries flattened into one Geometry, holes and Z kept, curves linearised; Integer and
// Integer64 fields -> Integer, Real -> Real, everything else -> String (null/unset -> monostate).
// A bbox that does not intersect the source (raster or vector layers) is an error.
// LAS sources (io/las_reader.hpp): a PointCloud. CRS: the declared `crs`, else the file's OGC
// WKT record, else its GeoTIFF EPSG key; none usable is an error asking to declare one. With a
// bbox (in the acquisition CRS), the points inside it, borders included; x/y reprojected when the
// acquisition CRS differs, z kept (verticalUnit from the GeoTIFF vertical-unit key or the CRS).
// Args "classes" (ASPRS codes to keep, default all) and "thin" (every Nth point). LAZ is decoded
// chunk by chunk: point formats 0-3 (point-wise LASzip) and 6-10 (layered LASzip, LAS 1.4); no
// point left after filtering is an error.
DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source);

// How geoserver sources (io/ows.hpp: WMS, WFS, WCS, WPS) reach their servers.
struct RemoteOptions {
  // Download cache folder: responses are stored under the SHA-256 of the request (method, URL,
  // body), so a second build of the same description sends no request. Empty: defaultCacheDir().
  std::filesystem::path cacheDir;
  bool useCache = true;  // false: neither read nor write the cache
  bool offline = false;  // never contact a server: every request must be in the cache (else an
                         // error naming the source, the acquisition and the missing request)
};
// $XDG_CACHE_HOME/theatergen, else $HOME/.cache/theatergen, else ./.theatergen-cache.
std::filesystem::path defaultCacheDir();
// acquire() with explicit remote options (the two-argument form uses RemoteOptions{}). Local
// sources ignore them. Geoserver sources: see io/ows.hpp and docs/sources.md for their args.
DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source, const RemoteOptions& remote);
// The same, the readers' warnings (NoData sentinels, features without geometry, LAS records past
// the header's count...) appended to `warnings` with the acquisition's pointer and id.
DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source, const RemoteOptions& remote, Diagnostics& warnings);

// The in-memory size of what acquire() would return, from headers alone (nothing is read):
// rasters (local, WMS, WCS) their cells in the bbox window x 4 bytes (an elevation's float
// height, an image's RGBA); LAS the header's point count times the bbox's share of the files'
// extent (divided by "thin") x 33 bytes; vector features and WFS/WPS answers are not known
// (known = false). Throws tg::Error as acquire() would for a source it cannot open.
SizeEstimate estimateAcquisition(const AcquisitionDecl& acquisition, const SourceDecl& source);

// Common-name -> GDAL driver mapping used by `format` ("GeoTIFF" -> "GTiff", "Shapefile" ->
// "ESRI Shapefile", "XYZ", "GML", "GeoJSON", "GPKG", "OSM", "PNG", "JPEG"). Empty when unknown.
std::string gdalDriverFor(const std::string& format);
// Names accepted in `format`, for suggestions.
std::vector<std::string> knownFormats();

// Options accepted in a Populate block's "args".
std::vector<OptionSpec> acquisitionOptions();

}  // namespace tg
