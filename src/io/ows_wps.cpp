// WPS 1.0.0 Execute (POST) -> the raw output of a process decoded as features, elevation or an
// image: literal, complex and reference inputs, the bbox as BoundingBoxData, RawDataOutput.
#include "core/strings.hpp"
#include "io/ows_common.hpp"

namespace tg::io::ows {

namespace {

std::string cdata(const std::string& v) {
  std::string o = "<![CDATA[";
  std::size_t p = 0, q;
  while ((q = v.find("]]>", p)) != std::string::npos) {
    o += v.substr(p, q - p) + "]]]]><![CDATA[>";
    p = q + 3;
  }
  return o + v.substr(p) + "]]>";
}

std::string wpsInput(const Remote& r, const std::string& name, const Json& v) {
  const std::string head = "<wps:Input><ows:Identifier>" + xmlEscape(name) + "</ows:Identifier>";
  if (v.is_string()) return head + "<wps:Data><wps:LiteralData>" + xmlEscape(v.get<std::string>()) + "</wps:LiteralData></wps:Data></wps:Input>";
  if (v.is_boolean()) return head + "<wps:Data><wps:LiteralData>" + (v.get<bool>() ? "true" : "false") + "</wps:LiteralData></wps:Data></wps:Input>";
  if (v.is_number_integer()) return head + "<wps:Data><wps:LiteralData>" + std::to_string(v.get<long long>()) + "</wps:LiteralData></wps:Data></wps:Input>";
  if (v.is_number()) return head + "<wps:Data><wps:LiteralData>" + fmt(v.get<double>()) + "</wps:LiteralData></wps:Data></wps:Input>";
  if (v.is_object() && v.contains("href") && v["href"].is_string()) {
    std::string a = " xlink:href=\"" + xmlEscape(v["href"].get<std::string>()) + "\"";
    if (v.contains("mimeType") && v["mimeType"].is_string()) a += " mimeType=\"" + xmlEscape(v["mimeType"].get<std::string>()) + "\"";
    return head + "<wps:Reference" + a + "/></wps:Input>";
  }
  if (v.is_object() && v.contains("value")) {
    const Json& val = v["value"];
    std::string a;
    if (v.contains("mimeType") && v["mimeType"].is_string()) a = " mimeType=\"" + xmlEscape(v["mimeType"].get<std::string>()) + "\"";
    const std::string text = val.is_string() ? val.get<std::string>() : val.dump();
    return head + "<wps:Data><wps:ComplexData" + a + ">" + cdata(text) + "</wps:ComplexData></wps:Data></wps:Input>";
  }
  failR(r, "\"inputs\": '" + name + "' must be a literal (string, number, boolean), {\"value\": ..., \"mimeType\": ...} or {\"href\": url}",
        "e.g. \"inputs\": {\"distance\": 10, \"features\": {\"mimeType\": \"application/geo+json\", \"value\": {...}}}");
}

DataKind wpsKind(const Remote& r, const std::string& mime) {
  if (r.args.has("kind")) {
    const std::string k = toLower(r.args.string("kind"));
    if (k == "elevation") return DataKind::Elevation;
    if (k == "image") return DataKind::Image;
    return DataKind::Features;
  }
  const std::string m = toLower(mime);
  if (m.find("tiff") != std::string::npos) return DataKind::Elevation;
  if (m.rfind("image/", 0) == 0) return DataKind::Image;
  return DataKind::Features;
}

}  // namespace

DataValue decodeWps(const Remote& r, const std::string& url, const HttpResponse& resp, DataKind kind) {
  const std::string what = kind == DataKind::Features ? "features" : kind == DataKind::Elevation ? "a raster" : "an image";
  const bool xmlPayload = kind == DataKind::Features && (resp.contentType.find("gml") != std::string::npos);
  if (!xmlPayload) rejectXml(r, url, resp, what);
  else requireXml(r, url, resp, what);
  MemFile mem(resp.body, kind == DataKind::Features ? (xmlPayload ? ".gml" : ".json") : ".tif");
  GdalErrorCapture cap;
  OpenedSource src;
  src.ds.reset(GDALDataset::Open(mem.name().c_str(), (kind == DataKind::Features ? GDAL_OF_VECTOR : GDAL_OF_RASTER) | GDAL_OF_READONLY,
                                 nullptr, nullptr, nullptr));
  if (!src.ds)
    failUrl(r, url, "the process output (" + answerSize(resp) + ") cannot be read as " + what + ": " + cap.message("unknown format"),
            "check \"output\", \"mime_type\" and \"kind\"");
  if (kind != DataKind::Features) requireRasterSize(r, url, resp, *src.ds);
  src.kind = kind;
  src.id = r.src->id;
  src.path = url;
  src.crs = r.target;
  src.crsDeclared = !r.target.empty();
  src.crsOverridden = src.crsDeclared;  // the answer is in the CRS asked for, whatever its layers say
  ReadRequest req = answerRequest(r, url);
  if (src.crs.empty()) {
    try {
      src.crs = kind == DataKind::Features ? (src.ds->GetLayerCount() > 0 ? crsFromSrs(src.ds->GetLayer(0)->GetSpatialRef()) : Crs())
                                           : crsFromSrs(src.ds->GetSpatialRef());
    } catch (const Error&) {
    }
  }
  req.target = src.crs;
  if (kind == DataKind::Features) return std::make_shared<const FeatureSet>(readFeatures(src, req));
  if (kind == DataKind::Image) return std::make_shared<const Image>(readImage(src, req));
  return std::make_shared<const ElevationRaster>(readElevation(src, req));
}

DataValue acquireWps(const Remote& r) {
  if (!r.args.has("process")) failR(r, "a WPS acquisition needs \"process\"", "give \"args\": {\"process\": \"buffer\", \"output\": \"...\"}");
  if (!r.args.has("output")) failR(r, "a WPS acquisition needs \"output\" (the process output to return)", "e.g. \"output\": \"result\"");
  std::string body =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<wps:Execute service=\"WPS\" version=\"1.0.0\" xmlns:wps=\"http://www.opengis.net/wps/1.0.0\" "
      "xmlns:ows=\"http://www.opengis.net/ows/1.1\" xmlns:xlink=\"http://www.w3.org/1999/xlink\">"
      "<ows:Identifier>" + xmlEscape(r.args.string("process")) + "</ows:Identifier><wps:DataInputs>";
  if (r.args.has("inputs"))
    for (const auto& [k, v] : r.args.json()["inputs"].items()) body += wpsInput(r, k, v);
  if (r.args.has("bbox_input")) {
    if (!r.bbox || r.target.empty()) failR(r, "\"bbox_input\" needs a bbox and a CRS on the acquisition");
    const CrsCode cc = crsCode(r);
    const Extent& b = *r.bbox;
    body += "<wps:Input><ows:Identifier>" + xmlEscape(r.args.string("bbox_input")) + "</ows:Identifier><wps:Data><wps:BoundingBoxData crs=\"" +
            cc.epsg + "\" dimensions=\"2\"><ows:LowerCorner>" + fmt(b.xmin) + " " + fmt(b.ymin) + "</ows:LowerCorner><ows:UpperCorner>" +
            fmt(b.xmax) + " " + fmt(b.ymax) + "</ows:UpperCorner></wps:BoundingBoxData></wps:Data></wps:Input>";
  }
  const std::string mime = r.args.has("mime_type") ? r.args.string("mime_type") : "";
  body += "</wps:DataInputs><wps:ResponseForm><wps:RawDataOutput" + (mime.empty() ? std::string() : " mimeType=\"" + xmlEscape(mime) + "\"") +
          "><ows:Identifier>" + xmlEscape(r.args.string("output")) + "</ows:Identifier></wps:RawDataOutput></wps:ResponseForm></wps:Execute>\n";
  HttpRequest req;
  req.url = addParams(r.src->url, r);
  req.body = body;
  req.contentType = "text/xml";
  DataValue out;
  fetch(req, r.policy, r.ctx, [&](const HttpResponse& resp) {
    out = decodeWps(r, req.url, resp, wpsKind(r, mime.empty() ? resp.contentType : mime));
  });
  return out;
}

std::vector<OptionSpec> wpsOptions() {
  return {
      enumOption("version", {"1.0.0"}, "WPS version").def("1.0.0"),
      option("process", OptionType::String, "process identifier").alias("identifier"),
      option("inputs", OptionType::Object,
             "process inputs by identifier: literals (string, number, boolean), {\"value\": ..., \"mimeType\": ...} "
             "for complex data, {\"href\": url} for references"),
      option("bbox_input", OptionType::String, "input that receives the acquisition's bbox and CRS as BoundingBoxData"),
      option("output", OptionType::String, "output identifier returned as raw data (RawDataOutput)"),
      option("mime_type", OptionType::String, "mime type asked for the output, e.g. application/geo+json or image/tiff"),
      enumOption("kind", {"features", "elevation", "image"}, "how to read the output; default: from its mime type (tiff: elevation, other images: image, else features)"),
  };
}

}  // namespace tg::io::ows
