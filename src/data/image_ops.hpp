#pragma once
// Pixel operations on images that several layers need (draping crops, writers' size limits).
#include "data/raster.hpp"

namespace tg {

// Throws tg::Error unless the image has 1..4 channels, a positive size and width*height*channels
// bytes of pixels.
void checkImage(const Image& image);

// The image scaled down by area averaging so that neither side exceeds maxSize (>= 1; 0 or
// less = no limit). Returns a copy of the pixels unchanged when it already fits.
Image downsampleToFit(const Image& image, int maxSize);

// The w x h pixels of `img` from column c0, row r0 (inside the image), georeference moved with them.
Image cropImage(const Image& img, int c0, int r0, int w, int h);

}  // namespace tg
