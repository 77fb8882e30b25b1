// LAZ arithmetic decoder and integer decompressor, after the LASzip specification (Isenburg 2013,
// LASzip/design/specification.rst) and A. Said, "Introduction to arithmetic coding - theory and
// practice" (HPL-2004-76), whose FastAC range coder LASzip uses: see arith_decoder.hpp.
#include "io/arith_decoder.hpp"

#include <algorithm>

namespace tg::io::laz {

namespace {
constexpr std::uint32_t kMinLength = 1u << 24;  // renormalise below this interval length
constexpr std::uint32_t kBitShift = 13;         // bit model probability precision
constexpr std::uint32_t kBitMaxCount = 1u << kBitShift;
constexpr std::uint32_t kSymShift = 15;         // symbol model distribution precision
constexpr std::uint32_t kSymMaxCount = 1u << kSymShift;
}  // namespace

SymbolModel::SymbolModel(std::uint32_t symbols) : symbols_(std::clamp<std::uint32_t>(symbols, 2, 2048)) {
  lastSymbol_ = symbols_ - 1;
  if (symbols_ > 16) {  // a lookup table speeds the search of large alphabets
    std::uint32_t tableBits = 3;
    while (symbols_ > (1u << (tableBits + 2))) ++tableBits;
    tableSize_ = 1u << tableBits;
    tableShift_ = kSymShift - tableBits;
    table_.assign(tableSize_ + 2, 0);
  }
  distribution_.assign(symbols_, 0);
  count_.assign(symbols_, 0);
  reset();
}

void SymbolModel::reset() {
  std::fill(count_.begin(), count_.end(), 1u);
  totalCount_ = 0;
  updateCycle_ = symbols_;
  update();
  untilUpdate_ = updateCycle_ = (symbols_ + 6) >> 1;
}

void SymbolModel::update() {
  if ((totalCount_ += updateCycle_) > kSymMaxCount) {
    totalCount_ = 0;
    for (std::uint32_t n = 0; n < symbols_; ++n) totalCount_ += (count_[n] = (count_[n] + 1) >> 1);
  }
  const std::uint32_t scale = 0x80000000u / totalCount_;
  std::uint32_t sum = 0, s = 0;
  for (std::uint32_t k = 0; k < symbols_; ++k) {
    distribution_[k] = (scale * sum) >> (31 - kSymShift);
    sum += count_[k];
    if (tableSize_ != 0) {
      const std::uint32_t w = distribution_[k] >> tableShift_;
      while (s < w) table_[++s] = k - 1;
    }
  }
  if (tableSize_ != 0) {
    table_[0] = 0;
    while (s <= tableSize_) table_[++s] = symbols_ - 1;
  }
  updateCycle_ = (5 * updateCycle_) >> 2;
  updateCycle_ = std::min(updateCycle_, (symbols_ + 6) << 3);
  untilUpdate_ = updateCycle_;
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

bool ArithDecoder::more() {
  const unsigned char* data = nullptr;
  const std::size_t n = refill_ ? refill_(data) : 0;
  if (n == 0 || data == nullptr) {
    ++overrun_;
    return false;
  }
  cur_ = data;
  end_ = data + n;
  return true;
}

void ArithDecoder::init() {
  length_ = 0xffffffffu;
  value_ = 0;
  for (int i = 0; i < 4; ++i) value_ = (value_ << 8) | byte();
}

std::uint32_t ArithDecoder::decodeBit(BitModel& m) {
  const std::uint32_t x = m.bit0Prob_ * (length_ >> kBitShift);
  const std::uint32_t sym = value_ >= x ? 1u : 0u;
  if (sym == 0) {
    length_ = x;
    ++m.bit0Count_;
  } else {
    value_ -= x;
    length_ -= x;
  }
  if (length_ < kMinLength) renorm();
  if (--m.untilUpdate_ == 0) m.update();
  return sym;
}

std::uint32_t ArithDecoder::decodeSymbol(SymbolModel& m) {
  std::uint32_t sym = 0, x = 0, y = length_;
  if (m.tableSize_ != 0) {
    length_ >>= kSymShift;
    const std::uint32_t dv = value_ / length_;
    const std::uint32_t t = std::min(dv >> m.tableShift_, m.tableSize_);
    sym = m.table_[t];
    std::uint32_t n = m.table_[t + 1] + 1;
    while (n > sym + 1) {  // bisection within the table's bracket
      const std::uint32_t k = (sym + n) >> 1;
      if (m.distribution_[k] > dv) n = k;
      else sym = k;
    }
    x = m.distribution_[sym] * length_;
    if (sym != m.lastSymbol_) y = m.distribution_[sym + 1] * length_;
  } else {
    length_ >>= kSymShift;
    std::uint32_t n = m.symbols_, k = n >> 1;
    do {
      const std::uint32_t z = length_ * m.distribution_[k];
      if (z > value_) {
        n = k;
        y = z;
      } else {
        sym = k;
        x = z;
      }
    } while ((k = (sym + n) >> 1) != sym);
  }
  value_ -= x;
  length_ = y - x;
  if (length_ < kMinLength) renorm();
  ++m.count_[sym];
  if (--m.untilUpdate_ == 0) m.update();
  return sym;
}

std::uint32_t ArithDecoder::readShort() {
  const std::uint32_t sym = value_ / (length_ >>= 16);
  value_ -= length_ * sym;
  if (length_ < kMinLength) renorm();
  return sym & 0xffffu;
}

std::uint32_t ArithDecoder::readBits(std::uint32_t bits) {
  if (bits > 19) {
    const std::uint32_t lower = readShort();
    return (readBits(bits - 16) << 16) | lower;
  }
  const std::uint32_t sym = value_ / (length_ >>= bits);
  value_ -= length_ * sym;
  if (length_ < kMinLength) renorm();
  return sym & ((1u << bits) - 1);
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
  mBits_.assign(std::max<std::uint32_t>(contexts, 1), SymbolModel(corrBits_ + 1));
  for (std::uint32_t i = 1; i <= corrBits_; ++i)
    corrector_.emplace_back(i <= bitsHigh_ ? 1u << i : 1u << bitsHigh_);
}

void IntegerDecompressor::reset() {
  for (auto& m : mBits_) m.reset();
  corrector0_.reset();
  for (auto& m : corrector_) m.reset();
  k_ = 0;
}

std::int32_t IntegerDecompressor::readCorrector(SymbolModel& bitsModel) {
  k_ = dec_->decodeSymbol(bitsModel);
  if (k_ == 0) return static_cast<std::int32_t>(dec_->decodeBit(corrector0_));
  if (k_ >= 32) return corrMin_;
  std::uint32_t c = 0;
  if (k_ <= bitsHigh_) {
    c = dec_->decodeSymbol(corrector_[k_ - 1]);
  } else {
    const std::uint32_t k1 = k_ - bitsHigh_;
    c = dec_->decodeSymbol(corrector_[k_ - 1]);
    c = (c << k1) | dec_->readBits(k1);
  }
  // c in [0, 2^k): the upper half is positive (2^(k-1) .. 2^k - 1 -> +2^(k-1) + 1 ..), the lower
  // half negative (0 .. 2^(k-1) - 1 -> -(2^k - 1) ..).
  if (c >= (1u << (k_ - 1))) return static_cast<std::int32_t>(c + 1);
  return static_cast<std::int32_t>(c - ((1u << k_) - 1));
}

std::int32_t IntegerDecompressor::decompress(std::int32_t prediction, std::uint32_t context) {
  SymbolModel& m = mBits_[std::min<std::uint32_t>(context, static_cast<std::uint32_t>(mBits_.size()) - 1)];
  const std::int32_t corr = readCorrector(m);
  // wrapping arithmetic in the corrector's range (modulo 2^32 for 32 bits)
  std::int64_t real = static_cast<std::int64_t>(prediction) + corr;
  if (corrRange_ != 0) {
    if (real < 0) real += corrRange_;
    else if (real >= static_cast<std::int64_t>(corrRange_)) real -= corrRange_;
  }
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(real)));
}

}  // namespace tg::io::laz
