#pragma once
// What the OGC clients (ows_wms.cpp, ows_wfs.cpp, ows_wcs.cpp, ows_wps.cpp, behind io/ows.hpp)
// share: the context of one acquisition and its errors, XML answers and OGC exception reports,
// GDAL datasets from memory, CRS and bbox parameters, request URLs, raster request sizes, and the
// one XML escape. Internal to src/io (includes GDAL).
#include <cpl_minixml.h>

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/options.hpp"
#include "data/value.hpp"
#include "io/acquisition.hpp"
#include "io/http.hpp"
#include "io/readers.hpp"
#include "scene/scene.hpp"

namespace tg::io::ows {

// ---------------------------------------------------------------------------------------------
// Context of one acquisition

struct Remote {
  const AcquisitionDecl* acq = nullptr;
  const SourceDecl* src = nullptr;
  std::string protocol;  // "WMS", "WFS", "WCS", "WPS"
  Args args;
  FetchPolicy policy;
  FetchContext ctx;
  Crs target;               // empty when neither the acquisition nor the source gives a CRS
  std::optional<Extent> bbox;  // in `target`
  std::string version;
  Diagnostics* diags = nullptr;  // warnings of reading the answers (NoData sentinels, features without geometry)
};

// Throws a tg::Error for the acquisition (its pointer and id, "<label>: <message>").
[[noreturn]] void failR(const Remote& r, const std::string& message, const std::string& hint = {});
// The same about one request: "<label>: request <url>: <message>".
[[noreturn]] void failUrl(const Remote& r, const std::string& url, const std::string& message, const std::string& hint = {});

// A number as sent to servers: up to 15 significant digits.
std::string fmt(double v);
// `s` without leading and trailing blanks (space, tab, CR, LF).
std::string trimmed(const std::string& s);
// `v` with <, >, & and " replaced by entities, for XML text and attribute values.
std::string xmlEscape(const std::string& v);

// ---------------------------------------------------------------------------------------------
// XML answers (GDAL's CPL minixml)

// A parsed document, namespaces stripped; `root` is null when the text is not XML.
struct XmlDoc {
  CPLXMLNode* root = nullptr;
  explicit XmlDoc(const std::string& text);
  ~XmlDoc();
  XmlDoc(const XmlDoc&) = delete;
  XmlDoc& operator=(const XmlDoc&) = delete;
  // The first element (depth first, siblings of the root included) satisfying `pred`.
  [[nodiscard]] const CPLXMLNode* find(const std::function<bool(const CPLXMLNode*)>& pred) const { return findIn(root, pred); }
  static const CPLXMLNode* findIn(const CPLXMLNode* n, const std::function<bool(const CPLXMLNode*)>& pred);
  // The first element that is not <?xml ...?> or a comment.
  [[nodiscard]] const CPLXMLNode* documentElement() const;
};

// The value of attribute (or child element) `name`, empty when absent.
std::string attr(const CPLXMLNode* n, const char* name);

// "<n> bytes, <content type>": how messages describe an answer that cannot be used.
std::string answerSize(const HttpResponse& resp);

// Throws when an answer that should be `expected` (e.g. "an image") is an OGC exception report,
// or XML that cannot be parsed, or some other XML document. Answers that are not XML pass.
void rejectXml(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& expected);
// Parses an XML answer, rejecting exception reports and malformed XML.
void requireXml(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& expected);

// ---------------------------------------------------------------------------------------------
// GDAL from memory

// The bytes of an answer as a /vsimem/ file (ending in `ext`) that GDAL can open, for the
// lifetime of this object. `bytes` must outlive it (they are not copied).
class MemFile {
 public:
  MemFile(const std::string& bytes, const std::string& ext);
  ~MemFile();
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  std::string name_;
};

// The read request for decoding one answer with the local readers (io/readers.hpp): labelled
// "<acquisition label>: request <url>", with the acquisition's pointer and id.
ReadRequest answerRequest(const Remote& r, const std::string& url);

// ---------------------------------------------------------------------------------------------
// Requests

struct CrsCode {
  std::string epsg;  // "EPSG:3946"
  int code = 0;
  bool northFirst = false;  // the authority's axis order is lat/lon or northing/easting
};
// The EPSG code of the acquisition's target CRS, or an error (OGC servers need one).
CrsCode crsCode(const Remote& r);
// "urn:ogc:def:crs:EPSG::3946".
std::string urn(const CrsCode& c);
// "a,b,c,d": xmin,ymin,xmax,ymax, or with `swap` in north-first order (ymin,xmin,ymax,xmax).
std::string bboxText(const Extent& e, bool swap);

// The source URL with SERVICE (the protocol), VERSION and REQUEST (e.g. "GetMap") appended.
std::string requestUrl(const Remote& r, const std::string& request);
// `url` with the extra query parameters of the "params" arg (vendor parameters, e.g. {"map": "/x.map"}).
std::string addParams(std::string url, const Remote& r);
// GET `url` (through the cache), `validate` deciding whether the answer is usable.
HttpResponse get(const Remote& r, const std::string& url, const Validator& validate);

// Pixel size of a raster request (WMS, WCS): "width"/"height", or "resolution", or 1024 on the
// long side; refused above "max_pixels".
std::pair<int, int> pixelSize(const Remote& r, const Extent& b);
// The args that size a raster request: resolution, width, height, max_pixels.
std::vector<OptionSpec> rasterSizeOptions();

// ---------------------------------------------------------------------------------------------
// Answer decoders: one usable-status server answer to data, or a tg::Error naming the request
// (an exception report, malformed XML, an unreadable or mis-sized payload). They are also the
// entry points of the fuzz target for OWS answers (tests/io/fuzz_ows.cpp).

// Refuses a raster answer of more cells than the acquisition's "max_pixels" (268,435,456 when it
// has none): a small compressed or sparse file may declare a size no memory can hold.
void requireRasterSize(const Remote& r, const std::string& url, const HttpResponse& resp, GDALDataset& ds);

struct ImageTile {  // one GetMap answer
  int w = 0, h = 0;
  bool colour = false, alpha = false;
  std::vector<std::uint8_t> rgba;  // w * h * 4
};
ImageTile decodeImage(const Remote& r, const std::string& url, const HttpResponse& resp, int w, int h);  // ows_wms.cpp
// GML features; `xsdBytes` is the DescribeFeatureType answer (may be empty).
FeatureSet decodeFeatures(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& xsdBytes);  // ows_wfs.cpp
ElevationRaster decodeCoverage(const Remote& r, const std::string& url, const HttpResponse& resp);  // ows_wcs.cpp
// A raw WPS output of `kind` (Features: GML or GeoJSON; Elevation: GeoTIFF; Image).
DataValue decodeWps(const Remote& r, const std::string& url, const HttpResponse& resp, DataKind kind);  // ows_wps.cpp

// ---------------------------------------------------------------------------------------------
// The protocols, one file each: their args (after the common ones, io::remoteOptions) and reader.

std::vector<OptionSpec> wmsOptions();
DataValue acquireWms(const Remote& r);  // ows_wms.cpp
std::vector<OptionSpec> wfsOptions();
DataValue acquireWfs(const Remote& r);  // ows_wfs.cpp
std::vector<OptionSpec> wcsOptions();
DataValue acquireWcs(const Remote& r);  // ows_wcs.cpp
std::vector<OptionSpec> wpsOptions();
DataValue acquireWps(const Remote& r);  // ows_wps.cpp

}  // namespace tg::io::ows
