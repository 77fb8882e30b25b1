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
  // The same from `d`, a copy of the decoder given at construction that the caller keeps in a
  // local variable (see IntegerDecompressor::decompress), inline.
  std::uint64_t read(ArithDecoder& d);

 private:
  bool step(ArithDecoder& d);
  void full(ArithDecoder& d);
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
  // The same from `d`, a local copy of the decoder (see GpsTimeDecoder::read), inline.
  void read(ArithDecoder& d, const std::uint16_t* last, std::uint16_t* out);

 private:
  std::uint32_t corr(ArithDecoder& d, int model, std::int32_t pred);
  ArithDecoder* d_;
  SymbolModel used_;
  std::vector<SymbolModel> diff_;
};

// The hot paths, inline (their decoder stays in registers: see IntegerDecompressor::decompress).

namespace gps {

// Point-wise codes (the layered coding shifts the codes past the multiples down by one).
inline constexpr std::uint32_t kMulti = 500, kUnchanged = 511, kCodeFull = 512, kTotal = 516;
inline constexpr std::int32_t kMinus = -10;

inline std::int32_t mul(std::int32_t a, std::int32_t b) {  // wrapping, as the encoder's 32-bit product
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b));
}

}  // namespace gps


TG_LAZ_INLINE std::uint64_t GpsTimeDecoder::read(ArithDecoder& d) {
  // A sequence switch decodes another symbol; valid streams switch once per point at most, so a
  // run of switches is a damaged stream: stop after a few.
  for (int guard = 0; guard < 8 && !step(d); ++guard) {
  }
  return time_[last_];
}

TG_LAZ_INLINE void GpsTimeDecoder::full(ArithDecoder& d) {  // a new sequence: the upper 32 bits predicted from the current one, the lower raw
  next_ = (next_ + 1) & 3u;
  const auto hi = static_cast<std::uint32_t>(ic_.decompress(d, static_cast<std::int32_t>(time_[last_] >> 32), 8));
  time_[next_] = (static_cast<std::uint64_t>(hi) << 32) | d.readInt();
  last_ = next_;
  diff_[last_] = 0;
  extreme_[last_] = 0;
}

inline void GpsTimeDecoder::extreme(std::int32_t diff) {
  if (++extreme_[last_] > 3) {
    diff_[last_] = diff;
    extreme_[last_] = 0;
  }
}

// One symbol; false when it switched to another sequence (the caller decodes again). The
// difference is decoded at one code site for every multiple (one inline copy of the integer
// decompressor), its prediction and context chosen first.
TG_LAZ_INLINE bool GpsTimeDecoder::step(ArithDecoder& d) {
  if (diff_[last_] == 0) {
    const std::uint32_t multi = d.decodeSymbol(zeroDiff_) + (layered_ ? 1 : 0);
    if (multi == 1) {
      diff_[last_] = ic_.decompress(d, 0, 0);
      add(diff_[last_]);
      extreme_[last_] = 0;
    } else if (multi == 2) {
      full(d);
    } else if (multi > 2) {
      last_ = (last_ + multi - 2) & 3u;
      return false;
    }
    return true;
  }
  std::uint32_t multi = d.decodeTable(multi_);
  if (layered_ && multi >= gps::kUnchanged) ++multi;
  if (multi >= gps::kUnchanged) [[unlikely]] {
    if (multi == gps::kCodeFull) {
      full(d);
    } else if (multi > gps::kCodeFull) {
      last_ = (last_ + multi - gps::kCodeFull) & 3u;
      return false;
    }
    return true;
  }
  const std::int32_t last = diff_[last_];
  std::int32_t pred = 0;
  std::uint32_t context = 0;
  bool isExtreme = false;
  if (multi == 1) {
    pred = last;
    context = 1;
  } else if (multi == 0) {
    context = 7;
    isExtreme = true;
  } else if (multi < gps::kMulti) {
    pred = gps::mul(static_cast<std::int32_t>(multi), last);
    context = multi < 10 ? 2 : 3;
  } else if (multi == gps::kMulti) {
    pred = gps::mul(static_cast<std::int32_t>(gps::kMulti), last);
    context = 4;
    isExtreme = true;
  } else {
    const std::int32_t neg = static_cast<std::int32_t>(gps::kMulti) - static_cast<std::int32_t>(multi);
    if (neg > gps::kMinus) {
      pred = gps::mul(neg, last);
      context = 5;
    } else {
      pred = gps::mul(gps::kMinus, last);
      context = 6;
      isExtreme = true;
    }
  }
  const std::int32_t diff = ic_.decompress(d, pred, context);
  add(diff);
  if (multi == 1) extreme_[last_] = 0;
  else if (isExtreme) extreme(diff);
  return true;
}

TG_LAZ_INLINE std::uint32_t RgbDecoder::corr(ArithDecoder& d, int model, std::int32_t pred) {
  const auto c = static_cast<std::int32_t>(d.decodeTable(diff_[static_cast<std::size_t>(model)]));
  return static_cast<std::uint32_t>(c + pred) & 0xffu;
}

TG_LAZ_INLINE void RgbDecoder::read(ArithDecoder& d, const std::uint16_t* last, std::uint16_t* out) {
  const std::uint32_t sym = d.decodeTable(used_);
  const auto lo = [](std::uint32_t x) { return static_cast<std::int32_t>(x & 0xffu); };
  const auto hi = [](std::uint32_t x) { return static_cast<std::int32_t>(x >> 8); };
  const auto clamp = [](std::int32_t x) { return x <= 0 ? 0 : (x >= 255 ? 255 : x); };
  const std::uint32_t l0 = last[0], l1 = last[1], l2 = last[2];
  std::array<std::uint32_t, 3> v{};
  v[0] = (sym & 1) ? corr(d, 0, lo(l0)) : (l0 & 0xffu);
  v[0] |= ((sym & 2) ? corr(d, 1, hi(l0)) : static_cast<std::uint32_t>(hi(l0))) << 8;
  if (sym & 64) {
    std::int32_t diff = lo(v[0]) - lo(l0);
    v[1] = (sym & 4) ? corr(d, 2, clamp(diff + lo(l1))) : (l1 & 0xffu);
    v[2] = (sym & 16) ? corr(d, 4, clamp((diff + (lo(v[1]) - lo(l1))) / 2 + lo(l2))) : (l2 & 0xffu);
    diff = hi(v[0]) - hi(l0);
    v[1] |= ((sym & 8) ? corr(d, 3, clamp(diff + hi(l1))) : static_cast<std::uint32_t>(hi(l1))) << 8;
    v[2] |= (sym & 32) ? corr(d, 5, clamp((diff + (hi(v[1]) - hi(l1))) / 2 + hi(l2))) << 8 : (l2 & 0xff00u);
  } else {
    v[1] = v[2] = v[0];
  }
  for (std::size_t c = 0; c < 3; ++c) out[c] = static_cast<std::uint16_t>(v[c]);
}

}  // namespace tg::io::laz
