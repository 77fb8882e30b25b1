// LASzip GPS time and RGB coders shared by the point-wise (v2) and layered (v3) items, after the
// LASzip specification (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS 79(2),
// 2013; LASzip/design/specification.rst): see laz_fields.hpp. Written from the published
// description of the models and contexts, not from LASzip's code.
#include "io/laz_fields.hpp"

namespace tg::io::laz {

namespace {

// Point-wise codes (the layered coding shifts the codes past the multiples down by one).
constexpr std::uint32_t kMulti = 500, kUnchanged = 511, kCodeFull = 512, kTotal = 516;
constexpr std::int32_t kMinus = -10;

std::int32_t mul(std::int32_t a, std::int32_t b) {  // wrapping, as the encoder's 32-bit product
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b));
}

}  // namespace

GpsTimeDecoder::GpsTimeDecoder(ArithDecoder& d, bool layered)
    : d_(&d), layered_(layered), multi_(layered ? kTotal - 1 : kTotal), zeroDiff_(layered ? 5 : 6), ic_(d, 32, 9) {}

void GpsTimeDecoder::init(std::uint64_t first) {
  last_ = next_ = 0;
  diff_.fill(0);
  extreme_.fill(0);
  time_.fill(0);
  time_[0] = first;
}

std::uint64_t GpsTimeDecoder::read() {
  // A sequence switch decodes another symbol; valid streams switch once per point at most, so a
  // run of switches is a damaged stream: stop after a few.
  for (int guard = 0; guard < 8 && !step(); ++guard) {
  }
  return time_[last_];
}

void GpsTimeDecoder::full() {  // a new sequence: the upper 32 bits predicted from the current one, the lower raw
  next_ = (next_ + 1) & 3u;
  const auto hi = static_cast<std::uint32_t>(ic_.decompress(static_cast<std::int32_t>(time_[last_] >> 32), 8));
  time_[next_] = (static_cast<std::uint64_t>(hi) << 32) | d_->readInt();
  last_ = next_;
  diff_[last_] = 0;
  extreme_[last_] = 0;
}

void GpsTimeDecoder::extreme(std::int32_t diff) {
  if (++extreme_[last_] > 3) {
    diff_[last_] = diff;
    extreme_[last_] = 0;
  }
}

// One symbol; false when it switched to another sequence (the caller decodes again).
bool GpsTimeDecoder::step() {
  if (diff_[last_] == 0) {
    const std::uint32_t multi = d_->decodeSymbol(zeroDiff_) + (layered_ ? 1 : 0);
    if (multi == 1) {
      diff_[last_] = ic_.decompress(0, 0);
      add(diff_[last_]);
      extreme_[last_] = 0;
    } else if (multi == 2) {
      full();
    } else if (multi > 2) {
      last_ = (last_ + multi - 2) & 3u;
      return false;
    }
    return true;
  }
  std::uint32_t multi = d_->decodeSymbol(multi_);
  if (layered_ && multi >= kUnchanged) ++multi;
  const std::int32_t last = diff_[last_];
  if (multi == 1) {
    add(ic_.decompress(last, 1));
    extreme_[last_] = 0;
  } else if (multi < kUnchanged) {
    std::int32_t diff = 0;
    if (multi == 0) {
      diff = ic_.decompress(0, 7);
      extreme(diff);
    } else if (multi < kMulti) {
      diff = ic_.decompress(mul(static_cast<std::int32_t>(multi), last), multi < 10 ? 2 : 3);
    } else if (multi == kMulti) {
      diff = ic_.decompress(mul(static_cast<std::int32_t>(kMulti), last), 4);
      extreme(diff);
    } else {
      const std::int32_t neg = static_cast<std::int32_t>(kMulti) - static_cast<std::int32_t>(multi);
      if (neg > kMinus) {
        diff = ic_.decompress(mul(neg, last), 5);
      } else {
        diff = ic_.decompress(mul(kMinus, last), 6);
        extreme(diff);
      }
    }
    add(diff);
  } else if (multi == kCodeFull) {
    full();
  } else if (multi > kCodeFull) {
    last_ = (last_ + multi - kCodeFull) & 3u;
    return false;
  }
  return true;
}

RgbDecoder::RgbDecoder(ArithDecoder& d) : d_(&d), used_(128), diff_(6, SymbolModel(256)) {}

[[gnu::always_inline]] inline std::uint32_t RgbDecoder::corr(ArithDecoder& d, int model, std::int32_t pred) {
  const auto c = static_cast<std::int32_t>(d.decodeSymbol(diff_[static_cast<std::size_t>(model)]));
  return static_cast<std::uint32_t>(c + pred) & 0xffu;
}

void RgbDecoder::read(const std::uint16_t* last, std::uint16_t* out) {
  ArithDecoder d = *d_;  // in registers for the colour (see IntegerDecompressor::decompress)
  const std::uint32_t sym = d.decodeSymbol(used_);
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
  *d_ = d;
  for (std::size_t c = 0; c < 3; ++c) out[c] = static_cast<std::uint16_t>(v[c]);
}

}  // namespace tg::io::laz
