// LASzip point-wise item decompressors of version 1 and WAVEPACKET13, after the LASzip
// specification (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013;
// LASzip/design/specification.rst): see laz_items_v1.hpp. Not a hot path (LASzip 1.x files are
// rare): one virtual call per item, the decoder through its pointer.
#include "io/laz_items_v1.hpp"

#include <algorithm>
#include <array>
#include <cstring>

#include "io/laz_common.hpp"
#include "io/laz_fields.hpp"

namespace tg::io::laz {

namespace {

std::int32_t median3(const std::array<std::int32_t, 3>& v) {
  return std::max(std::min(v[0], v[1]), std::min(std::max(v[0], v[1]), v[2]));
}

class Point10V1 final : public PointDecoder {
 public:
  explicit Point10V1(ArithDecoder& d)
      : d_(d), dx_(d, 32, 1), dy_(d, 32, 20), z_(d, 32, 20), intensity_(d, 16, 1), scanAngle_(d, 8, 2), sourceId_(d, 16, 1),
        changed_(64) {}

  void init(const unsigned char* item) override {
    dx_.reset();
    dy_.reset();
    z_.reset();
    intensity_.reset();
    scanAngle_.reset();
    sourceId_.reset();
    changed_.reset();
    bitByte_ = LazyModels<256>(256);
    classification_ = LazyModels<256>(256);
    userData_ = LazyModels<256>(256);
    lastX_.fill(0);
    lastY_.fill(0);
    next_ = 0;
    std::memcpy(last_, item, 20);
  }

  void read(unsigned char* item) override {
    const std::int32_t dx = dx_.decompress(median3(lastX_), 0);
    st<std::uint32_t>(last_, ld<std::uint32_t>(last_) + static_cast<std::uint32_t>(dx));
    std::uint32_t k = dx_.k();
    const std::int32_t dy = dy_.decompress(median3(lastY_), std::min<std::uint32_t>(k, 19));
    st<std::uint32_t>(last_ + 4, ld<std::uint32_t>(last_ + 4) + static_cast<std::uint32_t>(dy));
    k = (k + dy_.k()) / 2;
    st<std::int32_t>(last_ + 8, z_.decompress(ld<std::int32_t>(last_ + 8), std::min<std::uint32_t>(k, 19)));
    const std::uint32_t changed = d_.decodeSymbol(changed_);
    if (changed & 32) st<std::uint16_t>(last_ + 12, static_cast<std::uint16_t>(intensity_.decompress(ld<std::uint16_t>(last_ + 12))));
    if (changed & 16) last_[14] = static_cast<std::uint8_t>(d_.decodeSymbol(bitByte_.at(last_[14])));
    if (changed & 8) last_[15] = static_cast<std::uint8_t>(d_.decodeSymbol(classification_.at(last_[15])));
    if (changed & 4) last_[16] = static_cast<std::uint8_t>(scanAngle_.decompress(last_[16], k < 3 ? 1 : 0));
    if (changed & 2) last_[17] = static_cast<std::uint8_t>(d_.decodeSymbol(userData_.at(last_[17])));
    if (changed & 1) st<std::uint16_t>(last_ + 18, static_cast<std::uint16_t>(sourceId_.decompress(ld<std::uint16_t>(last_ + 18))));
    lastX_[next_] = dx;
    lastY_[next_] = dy;
    next_ = next_ == 2 ? 0 : next_ + 1;
    std::memcpy(item, last_, 20);
  }

 private:
  ArithDecoder& d_;
  IntegerDecompressor dx_, dy_, z_, intensity_, scanAngle_, sourceId_;
  SymbolModel changed_;
  LazyModels<256> bitByte_{256}, classification_{256}, userData_{256};
  std::array<std::int32_t, 3> lastX_{}, lastY_{};  // the last 3 differences, a ring
  std::size_t next_ = 0;
  unsigned char last_[20] = {};
};

class GpsTime11V1 final : public PointDecoder {
 public:
  // Codes of the multiplier model: 0-509 multiples (509 the largest), then these two.
  static constexpr std::uint32_t kExtreme = 509, kFull = 510, kSymbols = 512;
  explicit GpsTime11V1(ArithDecoder& d) : d_(d), multi_(kSymbols), zeroDiff_(3), ic_(d, 32, 6) {}

  void init(const unsigned char* item) override {
    multi_.reset();
    zeroDiff_.reset();
    ic_.reset();
    lastDiff_ = 0;
    extreme_ = 0;
    time_ = ld<std::uint64_t>(item);
  }

  void read(unsigned char* item) override {
    if (lastDiff_ == 0) {
      const std::uint32_t s = d_.decodeSymbol(zeroDiff_);
      if (s == 1) {
        lastDiff_ = ic_.decompress(0, 0);
        add(lastDiff_);
      } else if (s == 2) {
        time_ = readInt64();
      }
    } else {
      const std::uint32_t multi = d_.decodeSymbol(multi_);
      if (multi < kFull) {
        std::int32_t diff = 0;
        if (multi == 1) {
          diff = ic_.decompress(lastDiff_, 1);
          lastDiff_ = diff;
          extreme_ = 0;
        } else if (multi == 0) {
          diff = ic_.decompress(lastDiff_ / 4, 2);
          countExtreme(diff);
        } else {
          const std::int32_t pred = gps::mul(static_cast<std::int32_t>(multi), lastDiff_);
          diff = ic_.decompress(pred, multi < 10 ? 3 : multi < 50 ? 4 : 5);
          if (multi == kExtreme) countExtreme(diff);
        }
        add(diff);
      } else if (multi == kFull) {
        time_ = readInt64();
      }
    }
    st<std::uint64_t>(item, time_);
  }

 private:
  void add(std::int32_t diff) { time_ += static_cast<std::uint64_t>(static_cast<std::int64_t>(diff)); }
  void countExtreme(std::int32_t diff) {
    if (++extreme_ > 3) {
      lastDiff_ = diff;
      extreme_ = 0;
    }
  }
  std::uint64_t readInt64() {
    const std::uint64_t lo = d_.readInt();
    return (std::uint64_t{d_.readInt()} << 32) | lo;
  }
  ArithDecoder& d_;
  SymbolModel multi_, zeroDiff_;
  IntegerDecompressor ic_;
  std::int32_t lastDiff_ = 0;
  int extreme_ = 0;
  std::uint64_t time_ = 0;
};

class Rgb12V1 final : public PointDecoder {
 public:
  explicit Rgb12V1(ArithDecoder& d) : d_(d), used_(64), ic_(d, 8, 6) {}
  void init(const unsigned char* item) override {
    used_.reset();
    ic_.reset();
    std::memcpy(last_, item, 6);
  }
  void read(unsigned char* item) override {
    const std::uint32_t sym = d_.decodeSymbol(used_);
    for (std::uint32_t b = 0; b < 6; ++b)  // little-endian: byte b is channel b / 2's low (even b) or high byte
      if (sym & (1u << b)) last_[b] = static_cast<unsigned char>(ic_.decompress(last_[b], b));
    std::memcpy(item, last_, 6);
  }

 private:
  ArithDecoder& d_;
  SymbolModel used_;
  IntegerDecompressor ic_;
  unsigned char last_[6] = {};
};

class BytesV1 final : public PointDecoder {
 public:
  BytesV1(ArithDecoder& d, std::size_t n) : ic_(d, 8, static_cast<std::uint32_t>(n)), last_(n, 0) {}
  void init(const unsigned char* item) override {
    ic_.reset();
    std::memcpy(last_.data(), item, last_.size());
  }
  void read(unsigned char* item) override {
    for (std::size_t i = 0; i < last_.size(); ++i)
      last_[i] = static_cast<unsigned char>(ic_.decompress(last_[i], static_cast<std::uint32_t>(i)));
    std::memcpy(item, last_.data(), last_.size());
  }

 private:
  IntegerDecompressor ic_;  // a context per byte
  std::vector<unsigned char> last_;
};

// The wave packet (29 bytes): descriptor index (1), byte offset (8), packet size (4), return
// point location (4), dx, dy, dz (4 each; floats, coded as their 32-bit integer images).
class Wave13V1 final : public PointDecoder {
 public:
  explicit Wave13V1(ArithDecoder& d)
      : d_(d), index_(256), offsetKind_{SymbolModel(4), SymbolModel(4), SymbolModel(4), SymbolModel(4)}, offsetDiff_(d, 32, 1),
        size_(d, 32, 1), returnPoint_(d, 32, 1), xyz_(d, 32, 3) {}

  void init(const unsigned char* item) override {
    index_.reset();
    for (auto& m : offsetKind_) m.reset();
    offsetDiff_.reset();
    size_.reset();
    returnPoint_.reset();
    xyz_.reset();
    lastDiff_ = 0;
    lastKind_ = 0;
    std::memcpy(last_, item, 29);
  }

  void read(unsigned char* item) override {
    last_[0] = static_cast<unsigned char>(d_.decodeSymbol(index_));
    lastKind_ = d_.decodeSymbol(offsetKind_[lastKind_]);
    std::uint64_t offset = ld<std::uint64_t>(last_ + 1);
    if (lastKind_ == 1) {
      offset += ld<std::uint32_t>(last_ + 9);  // right after the last packet
    } else if (lastKind_ == 2) {
      lastDiff_ = offsetDiff_.decompress(lastDiff_);
      offset += static_cast<std::uint64_t>(static_cast<std::int64_t>(lastDiff_));
    } else if (lastKind_ == 3) {
      const std::uint64_t lo = d_.readInt();
      offset = (std::uint64_t{d_.readInt()} << 32) | lo;
    }
    st<std::uint64_t>(last_ + 1, offset);
    st<std::int32_t>(last_ + 9, size_.decompress(ld<std::int32_t>(last_ + 9)));
    st<std::int32_t>(last_ + 13, returnPoint_.decompress(ld<std::int32_t>(last_ + 13)));
    for (std::uint32_t c = 0; c < 3; ++c)
      st<std::int32_t>(last_ + 17 + 4 * c, xyz_.decompress(ld<std::int32_t>(last_ + 17 + 4 * c), c));
    std::memcpy(item, last_, 29);
  }

 private:
  ArithDecoder& d_;
  SymbolModel index_;
  std::array<SymbolModel, 4> offsetKind_;  // by the last offset's kind: same, after the last packet, difference, raw
  IntegerDecompressor offsetDiff_, size_, returnPoint_, xyz_;
  std::int32_t lastDiff_ = 0;
  std::uint32_t lastKind_ = 0;
  unsigned char last_[29] = {};
};

// Each part's decoder on its bytes of the record, in record (and stream) order.
class Parts final : public PointDecoder {
 public:
  void add(std::size_t offset, std::unique_ptr<PointDecoder> d) { parts_.push_back({offset, std::move(d)}); }
  void init(const unsigned char* record) override {
    for (const Part& p : parts_) p.dec->init(record + p.offset);
  }
  void read(unsigned char* record) override {
    for (const Part& p : parts_) p.dec->read(record + p.offset);
  }

 private:
  struct Part {
    std::size_t offset;
    std::unique_ptr<PointDecoder> dec;
  };
  std::vector<Part> parts_;
};

std::unique_ptr<PointDecoder> makeV1(ArithDecoder& dec, const PointwiseItem& it) {
  switch (it.type) {
    case 0: return std::make_unique<BytesV1>(dec, it.size);
    case 6: return std::make_unique<Point10V1>(dec);
    case 7: return std::make_unique<GpsTime11V1>(dec);
    case 8: return std::make_unique<Rgb12V1>(dec);
    case 9: return std::make_unique<Wave13V1>(dec);
    default: return nullptr;
  }
}

}  // namespace

bool pointwiseItemKnown(std::uint16_t type, std::uint16_t size, std::uint16_t version) {
  if (type == 9) return size == 29 && (version == 1 || version == 2);  // 2: laz-rs's label for the same coding
  if (version == 2) return itemKnown(type, size);
  return version == 1 && itemKnown(type, size);
}

std::unique_ptr<PointDecoder> makePointwiseDecoder(ArithDecoder& dec, const std::vector<PointwiseItem>& items) {
  for (const PointwiseItem& it : items)
    if (!pointwiseItemKnown(it.type, it.size, it.version)) return nullptr;
  std::vector<ItemSpec> run;  // consecutive version-2 items
  const auto v2 = [](const PointwiseItem& it) { return it.version == 2 && it.type != 9; };  // WAVEPACKET13: its one coding
  if (std::all_of(items.begin(), items.end(), v2)) {
    for (const PointwiseItem& it : items) run.push_back({it.type, it.size});
    return makePointDecoder(dec, run);
  }
  auto parts = std::make_unique<Parts>();
  std::size_t offset = 0, runAt = 0;
  const auto flush = [&] {
    if (!run.empty()) parts->add(runAt, makePointDecoder(dec, run));
    run.clear();
  };
  for (const PointwiseItem& it : items) {
    if (v2(it)) {
      if (run.empty()) runAt = offset;
      run.push_back({it.type, it.size});
    } else {
      flush();
      parts->add(offset, makeV1(dec, it));
    }
    offset += it.size;
  }
  flush();
  return parts;
}

}  // namespace tg::io::laz
