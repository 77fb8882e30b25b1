#pragma once
// The LAZ arithmetic encoder and integer compressor: the mirror of io/arith_decoder.hpp, after
// the LASzip specification (Isenburg 2013) and A. Said's FastAC range coder (HPL-2004-76), for
// the tests only. It writes streams that io::laz::ArithDecoder reads back, on the same models
// (io::laz::SymbolModel, io::laz::BitModel: the encoder is their friend and adapts them as the
// decoder does), so tests can make LAZ files that no tool on this machine can write (LASzip
// version-1 items, wave packets, point formats 9 and 10) and check the reader's byte layouts
// and predictors against records they chose.
//  - base/length of 32 bits; a symbol adds its interval's low end to `base` (a carry runs back
//    through the bytes already written) and renormalises byte-wise below 2^24;
//  - done() ends the stream as LASzip 3 (and laz-perf) do: one or two bytes that pin the
//    interval, then zero bytes up to 4 in all; Tail::Laszip2: always 3 zero bytes, as LASzip 2's
//    encoder did (files whose VLR says LASzip 2.2 may have either: laz-perf writes that version
//    with the short tail, e.g. laz_samples/point-color-time.las.laz).
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/arith_decoder.hpp"

namespace tg::io::laz {

class ArithEncoder {
 public:
  enum class Tail { Laszip3, Laszip2 };

  void encodeBit(BitModel& m, std::uint32_t bit) {
    const std::uint32_t x = m.bit0Prob_ * (length_ >> kLazBitShift);
    if (bit == 0) {
      length_ = x;
      ++m.bit0Count_;
    } else {
      add(x);
      length_ -= x;
    }
    if (length_ < kLazMinLength) renorm();
    if (--m.untilUpdate_ == 0) m.update();
  }

  void encodeSymbol(SymbolModel& m, std::uint32_t sym) {
    if (sym > m.lastSymbol_) throw std::logic_error("ArithEncoder: symbol " + std::to_string(sym) + " past the model's alphabet");
    if (sym == m.lastSymbol_) {
      const std::uint32_t x = m.distribution_[sym] * (length_ >> kLazSymShift);
      add(x);
      length_ -= x;
    } else {
      length_ >>= kLazSymShift;
      const std::uint32_t x = m.distribution_[sym] * length_;
      add(x);
      length_ = m.distribution_[sym + 1] * length_ - x;
    }
    if (length_ < kLazMinLength) renorm();
    ++m.count_[sym];
    if (--m.untilUpdate_ == 0) m.update();
  }

  // `value` of `bits` bits (1-32), raw.
  void writeBits(std::uint32_t bits, std::uint32_t value) {
    if (bits > 19) {
      writeShort(static_cast<std::uint16_t>(value & 0xffffu));
      value >>= 16;
      bits -= 16;
    }
    raw(bits, value);
  }
  void writeShort(std::uint16_t v) { raw(16, v); }
  void writeInt(std::uint32_t v) {
    writeShort(static_cast<std::uint16_t>(v & 0xffffu));
    writeShort(static_cast<std::uint16_t>(v >> 16));
  }
  void writeInt64(std::uint64_t v) {
    writeInt(static_cast<std::uint32_t>(v));
    writeInt(static_cast<std::uint32_t>(v >> 32));
  }

  // The whole stream; the encoder starts again.
  std::string done(Tail tail = Tail::Laszip3) {
    bool anotherByte = true;
    if (length_ > 2 * kLazMinLength) {
      add(kLazMinLength);
      length_ = kLazMinLength >> 1;
    } else {
      add(kLazMinLength >> 1);
      length_ = kLazMinLength >> 9;
      anotherByte = false;
    }
    renorm();
    out_.append(tail == Tail::Laszip2 || anotherByte ? 3 : 2, '\0');
    std::string s;
    s.swap(out_);
    base_ = 0;
    length_ = 0xffffffffu;
    return s;
  }

 private:
  void raw(std::uint32_t bits, std::uint32_t value) {
    length_ >>= bits;
    add(value * length_);
    if (length_ < kLazMinLength) renorm();
  }
  void add(std::uint32_t x) {
    const std::uint32_t before = base_;
    base_ += x;
    if (base_ < before)  // the carry runs back through the bytes written
      for (std::size_t i = out_.size(); i-- > 0;) {
        if (static_cast<unsigned char>(out_[i]) != 0xff) {
          ++out_[i];
          break;
        }
        out_[i] = 0;
      }
  }
  void renorm() {
    do {
      out_.push_back(static_cast<char>(base_ >> 24));
      base_ <<= 8;
    } while ((length_ <<= 8) < kLazMinLength);
  }
  std::string out_;
  std::uint32_t base_ = 0, length_ = 0xffffffffu;
};

// Integer compressor: the mirror of IntegerDecompressor (same bits, contexts, bitsHigh).
class IntegerCompressor {
 public:
  IntegerCompressor(ArithEncoder& enc, std::uint32_t bits, std::uint32_t contexts = 1, std::uint32_t bitsHigh = 8)
      : enc_(&enc), bitsHigh_(bitsHigh) {
    if (bits >= 1 && bits < 32) {
      corrBits_ = bits;
      corrRange_ = std::int64_t{1} << bits;
      corrMin_ = -static_cast<std::int32_t>(corrRange_ / 2);
      corrMax_ = static_cast<std::int32_t>(corrMin_ + corrRange_ - 1);
    }
    mBits_.assign(std::max<std::uint32_t>(contexts, 1), SymbolModel(corrBits_ + 1));
    for (std::uint32_t i = 1; i <= corrBits_; ++i) corrector_.emplace_back(i <= bitsHigh_ ? 1u << i : 1u << bitsHigh_);
  }
  void reset() {
    for (auto& m : mBits_) m.reset();
    corrector0_.reset();
    for (auto& m : corrector_) m.reset();
    k_ = 0;
  }
  // Codes `real` as its correction to `pred`, folded into the `bits`-bit range.
  void compress(std::int32_t pred, std::int32_t real, std::uint32_t context = 0) {
    std::int64_t corr = std::int64_t{real} - pred;
    if (corrRange_ != 0) {
      if (corr < corrMin_) corr += corrRange_;
      else if (corr > corrMax_) corr -= corrRange_;
    } else {
      corr = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(corr)));
    }
    writeCorrector(static_cast<std::int32_t>(corr), mBits_.at(context));
  }
  [[nodiscard]] std::uint32_t k() const { return k_; }

 private:
  void writeCorrector(std::int32_t c, SymbolModel& bitsModel) {
    // k: the tightest interval [-(2^k - 1), 2^k] holding c
    std::uint32_t mag = c <= 0 ? static_cast<std::uint32_t>(-static_cast<std::int64_t>(c)) : static_cast<std::uint32_t>(c) - 1;
    k_ = 0;
    while (mag != 0) {
      mag >>= 1;
      ++k_;
    }
    if (k_ >= 32) throw std::logic_error("IntegerCompressor: a 32-bit correction is not written");
    enc_->encodeSymbol(bitsModel, k_);
    if (k_ == 0) return enc_->encodeBit(corrector0_, static_cast<std::uint32_t>(c));
    // into [0, 2^k): the negative half below 2^(k-1), the positive half above
    const std::uint32_t v = c < 0 ? static_cast<std::uint32_t>(c + ((std::int64_t{1} << k_) - 1)) : static_cast<std::uint32_t>(c) - 1;
    if (k_ <= bitsHigh_) return enc_->encodeSymbol(corrector_[k_ - 1], v);
    const std::uint32_t k1 = k_ - bitsHigh_;
    enc_->encodeSymbol(corrector_[k_ - 1], v >> k1);
    enc_->writeBits(k1, v & ((1u << k1) - 1));
  }
  ArithEncoder* enc_;
  std::uint32_t bitsHigh_, corrBits_ = 32;
  std::int64_t corrRange_ = 0;
  std::int32_t corrMin_ = INT32_MIN, corrMax_ = INT32_MAX;
  std::uint32_t k_ = 0;
  std::vector<SymbolModel> mBits_;
  BitModel corrector0_;
  std::vector<SymbolModel> corrector_;  // index k - 1 for k in [1, corrBits]
};

}  // namespace tg::io::laz
