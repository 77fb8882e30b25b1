#pragma once
// Texture encoding for model writers (PNG / JPEG via stb_image_write, WebP via libwebp).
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
// Lossy WebP bytes (quality 1..100; libwebp's default lossless alpha, so NoData masks stay
// exact); grey images are encoded as RGB. At most kWebpMaxSide pixels a side. Throws tg::Error.
constexpr int kWebpMaxSide = 16383;
std::vector<std::uint8_t> encodeWebp(const Image& image, int quality);

// How an image's alpha channel (the last of 2 or 4) is used: Opaque when there is none or every
// alpha is 255, Mask when every alpha is 0 or 255, Blend when some alpha lies between.
enum class AlphaUse { Opaque, Mask, Blend };
AlphaUse alphaUse(const Image& image);

}  // namespace tg
