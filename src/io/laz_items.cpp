// LASzip point-wise item decompressors, version 2, after the LASzip specification (M. Isenburg,
// "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013; LASzip/design/
// specification.rst): see laz_items.hpp. Written from the published description of the models
// and contexts, not from LASzip's code.
#include "io/laz_items.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <deque>
#include <initializer_list>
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

class Point10 {
 public:
  explicit Point10(ArithDecoder& d)
      : changed_(64), scanAngle_{SymbolModel(256), SymbolModel(256)}, intensity_(d, 16, 4),
        sourceId_(d, 16, 1), dx_(d, 32, 2), dy_(d, 32, 22), z_(d, 32, 20) {}

  void init(const unsigned char* item) {
    mx_.fill(Median5{});
    my_.fill(Median5{});
    lastIntensity_.fill(0);
    lastHeight_.fill(0);
    std::memcpy(last_, item, 20);
    last_[12] = last_[13] = 0;  // the intensity prediction starts at 0
  }

  TG_LAZ_INLINE void read(ArithDecoder& d, unsigned char* item) {
    const std::uint32_t changed = d.decodeTable(changed_);
    if (changed & 32) last_[14] = static_cast<std::uint8_t>(d.decodeTable(bitByte_.at(last_[14])));
    const std::uint32_t r = last_[14] & 7u, n = (last_[14] >> 3) & 7u;
    const std::uint32_t m = kReturnMap[n][r], l = kReturnLevel[n][r];
    if (changed != 0) {
      if (changed & 16) {
        lastIntensity_[m] = static_cast<std::uint16_t>(intensity_.decompress(d, lastIntensity_[m], m < 3 ? m : 3));
      }
      st<std::uint16_t>(last_ + 12, lastIntensity_[m]);
      if (changed & 8) last_[15] = static_cast<std::uint8_t>(d.decodeTable(classification_.at(last_[15])));
      if (changed & 4) {
        const std::uint32_t v = d.decodeTable(scanAngle_[(last_[14] >> 6) & 1u]);
        last_[16] = static_cast<std::uint8_t>(v + last_[16]);
      }
      if (changed & 2) last_[17] = static_cast<std::uint8_t>(d.decodeTable(userData_.at(last_[17])));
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
    std::memcpy(item, last_, 20);
  }

 private:
  SymbolModel changed_;
  std::array<SymbolModel, 2> scanAngle_;  // by scan direction flag
  LazyModels<256> bitByte_{256}, classification_{256}, userData_{256};
  IntegerDecompressor intensity_, sourceId_, dx_, dy_, z_;
  std::array<Median5, 16> mx_, my_;
  std::array<std::uint16_t, 16> lastIntensity_{};
  std::array<std::int32_t, 8> lastHeight_{};
  unsigned char last_[20] = {};
};

class GpsTime11 {
 public:
  explicit GpsTime11(ArithDecoder& d) : gps_(d, false) {}
  void init(const unsigned char* item) { gps_.init(ld<std::uint64_t>(item)); }
  TG_LAZ_INLINE void read(ArithDecoder& d, unsigned char* item) { st<std::uint64_t>(item, gps_.read(d)); }

 private:
  GpsTimeDecoder gps_;
};

class Rgb12 {
 public:
  explicit Rgb12(ArithDecoder& d) : rgb_(d) {}
  void init(const unsigned char* item) { std::memcpy(last_.data(), item, 6); }
  TG_LAZ_INLINE void read(ArithDecoder& d, unsigned char* item) {
    rgb_.read(d, last_.data(), last_.data());
    std::memcpy(item, last_.data(), 6);
  }

 private:
  RgbDecoder rgb_;
  std::array<std::uint16_t, 3> last_{};
};

class Bytes {
 public:
  explicit Bytes(std::size_t n) : models_(n, SymbolModel(256)), last_(n, 0) {}
  void init(const unsigned char* item) { std::memcpy(last_.data(), item, last_.size()); }
  TG_LAZ_INLINE void read(ArithDecoder& d, unsigned char* item) {
    for (std::size_t i = 0; i < last_.size(); ++i) last_[i] = static_cast<unsigned char>(last_[i] + d.decodeTable(models_[i]));
    std::memcpy(item, last_.data(), last_.size());
  }

 private:
  std::deque<SymbolModel> models_;  // no single allocation grows with the number of extra bytes
  std::vector<unsigned char> last_;
};

// Every item of a record, decoded with one copy of the decoder in registers for the whole
// record (no virtual call per item; through memory, every item would store and reload it).
class Record final : public PointDecoder {
 public:
  Record(ArithDecoder& dec, const std::vector<ItemSpec>& items) : dec_(dec) {
    std::size_t offset = 0;
    for (const ItemSpec& it : items) {
      Step s{it.type == 6 ? Kind::Point : it.type == 7 ? Kind::Gps : it.type == 8 ? Kind::Rgb : Kind::Bytes, offset, nullptr};
      switch (s.kind) {
        case Kind::Point: s.item = points_.emplace_back(std::make_unique<Point10>(dec)).get(); break;
        case Kind::Gps: s.item = gps_.emplace_back(std::make_unique<GpsTime11>(dec)).get(); break;
        case Kind::Rgb: s.item = rgb_.emplace_back(std::make_unique<Rgb12>(dec)).get(); break;
        case Kind::Bytes: s.item = bytes_.emplace_back(std::make_unique<Bytes>(it.size)).get(); break;
      }
      steps_.push_back(s);
      offset += it.size;
    }
    // point formats 1 and 3 (the usual point-wise LAZ): their items in straight-line code
    const auto kinds = [&](std::initializer_list<Kind> k) {
      return steps_.size() == k.size() && std::equal(k.begin(), k.end(), steps_.begin(), [](Kind a, const Step& b) { return a == b.kind; });
    };
    if (kinds({Kind::Point, Kind::Gps, Kind::Rgb})) fixed_ = &Record::readFixed<Point10, GpsTime11, Rgb12>;
    else if (kinds({Kind::Point, Kind::Gps})) fixed_ = &Record::readFixed<Point10, GpsTime11>;
  }

  void init(const unsigned char* record) override {
    for (const Step& s : steps_) {
      switch (s.kind) {
        case Kind::Point: static_cast<Point10*>(s.item)->init(record + s.offset); break;
        case Kind::Gps: static_cast<GpsTime11*>(s.item)->init(record + s.offset); break;
        case Kind::Rgb: static_cast<Rgb12*>(s.item)->init(record + s.offset); break;
        case Kind::Bytes: static_cast<Bytes*>(s.item)->init(record + s.offset); break;
      }
    }
  }

  void read(unsigned char* record) override {
    if (fixed_ != nullptr) return (this->*fixed_)(record);
    ArithDecoder d = dec_;
    for (const Step& s : steps_) {
      switch (s.kind) {
        case Kind::Point: static_cast<Point10*>(s.item)->read(d, record + s.offset); break;
        case Kind::Gps: static_cast<GpsTime11*>(s.item)->read(d, record + s.offset); break;
        case Kind::Rgb: static_cast<Rgb12*>(s.item)->read(d, record + s.offset); break;
        case Kind::Bytes: static_cast<Bytes*>(s.item)->read(d, record + s.offset); break;
      }
    }
    dec_ = d;
  }

 private:
  enum class Kind : std::uint8_t { Point, Gps, Rgb, Bytes };
  struct Step {
    Kind kind;
    std::size_t offset;  // in the record
    void* item;          // the item's decoder, of the kind's class
  };
  // The steps known to be of the classes `I`, in this order: one function without the switch,
  // whose decoder copy the compiler keeps in registers across the items.
  template <typename... I>
  void readFixed(unsigned char* record) {
    ArithDecoder d = dec_;
    std::size_t k = 0;
    ((static_cast<I*>(steps_[k].item)->read(d, record + steps_[k].offset), ++k), ...);
    dec_ = d;
  }
  void (Record::*fixed_)(unsigned char*) = nullptr;
  ArithDecoder& dec_;
  std::vector<Step> steps_;
  std::vector<std::unique_ptr<Point10>> points_;
  std::vector<std::unique_ptr<GpsTime11>> gps_;
  std::vector<std::unique_ptr<Rgb12>> rgb_;
  std::vector<std::unique_ptr<Bytes>> bytes_;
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

std::unique_ptr<PointDecoder> makePointDecoder(ArithDecoder& dec, const std::vector<ItemSpec>& items) {
  for (const ItemSpec& it : items)
    if (!itemKnown(it.type, it.size)) return nullptr;
  return std::make_unique<Record>(dec, items);
}

}  // namespace tg::io::laz
