// LASzip point-wise item decompressors, version 2, after the LASzip specification (M. Isenburg,
// "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013; LASzip/design/
// specification.rst): see laz_items.hpp. Written from the published description of the models
// and contexts, not from LASzip's code.
#include "io/laz_items.hpp"

#include <array>
#include <cstring>
#include <vector>

namespace tg::io::laz {

namespace {

template <typename T>
T ld(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <typename T>
void st(unsigned char* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

// Running median of the last 5 values (LASzip's "StreamingMedian5"): values kept sorted, the
// insertion side alternating so that the window stays centred.
class Median5 {
 public:
  void reset() {
    v_.fill(0);
    high_ = true;
  }
  [[nodiscard]] std::int32_t get() const { return v_[2]; }
  void add(std::int32_t x) {
    auto& v = v_;
    if (high_) {
      if (x < v[2]) {
        v[4] = v[3];
        v[3] = v[2];
        if (x < v[0]) {
          v[2] = v[1];
          v[1] = v[0];
          v[0] = x;
        } else if (x < v[1]) {
          v[2] = v[1];
          v[1] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (x < v[3]) {
          v[4] = v[3];
          v[3] = x;
        } else {
          v[4] = x;
        }
        high_ = false;
      }
    } else {
      if (v[2] < x) {
        v[0] = v[1];
        v[1] = v[2];
        if (v[4] < x) {
          v[2] = v[3];
          v[3] = v[4];
          v[4] = x;
        } else if (v[3] < x) {
          v[2] = v[3];
          v[3] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (v[1] < x) {
          v[0] = v[1];
          v[1] = x;
        } else {
          v[0] = x;
        }
        high_ = true;
      }
    }
  }

 private:
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// Context of a (number of returns n, return number r) pair: 16 classes for intensity and x/y,
// and the level |n - r| (8) for z, per the specification's tables.
constexpr std::uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8}, {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},   {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
constexpr std::uint8_t kReturnLevel[8][8] = {
    {0, 1, 2, 3, 4, 5, 6, 7}, {1, 0, 1, 2, 3, 4, 5, 6}, {2, 1, 0, 1, 2, 3, 4, 5}, {3, 2, 1, 0, 1, 2, 3, 4},
    {4, 3, 2, 1, 0, 1, 2, 3}, {5, 4, 3, 2, 1, 0, 1, 2}, {6, 5, 4, 3, 2, 1, 0, 1}, {7, 6, 5, 4, 3, 2, 1, 0}};

std::uint32_t evenFloor(std::uint32_t k, std::uint32_t cap) { return k < cap ? (k & ~1u) : cap; }

// A model per previous byte value, created on first use.
class LazyModels {
 public:
  SymbolModel& at(std::uint8_t prev) {
    auto& m = models_[prev];
    if (!m) m = std::make_unique<SymbolModel>(256);
    return *m;
  }

 private:
  std::array<std::unique_ptr<SymbolModel>, 256> models_;
};

class Point10 final : public ItemDecoder {
 public:
  explicit Point10(ArithDecoder& d)
      : d_(d), changed_(64), scanAngle_{SymbolModel(256), SymbolModel(256)}, intensity_(d, 16, 4),
        sourceId_(d, 16, 1), dx_(d, 32, 2), dy_(d, 32, 22), z_(d, 32, 20) {}

  void init(const unsigned char* item) override {
    for (auto& m : mx_) m.reset();
    for (auto& m : my_) m.reset();
    lastIntensity_.fill(0);
    lastHeight_.fill(0);
    std::memcpy(last_, item, 20);
    last_[12] = last_[13] = 0;  // the intensity prediction starts at 0
  }

  void read(unsigned char* item) override {
    const std::uint32_t changed = d_.decodeSymbol(changed_);
    if (changed & 32) last_[14] = static_cast<std::uint8_t>(d_.decodeSymbol(bitByte_.at(last_[14])));
    const std::uint32_t r = last_[14] & 7u, n = (last_[14] >> 3) & 7u;
    const std::uint32_t m = kReturnMap[n][r], l = kReturnLevel[n][r];
    if (changed != 0) {
      if (changed & 16) {
        lastIntensity_[m] = static_cast<std::uint16_t>(intensity_.decompress(lastIntensity_[m], m < 3 ? m : 3));
      }
      st<std::uint16_t>(last_ + 12, lastIntensity_[m]);
      if (changed & 8) last_[15] = static_cast<std::uint8_t>(d_.decodeSymbol(classification_.at(last_[15])));
      if (changed & 4) {
        const std::uint32_t v = d_.decodeSymbol(scanAngle_[(last_[14] >> 6) & 1u]);
        last_[16] = static_cast<std::uint8_t>(v + last_[16]);
      }
      if (changed & 2) last_[17] = static_cast<std::uint8_t>(d_.decodeSymbol(userData_.at(last_[17])));
      if (changed & 1)
        st<std::uint16_t>(last_ + 18, static_cast<std::uint16_t>(sourceId_.decompress(ld<std::uint16_t>(last_ + 18))));
    }
    const std::int32_t ddx = dx_.decompress(mx_[m].get(), n == 1 ? 1 : 0);
    st<std::uint32_t>(last_, ld<std::uint32_t>(last_) + static_cast<std::uint32_t>(ddx));
    mx_[m].add(ddx);
    const std::int32_t ddy = dy_.decompress(my_[m].get(), (n == 1 ? 1 : 0) + evenFloor(dx_.k(), 20));
    st<std::uint32_t>(last_ + 4, ld<std::uint32_t>(last_ + 4) + static_cast<std::uint32_t>(ddy));
    my_[m].add(ddy);
    const std::uint32_t kz = (dx_.k() + dy_.k()) / 2;
    lastHeight_[l] = z_.decompress(lastHeight_[l], (n == 1 ? 1 : 0) + evenFloor(kz, 18));
    st<std::int32_t>(last_ + 8, lastHeight_[l]);
    std::memcpy(item, last_, 20);
  }

 private:
  ArithDecoder& d_;
  SymbolModel changed_;
  std::array<SymbolModel, 2> scanAngle_;  // by scan direction flag
  LazyModels bitByte_, classification_, userData_;
  IntegerDecompressor intensity_, sourceId_, dx_, dy_, z_;
  std::array<Median5, 16> mx_, my_;
  std::array<std::uint16_t, 16> lastIntensity_{};
  std::array<std::int32_t, 8> lastHeight_{};
  unsigned char last_[20] = {};
};

class GpsTime11 final : public ItemDecoder {
 public:
  explicit GpsTime11(ArithDecoder& d) : d_(d), multi_(kTotal), zeroDiff_(6), ic_(d, 32, 9) {}

  void init(const unsigned char* item) override {
    last_ = next_ = 0;
    diff_.fill(0);
    extreme_.fill(0);
    time_.fill(0);
    time_[0] = ld<std::uint64_t>(item);
  }

  void read(unsigned char* item) override {
    // A sequence switch decodes another symbol; valid streams switch once per point at most,
    // so a run of switches is a damaged stream: stop after a few.
    for (int guard = 0; guard < 8; ++guard) {
      if (step()) {
        st<std::uint64_t>(item, time_[last_]);
        return;
      }
    }
    st<std::uint64_t>(item, time_[last_]);
  }

 private:
  static constexpr std::uint32_t kMulti = 500, kUnchanged = 511, kCodeFull = 512, kTotal = 516;
  static constexpr std::int32_t kMinus = -10;

  static std::int32_t mul(std::int32_t a, std::int32_t b) {  // wrapping, as the encoder's 32-bit product
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b));
  }
  void add(std::int32_t diff) { time_[last_] += static_cast<std::uint64_t>(static_cast<std::int64_t>(diff)); }
  void full() {  // a new sequence: the upper 32 bits predicted from the current one, the lower raw
    next_ = (next_ + 1) & 3u;
    const auto hi = static_cast<std::uint32_t>(ic_.decompress(static_cast<std::int32_t>(time_[last_] >> 32), 8));
    time_[next_] = (static_cast<std::uint64_t>(hi) << 32) | d_.readInt();
    last_ = next_;
    diff_[last_] = 0;
    extreme_[last_] = 0;
  }
  void extreme(std::int32_t diff) {
    if (++extreme_[last_] > 3) {
      diff_[last_] = diff;
      extreme_[last_] = 0;
    }
  }
  // One symbol; false when it switched to another sequence (the caller decodes again).
  bool step() {
    if (diff_[last_] == 0) {
      const std::uint32_t multi = d_.decodeSymbol(zeroDiff_);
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
    const std::uint32_t multi = d_.decodeSymbol(multi_);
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

  ArithDecoder& d_;
  SymbolModel multi_, zeroDiff_;
  IntegerDecompressor ic_;
  std::uint32_t last_ = 0, next_ = 0;
  std::array<std::uint64_t, 4> time_{};
  std::array<std::int32_t, 4> diff_{}, extreme_{};
};

class Rgb12 final : public ItemDecoder {
 public:
  explicit Rgb12(ArithDecoder& d) : d_(d), used_(128) {
    for (int i = 0; i < 6; ++i) diff_.emplace_back(256);
  }
  void init(const unsigned char* item) override {
    for (int c = 0; c < 3; ++c) last_[c] = ld<std::uint16_t>(item + 2 * c);
  }
  void read(unsigned char* item) override {
    const std::uint32_t sym = d_.decodeSymbol(used_);
    std::array<std::uint32_t, 3> v{};
    const auto lo = [](std::uint32_t x) { return static_cast<std::int32_t>(x & 0xffu); };
    const auto hi = [](std::uint32_t x) { return static_cast<std::int32_t>(x >> 8); };
    const auto clamp = [](std::int32_t x) { return x <= 0 ? 0 : (x >= 255 ? 255 : x); };
    const auto corr = [&](int model, std::int32_t pred) {
      return static_cast<std::uint32_t>(static_cast<std::int32_t>(d_.decodeSymbol(diff_[static_cast<std::size_t>(model)])) + pred) & 0xffu;
    };
    v[0] = (sym & 1) ? corr(0, lo(last_[0])) : (last_[0] & 0xffu);
    v[0] |= ((sym & 2) ? corr(1, hi(last_[0])) : static_cast<std::uint32_t>(hi(last_[0]))) << 8;
    if (sym & 64) {
      std::int32_t diff = lo(v[0]) - lo(last_[0]);
      v[1] = (sym & 4) ? corr(2, clamp(diff + lo(last_[1]))) : (last_[1] & 0xffu);
      if (sym & 16) {
        const std::int32_t d2 = (diff + (lo(v[1]) - lo(last_[1]))) / 2;
        v[2] = corr(4, clamp(d2 + lo(last_[2])));
      } else {
        v[2] = last_[2] & 0xffu;
      }
      diff = hi(v[0]) - hi(last_[0]);
      v[1] |= ((sym & 8) ? corr(3, clamp(diff + hi(last_[1]))) : static_cast<std::uint32_t>(hi(last_[1]))) << 8;
      if (sym & 32) {
        const std::int32_t d2 = (diff + (hi(v[1]) - hi(last_[1]))) / 2;
        v[2] |= corr(5, clamp(d2 + hi(last_[2]))) << 8;
      } else {
        v[2] |= last_[2] & 0xff00u;
      }
    } else {
      v[1] = v[2] = v[0];
    }
    for (int c = 0; c < 3; ++c) {
      last_[c] = static_cast<std::uint16_t>(v[static_cast<std::size_t>(c)]);
      st<std::uint16_t>(item + 2 * c, last_[c]);
    }
  }

 private:
  ArithDecoder& d_;
  SymbolModel used_;
  std::vector<SymbolModel> diff_;
  std::array<std::uint16_t, 3> last_{};
};

class Bytes final : public ItemDecoder {
 public:
  Bytes(ArithDecoder& d, std::size_t n) : d_(d), models_(n, SymbolModel(256)), last_(n, 0) {}
  void init(const unsigned char* item) override { std::memcpy(last_.data(), item, last_.size()); }
  void read(unsigned char* item) override {
    for (std::size_t i = 0; i < last_.size(); ++i)
      last_[i] = static_cast<unsigned char>(last_[i] + d_.decodeSymbol(models_[i]));
    std::memcpy(item, last_.data(), last_.size());
  }

 private:
  ArithDecoder& d_;
  std::vector<SymbolModel> models_;
  std::vector<unsigned char> last_;
};

}  // namespace

std::unique_ptr<ItemDecoder> makeItemDecoder(ArithDecoder& dec, std::uint16_t type, std::uint16_t size) {
  switch (type) {
    case 0: return size > 0 ? std::make_unique<Bytes>(dec, size) : nullptr;
    case 6: return size == 20 ? std::make_unique<Point10>(dec) : nullptr;
    case 7: return size == 8 ? std::make_unique<GpsTime11>(dec) : nullptr;
    case 8: return size == 6 ? std::make_unique<Rgb12>(dec) : nullptr;
    default: return nullptr;
  }
}

}  // namespace tg::io::laz
