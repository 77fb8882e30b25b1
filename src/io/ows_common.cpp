// Shared pieces of the OGC clients: acquisition errors, XML answers and exception reports,
// /vsimem/ files, CRS codes, request URLs and raster request sizes (see io/ows_common.hpp).
#include "io/ows_common.hpp"

#include <cpl_vsi.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/strings.hpp"
#include "io/gdal_util.hpp"

namespace tg::io::ows {

void failR(const Remote& r, const std::string& message, const std::string& hint) {
  failAcquisition(r.acq->pointer, r.acq->id, r.ctx.label, message, hint);
}

void failUrl(const Remote& r, const std::string& url, const std::string& message, const std::string& hint) {
  failR(r, "request " + url + ": " + message, hint);
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  return s.str();
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::string xmlEscape(const std::string& v) {
  std::string o;
  for (char c : v) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

// ---------------------------------------------------------------------------------------------
// XML answers

XmlDoc::XmlDoc(const std::string& text) {
  GdalErrorCapture quiet;
  root = CPLParseXMLString(text.c_str());
  if (root) CPLStripXMLNamespace(root, nullptr, TRUE);
}

XmlDoc::~XmlDoc() {
  if (root) CPLDestroyXMLNode(root);
}

const CPLXMLNode* XmlDoc::findIn(const CPLXMLNode* n, const std::function<bool(const CPLXMLNode*)>& pred) {
  for (; n; n = n->psNext) {
    if (n->eType == CXT_Element) {
      if (pred(n)) return n;
      if (const CPLXMLNode* c = findIn(n->psChild, pred)) return c;
    }
  }
  return nullptr;
}

const CPLXMLNode* XmlDoc::documentElement() const {
  for (const CPLXMLNode* n = root; n; n = n->psNext)
    if (n->eType == CXT_Element && n->pszValue[0] != '?') return n;
  return nullptr;
}

namespace {

std::string textOf(const CPLXMLNode* n) {
  std::string out;
  if (!n) return out;
  for (const CPLXMLNode* c = n->psChild; c; c = c->psNext) {
    if (c->eType == CXT_Text) out += c->pszValue;
    else if (c->eType == CXT_Element) out += textOf(c);
  }
  return trimmed(out);
}

bool looksLikeXml(const HttpResponse& r) {
  if (r.contentType.find("xml") != std::string::npos || r.contentType.find("html") != std::string::npos) return true;
  for (char c : r.body.substr(0, 64)) {
    if (std::isspace(static_cast<unsigned char>(c))) continue;
    return c == '<';
  }
  return false;
}

// The server's message when `doc` is an OGC exception report (WMS ServiceExceptionReport, OWS
// ExceptionReport of WFS/WCS/WPS); nullopt otherwise.
std::optional<std::string> exceptionMessage(const XmlDoc& doc) {
  const CPLXMLNode* top = doc.documentElement();
  if (!top) return std::nullopt;
  const std::string rootName = top->pszValue;
  if (rootName != "ServiceExceptionReport" && rootName != "ExceptionReport") return std::nullopt;
  std::vector<std::string> parts;
  for (const CPLXMLNode* c = top->psChild; c; c = c->psNext) {
    if (c->eType != CXT_Element) continue;
    const std::string name = c->pszValue;
    if (name != "ServiceException" && name != "Exception") continue;
    std::string code = attr(c, "code");
    if (code.empty()) code = attr(c, "exceptionCode");
    const std::string locator = attr(c, "locator");
    const std::string text = textOf(c);
    std::string part = code;
    if (!locator.empty()) part += (part.empty() ? "" : " ") + std::string("(") + locator + ")";
    if (!text.empty()) part += (part.empty() ? "" : ": ") + text;
    if (!part.empty()) parts.push_back(part);
  }
  if (parts.empty()) parts.emplace_back("(no message)");
  return join(parts, "; ");
}

// Throws when `doc` is an exception report, with the server's message.
void rejectExceptionReport(const Remote& r, const std::string& url, const XmlDoc& doc) {
  if (auto msg = exceptionMessage(doc))
    failUrl(r, url, "the server reported an exception: " + *msg, "check the layer/type/coverage/process name and the args");
}

}  // namespace

std::string attr(const CPLXMLNode* n, const char* name) {
  const char* v = CPLGetXMLValue(n, name, nullptr);
  return v ? v : "";
}

std::string answerSize(const HttpResponse& resp) {
  return std::to_string(resp.body.size()) + " bytes, " + (resp.contentType.empty() ? "no content type" : resp.contentType);
}

void rejectXml(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& expected) {
  if (!looksLikeXml(resp)) return;
  XmlDoc doc(resp.body);
  if (!doc.root)
    failUrl(r, url, "the server answered with malformed XML (" + answerSize(resp) + ") instead of " + expected,
            "check the url and the server's logs");
  rejectExceptionReport(r, url, doc);
  const CPLXMLNode* top = doc.documentElement();
  failUrl(r, url, std::string("the server answered with an XML document <") + (top ? top->pszValue : "?") + "> instead of " + expected,
          "check the url, \"protocol\" and \"version\"");
}

void requireXml(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& expected) {
  XmlDoc doc(resp.body);
  if (!doc.root)
    failUrl(r, url, "the server answered with malformed XML or not XML at all (" + answerSize(resp) + ") instead of " + expected,
            "check the url and the server's logs");
  rejectExceptionReport(r, url, doc);
}

// ---------------------------------------------------------------------------------------------
// GDAL from memory

MemFile::MemFile(const std::string& bytes, const std::string& ext) {
  static std::atomic<unsigned long> counter{0};
  name_ = "/vsimem/theatergen_ows_" + std::to_string(counter.fetch_add(1)) + ext;
  VSIFCloseL(VSIFileFromMemBuffer(name_.c_str(), reinterpret_cast<GByte*>(const_cast<char*>(bytes.data())),
                                  static_cast<vsi_l_offset>(bytes.size()), FALSE));
}

MemFile::~MemFile() { VSIUnlink(name_.c_str()); }

void requireRasterSize(const Remote& r, const std::string& url, const HttpResponse& resp, GDALDataset& ds) {
  const double cap = r.args.has("max_pixels") ? static_cast<double>(r.args.integer("max_pixels")) : 268435456.0;
  const double cells = static_cast<double>(ds.GetRasterXSize()) * static_cast<double>(ds.GetRasterYSize());
  if (cells > cap)
    failUrl(r, url, "the server's raster (" + answerSize(resp) + ") is " + std::to_string(ds.GetRasterXSize()) + " x " +
                        std::to_string(ds.GetRasterYSize()) + " cells, more than max_pixels = " + fmt(cap),
            "ask for a smaller bbox or a coarser resolution; check the server");
}

ReadRequest answerRequest(const Remote& r, const std::string& url) {
  ReadRequest req;
  req.label = r.ctx.label + ": request " + url;
  req.id = r.acq->id;
  req.pointer = r.acq->pointer;
  req.diags = r.diags;
  return req;
}

// ---------------------------------------------------------------------------------------------
// Requests

CrsCode crsCode(const Remote& r) {
  CrsCode c;
  auto e = r.target.epsgCode();
  if (!e)
    failR(r, "the CRS " + r.target.name() + " has no EPSG code, which OGC servers need",
          "give the acquisition's \"crs\" as an EPSG code, e.g. \"EPSG:3946\"");
  c.epsg = *e;
  c.code = std::atoi(e->substr(e->find(':') + 1).c_str());
  OGRSpatialReference srs;
  GdalErrorCapture quiet;
  if (srs.importFromEPSG(c.code) == OGRERR_NONE) c.northFirst = srs.EPSGTreatsAsLatLong() || srs.EPSGTreatsAsNorthingEasting();
  return c;
}

std::string urn(const CrsCode& c) { return "urn:ogc:def:crs:EPSG::" + std::to_string(c.code); }

std::string bboxText(const Extent& e, bool swap) {
  if (swap) return fmt(e.ymin) + "," + fmt(e.xmin) + "," + fmt(e.ymax) + "," + fmt(e.xmax);
  return fmt(e.xmin) + "," + fmt(e.ymin) + "," + fmt(e.xmax) + "," + fmt(e.ymax);
}

std::string requestUrl(const Remote& r, const std::string& request) {
  std::string url = withParam(r.src->url, "SERVICE", r.protocol);
  url = withParam(url, "VERSION", r.version);
  return withParam(url, "REQUEST", request);
}

std::string addParams(std::string url, const Remote& r) {
  if (!r.args.has("params")) return url;
  for (const auto& [k, v] : r.args.json()["params"].items()) {
    if (v.is_string()) url = withParam(url, k, v.get<std::string>());
    else if (v.is_number_integer()) url = withParam(url, k, std::to_string(v.get<long long>()));
    else if (v.is_number()) url = withParam(url, k, fmt(v.get<double>()));
    else if (v.is_boolean()) url = withParam(url, k, v.get<bool>() ? "TRUE" : "FALSE");
    else failR(r, "\"params\": '" + k + "' must be a string, a number or a boolean", "e.g. \"params\": {\"map\": \"/srv/region.map\"}");
  }
  return url;
}

HttpResponse get(const Remote& r, const std::string& url, const Validator& validate) {
  HttpRequest req;
  req.url = url;
  return fetch(req, r.policy, r.ctx, validate);
}

std::pair<int, int> pixelSize(const Remote& r, const Extent& b) {
  const auto w = r.args.optInteger("width");
  const auto h = r.args.optInteger("height");
  const auto res = r.args.optNumber("resolution");
  double W = 0, H = 0;
  if (w && h) {
    W = static_cast<double>(*w);
    H = static_cast<double>(*h);
  } else if (w) {
    W = static_cast<double>(*w);
    H = std::round(W * b.height() / b.width());
  } else if (h) {
    H = static_cast<double>(*h);
    W = std::round(H * b.width() / b.height());
  } else if (res && *res > 0) {
    W = std::round(b.width() / *res);
    H = std::round(b.height() / *res);
  } else {
    const double s = 1024.0 / std::max(b.width(), b.height());
    W = std::round(b.width() * s);
    H = std::round(b.height() * s);
  }
  W = std::max(1.0, W);
  H = std::max(1.0, H);
  const double cap = static_cast<double>(r.args.integer("max_pixels"));
  if (!(W * H <= cap) || W > 1e6 || H > 1e6)
    failR(r, "the request would be " + fmt(W) + " x " + fmt(H) + " pixels, more than max_pixels = " + fmt(cap),
          "give a coarser \"resolution\" or a smaller bbox (or raise \"max_pixels\")");
  return {static_cast<int>(W), static_cast<int>(H)};
}

std::vector<OptionSpec> rasterSizeOptions() {
  return {
      option("resolution", OptionType::Number, "cell size in units of the acquisition CRS (width = bbox width / resolution)").range(0, std::nullopt),
      option("width", OptionType::Integer, "pixels across the bbox (with height, or height from the bbox's aspect)").range(1, std::nullopt).unit("px"),
      option("height", OptionType::Integer, "pixels down the bbox").range(1, std::nullopt).unit("px"),
      option("max_pixels", OptionType::Integer, "refuse requests larger than this many pixels in all").def(268435456).range(1, std::nullopt).unit("px"),
  };
}

}  // namespace tg::io::ows
