#include "export/image_encode.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/diagnostics.hpp"
#include "data/image_ops.hpp"

#include <webp/encode.h>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
// stb's own code trips GCC's -O3 null-dereference analysis; the warning is about the library.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace tg {
namespace {

void appendBytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(context);
  const auto* p = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

}  // namespace

std::vector<std::uint8_t> encodePng(const Image& image) {
  checkImage(image);
  std::vector<std::uint8_t> out;
  const int ok = stbi_write_png_to_func(appendBytes, &out, image.grid.width, image.grid.height, image.channels,
                                        image.pixels.data(), image.grid.width * image.channels);
  if (!ok || out.empty()) throw Error("PNG encoding of a " + std::to_string(image.grid.width) + "x" +
                                      std::to_string(image.grid.height) + " texture failed");
  return out;
}

std::vector<std::uint8_t> encodeJpeg(const Image& image, int quality) {
  checkImage(image);
  std::vector<std::uint8_t> out;
  const Image* src = &image;
  Image stripped;
  if (image.channels == 2 || image.channels == 4) {  // drop alpha explicitly
    stripped.grid = image.grid;
    stripped.channels = image.channels - 1;
    stripped.pixels.resize(image.grid.cells() * static_cast<std::size_t>(stripped.channels));
    const auto ci = static_cast<std::size_t>(image.channels), co = static_cast<std::size_t>(stripped.channels);
    for (std::size_t i = 0; i < image.grid.cells(); ++i)
      for (std::size_t c = 0; c < co; ++c) stripped.pixels[i * co + c] = image.pixels[i * ci + c];
    src = &stripped;
  }
  const int ok = stbi_write_jpg_to_func(appendBytes, &out, src->grid.width, src->grid.height, src->channels,
                                        src->pixels.data(), std::clamp(quality, 1, 100));
  if (!ok || out.empty()) throw Error("JPEG encoding of a " + std::to_string(image.grid.width) + "x" +
                                      std::to_string(image.grid.height) + " texture failed");
  return out;
}

std::vector<std::uint8_t> encodeWebp(const Image& image, int quality) {
  checkImage(image);
  const int w = image.grid.width, h = image.grid.height;
  if (w > kWebpMaxSide || h > kWebpMaxSide)
    throw Error("WebP holds at most " + std::to_string(kWebpMaxSide) + " pixels a side, the texture is " + std::to_string(w) + "x" +
                std::to_string(h));
  const bool alpha = image.channels == 2 || image.channels == 4;
  std::vector<std::uint8_t> rgb;  // grey (and grey + alpha) spread to RGB(A)
  const std::uint8_t* px = image.pixels.data();
  if (image.channels < 3) {
    const auto ci = static_cast<std::size_t>(image.channels), co = std::size_t{alpha ? 4u : 3u};
    rgb.resize(image.grid.cells() * co);
    for (std::size_t i = 0; i < image.grid.cells(); ++i) {
      for (std::size_t c = 0; c < 3; ++c) rgb[i * co + c] = image.pixels[i * ci];
      if (alpha) rgb[i * co + 3] = image.pixels[i * ci + 1];
    }
    px = rgb.data();
  }
  const int stride = w * (alpha ? 4 : 3);
  const auto q = static_cast<float>(std::clamp(quality, 1, 100));
  std::uint8_t* data = nullptr;
  const std::size_t n = alpha ? WebPEncodeRGBA(px, w, h, stride, q, &data) : WebPEncodeRGB(px, w, h, stride, q, &data);
  std::vector<std::uint8_t> out(data, data + n);
  WebPFree(data);
  if (out.empty()) throw Error("WebP encoding of a " + std::to_string(w) + "x" + std::to_string(h) + " texture failed");
  return out;
}

AlphaUse alphaUse(const Image& image) {
  if (image.channels != 2 && image.channels != 4) return AlphaUse::Opaque;
  const auto ch = static_cast<std::size_t>(image.channels);
  bool transparent = false;
  for (std::size_t i = ch - 1; i < image.pixels.size(); i += ch) {
    const std::uint8_t a = image.pixels[i];
    if (a != 0 && a != 255) return AlphaUse::Blend;
    transparent = transparent || a == 0;
  }
  return transparent ? AlphaUse::Mask : AlphaUse::Opaque;
}

}  // namespace tg
