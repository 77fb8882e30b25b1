#pragma once
// Two field coders that LASzip uses in both its point-wise (version 2) and layered (version 3)
// items, after the LASzip specification (Isenburg 2013; LASzip/design/specification.rst):
//  - GPS time (GPSTIME11 v2; the gps_time layer of POINT14 v3): the 64-bit integer image of the
//    double, coded as differences to the last one, expressed as multiples (-10..500) of the last
//    difference when they are, in up to 4 interleaved sequences (a "full" code starts a new
//    sequence: upper 32 bits predicted, lower 32 raw);
//  - RGB (RGB12 v2; the RGB layer of RGB14 / RGBNIR14 v3): a 7-bit mask of the bytes that changed
//    (bit 6: the colour is not grey), then per-byte corrections, green and blue predicted from
//    red's change.
#include <array>
#include <cstdint>
#include <vector>

#include "io/arith_decoder.hpp"

namespace tg::io::laz {

class GpsTimeDecoder {
 public:
  // `layered`: POINT14's coding, decoded only for points whose time changed, so without the
  // point-wise coding's "unchanged" symbols (its codes are the point-wise ones minus one past
  // the multiples).
  GpsTimeDecoder(ArithDecoder& d, bool layered);
  void init(std::uint64_t first);  // the first time of a chunk (or of a scanner channel)
  std::uint64_t read();            // the next time

 private:
  bool step();
  void full();
  void extreme(std::int32_t diff);
  void add(std::int32_t diff) { time_[last_] += static_cast<std::uint64_t>(static_cast<std::int64_t>(diff)); }
  ArithDecoder* d_;
  bool layered_;
  SymbolModel multi_, zeroDiff_;
  IntegerDecompressor ic_;
  std::uint32_t last_ = 0, next_ = 0;
  std::array<std::uint64_t, 4> time_{};
  std::array<std::int32_t, 4> diff_{}, extreme_{};
};

class RgbDecoder {
 public:
  explicit RgbDecoder(ArithDecoder& d);
  // The colour after `last` (red, green, blue) into `out` (may be `last`).
  void read(const std::uint16_t* last, std::uint16_t* out);

 private:
  std::uint32_t corr(ArithDecoder& d, int model, std::int32_t pred);
  ArithDecoder* d_;
  SymbolModel used_;
  std::vector<SymbolModel> diff_;
};

}  // namespace tg::io::laz
