// The image pyramid of quantized-mesh terrain (tiles/image_pyramid.hpp): 256 x 256 tiles on the
// geographic tiling scheme in the TMS layout (OSGeo Tile Map Service specification,
// global-geodetic profile), with its tilemapresource.xml.
#include "tiles/image_pyramid.hpp"

#include <sstream>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "export/image_encode.hpp"

namespace tg::geographic {
namespace fs = std::filesystem;

namespace {

// RGBA mip chain of the image (level k: 2^k source pixels a side, alpha-weighted box filter).
std::vector<Image> mipChain(const Image& src) {
  std::vector<Image> mips;
  Image base;
  base.grid = src.grid;
  base.channels = 4;
  base.pixels.resize(src.grid.cells() * 4);
  const int c = src.channels;
  for (std::size_t p = 0; p < src.grid.cells(); ++p) {
    const std::uint8_t* s = &src.pixels[p * std::size_t(c)];
    std::uint8_t* d = &base.pixels[p * 4];
    if (c <= 2) d[0] = d[1] = d[2] = s[0];
    else d[0] = s[0], d[1] = s[1], d[2] = s[2];
    d[3] = (c == 2 || c == 4) ? s[c - 1] : 255;
  }
  mips.push_back(std::move(base));
  while (mips.back().grid.width > 1 || mips.back().grid.height > 1) {
    const Image& a = mips.back();
    Image b;
    b.channels = 4;
    b.grid.width = std::max(1, (a.grid.width + 1) / 2);
    b.grid.height = std::max(1, (a.grid.height + 1) / 2);
    b.pixels.assign(b.grid.cells() * 4, 0);
    for (int y = 0; y < b.grid.height; ++y)
      for (int x = 0; x < b.grid.width; ++x) {
        double rgb[3] = {0, 0, 0}, al = 0;
        int cnt = 0;
        for (int q = 0; q < 4; ++q) {
          const int sx = 2 * x + (q & 1), sy = 2 * y + (q >> 1);
          if (sx >= a.grid.width || sy >= a.grid.height) continue;
          const std::uint8_t* s = &a.pixels[(std::size_t(sy) * std::size_t(a.grid.width) + std::size_t(sx)) * 4];
          for (int k = 0; k < 3; ++k) rgb[k] += double(s[k]) * s[3];
          al += s[3];
          ++cnt;
        }
        std::uint8_t* d = &b.pixels[(std::size_t(y) * std::size_t(b.grid.width) + std::size_t(x)) * 4];
        for (int k = 0; k < 3; ++k) d[k] = al > 0 ? std::uint8_t(std::lround(rgb[k] / al)) : 0;
        d[3] = std::uint8_t(std::lround(al / std::max(cnt, 1)));
      }
    mips.push_back(std::move(b));
  }
  return mips;
}

// Bilinear RGBA of mip `m` at pixel coordinates (x, y) (pixel centres at +0.5), premultiplied by alpha.
void sampleRgba(const Image& m, double x, double y, std::uint8_t* out) {
  const double fx = x - 0.5, fy = y - 0.5;
  const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
  const double a = fx - x0, c = fy - y0;
  double rgb[3] = {0, 0, 0}, al = 0;
  for (int q = 0; q < 4; ++q) {
    const int sx = x0 + (q & 1), sy = y0 + (q >> 1);
    if (sx < 0 || sy < 0 || sx >= m.grid.width || sy >= m.grid.height) continue;
    const double wt = ((q & 1) ? a : 1 - a) * ((q >> 1) ? c : 1 - c);
    const std::uint8_t* s = &m.pixels[(std::size_t(sy) * std::size_t(m.grid.width) + std::size_t(sx)) * 4];
    for (int k = 0; k < 3; ++k) rgb[k] += wt * s[k] * s[3];
    al += wt * s[3];
  }
  for (int k = 0; k < 3; ++k) out[k] = al > 0 ? std::uint8_t(std::clamp(std::lround(rgb[k] / al), 0l, 255l)) : 0;
  out[3] = std::uint8_t(std::clamp(std::lround(al), 0l, 255l));
}

struct Job {
  int level, x, y;
};

// The tiles over the image's extent at every level (level 0: the one or two over it).
std::vector<Job> imageJobs(const std::array<double, 4>& e, int top) {
  std::vector<Job> jobs;
  for (int l = 0; l <= top; ++l) {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    tileRange(l, e, x0, y0, x1, y1);
    if (l == 0) {
      x0 = e[0] >= 0 ? 1 : 0;
      x1 = e[2] >= 0 ? 1 : 0;
    }
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) jobs.push_back({l, x, y});
  }
  return jobs;
}

// One tile's pixels: `toLonLat` (image CRS -> EPSG:4326) places 17 x 17 control points, the pixels
// between them are interpolated; each pixel is a bilinear sample of `mip` (scale: its pixels per
// source pixel).
Image renderTile(const Image& img, const Image& mip, double scale, const Transformer& toLonLat, const Job& j, int channels) {
  const double deg = tileDegrees(j.level);
  const double west = -180.0 + j.x * deg, north = -90.0 + (j.y + 1) * deg;
  constexpr int kc = 17;
  std::vector<double> cx(kc * kc), cy(kc * kc);
  for (int b = 0; b < kc; ++b)
    for (int a = 0; a < kc; ++a) {
      cx[std::size_t(b * kc + a)] = west + deg * a / (kc - 1);
      cy[std::size_t(b * kc + a)] = north - deg * b / (kc - 1);
    }
  toLonLat.inverse(cx.data(), cy.data(), nullptr, cx.size());
  for (std::size_t q = 0; q < cx.size(); ++q) {
    cx[q] = (cx[q] - img.grid.x0) / img.grid.dx;
    cy[q] = (cy[q] - img.grid.y0) / img.grid.dy;
  }
  Image out;
  out.channels = channels;
  out.grid.width = out.grid.height = kImageTile;
  out.pixels.assign(std::size_t(kImageTile) * kImageTile * std::size_t(channels), 0);
  for (int py = 0; py < kImageTile; ++py)
    for (int px = 0; px < kImageTile; ++px) {
      const double fa = (px + 0.5) / kImageTile * (kc - 1), fb = (py + 0.5) / kImageTile * (kc - 1);
      const int a0 = std::min(int(fa), kc - 2), b0 = std::min(int(fb), kc - 2);
      const double ta = fa - a0, tb = fb - b0;
      const auto lerp = [&](const std::vector<double>& v) {
        const double v00 = v[std::size_t(b0 * kc + a0)], v10 = v[std::size_t(b0 * kc + a0 + 1)];
        const double v01 = v[std::size_t((b0 + 1) * kc + a0)], v11 = v[std::size_t((b0 + 1) * kc + a0 + 1)];
        return (v00 * (1 - ta) + v10 * ta) * (1 - tb) + (v01 * (1 - ta) + v11 * ta) * tb;
      };
      std::uint8_t rgba[4] = {0, 0, 0, 0};
      const double sx = lerp(cx) * scale, sy = lerp(cy) * scale;
      if (std::isfinite(sx) && std::isfinite(sy)) sampleRgba(mip, sx, sy, rgba);
      std::uint8_t* d = &out.pixels[(std::size_t(py) * kImageTile + std::size_t(px)) * std::size_t(channels)];
      for (int c = 0; c < channels; ++c) d[c] = rgba[c];
    }
  return out;
}

std::string tileMapXml(const ImagePyramidOptions& o, const ImagePyramidReport& r) {
  std::ostringstream xml;
  xml.precision(17);
  const auto& e = r.rectangle;
  xml << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<TileMap version=\"1.0.0\" tilemapservice=\"http://tms.osgeo.org/1.0.0\">\n"
      << "  <Title>" << o.title << "</Title>\n  <Abstract>theatergen image pyramid, EPSG:4326 geographic tiling</Abstract>\n"
      << "  <SRS>EPSG:4326</SRS>\n  <BoundingBox minx=\"" << e[0] << "\" miny=\"" << e[1] << "\" maxx=\"" << e[2] << "\" maxy=\"" << e[3]
      << "\"/>\n  <Origin x=\"-180\" y=\"-90\"/>\n  <TileFormat width=\"" << kImageTile << "\" height=\"" << kImageTile << "\" mime-type=\""
      << (r.extension == "jpg" ? "image/jpeg" : "image/png") << "\" extension=\"" << r.extension << "\"/>\n  <TileSets profile=\"geodetic\">\n";
  for (int l = 0; l < r.levels; ++l)
    xml << "    <TileSet href=\"" << l << "\" units-per-pixel=\"" << tileDegrees(l) / kImageTile << "\" order=\"" << l << "\"/>\n";
  xml << "  </TileSets>\n</TileMap>\n";
  return xml.str();
}

}  // namespace

ImagePyramidReport writeImagePyramid(const Image& img, const Crs& crsIfNone, const ImagePyramidOptions& o, const fs::path& folder) {
  if (!img.georeferenced) throw Error("image pyramid: the image has no georeference", "give an image with a geotransform and CRS");
  const Crs imgCrs = img.crs.empty() ? crsIfNone : img.crs;
  const Transformer toLonLat(imgCrs, Crs::fromUser("EPSG:4326"));
  const Extent ie = toLonLat.transformExtent(img.grid.extent());
  if (!ie.valid() || !std::isfinite(ie.xmin)) throw Error("image pyramid: PROJ cannot take the image's extent to longitude / latitude");
  ImagePyramidReport r;
  r.rectangle = {ie.xmin, ie.ymin, ie.xmax, ie.ymax};
  const double pixM = cellMetres(img.grid, imgCrs);
  int top = o.maxLevel;
  if (top <= 0) {
    top = 0;
    while (top < kDeepest && tileDegrees(top) / kImageTile * kMetresPerDegree > pixM) ++top;
  }
  top = std::clamp(top, 0, kDeepest);
  r.levels = top + 1;
  const bool jpeg = o.format == "jpeg";
  r.extension = jpeg ? "jpg" : "png";
  const std::vector<Image> mips = mipChain(img);
  const std::vector<Job> jobs = imageJobs(r.rectangle, top);
  std::vector<std::uintmax_t> sizes(jobs.size(), 0);
  parallelFor<std::unique_ptr<Transformer>>(jobs.size(), o.threads, [&](std::size_t k, std::unique_ptr<Transformer>& t) {
    if (!t) t = std::make_unique<Transformer>(toLonLat.clone());
    const Job& j = jobs[k];
    const double tilePix = tileDegrees(j.level) / kImageTile * kMetresPerDegree;
    int mip = 0;
    while (mip + 1 < int(mips.size()) && std::ldexp(pixM, mip + 1) <= tilePix) ++mip;
    const Image out = renderTile(img, mips[std::size_t(mip)], std::ldexp(1.0, -mip), *t, j, jpeg ? 3 : 4);
    const std::vector<std::uint8_t> bytes = jpeg ? encodeJpeg(out, o.quality) : encodePng(out);
    AtomicFile f(folder / std::to_string(j.level) / std::to_string(j.x) / (std::to_string(j.y) + "." + r.extension), Publish::InPlace);
    f.stream().write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    f.commit();
    sizes[k] = bytes.size();
  });
  r.tiles = jobs.size();
  for (auto s : sizes) r.bytes += s;
  AtomicFile f(folder / "tilemapresource.xml", Publish::WithBuild);
  f.stream() << tileMapXml(o, r);
  f.commit();
  return r;
}

}  // namespace tg::geographic
