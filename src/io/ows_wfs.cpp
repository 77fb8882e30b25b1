// WFS 1.1.0 / 2.0.0 GetFeature -> FeatureSet: the schema from DescribeFeatureType, "where" and
// the bbox as an OGC Filter (or a plain BBOX), srsName, and paging with STARTINDEX.
#include <algorithm>

#include "io/ows.hpp"
#include "io/ows_common.hpp"

namespace tg::io::ows {

namespace {

// The geometry property of a feature type from its DescribeFeatureType schema (empty if none).
std::string geometryProperty(const std::string& xsd) {
  XmlDoc doc(xsd);
  const CPLXMLNode* el = doc.find([](const CPLXMLNode* n) {
    if (std::string(n->pszValue) != "element") return false;
    const std::string type = attr(n, "type");
    return type.rfind("gml:", 0) == 0 && type.size() > 12 && type.compare(type.size() - 12, 12, "PropertyType") == 0;
  });
  return el ? attr(el, "name") : std::string();
}

}  // namespace

FeatureSet decodeFeatures(const Remote& r, const std::string& url, const HttpResponse& resp, const std::string& xsdBytes) {
  requireXml(r, url, resp, "GML features");
  MemFile gml(resp.body, ".gml");
  MemFile xsd(xsdBytes, ".xsd");
  const std::string xsdOpt = "XSD=" + xsd.name();
  const char* options[] = {xsdOpt.c_str(), "WRITE_GFS=NO", "EXPOSE_GML_ID=NO", "DOWNLOAD_SCHEMA=NO", nullptr};
  const char* drivers[] = {"GML", nullptr};
  GdalErrorCapture cap;
  DatasetPtr ds(GDALDataset::Open(gml.name().c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, drivers, options, nullptr));
  FeatureSet out;
  out.crs = r.target;
  if (!ds) {
    XmlDoc doc(resp.body);
    const CPLXMLNode* top = doc.documentElement();
    const bool empty = top && std::string(top->pszValue) == "FeatureCollection" &&
                       !XmlDoc::findIn(top->psChild, [](const CPLXMLNode* n) {
                         const std::string v = n->pszValue;
                         return v == "member" || v == "featureMember" || v == "featureMembers";
                       });
    if (empty) return out;
    failUrl(r, url, "GDAL cannot read the server's GML: " + cap.message(), "check \"typeName\" and \"output_format\"");
  }
  OpenedSource src;
  src.ds = std::move(ds);
  src.kind = DataKind::Features;
  src.crs = r.target;
  src.crsDeclared = false;
  src.driver = "GML";
  src.id = r.src->id;
  src.path = url;
  ReadRequest req = answerRequest(r, url);
  req.target = r.target;
  return readFeatures(src, req);
}

namespace {


void appendFeatures(FeatureSet& all, FeatureSet&& page) {
  if (all.fields.empty() && all.features.empty()) {
    const Crs crs = all.crs;
    all = std::move(page);
    if (all.crs.empty()) all.crs = crs;
    return;
  }
  std::vector<int> map;
  for (const Field& f : page.fields) {
    int i = all.fieldIndex(f.name);
    if (i < 0) {
      all.fields.push_back(f);
      for (Feature& x : all.features) x.attributes.emplace_back();
      i = static_cast<int>(all.fields.size()) - 1;
    }
    map.push_back(i);
  }
  for (Feature& f : page.features) {
    Feature g;
    g.fid = f.fid;
    g.geometry = std::move(f.geometry);
    g.attributes.resize(all.fields.size());
    for (std::size_t k = 0; k < f.attributes.size() && k < map.size(); ++k) g.attributes[static_cast<std::size_t>(map[k])] = std::move(f.attributes[k]);
    all.features.push_back(std::move(g));
  }
  all.extent.expand(page.extent.xmin, page.extent.ymin);
  all.extent.expand(page.extent.xmax, page.extent.ymax);
}

// The feature type's schema (DescribeFeatureType): typed attributes for the GML reader and the
// geometry property for the bbox filter.
HttpResponse describeFeatureType(const Remote& r, const std::string& typeName) {
  std::string url = requestUrl(r, "DescribeFeatureType");
  url = withParam(url, r.version == "2.0.0" ? "TYPENAMES" : "TYPENAME", typeName);
  url = addParams(url, r);
  return get(r, url, [&](const HttpResponse& resp) { requireXml(r, url, resp, "an XML schema"); });
}

// The bbox as an OGC BBOX operator on the geometry property ("geometry", else the schema's).
std::string bboxFilter(const Remote& r, const CrsCode& cc, const std::string& schema) {
  const bool v2 = r.version == "2.0.0";
  const Extent& b = *r.bbox;
  const bool swap = cc.northFirst;
  const std::string lower = swap ? fmt(b.ymin) + " " + fmt(b.xmin) : fmt(b.xmin) + " " + fmt(b.ymin);
  const std::string upper = swap ? fmt(b.ymax) + " " + fmt(b.xmax) : fmt(b.xmax) + " " + fmt(b.ymax);
  std::string geom = r.args.has("geometry") ? r.args.string("geometry") : geometryProperty(schema);
  const std::string p = v2 ? "fes:" : "ogc:";
  const std::string pn = geom.empty() ? "" : (v2 ? "<fes:ValueReference>" + geom + "</fes:ValueReference>" : "<ogc:PropertyName>" + geom + "</ogc:PropertyName>");
  return "<" + p + "BBOX>" + pn + "<gml:Envelope srsName=\"" + urn(cc) + "\"><gml:lowerCorner>" + lower +
         "</gml:lowerCorner><gml:upperCorner>" + upper + "</gml:upperCorner></gml:Envelope></" + p + "BBOX>";
}

// The FILTER parameter: "where" and (with "geometry" or a where) the bbox; empty when a plain
// BBOX parameter (or nothing) does.
std::string featureFilter(const Remote& r, const std::optional<CrsCode>& cc, const std::string& schema) {
  const bool where = r.args.has("where") && !trimmed(r.args.string("where")).empty();
  if (!where && !(r.bbox && r.args.has("geometry"))) return {};
  const std::string bboxXml = r.bbox ? bboxFilter(r, *cc, schema) : std::string();
  try {
    return whereToFilter(where ? r.args.string("where") : "", r.version == "2.0.0", bboxXml);
  } catch (const Error& e) {
    failR(r, e.diagnostics().items().front().message, e.diagnostics().items().front().hint);
  }
}

}  // namespace

DataValue acquireWfs(const Remote& r) {
  if (!r.args.has("typeName")) failR(r, "a WFS acquisition needs \"typeName\"", "give \"args\": {\"typeName\": \"buildings\"}");
  const bool v2 = r.version == "2.0.0";
  const std::string typeName = r.args.string("typeName");
  std::optional<CrsCode> cc;
  if (!r.target.empty()) cc = crsCode(r);
  if (r.bbox && !cc) failR(r, "a bbox needs a CRS", "set \"crs\" on the acquisition or the source");
  const HttpResponse schema = describeFeatureType(r, typeName);
  const std::string filter = featureFilter(r, cc, schema.body);

  const long long pageSize = r.args.integer("page_size");
  const long long maxFeatures = r.args.integer("max_features");
  FeatureSet all;
  all.crs = r.target;
  for (long long start = 0, page = 0;; ++page) {
    long long want = pageSize;
    if (maxFeatures > 0) want = std::min(want, maxFeatures - start);
    if (want <= 0) break;
    std::string url = requestUrl(r, "GetFeature");
    url = withParam(url, v2 ? "TYPENAMES" : "TYPENAME", typeName);
    if (cc) url = withParam(url, "SRSNAME", urn(*cc));
    if (!filter.empty()) url = withParam(url, "FILTER", filter);
    else if (r.bbox) url = withParam(url, "BBOX", bboxText(*r.bbox, cc->northFirst) + "," + urn(*cc));
    url = withParam(url, v2 ? "COUNT" : "MAXFEATURES", std::to_string(want));
    url = withParam(url, "STARTINDEX", std::to_string(start));
    if (r.args.has("output_format")) url = withParam(url, "OUTPUTFORMAT", r.args.string("output_format"));
    url = addParams(url, r);
    FeatureSet got;
    get(r, url, [&](const HttpResponse& resp) { got = decodeFeatures(r, url, resp, schema.body); });
    const long long n = static_cast<long long>(got.features.size());
    if (n > want)
      failUrl(r, url, "the server returned " + std::to_string(n) + " features for a page of " + std::to_string(want),
              "the server ignores paging; set \"page_size\" above the feature count");
    appendFeatures(all, std::move(got));
    start += n;
    if (n < want) break;
    if (page > 100000) failR(r, "more than 100000 pages", "raise \"page_size\" or set \"max_features\"");
  }
  if (all.layer.empty()) all.layer = typeName;
  return std::make_shared<const FeatureSet>(std::move(all));
}

std::vector<OptionSpec> wfsOptions() {
  return {
      enumOption("version", {"1.1.0", "2.0.0"}, "WFS version").def("2.0.0"),
      option("typeName", OptionType::String, "feature type(s) to read (TYPENAME / TYPENAMES)").alias("typeNames").alias("layer"),
      option("where", OptionType::String,
             "attribute filter sent as an OGC Filter: comparisons (=, <>, <, >, <=, >=, LIKE, IS [NOT] NULL, BETWEEN, IN) "
             "joined by AND / OR / NOT, e.g. \"building = 'house'\""),
      option("geometry", OptionType::String, "geometry property for the bbox filter; default: from DescribeFeatureType"),
      option("page_size", OptionType::Integer, "features per GetFeature request (COUNT / MAXFEATURES); pages follow with STARTINDEX").def(1000).range(1, 1000000),
      option("max_features", OptionType::Integer, "at most this many features in all (0 = all)").def(0).range(0, std::nullopt),
      option("output_format", OptionType::String, "OUTPUTFORMAT; default: the server's GML"),
  };
}

}  // namespace tg::io::ows
