// WMS 1.1.1 / 1.3.0 GetMap -> Image: the bbox in tiles of at most "max_size" pixels, each decoded
// with GDAL (palettes expanded, grey, RGB, alpha) and copied into one image.
#include <algorithm>

#include "io/ows_common.hpp"

namespace tg::io::ows {

ImageTile decodeImage(const Remote& r, const std::string& url, const HttpResponse& resp, int w, int h) {
  rejectXml(r, url, resp, "an image");
  MemFile mem(resp.body, "");
  GdalErrorCapture cap;
  DatasetPtr ds(GDALDataset::Open(mem.name().c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  if (!ds || ds->GetRasterCount() < 1)
    failUrl(r, url, "the server's answer (" + answerSize(resp) + ") is not a readable image: " + cap.message("unknown format"),
            "check \"format\" (image/png or image/jpeg)");
  if (ds->GetRasterXSize() != w || ds->GetRasterYSize() != h)
    failUrl(r, url, "the server sent a " + std::to_string(ds->GetRasterXSize()) + " x " + std::to_string(ds->GetRasterYSize()) +
                        " image for a " + std::to_string(w) + " x " + std::to_string(h) + " request",
            "lower \"max_size\" to the server's MaxWidth/MaxHeight");
  const int n = ds->GetRasterCount();
  for (int b = 1; b <= n; ++b)
    if (ds->GetRasterBand(b)->GetRasterDataType() != GDT_Byte)
      failUrl(r, url, "the server's image has non-8-bit bands", "ask for image/png or image/jpeg");
  ImageTile t;
  t.w = w;
  t.h = h;
  const std::size_t np = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  t.rgba.assign(np * 4, 255);
  std::vector<std::uint8_t> band(np);
  auto readBand = [&](int b) {
    if (ds->GetRasterBand(b)->RasterIO(GF_Read, 0, 0, w, h, band.data(), w, h, GDT_Byte, 0, 0, nullptr) != CE_None)
      failUrl(r, url, "the server's image is corrupt: " + cap.message(), "try again; check the server");
  };
  GDALColorTable* ct = ds->GetRasterBand(1)->GetColorTable();
  if (n <= 2 && ct && ds->GetRasterBand(1)->GetColorInterpretation() == GCI_PaletteIndex) {
    readBand(1);
    t.colour = true;
    for (std::size_t i = 0; i < np; ++i) {
      const GDALColorEntry* e = ct->GetColorEntry(band[i]);
      if (!e) continue;
      t.rgba[i * 4] = static_cast<std::uint8_t>(e->c1);
      t.rgba[i * 4 + 1] = static_cast<std::uint8_t>(e->c2);
      t.rgba[i * 4 + 2] = static_cast<std::uint8_t>(e->c3);
      t.rgba[i * 4 + 3] = static_cast<std::uint8_t>(e->c4);
      if (e->c4 < 255) t.alpha = true;
    }
    return t;
  }
  const int colourBands = n >= 3 ? 3 : 1;
  for (int c = 0; c < colourBands; ++c) {
    readBand(c + 1);
    for (std::size_t i = 0; i < np; ++i)
      for (int k = (colourBands == 1 ? 0 : c); k < (colourBands == 1 ? 3 : c + 1); ++k) t.rgba[i * 4 + static_cast<std::size_t>(k)] = band[i];
  }
  t.colour = colourBands == 3;
  if (n == 2 || n >= 4) {
    readBand(n == 2 ? 2 : 4);
    for (std::size_t i = 0; i < np; ++i) {
      t.rgba[i * 4 + 3] = band[i];
      if (band[i] < 255) t.alpha = true;
    }
  }
  return t;
}

DataValue acquireWms(const Remote& r) {
  if (!r.bbox) failR(r, "a WMS acquisition needs a \"bbox\"", "give \"bbox\": [xmin, ymin, xmax, ymax] in the acquisition's CRS");
  if (r.target.empty()) failR(r, "a WMS acquisition needs a CRS", "set \"crs\" on the acquisition or the source, e.g. \"EPSG:3946\"");
  if (!r.args.has("layers")) failR(r, "a WMS acquisition needs \"layers\"", "give \"args\": {\"layers\": \"name\"} (comma-separated names)");
  const std::string format = r.args.string("format");
  if (format.rfind("image/", 0) != 0) failR(r, "\"format\" '" + format + "' is not an image type", "use \"image/png\" or \"image/jpeg\"");
  const CrsCode cc = crsCode(r);
  const bool v13 = r.version == "1.3.0";
  const bool swap = v13 && cc.northFirst;
  const Extent b = *r.bbox;
  const auto [W, H] = pixelSize(r, b);
  const int ts = static_cast<int>(r.args.integer("max_size"));
  const double dx = b.width() / W, dy = b.height() / H;

  Image img;
  img.georeferenced = true;
  img.crs = r.target;
  img.grid.width = W;
  img.grid.height = H;
  img.grid.x0 = b.xmin;
  img.grid.y0 = b.ymax;
  img.grid.dx = dx;
  img.grid.dy = -dy;
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(W) * static_cast<std::size_t>(H) * 4, 0);
  bool colour = false, alpha = false;
  for (int row0 = 0; row0 < H; row0 += ts) {
    for (int col0 = 0; col0 < W; col0 += ts) {
      const int tw = std::min(ts, W - col0), th = std::min(ts, H - row0);
      // Edges computed from the whole grid so neighbouring tiles share them exactly.
      const Extent te{b.xmin + col0 * dx, b.ymax - (row0 + th) * dy, col0 + tw == W ? b.xmax : b.xmin + (col0 + tw) * dx,
                      row0 == 0 ? b.ymax : b.ymax - row0 * dy};
      std::string url = requestUrl(r, "GetMap");
      url = withParam(url, "LAYERS", r.args.string("layers"));
      url = withParam(url, "STYLES", r.args.has("styles") ? r.args.string("styles") : "");
      url = withParam(url, v13 ? "CRS" : "SRS", cc.epsg);
      url = withParam(url, "BBOX", bboxText(te, swap));
      url = withParam(url, "WIDTH", std::to_string(tw));
      url = withParam(url, "HEIGHT", std::to_string(th));
      url = withParam(url, "FORMAT", format);
      url = withParam(url, "TRANSPARENT", r.args.boolean("transparent") ? "TRUE" : "FALSE");
      url = withParam(url, "EXCEPTIONS", v13 ? "XML" : "application/vnd.ogc.se_xml");
      url = addParams(url, r);
      ImageTile t;
      get(r, url, [&](const HttpResponse& resp) { t = decodeImage(r, url, resp, tw, th); });
      colour = colour || t.colour;
      alpha = alpha || t.alpha;
      for (int y = 0; y < th; ++y)
        std::copy_n(t.rgba.begin() + static_cast<std::ptrdiff_t>(y) * tw * 4, static_cast<std::size_t>(tw) * 4,
                    rgba.begin() + (static_cast<std::ptrdiff_t>(row0 + y) * W + col0) * 4);
    }
  }
  img.channels = (colour ? 3 : 1) + (alpha ? 1 : 0);
  const std::size_t np = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  img.pixels.resize(np * static_cast<std::size_t>(img.channels));
  for (std::size_t i = 0; i < np; ++i) {
    std::uint8_t* o = img.pixels.data() + i * static_cast<std::size_t>(img.channels);
    const std::uint8_t* s = rgba.data() + i * 4;
    int k = 0;
    o[k++] = s[0];
    if (colour) {
      o[k++] = s[1];
      o[k++] = s[2];
    }
    if (alpha) o[k++] = s[3];
  }
  img.encoding = format.find("jpeg") != std::string::npos ? "jpeg" : "png";
  return std::make_shared<const Image>(std::move(img));
}

std::vector<OptionSpec> wmsOptions() {
  std::vector<OptionSpec> o = {
      enumOption("version", {"1.1.1", "1.3.0"}, "WMS version; 1.3.0 sends geographic (and other north-first EPSG) bboxes in lat/lon order").def("1.3.0"),
      option("layers", OptionType::String, "comma-separated layer names (LAYERS)").alias("layer"),
      option("styles", OptionType::String, "comma-separated style names (STYLES); default: the layers' default styles"),
      option("format", OptionType::String, "image type asked for: image/png or image/jpeg").def("image/png"),
      option("transparent", OptionType::Bool, "ask for transparency where the layers have no data (PNG: alpha 0 there)").def(true),
  };
  for (OptionSpec& s : rasterSizeOptions()) o.push_back(std::move(s));
  o.push_back(option("max_size", OptionType::Integer, "largest width or height of one GetMap (the server's MaxWidth/MaxHeight); larger images are requested in tiles")
                  .def(2048).range(16, 65536).unit("px"));
  return o;
}

}  // namespace tg::io::ows
