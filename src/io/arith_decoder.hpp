#pragma once
// Adaptive arithmetic decoder and integer decompressor of LAZ (LASzip), after the LASzip
// specification (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013,
// and LASzip/design/specification.rst), whose entropy coder is A. Said's range coder ("FastAC",
// "Introduction to arithmetic coding - theory and practice", HP Labs HPL-2004-76):
//  - 32-bit interval `length` and code `value`, renormalised byte-wise when length < 2^24;
//  - bit models with 13-bit probabilities, symbol models (2 to 2048 symbols) with 15-bit
//    cumulative distributions, both adapting at growing update cycles;
//  - the integer decompressor codes a correction to a prediction: the number k of significant
//    bits of the correction (a symbol model per context), then its low bits (a model per k for
//    k <= 8, higher bits raw).
// Input comes from one buffer (setInput: a whole chunk or layer, followed by 4 zero bytes); reads
// past its end yield zeros and are counted, so a damaged stream ends as an error (overrun())
// rather than a hang.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace tg::io::laz {

// The hot paths are forced inline into the item decoders (GCC/Clang): a call per symbol costs
// as much as the symbol's arithmetic.
#define TG_LAZ_INLINE [[gnu::always_inline]] inline

inline constexpr std::uint32_t kLazMinLength = 1u << 24;  // renormalise below this interval length
inline constexpr std::uint32_t kLazBitShift = 13;         // bit model probability precision
inline constexpr std::uint32_t kLazSymShift = 15;         // symbol model distribution precision
inline constexpr std::uint32_t kLazMpsShare = 3u << (kLazSymShift - 2);  // 3/4: the test right 3 times in 4 or more (7/8: 1 % slower)

// Symbol model: `symbols` in [2, 2048].
class SymbolModel {
 public:
  // `table`: a decoder table even for 16 symbols or fewer (searched by multiplications otherwise).
  explicit SymbolModel(std::uint32_t symbols = 2, bool table = false);
  void reset();

 private:
  friend class ArithDecoder;
  friend class ArithEncoder;  // its mirror, for the tests (tests/io/laz_encoder.hpp)
  void update();
  // Bisection of the decoder table's bracket [sym, n) down to 2 symbols: the first of them.
  [[nodiscard]] std::uint32_t narrow(std::uint32_t sym, std::uint32_t n, std::uint32_t dv) const;
  std::uint32_t symbols_, lastSymbol_, tableSize_ = 0, tableShift_ = 0;
  // A table model's most probable symbol when it has at least kLazMpsShare of the distribution
  // (and is not the last symbol): its interval [mpsLow_, mpsHigh_) is tried first, without the
  // division (mpsHigh_ 0: none). E.g. an extra byte that seldom changes.
  std::uint32_t mps_ = 0, mpsLow_ = 0, mpsHigh_ = 0;
  std::uint32_t totalCount_ = 0, updateCycle_ = 0, untilUpdate_ = 0;
  // 16 bits suffice (distribution and counts below 2^16, symbols below 2048): half the cache
  // footprint. distribution_ has 2 sentinels (0xffff) past the last symbol; table_ holds byte
  // offsets (2 symbol) into distribution_.
  std::vector<std::uint16_t> distribution_, count_, table_;
};

class BitModel {
 public:
  BitModel() { reset(); }
  void reset() {
    bit0Count_ = 1;
    bitCount_ = 2;
    bit0Prob_ = 1u << 12;
    updateCycle_ = untilUpdate_ = 4;
  }

 private:
  friend class ArithDecoder;
  friend class ArithEncoder;
  void update();
  std::uint32_t bit0Count_, bitCount_, bit0Prob_, updateCycle_, untilUpdate_;
};

class ArithDecoder {
 public:
  // The input is what setInput gives (a point-wise chunk, a layer of a layered chunk).
  ArithDecoder() = default;

  // Zero bytes that must follow the input (setInput).
  static constexpr std::size_t kPadding = 4;

  // The whole input: `n` bytes at `data`, followed by kPadding zero bytes (both kept by the
  // caller; `data` may be null when `n` is 0); resets the overrun count.
  void setInput(const unsigned char* data, std::size_t n) {
    data_ = n > 0 && data != nullptr ? data : kNoInput;
    n_ = data_ == kNoInput ? 0 : n;
    pos_ = 0;
  }

  void init();  // reads the first 4 bytes of a stream
  std::uint32_t decodeBit(BitModel& m);
  std::uint32_t decodeSymbol(SymbolModel& m);
  // The same for a model known to have a decoder table (more than 16 symbols, or made with
  // `table`), without the test: a smaller inline copy.
  std::uint32_t decodeTable(SymbolModel& m);
  std::uint32_t readBits(std::uint32_t bits);  // bits in [1, 32]
  std::uint32_t readInt() {
    const std::uint32_t lo = readShort();
    return (readShort() << 16) | lo;
  }
  // Bytes asked for beyond the end of the input (each yielded 0).
  [[nodiscard]] std::uint64_t overrun() const { return pos_ > n_ ? pos_ - n_ : 0; }
  // Bytes of the input read so far. A stream read through a sliding window continues in the
  // next buffer by setInput (which keeps the coder's state) on the bytes from here on.
  [[nodiscard]] std::uint64_t position() const { return pos_; }
  void resetInput() { setInput(nullptr, 0); }

 private:
  static constexpr unsigned char kNoInput[kPadding] = {};
  std::uint32_t readShort();
  unsigned char byte() {
    const unsigned char b = pos_ < n_ ? data_[pos_] : 0;
    ++pos_;
    return b;
  }
  // After every symbol: shifts in the bytes that bring length_ back to 2^24 or more (0 to 3: a
  // symbol leaves length_ >= 2^5), without a branch on the count (whether a symbol needs bytes
  // is a coin toss), nor on the end of the input: the 4 bytes are read at the position, or at the
  // end once past it, where the zero padding gives the zeros that bytes past the end are (and
  // pos_ keeps counting them). No slow path: the many inline copies of the decoder stay small.
  TG_LAZ_INLINE void renorm() {
    // From the highest set bit b of length_ (bsr; length_ is never 0: it stays above value_):
    // r = b & 24 is 24 - 8 * bytes (bytes: 0 when >= 2^24). Every shift is by r, right, of
    // values shifted and joined before (off the chain of symbols): 2 steps after bsr, not 6.
    const std::uint32_t r = (31u ^ static_cast<std::uint32_t>(__builtin_clz(length_))) & 24u;
    std::uint32_t w;
    std::memcpy(&w, data_ + std::min(pos_, n_), 4);
    w = __builtin_bswap32(w) >> 8;  // the next 3 bytes, first one highest
    value_ = static_cast<std::uint32_t>(((std::uint64_t{value_} << 24) | w) >> r);  // joined before the shift
    length_ = static_cast<std::uint32_t>((std::uint64_t{length_} << 24) >> r);
    pos_ += (24u - r) >> 3;
  }
  const unsigned char* data_ = kNoInput;
  std::uint64_t n_ = 0, pos_ = 0;
  std::uint32_t value_ = 0, length_ = 0;
};

// Integer decompressor: values of `bits` bits (1-32) predicted per context (contexts >= 1).
class IntegerDecompressor {
 public:
  IntegerDecompressor(ArithDecoder& dec, std::uint32_t bits, std::uint32_t contexts, std::uint32_t bitsHigh = 8);
  void reset();
  // The decoded value: prediction + correction, wrapped into the `bits`-bit range.
  std::int32_t decompress(std::int32_t prediction, std::uint32_t context = 0) { return decompress(*dec_, prediction, context); }
  // The same from `dec`, a copy of the decoder given at construction that the caller keeps in a
  // local variable during a point (its state then stays in registers: through the pointer, every
  // symbol stores and reloads it, as the compiler cannot rule out aliasing with the models).
  std::int32_t decompress(ArithDecoder& dec, std::int32_t prediction, std::uint32_t context = 0);
  // The bit count k of the last correction (0-32), a context for other fields.
  [[nodiscard]] std::uint32_t k() const { return k_; }

 private:
  std::int32_t readCorrector(ArithDecoder& dec, SymbolModel& bitsModel);
  ArithDecoder* dec_;
  std::uint32_t bitsHigh_, corrBits_, corrRange_;
  std::int32_t corrMin_;
  std::uint32_t k_ = 0;
  std::uint32_t contexts_ = 1;
  std::vector<SymbolModel> mBits_;
  BitModel corrector0_;
  std::vector<SymbolModel> corrector_;  // index k - 1 for k in [1, corrBits]
};

// The hot paths, inline.

TG_LAZ_INLINE std::uint32_t ArithDecoder::decodeBit(BitModel& m) {
  const std::uint32_t x = m.bit0Prob_ * (length_ >> kLazBitShift);
  const std::uint32_t sym = value_ >= x ? 1u : 0u;
  // branch-free (masks; GCC turns selects into a branch): the bit is a coin toss
  const std::uint32_t one = 0u - sym;  // all ones for a 1
  value_ -= x & one;
  length_ = (x & ~one) | ((length_ - x) & one);
  m.bit0Count_ += sym ^ 1u;
  renorm();
  if (--m.untilUpdate_ == 0) m.update();
  return sym;
}

TG_LAZ_INLINE std::uint32_t ArithDecoder::decodeTable(SymbolModel& m) {
  std::uint32_t sym = 0, x = 0, y = length_;
  // the unit in a local: length_ written once (a decoder in memory, as the extra bytes' lanes,
  // would else be stored before every load from the model, which may alias it)
  const std::uint32_t unit = length_ >> kLazSymShift;
  if (m.mpsHigh_ != 0) {  // the most probable symbol's interval first (exact: the symbol is the one whose interval holds value_)
    const std::uint32_t lo = m.mpsLow_ * unit, hi = m.mpsHigh_ * unit;
    if (value_ - lo < hi - lo) [[likely]] {
      value_ -= lo;
      length_ = hi - lo;
      if (length_ < kLazMinLength) renorm();  // seldom: the symbol is probable
      ++m.count_[m.mps_];
      if (--m.untilUpdate_ == 0) m.update();
      return m.mps_;
    }
  }
  const std::uint32_t dv = value_ / unit;
  // No clamp: value_ < length_ (init() makes it so and every step keeps it), so dv < 2^15 +
  // 2^6 and t <= tableSize_ + 1 (tableShift_ >= 5), t + 1 within the table (update()).
  // table_ holds byte offsets (2 sym) into distribution_: the loads below need no scaling step
  const std::uint32_t t = dv >> m.tableShift_;
  std::uint32_t off = m.table_[t];
  sym = off >> 1;
  const std::uint32_t n = (m.table_[t + 1] >> 1) + 1;
  // The symbol is the last one of the bracket [sym, n) whose distribution_ entry is <= dv.
  // With 4 table entries a symbol the bracket mostly holds 1 or 2 symbols: bisection only
  // narrows a wider one to 2, then one comparison picks (the sentinels past the last symbol
  // exceed any dv). GCC compiles the pick into a branch, mostly right (the bracket mostly holds
  // one symbol), which lets the next symbol start early: the same with masks is 7 % slower.
  if (n > sym + 2) [[unlikely]] off = 2 * (sym = m.narrow(sym, n, dv));
  const auto* d = reinterpret_cast<const unsigned char*>(m.distribution_.data()) + off;
  const auto dist = [d](int i) {
    std::uint16_t v;
    std::memcpy(&v, d + 2 * i, 2);
    return std::uint32_t{v};
  };
  const std::uint32_t d1 = dist(1);
  const std::uint32_t x0 = dist(0) * unit, x1 = d1 * unit, x2 = dist(2) * unit;
  const bool up = d1 <= dv;
  sym += up ? 1u : 0u;
  x = up ? x1 : x0;
  if (sym != m.lastSymbol_) y = up ? x2 : x1;
  value_ -= x;
  length_ = y - x;
  renorm();
  ++m.count_[sym];
  if (--m.untilUpdate_ == 0) m.update();
  return sym;
}

TG_LAZ_INLINE std::uint32_t ArithDecoder::decodeSymbol(SymbolModel& m) {
  if (m.tableSize_ != 0) return decodeTable(m);
  std::uint32_t sym = 0, x = 0, y = length_;
  length_ >>= kLazSymShift;
  std::uint32_t n = m.symbols_, k = n >> 1;
  do {  // branch-free steps (masks: GCC turns selects into branches, and the comparisons are unpredictable)
    const std::uint32_t z = length_ * m.distribution_[k];
    const std::uint32_t above = 0u - static_cast<std::uint32_t>(z > value_);  // all ones when z > value
    n = (k & above) | (n & ~above);
    y = (z & above) | (y & ~above);
    sym = (sym & above) | (k & ~above);
    x = (x & above) | (z & ~above);
  } while ((k = (sym + n) >> 1) != sym);
  value_ -= x;
  length_ = y - x;
  renorm();
  ++m.count_[sym];
  if (--m.untilUpdate_ == 0) m.update();
  return sym;
}

TG_LAZ_INLINE std::uint32_t ArithDecoder::readShort() {
  const std::uint32_t sym = value_ / (length_ >>= 16);
  value_ -= length_ * sym;
  renorm();
  return sym & 0xffffu;
}

TG_LAZ_INLINE std::uint32_t ArithDecoder::readBits(std::uint32_t bits) {
  std::uint32_t lower = 0, shift = 0;
  if (bits > 19) {  // 16 low bits first (at most once: bits <= 32)
    lower = readShort();
    bits -= 16;
    shift = 16;
  }
  const std::uint32_t sym = value_ / (length_ >>= bits);
  value_ -= length_ * sym;
  renorm();
  return ((sym & ((1u << bits) - 1)) << shift) | lower;
}

TG_LAZ_INLINE std::int32_t IntegerDecompressor::readCorrector(ArithDecoder& dec, SymbolModel& bitsModel) {
  k_ = dec.decodeTable(bitsModel);
  if (k_ == 0) return static_cast<std::int32_t>(dec.decodeBit(corrector0_));
  if (k_ >= 32) return corrMin_;
  // one inline copy of the table decode for every k (the high bits of a wide correction)
  std::uint32_t c = dec.decodeTable(corrector_[k_ - 1]);
  if (k_ > bitsHigh_) {
    const std::uint32_t k1 = k_ - bitsHigh_;
    c = (c << k1) | dec.readBits(k1);
  }
  // c in [0, 2^k): the upper half is positive (2^(k-1) .. 2^k - 1 -> +2^(k-1) + 1 ..), the lower
  // half negative (0 .. 2^(k-1) - 1 -> -(2^k - 1) ..).
  // Branch-free (the sign is a coin toss): c + 1, less 2^k in the lower half.
  return static_cast<std::int32_t>(c + 1 - (c < (1u << (k_ - 1)) ? 1u << k_ : 0u));
}

TG_LAZ_INLINE std::int32_t IntegerDecompressor::decompress(ArithDecoder& dec, std::int32_t prediction, std::uint32_t context) {
  SymbolModel& m = mBits_[context < contexts_ ? context : contexts_ - 1];
  const std::int32_t corr = readCorrector(dec, m);
  // wrapping arithmetic in the corrector's range (modulo 2^32 for 32 bits)
  std::int64_t real = static_cast<std::int64_t>(prediction) + corr;
  if (corrRange_ != 0) {
    if (real < 0) real += corrRange_;
    else if (real >= static_cast<std::int64_t>(corrRange_)) real -= corrRange_;
  }
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(real)));
}

}  // namespace tg::io::laz
