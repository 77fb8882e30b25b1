#pragma once
// Texture encoding for model writers (PNG / JPEG via stb_image_write).
//
// stb_image_write is used rather than GDAL because export must not depend on GDAL (tg_export
// links only tg_data); it is a single header, packaged by Debian (libstb-dev).
#include <cstdint>
#include <vector>

#include "data/raster.hpp"

namespace tg {

// PNG bytes of an 8-bit image with 1..4 channels. Throws tg::Error on failure.
std::vector<std::uint8_t> encodePng(const Image& image);
// JPEG bytes (quality 1..100); 2- and 4-channel images lose their alpha. Throws tg::Error.
std::vector<std::uint8_t> encodeJpeg(const Image& image, int quality);

}  // namespace tg
