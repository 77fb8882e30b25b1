#pragma once
// Geoserver sources (paper 3.1.1, t2 = OGC web services; 4.1 step "c": data held by the server in
// one CRS, e.g. EPSG:3857, requested in the acquisition's CRS). Internal to src/io.
//
//   WMS 1.1.1 / 1.3.0 GetMap      -> Image  (bbox and CRS of the acquisition; tiled when larger
//                                            than the server's max size; 1.3.0 lat/lon axis order)
//   WFS 1.1.0 / 2.0.0 GetFeature  -> FeatureSet (srsName, BBOX, OGC Filter from "where", paging)
//   WCS 1.0.0 / 2.0.1 GetCoverage -> ElevationRaster (GeoTIFF)
//   WPS 1.0.0 Execute (POST)      -> the raw output decoded as features, elevation or image
//
// One file per protocol (ows_wms.cpp, ows_wfs.cpp, ows_wcs.cpp, ows_wps.cpp; what they share in
// io/ows_common.hpp, the "where" parser in ows_where.cpp). Requests are sent with io/http
// (timeout, retries, cache); payloads are decoded with GDAL from memory (/vsimem/). Every failure
// is a tg::Error naming the acquisition, the source, the URL and the server's own message.
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/value.hpp"
#include "core/size_estimate.hpp"
#include "io/acquisition.hpp"
#include "io/sources.hpp"
#include "scene/scene.hpp"

namespace tg::io {

// "source 'id' (WMS http://...)": how acquisition labels name a geoserver source.
std::string describeRemote(const SourceDecl& source);

// Reads one geoserver acquisition (its bbox already checked, io/acquisition.hpp).
DataValue acquireRemote(const Acquisition& acquisition, const RemoteOptions& remote);
// Its size before any request: WMS and WCS from their pixel size (width/height/resolution) x 4
// bytes; WFS and WPS answers are unknown until read.
SizeEstimate estimateRemote(const Acquisition& acquisition);

// The args a geoserver acquisition (or its source, as defaults) accepts for `protocol` (WMS, WFS,
// WCS, WPS; any case). Unknown protocol: the common ones only.
std::vector<OptionSpec> remoteOptions(const std::string& protocol);

// OGC Filter XML (<fes:Filter> for WFS 2.0, <ogc:Filter> for 1.1) for a "where" expression:
// comparisons (=, <>, !=, <, >, <=, >=) of a property with a number or a 'string', LIKE,
// IS [NOT] NULL, BETWEEN a AND b, IN (...), combined with AND, OR, NOT and parentheses; plus,
// when `bboxXml` is not empty, that spatial operator ANDed in. Throws tg::Error (message
// only) on a syntax error.
std::string whereToFilter(const std::string& where, bool fes2, const std::string& bboxXml);

}  // namespace tg::io
