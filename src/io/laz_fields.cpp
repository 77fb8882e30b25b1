// LASzip GPS time and RGB coders shared by the point-wise (v2) and layered (v3) items, after the
// LASzip specification (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS 79(2),
// 2013; LASzip/design/specification.rst): see laz_fields.hpp. Written from the published
// description of the models and contexts, not from LASzip's code.
#include "io/laz_fields.hpp"

namespace tg::io::laz {

GpsTimeDecoder::GpsTimeDecoder(ArithDecoder& d, bool layered)
    : d_(&d), layered_(layered), multi_(layered ? gps::kTotal - 1 : gps::kTotal), zeroDiff_(layered ? 5 : 6), ic_(d, 32, 9) {}

void GpsTimeDecoder::init(std::uint64_t first) {
  last_ = next_ = 0;
  diff_.fill(0);
  extreme_.fill(0);
  time_.fill(0);
  time_[0] = first;
}

std::uint64_t GpsTimeDecoder::read() {
  ArithDecoder d = *d_;
  const std::uint64_t t = read(d);
  *d_ = d;
  return t;
}

RgbDecoder::RgbDecoder(ArithDecoder& d) : d_(&d), used_(128), diff_(6, SymbolModel(256)) {}

void RgbDecoder::read(const std::uint16_t* last, std::uint16_t* out) {
  ArithDecoder d = *d_;  // in registers for the colour (see IntegerDecompressor::decompress)
  read(d, last, out);
  *d_ = d;
}

}  // namespace tg::io::laz
