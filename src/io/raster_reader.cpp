// Raster acquisitions: elevation grids and images through GDAL.
//
// Same CRS: only the window of source cells covering the bbox is read (RasterIO on that window),
// snapped outward to whole cells plus `margin` cells, so the result's geotransform is the
// source's and every value is a source cell (no resampling).
// Other CRS: the source is warped (GDALWarp into a MEM dataset; GDAL reads only the source
// blocks each output chunk needs) onto a grid in the acquisition CRS covering the bbox, aligned
// to multiples of a resolution equivalent to the source cells (square cells whose area is that
// of one source cell at the bbox centre).
#include <gdal_utils.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <type_traits>

#include "core/parallel.hpp"
#include "core/strings.hpp"
#include "io/gdal_height_sampler.hpp"
#include "io/nodata_sentinels.hpp"
#include "io/readers.hpp"

namespace tg::io {

namespace {

struct Window {
  int col = 0, row = 0, w = 0, h = 0;
};

bool northUp(const double gt[6]) { return gt[2] == 0.0 && gt[4] == 0.0 && gt[1] > 0.0 && gt[5] < 0.0; }

std::string crsLabel(const Crs& c) {
  if (c.empty()) return "unknown CRS";
  if (auto e = c.epsgCode()) return *e;
  return c.name();
}

[[noreturn]] void noOverlap(const ReadRequest& req, const OpenedSource& src, const Extent& srcExtent) {
  std::string hint;
  if (req.reproject) {
    try {
      Transformer t(src.crs, req.target);
      hint = "the source covers " + t.transformExtent(srcExtent).str() + " in " + crsLabel(req.target);
    } catch (const Error&) {
      hint = "give a bbox inside the source extent";
    }
  } else {
    hint = "give a bbox inside the source extent";
  }
  fail(req, "bbox " + req.bbox->str() + " (" + crsLabel(req.target) + ") does not intersect the source extent " +
                srcExtent.str() + " (" + crsLabel(src.crs) + ")",
       hint);
}

// Cells of a north-up raster covering `b`, snapped outward, plus `margin` cells, clamped.
Window windowFor(const double gt[6], int width, int height, const Extent& b, int margin) {
  constexpr double eps = 1e-6;  // cells: a bbox edge on a cell edge does not pull in the neighbour
  const double c0 = (b.xmin - gt[0]) / gt[1], c1 = (b.xmax - gt[0]) / gt[1];
  const double r0 = (b.ymax - gt[3]) / gt[5], r1 = (b.ymin - gt[3]) / gt[5];
  const double lo = -1e9, hi = 1e9;
  auto clampD = [&](double v) { return std::clamp(v, lo, hi); };
  int ic0 = static_cast<int>(std::floor(clampD(c0 + eps))) - margin;
  int ic1 = static_cast<int>(std::ceil(clampD(c1 - eps))) + margin;
  int ir0 = static_cast<int>(std::floor(clampD(r0 + eps))) - margin;
  int ir1 = static_cast<int>(std::ceil(clampD(r1 - eps))) + margin;
  ic0 = std::clamp(ic0, 0, width);
  ic1 = std::clamp(ic1, 0, width);
  ir0 = std::clamp(ir0, 0, height);
  ir1 = std::clamp(ir1, 0, height);
  return {ic0, ir0, ic1 - ic0, ir1 - ir0};
}

GridGeometry gridOf(const double gt[6], const Window& w) {
  GridGeometry g;
  g.width = w.w;
  g.height = w.h;
  g.x0 = gt[0] + w.col * gt[1];
  g.y0 = gt[3] + w.row * gt[5];
  g.dx = gt[1];
  g.dy = gt[5];
  return g;
}

double unitTypeToMetre(const std::string& unit) {
  const std::string u = toLower(unit);
  if (u.empty() || u == "m" || u == "metre" || u == "meter" || u == "metres" || u == "meters") return 1.0;
  if (u == "us-ft" || u == "ftus" || u == "us_ft" || u == "us survey foot" || u == "us_survey_foot" ||
      u == "foot_us" || u == "survey foot" || u == "us foot" || u == "us feet" || u == "us survey feet")
    return 0.3048006096012192;
  if (u == "ft" || u == "foot" || u == "feet" || u == "international foot" || u == "intl foot" || u == "'")
    return 0.3048;
  if (u == "cm" || u == "centimetre" || u == "centimeter") return 0.01;
  if (u == "mm" || u == "millimetre" || u == "millimeter") return 0.001;
  if (u == "km" || u == "kilometre" || u == "kilometer") return 1000.0;
  return 1.0;
}

// The NoData value as the band's own type would hold it (a Float32 band's -3.4e38 etc.).
double nodataInBandType(double nd, GDALDataType t) {
  if (t == GDT_Float32 && std::isfinite(nd)) return static_cast<double>(static_cast<float>(nd));
  return nd;
}

// Reads `w` of `band` as doubles, strip by strip, calling sink(row, values) per row.
template <typename Sink>
void readRows(GDALRasterBand& band, const Window& w, const ReadRequest& req, Sink&& sink) {
  if (w.w <= 0 || w.h <= 0) return;
  const int strip = std::max(1, std::min(w.h, (1 << 22) / std::max(1, w.w)));
  std::vector<double> buf(static_cast<std::size_t>(strip) * static_cast<std::size_t>(w.w));
  GdalErrorCapture cap;
  for (int r = 0; r < w.h; r += strip) {
    const int n = std::min(strip, w.h - r);
    if (band.RasterIO(GF_Read, w.col, w.row + r, w.w, n, buf.data(), w.w, n, GDT_Float64, 0, 0, nullptr) != CE_None)
      fail(req, "reading the raster failed: " + cap.message(), "check the file is complete");
    for (int i = 0; i < n; ++i) sink(r + i, buf.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(w.w));
  }
}

// Per-dataset mask (e.g. a .msk file or an alpha band) of `band`, if any: 0 = invalid.
std::vector<std::uint8_t> readMask(GDALRasterBand& band, const Window& w, const ReadRequest& req) {
  const int flags = band.GetMaskFlags();
  if ((flags & GMF_ALL_VALID) || (flags & GMF_NODATA) || !(flags & (GMF_PER_DATASET | GMF_ALPHA))) return {};
  GDALRasterBand* mask = band.GetMaskBand();
  if (!mask) return {};
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w.w) * static_cast<std::size_t>(w.h));
  GdalErrorCapture cap;
  if (mask->RasterIO(GF_Read, w.col, w.row, w.w, w.h, m.data(), w.w, w.h, GDT_Byte, 0, 0, nullptr) != CE_None)
    fail(req, "reading the raster mask failed: " + cap.message());
  return m;
}

std::string resamplingFor(const ReadRequest& req, const char* fallback) {
  return req.args.has("resampling") ? req.args.string("resampling") : std::string(fallback);
}

// The output grid of a reprojection: covers the bbox (or the whole source) in the target CRS.
GridGeometry targetGrid(OpenedSource& src, const ReadRequest& req, int margin) {
  const Extent srcExtent = io::rasterExtent(*src.ds);
  Transformer fwd(src.crs, req.target);
  const Extent all = fwd.transformExtent(srcExtent);
  if (!all.valid()) fail(req, "the source extent " + srcExtent.str() + " cannot be transformed to " + crsLabel(req.target));
  Extent region = all;
  if (req.bbox) {
    Transformer inv(req.target, src.crs);
    const Extent back = inv.transformExtent(*req.bbox);
    if (!back.intersects(srcExtent) || !req.bbox->intersects(all)) noOverlap(req, src, srcExtent);
    region = req.bbox->intersection(all);
  }
  double res = 0;
  if (auto r = req.args.optNumber("resolution"); r && *r > 0) {
    res = *r;
  } else {
    double gt[6];
    src.ds->GetGeoTransform(gt);
    Transformer inv(req.target, src.crs);
    auto c = inv.transform(region.cx(), region.cy());
    if (!std::isfinite(c[0])) c = {srcExtent.cx(), srcExtent.cy(), 0};
    double xs[3] = {c[0], c[0] + gt[1], c[0] + gt[2]};
    double ys[3] = {c[1], c[1] + gt[4], c[1] + gt[5]};
    fwd.transform(xs, ys, nullptr, 3);
    const double ax = xs[1] - xs[0], ay = ys[1] - ys[0], bx = xs[2] - xs[0], by = ys[2] - ys[0];
    res = std::sqrt(std::abs(ax * by - ay * bx));
    if (!std::isfinite(res) || res <= 0)
      fail(req, "cannot work out a cell size in " + crsLabel(req.target), "give \"resolution\" in the acquisition's args");
  }
  constexpr double eps = 1e-9;
  const double x0 = (std::floor(region.xmin / res + eps) - margin) * res;
  const double x1 = (std::ceil(region.xmax / res - eps) + margin) * res;
  const double y0 = (std::ceil(region.ymax / res - eps) + margin) * res;
  const double y1 = (std::floor(region.ymin / res + eps) - margin) * res;
  const double w = std::round((x1 - x0) / res), h = std::round((y0 - y1) / res);
  if (!(w >= 1 && h >= 1) || w * h > 1.5e9)
    fail(req, "the reprojected grid would be " + std::to_string(w) + " x " + std::to_string(h) + " cells",
         "give a smaller bbox or a larger \"resolution\"");
  GridGeometry g;
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.x0 = x0;
  g.y0 = y0;
  g.dx = res;
  g.dy = -res;
  return g;
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

struct OptionList {
  std::vector<std::string> items;
  void add(std::initializer_list<std::string> v) { items.insert(items.end(), v); }
  std::vector<char*> argv() {
    std::vector<char*> out;
    for (auto& s : items) out.push_back(s.data());
    out.push_back(nullptr);
    return out;
  }
};

// A VRT view of `bands` of the source (optionally with a NoData override or palette expansion).
DatasetPtr bandSubset(OpenedSource& src, const ReadRequest& req, const std::vector<int>& bands,
                      std::optional<double> nodata, bool expandPalette) {
  OptionList o;
  o.add({"-of", "VRT"});
  if (expandPalette) {
    o.add({"-expand", "rgba"});
  } else {
    for (int b : bands) o.add({"-b", std::to_string(b)});
  }
  if (nodata) o.add({"-a_nodata", num(*nodata)});
  auto argv = o.argv();
  GdalErrorCapture cap;
  GDALTranslateOptions* opts = GDALTranslateOptionsNew(argv.data(), nullptr);
  if (!opts) fail(req, "bad band selection: " + cap.message());
  int usageError = 0;
  GDALDatasetH out = GDALTranslate("", GDALDataset::ToHandle(src.ds.get()), opts, &usageError);
  GDALTranslateOptionsFree(opts);
  if (!out) fail(req, "selecting bands failed: " + cap.message());
  return DatasetPtr(GDALDataset::FromHandle(out));
}

// Warps `in` (a view of the source) onto `grid` in the target CRS, into a MEM dataset.
DatasetPtr warp(GDALDataset& in, const OpenedSource& src, const ReadRequest& req, const GridGeometry& grid,
                const std::string& resampling, bool elevation) {
  OptionList o;
  o.add({"-of", "MEM", "-s_srs", src.crs.wkt(), "-t_srs", req.target.wkt()});
  o.add({"-te", num(grid.x0), num(grid.y0 + grid.height * grid.dy), num(grid.x0 + grid.width * grid.dx), num(grid.y0)});
  o.add({"-ts", std::to_string(grid.width), std::to_string(grid.height), "-r", resampling});
  if (elevation) o.add({"-ot", "Float64", "-dstnodata", "nan"});
  else o.add({"-dstalpha"});
  auto argv = o.argv();
  GdalErrorCapture cap;
  GDALWarpAppOptions* opts = GDALWarpAppOptionsNew(argv.data(), nullptr);
  if (!opts) fail(req, "bad reprojection options: " + cap.message());
  GDALDatasetH inH = GDALDataset::ToHandle(&in);
  int usageError = 0;
  GDALDatasetH out = GDALWarp("", nullptr, 1, &inH, opts, &usageError);
  GDALWarpAppOptionsFree(opts);
  if (!out) fail(req, "reprojection to " + crsLabel(req.target) + " failed: " + cap.message());
  return DatasetPtr(GDALDataset::FromHandle(out));
}

std::optional<double> nodataOf(GDALRasterBand& band, const ReadRequest& req) {
  if (auto nd = req.args.optNumber("nodata")) return nd;
  int has = 0;
  const double v = band.GetNoDataValue(&has);
  if (has) return v;
  return std::nullopt;
}

// What a cell of `band` is for this acquisition: its NoData ("nodata", else the band's, as the
// band's type holds it) and the sentinels (io/nodata_sentinels.hpp) unless "sentinels": "heights".
CellRule cellRule(GDALRasterBand& band, const ReadRequest& req) {
  std::optional<double> nd = nodataOf(band, req);
  if (nd) nd = nodataInBandType(*nd, band.GetRasterDataType());
  return CellRule(nd, req.args.has("sentinels") && req.args.string("sentinels") == "heights");
}

// The counted sentinels of an acquisition as one warning naming the values and their cells.
void warnSentinels(const ReadRequest& req, const std::optional<double>& nd, const SentinelCounts& counts) {
  if (counts.empty()) return;
  const std::string declared = !nd ? std::string("the band declares no NoData") : "its NoData is " + num(*nd);
  warn(req, "NoData.Sentinel: " + counts.describe() + " (" + declared + "): common NoData values are never heights, these cells are NoData",
       "give the file's NoData in \"nodata\"; \"sentinels\": \"heights\" keeps -9999, -32768 and ±3.4e38 as heights");
}

// The source cells a warp onto `grid` reads (the grid's extent taken back to the source CRS, plus
// 4 cells for the resampling kernel), as a Float64 MEM dataset whose NoData and sentinel cells
// are NaN (its NoData); nullptr, reading nothing more, when those cells hold no sentinel.
DatasetPtr cleanedWindow(OpenedSource& src, GDALRasterBand& band, const ReadRequest& req, const GridGeometry& grid,
                         const CellRule& rule, SentinelCounts& counts);

// Heights of `w` of `band` into `out`: NoData, sentinel and masked cells -> NaN, scale/offset
// applied. Returns the sentinel cells met (masked cells are not counted).
SentinelCounts fillHeights(GDALRasterBand& band, const Window& w, const ReadRequest& req, const CellRule& rule, double scale,
                           double offset, std::vector<float>& out) {
  out.assign(static_cast<std::size_t>(w.w) * static_cast<std::size_t>(w.h), std::numeric_limits<float>::quiet_NaN());
  const std::vector<std::uint8_t> mask = readMask(band, w, req);
  SentinelCounts counts;
  readRows(band, w, req, [&](int row, const double* v) {
    const std::size_t base = static_cast<std::size_t>(row) * static_cast<std::size_t>(w.w);
    for (int c = 0; c < w.w; ++c) {
      if (!mask.empty() && mask[base + static_cast<std::size_t>(c)] == 0) continue;
      const double x = v[c];
      if (rule.height(x, counts)) out[base + static_cast<std::size_t>(c)] = static_cast<float>(x * scale + offset);
    }
  });
  return counts;
}

std::vector<int> parseBands(const ReadRequest& req, int count) {
  std::vector<int> bands;
  const std::string text = req.args.string("bands");
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const long b = std::strtol(item.c_str(), &end, 10);
    while (end && *end == ' ') ++end;
    if (item.empty() || !end || *end != '\0' || b < 1 || b > count)
      fail(req, "\"bands\": '" + text + "' is not a list of band numbers between 1 and " + std::to_string(count),
           "give e.g. \"1,2,3\"");
    bands.push_back(static_cast<int>(b));
  }
  if (bands.empty() || bands.size() > 4) fail(req, "\"bands\" must list 1 to 4 bands, got '" + text + "'");
  return bands;
}

// Default image bands: grey, grey+alpha, RGB or RGBA (alpha only when band 4 says so).
std::vector<int> defaultImageBands(GDALDataset& ds) {
  const int n = ds.GetRasterCount();
  auto isAlpha = [&](int b) { return ds.GetRasterBand(b)->GetColorInterpretation() == GCI_AlphaBand; };
  if (n == 1) return {1};
  if (n == 2) return isAlpha(2) ? std::vector<int>{1, 2} : std::vector<int>{1};
  if (n == 3) return {1, 2, 3};
  return isAlpha(4) ? std::vector<int>{1, 2, 3, 4} : std::vector<int>{1, 2, 3};
}

// Builds an 8-bit image from `bands` of `ds` over `w`: bands.size() 1 = grey, 2 = grey+alpha,
// 3 = RGB, 4 = RGBA. A single palette band is expanded to RGB(A). With `nodataAlpha`, an alpha
// channel is added (when there is none) that is 0 where every colour band holds its NoData.
Image buildImage(GDALDataset& ds, const Window& w, const std::vector<int>& bands, bool nodataAlpha,
                 const ReadRequest& req) {
  const std::size_t npx = static_cast<std::size_t>(w.w) * static_cast<std::size_t>(w.h);
  const bool hasAlpha = bands.size() == 2 || bands.size() == 4;
  const std::size_t colourCount = hasAlpha ? bands.size() - 1 : bands.size();

  // Colour planes, as doubles, plus a validity plane.
  std::vector<std::vector<double>> planes;
  std::vector<bool> anyNodata(colourCount, false);
  std::vector<std::vector<std::uint8_t>> nodataHit;
  GDALColorTable* palette = nullptr;
  if (colourCount == 1) {
    GDALRasterBand* b = ds.GetRasterBand(bands[0]);
    if (b->GetColorInterpretation() == GCI_PaletteIndex) palette = b->GetColorTable();
  }
  for (std::size_t i = 0; i < colourCount; ++i) {
    GDALRasterBand& band = *ds.GetRasterBand(bands[i]);
    std::vector<double> plane(npx);
    readRows(band, w, req, [&](int row, const double* v) {
      std::memcpy(plane.data() + static_cast<std::size_t>(row) * static_cast<std::size_t>(w.w), v,
                  sizeof(double) * static_cast<std::size_t>(w.w));
    });
    std::vector<std::uint8_t> hit;
    if (auto nd = nodataOf(band, req); nd && nodataAlpha) {
      const double v = nodataInBandType(*nd, band.GetRasterDataType());
      hit.resize(npx);
      for (std::size_t p = 0; p < npx; ++p) hit[p] = (plane[p] == v || (std::isnan(v) && std::isnan(plane[p]))) ? 1 : 0;
      anyNodata[i] = true;
    }
    nodataHit.push_back(std::move(hit));
    planes.push_back(std::move(plane));
  }
  std::vector<std::uint8_t> alpha;
  if (hasAlpha) {
    GDALRasterBand& band = *ds.GetRasterBand(bands.back());
    const GDALDataType t = band.GetRasterDataType();
    const double amax = t == GDT_UInt16 ? 65535.0 : (t == GDT_Byte ? 255.0 : 1.0);
    alpha.resize(npx);
    readRows(band, w, req, [&](int row, const double* v) {
      for (int c = 0; c < w.w; ++c) {
        const double a = std::clamp(std::round(v[c] / amax * 255.0), 0.0, 255.0);
        alpha[static_cast<std::size_t>(row) * static_cast<std::size_t>(w.w) + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(a);
      }
    });
  } else if (nodataAlpha && std::any_of(anyNodata.begin(), anyNodata.end(), [](bool b) { return b; })) {
    alpha.assign(npx, 255);
    for (std::size_t p = 0; p < npx; ++p) {
      bool all = true;
      for (std::size_t i = 0; i < colourCount && all; ++i) all = anyNodata[i] && nodataHit[i][p];
      if (all) alpha[p] = 0;
    }
  } else if (nodataAlpha) {
    // A per-dataset mask (.msk) without alpha band.
    std::vector<std::uint8_t> mask = readMask(*ds.GetRasterBand(bands[0]), w, req);
    if (!mask.empty()) {
      alpha.resize(npx);
      for (std::size_t p = 0; p < npx; ++p) alpha[p] = mask[p] ? 255 : 0;
    }
  }

  Image img;
  std::vector<std::array<std::uint8_t, 4>> lut;
  bool paletteAlpha = false;
  if (palette) {
    lut.resize(256, {0, 0, 0, 0});
    for (int i = 0; i < std::min(256, palette->GetColorEntryCount()); ++i) {
      const GDALColorEntry* e = palette->GetColorEntry(i);
      lut[static_cast<std::size_t>(i)] = {static_cast<std::uint8_t>(std::clamp<short>(e->c1, 0, 255)),
                                          static_cast<std::uint8_t>(std::clamp<short>(e->c2, 0, 255)),
                                          static_cast<std::uint8_t>(std::clamp<short>(e->c3, 0, 255)),
                                          static_cast<std::uint8_t>(std::clamp<short>(e->c4, 0, 255))};
      paletteAlpha = paletteAlpha || e->c4 < 255;
    }
  }
  const int colourChannels = palette ? 3 : static_cast<int>(colourCount);
  const bool outAlpha = !alpha.empty() || paletteAlpha;
  img.channels = colourChannels + (outAlpha ? 1 : 0);
  img.pixels.assign(npx * static_cast<std::size_t>(img.channels), 0);
  const auto ch = static_cast<std::size_t>(img.channels);

  if (palette) {
    for (std::size_t p = 0; p < npx; ++p) {
      const auto idx = static_cast<std::size_t>(std::clamp(planes[0][p], 0.0, 255.0));
      for (std::size_t k = 0; k < 3; ++k) img.pixels[p * ch + k] = lut[idx][k];
      if (outAlpha) img.pixels[p * ch + 3] = std::min(lut[idx][3], alpha.empty() ? std::uint8_t{255} : alpha[p]);
    }
  } else {
    // Byte bands are copied; other types are stretched linearly from their joint min..max.
    bool allByte = true;
    for (std::size_t i = 0; i < colourCount; ++i) allByte = allByte && ds.GetRasterBand(bands[i])->GetRasterDataType() == GDT_Byte;
    double lo = 0, hi = 255;
    if (!allByte) {
      lo = std::numeric_limits<double>::infinity();
      hi = -lo;
      for (std::size_t i = 0; i < colourCount; ++i)
        for (std::size_t p = 0; p < npx; ++p) {
          const double v = planes[i][p];
          if (!std::isfinite(v) || (anyNodata[i] && nodataHit[i][p]) || (!alpha.empty() && alpha[p] == 0)) continue;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      if (!(hi > lo)) { lo = std::isfinite(lo) ? lo : 0; hi = lo + 1; }
    }
    const double k = 255.0 / (hi - lo);
    for (std::size_t i = 0; i < colourCount; ++i)
      for (std::size_t p = 0; p < npx; ++p) {
        const double v = planes[i][p];
        const double s = std::isfinite(v) ? std::clamp(std::round((v - lo) * k), 0.0, 255.0) : 0.0;
        img.pixels[p * ch + i] = static_cast<std::uint8_t>(s);
      }
    if (outAlpha)
      for (std::size_t p = 0; p < npx; ++p) img.pixels[p * ch + colourCount] = alpha[p];
  }
  return img;
}

DatasetPtr cleanedWindow(OpenedSource& src, GDALRasterBand& band, const ReadRequest& req, const GridGeometry& grid,
                         const CellRule& rule, SentinelCounts& counts) {
  GDALDataset& ds = *src.ds;
  double gt[6], inv[6];
  ds.GetGeoTransform(gt);
  if (!GDALInvGeoTransform(gt, inv)) return nullptr;
  Extent e{grid.x0, grid.y0 + grid.height * grid.dy, grid.x0 + grid.width * grid.dx, grid.y0};
  if (!src.crs.empty() && !req.target.empty() && !src.crs.equivalentTo(req.target)) e = Transformer(req.target, src.crs).transformExtent(e);
  if (!e.valid()) return nullptr;
  double c0 = 1e18, c1 = -1e18, r0 = 1e18, r1 = -1e18;
  for (const auto& [x, y] : {std::pair{e.xmin, e.ymin}, {e.xmin, e.ymax}, {e.xmax, e.ymin}, {e.xmax, e.ymax}}) {
    const double c = inv[0] + x * inv[1] + y * inv[2], r = inv[3] + x * inv[4] + y * inv[5];
    c0 = std::min(c0, c), c1 = std::max(c1, c), r0 = std::min(r0, r), r1 = std::max(r1, r);
  }
  constexpr int kernel = 4;
  const int W = ds.GetRasterXSize(), H = ds.GetRasterYSize();
  const int ic0 = std::clamp(static_cast<int>(std::floor(std::max(c0, -1e9))) - kernel, 0, W);
  const int ic1 = std::clamp(static_cast<int>(std::ceil(std::min(c1, 1e9))) + kernel, 0, W);
  const int ir0 = std::clamp(static_cast<int>(std::floor(std::max(r0, -1e9))) - kernel, 0, H);
  const int ir1 = std::clamp(static_cast<int>(std::ceil(std::min(r1, 1e9))) + kernel, 0, H);
  const Window w{ic0, ir0, ic1 - ic0, ir1 - ir0};
  if (w.w <= 0 || w.h <= 0) return nullptr;
  std::vector<double> cells(static_cast<std::size_t>(w.w) * static_cast<std::size_t>(w.h), std::nan(""));
  const std::vector<std::uint8_t> mask = readMask(band, w, req);
  readRows(band, w, req, [&](int row, const double* v) {
    const std::size_t base = static_cast<std::size_t>(row) * static_cast<std::size_t>(w.w);
    for (int c = 0; c < w.w; ++c)
      if ((mask.empty() || mask[base + static_cast<std::size_t>(c)] != 0) && rule.height(v[c], counts)) cells[base + static_cast<std::size_t>(c)] = v[c];
  });
  if (counts.empty()) return nullptr;
  GdalErrorCapture cap;
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  DatasetPtr out(mem ? mem->Create("", w.w, w.h, 1, GDT_Float64, nullptr) : nullptr);
  if (!out) fail(req, "cannot make a copy of the source cells without their NoData sentinels: " + cap.message());
  double wgt[6] = {gt[0] + w.col * gt[1] + w.row * gt[2], gt[1], gt[2], gt[3] + w.col * gt[4] + w.row * gt[5], gt[4], gt[5]};
  out->SetGeoTransform(wgt);
  if (const OGRSpatialReference* srs = ds.GetSpatialRef()) out->SetSpatialRef(srs);
  GDALRasterBand* b = out->GetRasterBand(1);
  b->SetNoDataValue(std::nan(""));
  if (b->RasterIO(GF_Write, 0, 0, w.w, w.h, cells.data(), w.w, w.h, GDT_Float64, 0, 0, nullptr) != CE_None)
    fail(req, "cannot make a copy of the source cells without their NoData sentinels: " + cap.message());
  return out;
}

}  // namespace

ElevationRaster readElevation(OpenedSource& src, const ReadRequest& req) {
  GDALDataset& ds = *src.ds;
  const int bandNo = static_cast<int>(req.args.has("band") ? req.args.integer("band") : 1);
  if (bandNo < 1 || bandNo > ds.GetRasterCount())
    fail(req, "has no band " + std::to_string(bandNo) + " (it has " + std::to_string(ds.GetRasterCount()) + ")",
         "set \"band\" between 1 and " + std::to_string(ds.GetRasterCount()));
  GDALRasterBand& band = *ds.GetRasterBand(bandNo);
  const int margin = static_cast<int>(req.args.has("margin") ? req.args.integer("margin") : 1);
  int hasScale = 0, hasOffset = 0;
  double scale = band.GetScale(&hasScale), offset = band.GetOffset(&hasOffset);
  if (!hasScale || scale == 0.0) scale = 1.0;
  if (!hasOffset) offset = 0.0;
  const CellRule rule = cellRule(band, req);

  ElevationRaster out;
  out.crs = req.target;
  out.verticalUnit = req.args.has("verticalUnit") ? req.args.number("verticalUnit")
                                                  : unitTypeToMetre(band.GetUnitType() ? band.GetUnitType() : "");
  double gt[6];
  ds.GetGeoTransform(gt);
  if (!req.reproject && northUp(gt)) {
    Window w{0, 0, ds.GetRasterXSize(), ds.GetRasterYSize()};
    if (req.bbox) {
      const Extent e = io::rasterExtent(ds);
      if (!req.bbox->intersects(e)) noOverlap(req, src, e);
      w = windowFor(gt, ds.GetRasterXSize(), ds.GetRasterYSize(), *req.bbox, margin);
      if (w.w <= 0 || w.h <= 0) noOverlap(req, src, e);
    }
    out.grid = gridOf(gt, w);
    warnSentinels(req, nodataOf(band, req), fillHeights(band, w, req, rule, scale, offset, out.z));
    return out;
  }
  if (src.crs.empty() && req.target.empty())
    fail(req, "is not north-up and has no CRS to warp it in", "declare \"crs\" on the source");
  ReadRequest same = req;
  if (!req.reproject) same.target = src.crs;
  const GridGeometry grid = targetGrid(src, same, margin);
  // Sentinels must not be blended into heights: the source cells the warp reads are copied with
  // them (and the NoData) as NaN when there are any.
  SentinelCounts counts;
  DatasetPtr view = cleanedWindow(src, band, same, grid, rule, counts);
  if (!view) view = bandSubset(src, req, {bandNo}, req.args.optNumber("nodata"), false);
  warnSentinels(req, nodataOf(band, req), counts);
  DatasetPtr warped = warp(*view, src, same, grid, resamplingFor(req, "bilinear"), true);
  out.grid = grid;
  fillHeights(*warped->GetRasterBand(1), Window{0, 0, grid.width, grid.height}, req, CellRule(std::nan(""), true), scale, offset, out.z);
  return out;
}

std::uint64_t rasterCells(OpenedSource& src, const ReadRequest& req) {
  GDALDataset& ds = *src.ds;
  const int margin = static_cast<int>(req.args.has("margin") ? req.args.integer("margin") : 1);
  double gt[6];
  ds.GetGeoTransform(gt);
  if (!req.reproject && northUp(gt)) {
    Window w{0, 0, ds.GetRasterXSize(), ds.GetRasterYSize()};
    if (req.bbox) {
      if (!req.bbox->intersects(io::rasterExtent(ds))) return 0;
      w = windowFor(gt, ds.GetRasterXSize(), ds.GetRasterYSize(), *req.bbox, margin);
    }
    return static_cast<std::uint64_t>(std::max(0, w.w)) * static_cast<std::uint64_t>(std::max(0, w.h));
  }
  ReadRequest same = req;
  if (!req.reproject) same.target = src.crs;
  const GridGeometry grid = targetGrid(src, same, margin);
  return static_cast<std::uint64_t>(grid.width) * static_cast<std::uint64_t>(grid.height);
}

Image readImage(OpenedSource& src, const ReadRequest& req) {
  GDALDataset& ds = *src.ds;
  const std::vector<int> bands = req.args.has("bands") ? parseBands(req, ds.GetRasterCount()) : defaultImageBands(ds);
  const int margin = static_cast<int>(req.args.has("margin") ? req.args.integer("margin") : 1);
  double gt[6];
  ds.GetGeoTransform(gt);
  Image img;
  if (!req.reproject && northUp(gt)) {
    Window w{0, 0, ds.GetRasterXSize(), ds.GetRasterYSize()};
    if (req.bbox) {
      const Extent e = io::rasterExtent(ds);
      if (!req.bbox->intersects(e)) noOverlap(req, src, e);
      w = windowFor(gt, ds.GetRasterXSize(), ds.GetRasterYSize(), *req.bbox, margin);
      if (w.w <= 0 || w.h <= 0) noOverlap(req, src, e);
    }
    img = buildImage(ds, w, bands, true, req);
    img.grid = gridOf(gt, w);
  } else {
    if (src.crs.empty()) fail(req, "is not north-up and has no CRS to warp it in", "declare \"crs\" on the source");
    ReadRequest same = req;
    if (!req.reproject) same.target = src.crs;
    const GridGeometry grid = targetGrid(src, same, margin);
    const bool palette = bands.size() == 1 && ds.GetRasterBand(bands[0])->GetColorInterpretation() == GCI_PaletteIndex;
    DatasetPtr view = bandSubset(src, req, bands, req.args.optNumber("nodata"), palette);
    DatasetPtr warped = warp(*view, src, same, grid, resamplingFor(req, "cubic"), false);
    // Output: the colour bands, then the alpha band GDALWarp added (or carried over).
    const int n = warped->GetRasterCount();
    std::vector<int> outBands;
    for (int b = 1; b <= n; ++b) outBands.push_back(b);
    if (outBands.size() > 4) outBands.erase(outBands.begin() + 3, outBands.end() - 1);
    img = buildImage(*warped, Window{0, 0, grid.width, grid.height}, outBands, false, req);
    img.grid = grid;
  }
  img.georeferenced = true;
  img.crs = req.reproject ? req.target : src.crs;
  return img;
}

std::shared_ptr<HeightSampler> elevationSampler(OpenedSource& src, const ReadRequest& req, std::string* whyNot) {
  GDALDataset& ds = *src.ds;
  const int bandNo = static_cast<int>(req.args.has("band") ? req.args.integer("band") : 1);
  if (bandNo < 1 || bandNo > ds.GetRasterCount())
    fail(req, "has no band " + std::to_string(bandNo) + " (it has " + std::to_string(ds.GetRasterCount()) + ")",
         "set \"band\" between 1 and " + std::to_string(ds.GetRasterCount()));
  double gt[6];
  ds.GetGeoTransform(gt);
  if (req.reproject || !northUp(gt)) {
    if (whyNot) *whyNot = req.reproject ? "the acquisition reprojects" : "the raster is not north-up";
    return nullptr;
  }
  const int maskFlags = ds.GetRasterBand(bandNo)->GetMaskFlags();
  if (!(maskFlags & GMF_ALL_VALID) && !(maskFlags & GMF_NODATA) && (maskFlags & (GMF_PER_DATASET | GMF_ALPHA))) {
    if (whyNot) *whyNot = "the raster has a mask band";
    return nullptr;
  }
  GDALRasterBand& band = *ds.GetRasterBand(bandNo);
  const int margin = static_cast<int>(req.args.has("margin") ? req.args.integer("margin") : 1);
  int hasScale = 0, hasOffset = 0;
  double scale = band.GetScale(&hasScale), offset = band.GetOffset(&hasOffset);
  if (!hasScale || scale == 0.0) scale = 1.0;
  if (!hasOffset) offset = 0.0;
  const double vunit = req.args.has("verticalUnit") ? req.args.number("verticalUnit")
                                                    : unitTypeToMetre(band.GetUnitType() ? band.GetUnitType() : "");
  Window w{0, 0, ds.GetRasterXSize(), ds.GetRasterYSize()};
  if (req.bbox) {
    const Extent e = io::rasterExtent(ds);
    if (!req.bbox->intersects(e)) noOverlap(req, src, e);
    w = windowFor(gt, ds.GetRasterXSize(), ds.GetRasterYSize(), *req.bbox, margin);
    if (w.w <= 0 || w.h <= 0) noOverlap(req, src, e);
  }
  // Tiles read the raster once per level, row span by row span: GDAL's block cache only needs
  // to hold one row of blocks. Unless the user set GDAL_CACHEMAX, it is capped at 128 MiB (the
  // default is 5 % of the RAM) so that memory does not grow with the area.
  if (!CPLGetConfigOption("GDAL_CACHEMAX", nullptr) && GDALGetCacheMax64() > (GIntBig(128) << 20)) GDALSetCacheMax64(GIntBig(128) << 20);
  // The sentinels are counted as the tiles read their cells, each once (the sampler's decoded
  // blocks), and named after the reads by warnAboutReads, as acquire() would name them.
  const CellRule rule = cellRule(band, req);
  int blockW = 0, blockH = 0;
  band.GetBlockSize(&blockW, &blockH);
  GdalSamplerSpec spec{src.path,       src.driver, bandNo, {w.col, w.row, w.w, w.h}, band.GetXSize(), band.GetYSize(), blockW, blockH,
                       gridOf(gt, w), req.target, vunit,  rule,   scale,  offset,  req.label, {}};
  if (req.diags)
    spec.warnSentinels = [req, nd = nodataOf(band, req)](const SentinelCounts& counts, Diagnostics& diags) {
      ReadRequest to = req;
      to.diags = &diags;
      warnSentinels(to, nd, counts);
    };
  return makeGdalHeightSampler(std::move(spec));
}

}  // namespace tg::io
