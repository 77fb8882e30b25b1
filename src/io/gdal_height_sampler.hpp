#pragma once
// The HeightSampler over a GDAL raster band that tiled outputs read window by window
// (io/sources.hpp openElevationSampler). Internal to src/io.
#include <functional>
#include <memory>
#include <string>

#include "data/height_sampler.hpp"
#include "io/nodata_sentinels.hpp"

namespace tg::io {

struct GdalSamplerSpec {
  std::string path, driver;  // reopened per worker thread (driver: "" = any)
  int band = 1;
  struct Window {
    int col = 0, row = 0, w = 0, h = 0;  // the acquired cells of the band
  } window;
  int bandWidth = 0, bandHeight = 0;     // the band's size in cells
  int blockWidth = 0, blockHeight = 0;   // its blocks' (GDALRasterBand::GetBlockSize)
  GridGeometry grid;  // of the window
  Crs crs;
  double verticalUnit = 1.0;
  CellRule rule{std::nullopt, false};  // NoData and sentinels
  double scale = 1.0, offset = 0.0;  // height = value * scale + offset
  std::string label;                 // for messages
  // The acquisition's warning about the sentinel cells read (HeightSampler::warnAboutReads); none: no warning.
  std::function<void(const SentinelCounts&, Diagnostics&)> warnSentinels;
};

// Reads nothing until asked: the sentinels are counted as the cells are read.
std::shared_ptr<HeightSampler> makeGdalHeightSampler(GdalSamplerSpec spec);

}  // namespace tg::io
