// LASzip point-wise item decompressors, version 2, after the LASzip specification (M. Isenburg,
// "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013; LASzip/design/
// specification.rst): see laz_items.hpp. Written from the published description of the models
// and contexts, not from LASzip's code.
#include "io/laz_items.hpp"

#include <array>
#include <cstring>
#include <deque>
#include <vector>

#include "io/laz_common.hpp"
#include "io/laz_fields.hpp"

namespace tg::io::laz {

namespace {

// Context of a (number of returns n, return number r) pair: 16 classes for intensity and x/y,
// and the level |n - r| (8) for z, per the specification's tables.
constexpr std::uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8}, {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},   {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
constexpr std::uint8_t kReturnLevel[8][8] = {
    {0, 1, 2, 3, 4, 5, 6, 7}, {1, 0, 1, 2, 3, 4, 5, 6}, {2, 1, 0, 1, 2, 3, 4, 5}, {3, 2, 1, 0, 1, 2, 3, 4},
    {4, 3, 2, 1, 0, 1, 2, 3}, {5, 4, 3, 2, 1, 0, 1, 2}, {6, 5, 4, 3, 2, 1, 0, 1}, {7, 6, 5, 4, 3, 2, 1, 0}};

class Point10 final : public ItemDecoder {
 public:
  explicit Point10(ArithDecoder& d)
      : d_(d), changed_(64), scanAngle_{SymbolModel(256), SymbolModel(256)}, intensity_(d, 16, 4),
        sourceId_(d, 16, 1), dx_(d, 32, 2), dy_(d, 32, 22), z_(d, 32, 20) {}

  void init(const unsigned char* item) override {
    mx_.fill(Median5{});
    my_.fill(Median5{});
    lastIntensity_.fill(0);
    lastHeight_.fill(0);
    std::memcpy(last_, item, 20);
    last_[12] = last_[13] = 0;  // the intensity prediction starts at 0
  }

  void read(unsigned char* item) override {
    ArithDecoder d = d_;  // in registers for the point (see IntegerDecompressor::decompress)
    const std::uint32_t changed = d.decodeSymbol(changed_);
    if (changed & 32) last_[14] = static_cast<std::uint8_t>(d.decodeSymbol(bitByte_.at(last_[14])));
    const std::uint32_t r = last_[14] & 7u, n = (last_[14] >> 3) & 7u;
    const std::uint32_t m = kReturnMap[n][r], l = kReturnLevel[n][r];
    if (changed != 0) {
      if (changed & 16) {
        lastIntensity_[m] = static_cast<std::uint16_t>(intensity_.decompress(d, lastIntensity_[m], m < 3 ? m : 3));
      }
      st<std::uint16_t>(last_ + 12, lastIntensity_[m]);
      if (changed & 8) last_[15] = static_cast<std::uint8_t>(d.decodeSymbol(classification_.at(last_[15])));
      if (changed & 4) {
        const std::uint32_t v = d.decodeSymbol(scanAngle_[(last_[14] >> 6) & 1u]);
        last_[16] = static_cast<std::uint8_t>(v + last_[16]);
      }
      if (changed & 2) last_[17] = static_cast<std::uint8_t>(d.decodeSymbol(userData_.at(last_[17])));
      if (changed & 1)
        st<std::uint16_t>(last_ + 18, static_cast<std::uint16_t>(sourceId_.decompress(d, ld<std::uint16_t>(last_ + 18))));
    }
    const std::int32_t ddx = dx_.decompress(d, mx_[m].get(), n == 1 ? 1 : 0);
    st<std::uint32_t>(last_, ld<std::uint32_t>(last_) + static_cast<std::uint32_t>(ddx));
    mx_[m].add(ddx);
    const std::int32_t ddy = dy_.decompress(d, my_[m].get(), (n == 1 ? 1 : 0) + evenFloor(dx_.k(), 20));
    st<std::uint32_t>(last_ + 4, ld<std::uint32_t>(last_ + 4) + static_cast<std::uint32_t>(ddy));
    my_[m].add(ddy);
    const std::uint32_t kz = (dx_.k() + dy_.k()) / 2;
    lastHeight_[l] = z_.decompress(d, lastHeight_[l], (n == 1 ? 1 : 0) + evenFloor(kz, 18));
    st<std::int32_t>(last_ + 8, lastHeight_[l]);
    d_ = d;
    std::memcpy(item, last_, 20);
  }

 private:
  ArithDecoder& d_;
  SymbolModel changed_;
  std::array<SymbolModel, 2> scanAngle_;  // by scan direction flag
  LazyModels<256> bitByte_{256}, classification_{256}, userData_{256};
  IntegerDecompressor intensity_, sourceId_, dx_, dy_, z_;
  std::array<Median5, 16> mx_, my_;
  std::array<std::uint16_t, 16> lastIntensity_{};
  std::array<std::int32_t, 8> lastHeight_{};
  unsigned char last_[20] = {};
};

class GpsTime11 final : public ItemDecoder {
 public:
  explicit GpsTime11(ArithDecoder& d) : gps_(d, false) {}
  void init(const unsigned char* item) override { gps_.init(ld<std::uint64_t>(item)); }
  void read(unsigned char* item) override { st<std::uint64_t>(item, gps_.read()); }

 private:
  GpsTimeDecoder gps_;
};

class Rgb12 final : public ItemDecoder {
 public:
  explicit Rgb12(ArithDecoder& d) : rgb_(d) {}
  void init(const unsigned char* item) override { std::memcpy(last_.data(), item, 6); }
  void read(unsigned char* item) override {
    rgb_.read(last_.data(), last_.data());
    std::memcpy(item, last_.data(), 6);
  }

 private:
  RgbDecoder rgb_;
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
  std::deque<SymbolModel> models_;  // no single allocation grows with the number of extra bytes
  std::vector<unsigned char> last_;
};

}  // namespace

bool itemKnown(std::uint16_t type, std::uint16_t size) {
  switch (type) {
    case 0: return size > 0;
    case 6: return size == 20;
    case 7: return size == 8;
    case 8: return size == 6;
    default: return false;
  }
}

std::unique_ptr<ItemDecoder> makeItemDecoder(ArithDecoder& dec, std::uint16_t type, std::uint16_t size) {
  if (!itemKnown(type, size)) return nullptr;
  switch (type) {
    case 0: return std::make_unique<Bytes>(dec, size);
    case 6: return std::make_unique<Point10>(dec);
    case 7: return std::make_unique<GpsTime11>(dec);
    default: return std::make_unique<Rgb12>(dec);
  }
}

}  // namespace tg::io::laz
