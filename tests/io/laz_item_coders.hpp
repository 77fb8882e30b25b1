#pragma once
// Two field coders that LASzip's writers use in both the point-wise (version 2) and the layered
// (versions 3 and 4) items, for the tests' encoders (laz_pointwise_encoder.cpp,
// laz_layered_encoder.cpp): the GPS time and the RGB colour, the mirrors of io/laz_fields.hpp's
// decoders, after the LASzip specification (Isenburg 2013) and the encoder decisions LASzip's
// writers make (laswriteitemcompressed_v2.cpp, _v3.cpp).
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "laz_encoder.hpp"

namespace tg::test {

// GPS times as the 64-bit integers of their doubles. `layered`: POINT14's coding, written only for
// points whose time changed, without the point-wise "unchanged" symbols (its codes past the
// multiples one lower; models of 515 and 5 symbols instead of 516 and 6).
class GpsTimeEncoder {
 public:
  static constexpr std::uint32_t kMulti = 500, kUnchanged = 511, kCodeFull = 512;
  static constexpr std::int32_t kMinus = -10;
  GpsTimeEncoder(io::laz::ArithEncoder& e, bool layered)
      : e_(&e), shift_(layered ? 1 : 0), multi_(516 - shift_), zeroDiff_(6 - shift_), ic_(e, 32, 9) {}
  void init(std::int64_t first) { time_[0] = first; }
  void write(std::int64_t t) {
    if (shift_ == 0 && t == time_[last_]) return e_->encodeSymbol(diff_[last_] == 0 ? zeroDiff_ : multi_, diff_[last_] == 0 ? 0 : kUnchanged);
    const std::int64_t d64 = t - time_[last_];
    if (!fits32(d64)) {
      for (std::uint32_t i = 1; i < 4; ++i)
        if (fits32(t - time_[(last_ + i) & 3])) {  // another sequence
          e_->encodeSymbol(diff_[last_] == 0 ? zeroDiff_ : multi_, diff_[last_] == 0 ? i + 2 - shift_ : kCodeFull - shift_ + i);
          last_ = (last_ + i) & 3;
          return write(t);
        }
      e_->encodeSymbol(diff_[last_] == 0 ? zeroDiff_ : multi_, diff_[last_] == 0 ? 2 - shift_ : kCodeFull - shift_);
      ic_.compress(i32(static_cast<std::uint32_t>(static_cast<std::uint64_t>(time_[last_]) >> 32)),
                   i32(static_cast<std::uint32_t>(static_cast<std::uint64_t>(t) >> 32)), 8);
      e_->writeInt(static_cast<std::uint32_t>(static_cast<std::uint64_t>(t)));
      next_ = (next_ + 1) & 3;
      last_ = next_;
      diff_[last_] = 0;
      extreme_[last_] = 0;
      time_[last_] = t;
      return;
    }
    const auto d = static_cast<std::int32_t>(d64);
    if (diff_[last_] == 0) {
      e_->encodeSymbol(zeroDiff_, 1 - shift_);
      ic_.compress(0, d, 0);
      diff_[last_] = d;
      extreme_[last_] = 0;
    } else {
      const std::int32_t last = diff_[last_];
      const std::int32_t multi = quantize(static_cast<float>(d) / static_cast<float>(last));
      if (multi == 1) {
        e_->encodeSymbol(multi_, 1);
        ic_.compress(last, d, 1);
        extreme_[last_] = 0;
      } else if (multi > 0 && multi < static_cast<std::int32_t>(kMulti)) {
        e_->encodeSymbol(multi_, static_cast<std::uint32_t>(multi));
        ic_.compress(mul(multi, last), d, multi < 10 ? 2 : 3);
      } else if (multi > 0) {
        e_->encodeSymbol(multi_, kMulti);
        ic_.compress(mul(kMulti, last), d, 4);
        extreme(d);
      } else if (multi < 0 && multi > kMinus) {
        e_->encodeSymbol(multi_, static_cast<std::uint32_t>(static_cast<std::int32_t>(kMulti) - multi));
        ic_.compress(mul(multi, last), d, 5);
      } else if (multi < 0) {
        e_->encodeSymbol(multi_, static_cast<std::uint32_t>(static_cast<std::int32_t>(kMulti) - kMinus));
        ic_.compress(mul(kMinus, last), d, 6);
        extreme(d);
      } else {
        e_->encodeSymbol(multi_, 0);
        ic_.compress(0, d, 7);
        extreme(d);
      }
    }
    time_[last_] = t;
  }

 private:
  static std::int32_t i32(std::uint32_t v) { return static_cast<std::int32_t>(v); }
  // LASzip's I32_QUANTIZE of the float ratio (clamped first: beyond +-1e6 every ratio codes alike).
  static std::int32_t quantize(float f) {
    f = std::clamp(f, -1e6f, 1e6f);
    return f >= 0 ? static_cast<std::int32_t>(f + 0.5f) : static_cast<std::int32_t>(f - 0.5f);
  }
  static std::int32_t mul(std::int32_t a, std::int32_t b) { return i32(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b)); }
  static bool fits32(std::int64_t v) { return v == static_cast<std::int32_t>(v); }
  void extreme(std::int32_t d) {
    if (++extreme_[last_] > 3) {
      diff_[last_] = d;
      extreme_[last_] = 0;
    }
  }
  io::laz::ArithEncoder* e_;
  std::uint32_t shift_;
  io::laz::SymbolModel multi_, zeroDiff_;
  io::laz::IntegerCompressor ic_;
  std::uint32_t last_ = 0, next_ = 0;
  std::array<std::int64_t, 4> time_{};
  std::array<std::int32_t, 4> diff_{}, extreme_{};
};

// The RGB colour `it` (6 bytes: red, green, blue, each low then high byte) against `last`: the
// changed-bytes symbol on `used` (128), then the corrections on `diff` (6 models of 256).
// Returns the symbol (0: the colour did not change).
inline std::uint32_t encodeRgb(io::laz::ArithEncoder& e, io::laz::SymbolModel& used, std::vector<io::laz::SymbolModel>& diff,
                               const unsigned char* last, const unsigned char* it) {
  const auto clamp8 = [](int v) { return std::clamp(v, 0, 255); };
  std::uint32_t sym = 0;
  for (int b = 0; b < 6; ++b) sym |= (last[b] != it[b] ? 1u : 0u) << b;
  sym |= (it[0] != it[2] || it[0] != it[4] || it[1] != it[3] || it[1] != it[5] ? 1u : 0u) << 6;
  e.encodeSymbol(used, sym);
  const auto code = [&](int model, int value) { e.encodeSymbol(diff[static_cast<std::size_t>(model)], static_cast<std::uint8_t>(value)); };
  int dl = 0, dh = 0;
  if (sym & 1) code(0, dl = it[0] - last[0]);
  if (sym & 2) code(1, dh = it[1] - last[1]);
  if (sym & 64) {
    if (sym & 4) code(2, it[2] - clamp8(dl + last[2]));
    if (sym & 16) code(4, it[4] - clamp8((dl + it[2] - last[2]) / 2 + last[4]));
    if (sym & 8) code(3, it[3] - clamp8(dh + last[3]));
    if (sym & 32) code(5, it[5] - clamp8((dh + it[3] - last[3]) / 2 + last[5]));
  }
  return sym;
}

}  // namespace tg::test
