// WCS 1.0.0 / 2.0.1 GetCoverage -> ElevationRaster: the bbox (BBOX, or SUBSET on the coverage's
// axes), an optional size, a GeoTIFF answer read with the local elevation reader.
#include "io/ows_common.hpp"

namespace tg::io::ows {

ElevationRaster decodeCoverage(const Remote& r, const std::string& url, const HttpResponse& resp) {
  rejectXml(r, url, resp, "a GeoTIFF coverage");
  MemFile mem(resp.body, ".tif");
  GdalErrorCapture cap;
  OpenedSource src;
  src.ds.reset(GDALDataset::Open(mem.name().c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  if (!src.ds || src.ds->GetRasterCount() < 1)
    failUrl(r, url, "the server's answer (" + answerSize(resp) + ") is not a readable raster: " + cap.message("unknown format"),
            "ask for a GeoTIFF (\"format\": \"image/tiff\" for WCS 2.0, \"GTiff\" for 1.0)");
  requireRasterSize(r, url, resp, *src.ds);
  double gt[6];
  if (src.ds->GetGeoTransform(gt) != CE_None) failUrl(r, url, "the server's coverage has no georeferencing", "ask for a GeoTIFF");
  src.kind = DataKind::Elevation;
  src.id = r.src->id;
  src.path = url;
  try {
    src.crs = crsFromSrs(src.ds->GetSpatialRef());
  } catch (const Error&) {
    src.crs = Crs();
  }
  if (src.crs.empty()) src.crs = r.target;
  if (!r.target.empty() && !src.crs.equivalentTo(r.target))
    failUrl(r, url, "the server sent the coverage in " + src.crs.name() + " instead of " + r.target.name(),
            "the server may not reproject coverages: ask in its native CRS");
  ReadRequest req = answerRequest(r, url);
  req.target = src.crs;
  Json a = Json::object();
  for (const char* k : {"band", "nodata", "verticalUnit"})
    if (r.args.has(k)) a[k] = r.args.json()[k];
  req.args = Args(a);
  return readElevation(src, req);
}

DataValue acquireWcs(const Remote& r) {
  if (!r.bbox) failR(r, "a WCS acquisition needs a \"bbox\"", "give \"bbox\": [xmin, ymin, xmax, ymax] in the acquisition's CRS");
  if (r.target.empty()) failR(r, "a WCS acquisition needs a CRS", "set \"crs\" on the acquisition or the source");
  if (!r.args.has("coverage")) failR(r, "a WCS acquisition needs \"coverage\"", "give \"args\": {\"coverage\": \"dem\"}");
  const CrsCode cc = crsCode(r);
  const Extent& b = *r.bbox;
  const bool v2 = r.version == "2.0.1";
  std::string url = requestUrl(r, "GetCoverage");
  const bool sized = r.args.has("width") || r.args.has("height") || r.args.has("resolution");
  if (!v2) {
    url = withParam(url, "COVERAGE", r.args.string("coverage"));
    url = withParam(url, "CRS", cc.epsg);
    url = withParam(url, "BBOX", bboxText(b, false));
    if (!sized) failR(r, "a WCS 1.0 acquisition needs \"resolution\" (or \"width\"/\"height\")", "e.g. \"resolution\": 1 (CRS units per cell)");
    const auto [W, H] = pixelSize(r, b);
    url = withParam(url, "WIDTH", std::to_string(W));
    url = withParam(url, "HEIGHT", std::to_string(H));
    url = withParam(url, "FORMAT", r.args.has("format") ? r.args.string("format") : "GTiff");
  } else {
    std::string labels = r.args.has("axis_labels") ? r.args.string("axis_labels") : (r.target.isGeographic() ? "long,lat" : "x,y");
    const auto comma = labels.find(',');
    if (comma == std::string::npos) failR(r, "\"axis_labels\" must be two names, e.g. \"x,y\"");
    const std::string ax = trimmed(labels.substr(0, comma)), ay = trimmed(labels.substr(comma + 1));
    const std::string crsUri = "http://www.opengis.net/def/crs/EPSG/0/" + std::to_string(cc.code);
    url = withParam(url, "COVERAGEID", r.args.string("coverage"));
    url = withParam(url, "SUBSETTINGCRS", crsUri);
    url = withParam(url, "OUTPUTCRS", crsUri);
    url = withParam(url, "SUBSET", ax + "(" + fmt(b.xmin) + "," + fmt(b.xmax) + ")");
    url = withParam(url, "SUBSET", ay + "(" + fmt(b.ymin) + "," + fmt(b.ymax) + ")");
    if (sized) {
      const auto [W, H] = pixelSize(r, b);
      url = withParam(url, "SCALESIZE", ax + "(" + std::to_string(W) + ")," + ay + "(" + std::to_string(H) + ")");
    }
    url = withParam(url, "FORMAT", r.args.has("format") ? r.args.string("format") : "image/tiff");
  }
  url = addParams(url, r);
  ElevationRaster out;
  get(r, url, [&](const HttpResponse& resp) { out = decodeCoverage(r, url, resp); });
  return std::make_shared<const ElevationRaster>(std::move(out));
}

std::vector<OptionSpec> wcsOptions() {
  std::vector<OptionSpec> o = {
      enumOption("version", {"1.0.0", "2.0.1"}, "WCS version").def("2.0.1"),
      option("coverage", OptionType::String, "coverage name (COVERAGE for 1.0, COVERAGEID for 2.0)").alias("coverageId"),
      option("format", OptionType::String, "FORMAT of the answer, a GeoTIFF; default: image/tiff (2.0), GTiff (1.0)"),
      option("axis_labels", OptionType::String, "WCS 2.0: the coverage's axis labels for SUBSET, x then y; default \"x,y\" (\"long,lat\" for geographic CRSs)"),
      option("band", OptionType::Integer, "band holding the heights").def(1).range(1, std::nullopt),
      option("nodata", OptionType::Number, "NoData value overriding the coverage's"),
      option("verticalUnit", OptionType::Number, "metres per height unit").range(0, std::nullopt).unit("m"),
  };
  for (OptionSpec& s : rasterSizeOptions()) o.push_back(std::move(s));
  return o;
}

}  // namespace tg::io::ows
