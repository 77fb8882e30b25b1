// LAZ arithmetic decoder and integer decompressor, after the LASzip specification (Isenburg 2013,
// LASzip/design/specification.rst) and A. Said, "Introduction to arithmetic coding - theory and
// practice" (HPL-2004-76), whose FastAC range coder LASzip uses: see arith_decoder.hpp.
#include "io/arith_decoder.hpp"

#include <algorithm>

namespace tg::io::laz {

namespace {
constexpr std::uint32_t kBitShift = kLazBitShift;
constexpr std::uint32_t kBitMaxCount = 1u << kBitShift;
constexpr std::uint32_t kSymShift = kLazSymShift;
constexpr std::uint32_t kSymMaxCount = 1u << kSymShift;
// Decoder tables of 4 entries a symbol (LASzip: 1/4 to 1/2), at most 2^10: the table's bracket
// then mostly holds one symbol, so the bisection after the lookup seldom runs (measured: IGN
// records +3 %, autzen flat; the larger tables cost more in update()).
constexpr std::uint32_t kTableEntriesPerSymbol = 4, kTableMaxBits = 10;
}  // namespace

SymbolModel::SymbolModel(std::uint32_t symbols, bool table) : symbols_(std::clamp<std::uint32_t>(symbols, 2, 2048)) {
  lastSymbol_ = symbols_ - 1;
  if (symbols_ > 16 || table) {  // a lookup table speeds the search of large alphabets
    std::uint32_t tableBits = 3;
    while (tableBits < kTableMaxBits && (1u << tableBits) < kTableEntriesPerSymbol * symbols_) ++tableBits;
    tableSize_ = 1u << tableBits;
    tableShift_ = kSymShift - tableBits;
    table_.assign(tableSize_ + 10, 0);  // 8 past the last entry (update())
  }
  distribution_.assign(symbols_ + 2, 0xffffu);  // sentinels: above any dv (< 2^15 + 2^6)
  count_.assign(symbols_, 0);
  reset();
}

void SymbolModel::reset() {
  std::fill(count_.begin(), count_.end(), std::uint16_t{1});
  totalCount_ = 0;
  updateCycle_ = symbols_;
  update();
  untilUpdate_ = updateCycle_ = (symbols_ + 6) >> 1;
}

void SymbolModel::update() {
  if ((totalCount_ += updateCycle_) > kSymMaxCount) {
    totalCount_ = 0;
    for (std::uint32_t n = 0; n < symbols_; ++n) totalCount_ += (count_[n] = static_cast<std::uint16_t>((count_[n] + 1) >> 1));
  }
  const std::uint32_t scale = 0x80000000u / totalCount_;
  std::uint32_t sum = 0, s = 0;
  if (tableSize_ == 0) {
    for (std::uint32_t k = 0; k < symbols_; ++k) {
      distribution_[k] = static_cast<std::uint16_t>((scale * sum) >> (31 - kSymShift));
      sum += count_[k];
    }
  } else {
    // with the decoder table, and the most probable symbol if it holds kLazMpsShare of the
    // distribution (not the last one, whose interval ends at the whole length)
    mpsHigh_ = 0;
    std::uint32_t prev = 0;
    for (std::uint32_t k = 0; k < symbols_; ++k) {
      const std::uint32_t d = (scale * sum) >> (31 - kSymShift);
      distribution_[k] = static_cast<std::uint16_t>(d);
      sum += count_[k];
      if (d - prev >= kLazMpsShare) {
        mps_ = k - 1;
        mpsLow_ = prev;
        mpsHigh_ = d;
      }
      prev = d;
      // table_[s + 1 .. w] = k - 1: 8 entries unconditionally (what lies past w belongs to a
      // later symbol, which overwrites it), a loop only for a wide bracket; the trip count of a
      // plain loop is a misprediction per symbol
      const std::uint32_t w = d >> tableShift_;
      const auto v = static_cast<std::uint16_t>(2 * (k - 1));  // a byte offset (decodeTable)
      std::uint16_t* t = table_.data() + s;
      for (std::uint32_t u = 1; u <= 8; ++u) t[u] = v;
      for (std::uint32_t u = s + 9; u <= w; ++u) table_[u] = v;
      s = std::max(s, w);
    }
    table_[0] = 0;
    while (s <= tableSize_ + 1) table_[++s] = static_cast<std::uint16_t>(2 * (symbols_ - 1));  // to tableSize_ + 2 (decodeTable)
  }
  updateCycle_ = (5 * updateCycle_) >> 2;
  updateCycle_ = std::min(updateCycle_, (symbols_ + 6) << 3);
  untilUpdate_ = updateCycle_;
}

std::uint32_t SymbolModel::narrow(std::uint32_t sym, std::uint32_t n, std::uint32_t dv) const {
  while (n > sym + 2) {
    const std::uint32_t k = (sym + n) >> 1;
    if (distribution_[k] > dv) n = k;
    else sym = k;
  }
  return sym;
}

void BitModel::update() {
  if ((bitCount_ += updateCycle_) > kBitMaxCount) {
    bitCount_ = (bitCount_ + 1) >> 1;
    bit0Count_ = (bit0Count_ + 1) >> 1;
    if (bit0Count_ == bitCount_) ++bitCount_;
  }
  const std::uint32_t scale = 0x80000000u / bitCount_;
  bit0Prob_ = (bit0Count_ * scale) >> (31 - kBitShift);
  updateCycle_ = std::min<std::uint32_t>((5 * updateCycle_) >> 2, 64);
  untilUpdate_ = updateCycle_;
}

void ArithDecoder::init() {
  length_ = 0xffffffffu;
  value_ = 0;
  for (int i = 0; i < 4; ++i) value_ = (value_ << 8) | byte();
  // An encoder's first 4 bytes are below 2^32 - 1 (its code value lies in [0, length_)); only a
  // damaged stream starts with ff ff ff ff. Taken as ff ff ff fe, every step keeps value_ <
  // length_, which bounds the decoder table's index (decodeTable) and keeps length_ above 0.
  value_ = std::min(value_, length_ - 1);
}

IntegerDecompressor::IntegerDecompressor(ArithDecoder& dec, std::uint32_t bits, std::uint32_t contexts,
                                         std::uint32_t bitsHigh)
    : dec_(&dec), bitsHigh_(bitsHigh) {
  if (bits >= 1 && bits < 32) {
    corrBits_ = bits;
    corrRange_ = 1u << bits;
    corrMin_ = -static_cast<std::int32_t>(corrRange_ / 2);
  } else {
    corrBits_ = 32;
    corrRange_ = 0;
    corrMin_ = INT32_MIN;
  }
  contexts_ = std::max<std::uint32_t>(contexts, 1);
  mBits_.assign(contexts_, SymbolModel(corrBits_ + 1, true));  // decodeTable
  for (std::uint32_t i = 1; i <= corrBits_; ++i)
    corrector_.emplace_back(i <= bitsHigh_ ? 1u << i : 1u << bitsHigh_, true);
}

void IntegerDecompressor::reset() {
  for (auto& m : mBits_) m.reset();
  corrector0_.reset();
  for (auto& m : corrector_) m.reset();
  k_ = 0;
}

}  // namespace tg::io::laz
