// libFuzzer entry point for the decoders of OGC server answers (io/ows_common.hpp): WMS images,
// WFS GML features, WCS GeoTIFF coverages, WPS outputs (GeoJSON features, GeoTIFF rasters).
//
// Input: byte 0 picks the decoder (modulo 5: WMS, WFS, WCS, WPS features, WPS raster), bytes 1 and
// 2 the width and height a WMS request asked for, the rest is the answer's body.
//
// Called by the ctest regression OwsFuzz.* (test_ows_fuzz.cpp: deterministic mutations of real
// answers made with GDAL and of the kept corpus tests/fuzz/ows), and by the libFuzzer target
// `fuzz_ows` (clang only, -DTG_FUZZ=ON; scripts/fuzz.sh).
//
// The contract: any answer gives data or a tg::Error naming the request, never a crash or an
// allocation the answer's size and max_pixels cannot back; decoded data is consistent (an image
// of the asked size, a raster of its grid's cells).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "io/ows_common.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

const tg::io::ows::Remote& remote() {
  static const tg::SourceDecl src = [] {
    tg::SourceDecl s;
    s.id = "Server";
    s.type = tg::SourceDecl::Type::Geoserver;
    return s;
  }();
  static const tg::AcquisitionDecl acq = [] {
    tg::AcquisitionDecl a;
    a.source = "Server";
    a.id = "Answer";
    a.pointer = "/Populate/0";
    return a;
  }();
  static const tg::io::ows::Remote r = [] {
    tg::io::ows::Remote x;
    x.acq = &acq;
    x.src = &src;
    x.protocol = "WMS";
    x.ctx.label = "acquisition 'Answer' of source 'Server'";
    x.args = tg::Args(tg::Json{{"max_pixels", 1 << 20}});  // 4 MiB of floats at most
    return x;
  }();
  return r;
}

void decode(int which, int w, int h, const tg::io::HttpResponse& resp) {
  using namespace tg::io::ows;
  const Remote& r = remote();
  const std::string url = "http://127.0.0.1/fuzz";
  switch (which) {
    case 0: {
      const ImageTile t = decodeImage(r, url, resp, w, h);
      check(t.w == w && t.h == h && t.rgba.size() == static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4);
      break;
    }
    case 1: {
      const tg::FeatureSet f = decodeFeatures(r, url, resp, {});
      (void)f;
      break;
    }
    case 2: {
      const tg::ElevationRaster e = decodeCoverage(r, url, resp);
      check(e.z.size() == e.grid.cells() && e.grid.cells() <= (1u << 20));
      break;
    }
    default: {
      const tg::DataValue v = decodeWps(r, url, resp, which == 3 ? tg::DataKind::Features : tg::DataKind::Elevation);
      if (auto e = std::get_if<std::shared_ptr<const tg::ElevationRaster>>(&v)) check((*e)->z.size() == (*e)->grid.cells());
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 3) return 0;
  tg::io::ensureGdal();
  static const char* types[] = {"image/png", "text/xml; subtype=gml/3.2.1", "image/tiff", "application/json", "image/tiff"};
  const int which = data[0] % 5;
  tg::io::HttpResponse resp;
  resp.status = 200;
  resp.contentType = types[which];
  resp.body.assign(reinterpret_cast<const char*>(data) + 3, size - 3);
  try {
    decode(which, 1 + data[1] % 64, 1 + data[2] % 64, resp);
  } catch (const tg::Error&) {
    // a refused answer: fine
  }
  return 0;
}
