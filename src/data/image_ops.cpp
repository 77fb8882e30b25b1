#include "data/image_ops.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "core/diagnostics.hpp"

namespace tg {

void checkImage(const Image& image) {
  const std::size_t need = image.grid.cells() * static_cast<std::size_t>(image.channels);
  if (image.channels < 1 || image.channels > 4 || image.grid.width <= 0 || image.grid.height <= 0 ||
      image.pixels.size() != need)
    throw Error("texture image is malformed (" + std::to_string(image.grid.width) + "x" +
                    std::to_string(image.grid.height) + "x" + std::to_string(image.channels) + ", " +
                    std::to_string(image.pixels.size()) + " bytes)",
                "expected width*height*channels bytes with 1..4 channels");
}

Image downsampleToFit(const Image& image, int maxSize) {
  checkImage(image);
  const int w = image.grid.width, h = image.grid.height;
  if (maxSize <= 0 || (w <= maxSize && h <= maxSize)) return image;
  const double s = static_cast<double>(maxSize) / std::max(w, h);
  const int nw = std::max(1, static_cast<int>(std::lround(w * s)));
  const int nh = std::max(1, static_cast<int>(std::lround(h * s)));
  Image out;
  out.channels = image.channels;
  out.georeferenced = image.georeferenced;
  out.crs = image.crs;
  out.grid = image.grid;
  out.grid.width = nw;
  out.grid.height = nh;
  out.grid.dx = image.grid.dx * w / nw;
  out.grid.dy = image.grid.dy * h / nh;
  const auto ch = static_cast<std::size_t>(image.channels);
  out.pixels.resize(static_cast<std::size_t>(nw) * static_cast<std::size_t>(nh) * ch);
  std::vector<double> acc(ch);
  for (int oy = 0; oy < nh; ++oy) {
    const int y0 = static_cast<int>(static_cast<long long>(oy) * h / nh);
    const int y1 = std::max(y0 + 1, static_cast<int>(static_cast<long long>(oy + 1) * h / nh));
    for (int ox = 0; ox < nw; ++ox) {
      const int x0 = static_cast<int>(static_cast<long long>(ox) * w / nw);
      const int x1 = std::max(x0 + 1, static_cast<int>(static_cast<long long>(ox + 1) * w / nw));
      std::fill(acc.begin(), acc.end(), 0.0);
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) * ch;
          for (std::size_t c = 0; c < ch; ++c) acc[c] += image.pixels[i + c];
        }
      const double n = static_cast<double>((y1 - y0) * (x1 - x0));
      const std::size_t o = (static_cast<std::size_t>(oy) * static_cast<std::size_t>(nw) + static_cast<std::size_t>(ox)) * ch;
      for (std::size_t c = 0; c < ch; ++c) out.pixels[o + c] = static_cast<std::uint8_t>(std::lround(acc[c] / n));
    }
  }
  return out;
}

Image cropImage(const Image& img, int c0, int r0, int w, int h) {
  Image out;
  out.georeferenced = img.georeferenced;
  out.crs = img.crs;
  out.channels = img.channels;
  out.grid = img.grid;
  out.grid.width = w;
  out.grid.height = h;
  out.grid.x0 = img.grid.x0 + c0 * img.grid.dx;
  out.grid.y0 = img.grid.y0 + r0 * img.grid.dy;
  const auto ch = static_cast<std::size_t>(img.channels);
  const auto rowBytes = static_cast<std::size_t>(w) * ch;
  out.pixels.resize(rowBytes * static_cast<std::size_t>(h));
  for (int r = 0; r < h; ++r) {
    const std::size_t src = (static_cast<std::size_t>(r0 + r) * static_cast<std::size_t>(img.grid.width) + static_cast<std::size_t>(c0)) * ch;
    std::memcpy(out.pixels.data() + static_cast<std::size_t>(r) * rowBytes, img.pixels.data() + src, rowBytes);
  }
  return out;
}

}  // namespace tg
