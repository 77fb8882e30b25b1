#pragma once
// Internal interface between sources.cpp (opening, probing, dispatch) and the raster and
// vector readers. Includes GDAL: only for src/io.
#include <cstdint>
#include <optional>
#include <string>

#include "core/data_kind.hpp"
#include "core/options.hpp"
#include "data/features.hpp"
#include "data/height_sampler.hpp"
#include "data/raster.hpp"
#include "io/gdal_util.hpp"

namespace tg::io {

// An opened source with its effective CRS (io/source_crs.hpp: the file's own, else the declared
// `crs`; `override_crs` wins over both).
struct OpenedSource {
  DatasetPtr ds;
  DataKind kind = DataKind::Any;
  Crs crs;             // may be empty (file without CRS and none declared)
  bool crsDeclared = false;  // `crs` comes from the source declaration (the file has none, or override_crs)
  bool crsOverridden = false;  // from "override_crs": every layer is read in it
  std::string crsConflict, crsHint;  // the Crs.Conflict warning when "crs" differs from the file's
  std::string driver;  // GDAL driver short name
  std::string id;      // source id
  std::string path;
};

// What one acquisition asks for.
struct ReadRequest {
  std::string label;            // "acquisition 'x' of source 'y' (path)" for messages
  std::string id;               // acquisition id (for diagnostics)
  std::string pointer;          // acquisition JSON pointer
  std::optional<Extent> bbox;   // in `target` coordinates
  Crs target;                   // CRS of the result (the source's when not reprojecting)
  bool reproject = false;       // target differs from the source CRS
  Args args;                    // validated acquisitionOptions()
  Diagnostics* diags = nullptr; // where the readers' warnings go (none: dropped)
};

ElevationRaster readElevation(OpenedSource& src, const ReadRequest& req);
// The cells readElevation would read, as a windowed sampler (no pixel read now); nullptr (and
// `whyNot`) when the acquisition reprojects, the raster is not north-up or has a mask band.
std::shared_ptr<HeightSampler> elevationSampler(OpenedSource& src, const ReadRequest& req, std::string* whyNot);
Image readImage(OpenedSource& src, const ReadRequest& req);
// The cells readElevation / readImage would read for `req`, from the header alone (no pixel read).
std::uint64_t rasterCells(OpenedSource& src, const ReadRequest& req);
FeatureSet readFeatures(OpenedSource& src, const ReadRequest& req);

// Throws a tg::Error for one acquisition (pointer, id, message, hint).
[[noreturn]] void fail(const ReadRequest& req, const std::string& message, const std::string& hint = {});
// A warning of one acquisition (pointer, id, "<label>: <message>", hint) into req.diags, if any.
void warn(const ReadRequest& req, const std::string& message, const std::string& hint = {});

}  // namespace tg::io
