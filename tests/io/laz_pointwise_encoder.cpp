// LASzip's point-wise item encoders (versions 1 and 2, WAVEPACKET13 version 1) and LAZ writer for
// the tests, after the LASzip specification (Isenburg 2013; LASzip/design/specification.rst):
// see laz_pointwise_encoder.hpp. Each mirrors the decoder of io/laz_items.cpp or
// io/laz_items_v1.cpp on the same models.
#include "laz_pointwise_encoder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "io/laz_common.hpp"
#include "laz_item_coders.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {

using io::laz::ArithEncoder;
using io::laz::IntegerCompressor;
using io::laz::ld;
using io::laz::SymbolModel;

class PointwiseEncoder::Item {
 public:
  virtual ~Item() = default;
  virtual void init(const unsigned char* item) = 0;
  virtual void write(const unsigned char* item) = 0;
};

namespace {

using Item = PointwiseEncoder::Item;

// Context of a (number of returns n, return number r) pair, as the decoder's (laz_items.cpp).
constexpr std::uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8}, {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},   {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};

// Lazily created 256-symbol models by context.
class Models256 {
 public:
  SymbolModel& at(std::size_t c) {
    if (!m_[c]) m_[c] = std::make_unique<SymbolModel>(256);
    return *m_[c];
  }

 private:
  std::array<std::unique_ptr<SymbolModel>, 256> m_;
};

std::int32_t i32(std::uint32_t v) { return static_cast<std::int32_t>(v); }

class Point10V2 final : public Item {
 public:
  explicit Point10V2(ArithEncoder& e)
      : e_(e), changed_(64), scanAngle_{SymbolModel(256), SymbolModel(256)}, intensity_(e, 16, 4), sourceId_(e, 16, 1),
        dx_(e, 32, 2), dy_(e, 32, 22), z_(e, 32, 20) {}
  void init(const unsigned char* item) override { std::memcpy(last_, item, 20); }
  void write(const unsigned char* it) override {
    const std::uint32_t r = it[14] & 7u, n = (it[14] >> 3) & 7u, m = kReturnMap[n][r], l = n > r ? n - r : r - n;
    const auto intensity = ld<std::uint16_t>(it + 12);
    const std::uint32_t changed = (last_[14] != it[14]) << 5 | (lastIntensity_[m] != intensity) << 4 |
                                  (last_[15] != it[15]) << 3 | (last_[16] != it[16]) << 2 | (last_[17] != it[17]) << 1 |
                                  (ld<std::uint16_t>(last_ + 18) != ld<std::uint16_t>(it + 18) ? 1u : 0u);
    e_.encodeSymbol(changed_, changed);
    if (changed & 32) e_.encodeSymbol(bitByte_.at(last_[14]), it[14]);
    if (changed & 16) {
      intensity_.compress(lastIntensity_[m], intensity, std::min<std::uint32_t>(m, 3));
      lastIntensity_[m] = intensity;
    }
    if (changed & 8) e_.encodeSymbol(classification_.at(last_[15]), it[15]);
    if (changed & 4) e_.encodeSymbol(scanAngle_[(it[14] >> 6) & 1u], static_cast<std::uint8_t>(it[16] - last_[16]));
    if (changed & 2) e_.encodeSymbol(userData_.at(last_[17]), it[17]);
    if (changed & 1) sourceId_.compress(ld<std::uint16_t>(last_ + 18), ld<std::uint16_t>(it + 18));
    const std::uint32_t one = n == 1 ? 1 : 0;
    const std::int32_t dx = i32(ld<std::uint32_t>(it) - ld<std::uint32_t>(last_));
    dx_.compress(mx_[m].get(), dx, one);
    mx_[m].add(dx);
    const std::int32_t dy = i32(ld<std::uint32_t>(it + 4) - ld<std::uint32_t>(last_ + 4));
    dy_.compress(my_[m].get(), dy, one + io::laz::evenFloor(dx_.k(), 20));
    my_[m].add(dy);
    const std::uint32_t kz = (dx_.k() + dy_.k()) / 2;
    z_.compress(lastHeight_[l], ld<std::int32_t>(it + 8), one + io::laz::evenFloor(kz, 18));
    lastHeight_[l] = ld<std::int32_t>(it + 8);
    std::memcpy(last_, it, 20);
  }

 private:
  ArithEncoder& e_;
  SymbolModel changed_;
  std::array<SymbolModel, 2> scanAngle_;
  Models256 bitByte_, classification_, userData_;
  IntegerCompressor intensity_, sourceId_, dx_, dy_, z_;
  std::array<io::laz::Median5, 16> mx_, my_;
  std::array<std::uint16_t, 16> lastIntensity_{};
  std::array<std::int32_t, 8> lastHeight_{};
  unsigned char last_[20] = {};
};

std::int32_t mul(std::int32_t a, std::int32_t b) { return i32(static_cast<std::uint32_t>(a) * static_cast<std::uint32_t>(b)); }
bool fits32(std::int64_t v) { return v == static_cast<std::int32_t>(v); }

class GpsTime11V2 final : public Item {
 public:
  explicit GpsTime11V2(ArithEncoder& e) : gps_(e, false) {}
  void init(const unsigned char* item) override { gps_.init(ld<std::int64_t>(item)); }
  void write(const unsigned char* item) override { gps_.write(ld<std::int64_t>(item)); }

 private:
  GpsTimeEncoder gps_;
};

class Rgb12V2 final : public Item {
 public:
  explicit Rgb12V2(ArithEncoder& e) : e_(e), used_(128), diff_(6, SymbolModel(256)) {}
  void init(const unsigned char* item) override { std::memcpy(last_, item, 6); }
  void write(const unsigned char* it) override {
    encodeRgb(e_, used_, diff_, last_, it);
    std::memcpy(last_, it, 6);
  }

 private:
  ArithEncoder& e_;
  SymbolModel used_;
  std::vector<SymbolModel> diff_;
  unsigned char last_[6] = {};
};

class BytesV2 final : public Item {
 public:
  BytesV2(ArithEncoder& e, std::size_t n) : e_(e), models_(n, SymbolModel(256)), last_(n) {}
  void init(const unsigned char* item) override { std::memcpy(last_.data(), item, last_.size()); }
  void write(const unsigned char* it) override {
    for (std::size_t i = 0; i < last_.size(); ++i) e_.encodeSymbol(models_[i], static_cast<std::uint8_t>(it[i] - last_[i]));
    std::memcpy(last_.data(), it, last_.size());
  }

 private:
  ArithEncoder& e_;
  std::vector<SymbolModel> models_;
  std::vector<unsigned char> last_;
};

std::int32_t median3(const std::array<std::int32_t, 3>& v) {
  return std::max(std::min(v[0], v[1]), std::min(std::max(v[0], v[1]), v[2]));
}

class Point10V1 final : public Item {
 public:
  explicit Point10V1(ArithEncoder& e)
      : e_(e), dx_(e, 32, 1), dy_(e, 32, 20), z_(e, 32, 20), intensity_(e, 16, 1), scanAngle_(e, 8, 2), sourceId_(e, 16, 1),
        changed_(64) {}
  void init(const unsigned char* item) override { std::memcpy(last_, item, 20); }
  void write(const unsigned char* it) override {
    const std::int32_t dx = i32(ld<std::uint32_t>(it) - ld<std::uint32_t>(last_));
    const std::int32_t dy = i32(ld<std::uint32_t>(it + 4) - ld<std::uint32_t>(last_ + 4));
    dx_.compress(median3(lastX_), dx, 0);
    std::uint32_t k = dx_.k();
    dy_.compress(median3(lastY_), dy, std::min<std::uint32_t>(k, 19));
    k = (k + dy_.k()) / 2;
    z_.compress(ld<std::int32_t>(last_ + 8), ld<std::int32_t>(it + 8), std::min<std::uint32_t>(k, 19));
    const std::uint32_t changed = (ld<std::uint16_t>(last_ + 12) != ld<std::uint16_t>(it + 12)) << 5 |
                                  (last_[14] != it[14]) << 4 | (last_[15] != it[15]) << 3 | (last_[16] != it[16]) << 2 |
                                  (last_[17] != it[17]) << 1 | (ld<std::uint16_t>(last_ + 18) != ld<std::uint16_t>(it + 18) ? 1u : 0u);
    e_.encodeSymbol(changed_, changed);
    if (changed & 32) intensity_.compress(ld<std::uint16_t>(last_ + 12), ld<std::uint16_t>(it + 12));
    if (changed & 16) e_.encodeSymbol(bitByte_.at(last_[14]), it[14]);
    if (changed & 8) e_.encodeSymbol(classification_.at(last_[15]), it[15]);
    if (changed & 4) scanAngle_.compress(last_[16], it[16], k < 3 ? 1 : 0);
    if (changed & 2) e_.encodeSymbol(userData_.at(last_[17]), it[17]);
    if (changed & 1) sourceId_.compress(ld<std::uint16_t>(last_ + 18), ld<std::uint16_t>(it + 18));
    lastX_[next_] = dx;
    lastY_[next_] = dy;
    next_ = next_ == 2 ? 0 : next_ + 1;
    std::memcpy(last_, it, 20);
  }

 private:
  ArithEncoder& e_;
  IntegerCompressor dx_, dy_, z_, intensity_, scanAngle_, sourceId_;
  SymbolModel changed_;
  Models256 bitByte_, classification_, userData_;
  std::array<std::int32_t, 3> lastX_{}, lastY_{};
  std::size_t next_ = 0;
  unsigned char last_[20] = {};
};

class GpsTime11V1 final : public Item {
 public:
  explicit GpsTime11V1(ArithEncoder& e) : e_(e), multi_(512), zeroDiff_(3), ic_(e, 32, 6) {}
  void init(const unsigned char* item) override { time_ = ld<std::int64_t>(item); }
  void write(const unsigned char* item) override {
    const auto t = ld<std::int64_t>(item);
    const std::int64_t d64 = t - time_;
    if (lastDiff_ == 0) {
      if (t == time_) return e_.encodeSymbol(zeroDiff_, 0);
      if (fits32(d64)) {
        e_.encodeSymbol(zeroDiff_, 1);
        ic_.compress(0, static_cast<std::int32_t>(d64), 0);
        lastDiff_ = static_cast<std::int32_t>(d64);
      } else {
        e_.encodeSymbol(zeroDiff_, 2);
        e_.writeInt64(static_cast<std::uint64_t>(t));
      }
    } else if (t == time_) {
      return e_.encodeSymbol(multi_, 511);
    } else if (!fits32(d64)) {
      e_.encodeSymbol(multi_, 510);
      e_.writeInt64(static_cast<std::uint64_t>(t));
    } else {
      const auto d = static_cast<std::int32_t>(d64);
      const float f = std::clamp(static_cast<float>(d) / static_cast<float>(lastDiff_) + 0.5f, -1e6f, 1e6f);
      const std::int32_t multi = std::clamp(static_cast<std::int32_t>(f), 0, 509);
      e_.encodeSymbol(multi_, static_cast<std::uint32_t>(multi));
      if (multi == 1) {
        ic_.compress(lastDiff_, d, 1);
        lastDiff_ = d;
        extreme_ = 0;
      } else if (multi == 0) {
        ic_.compress(lastDiff_ / 4, d, 2);
        extreme(d);
      } else {
        ic_.compress(mul(multi, lastDiff_), d, multi < 10 ? 3 : multi < 50 ? 4 : 5);
        if (multi == 509) extreme(d);
      }
    }
    time_ = t;
  }

 private:
  void extreme(std::int32_t d) {
    if (++extreme_ > 3) {
      lastDiff_ = d;
      extreme_ = 0;
    }
  }
  ArithEncoder& e_;
  SymbolModel multi_, zeroDiff_;
  IntegerCompressor ic_;
  std::int32_t lastDiff_ = 0;
  int extreme_ = 0;
  std::int64_t time_ = 0;
};

class Rgb12V1 final : public Item {
 public:
  explicit Rgb12V1(ArithEncoder& e) : e_(e), used_(64), ic_(e, 8, 6) {}
  void init(const unsigned char* item) override { std::memcpy(last_, item, 6); }
  void write(const unsigned char* it) override {
    std::uint32_t sym = 0;
    for (int b = 0; b < 6; ++b) sym |= (last_[b] != it[b] ? 1u : 0u) << b;
    e_.encodeSymbol(used_, sym);
    for (std::uint32_t b = 0; b < 6; ++b)
      if (sym & (1u << b)) ic_.compress(last_[b], it[b], b);
    std::memcpy(last_, it, 6);
  }

 private:
  ArithEncoder& e_;
  SymbolModel used_;
  IntegerCompressor ic_;
  unsigned char last_[6] = {};
};

class BytesV1 final : public Item {
 public:
  BytesV1(ArithEncoder& e, std::size_t n) : ic_(e, 8, static_cast<std::uint32_t>(n)), last_(n) {}
  void init(const unsigned char* item) override { std::memcpy(last_.data(), item, last_.size()); }
  void write(const unsigned char* it) override {
    for (std::size_t i = 0; i < last_.size(); ++i) ic_.compress(last_[i], it[i], static_cast<std::uint32_t>(i));
    std::memcpy(last_.data(), it, last_.size());
  }

 private:
  IntegerCompressor ic_;
  std::vector<unsigned char> last_;
};

class Wave13V1 final : public Item {
 public:
  explicit Wave13V1(ArithEncoder& e)
      : e_(e), index_(256), kind_{SymbolModel(4), SymbolModel(4), SymbolModel(4), SymbolModel(4)}, offsetDiff_(e, 32, 1),
        size_(e, 32, 1), returnPoint_(e, 32, 1), xyz_(e, 32, 3) {}
  void init(const unsigned char* item) override { std::memcpy(last_, item, 29); }
  void write(const unsigned char* it) override {
    e_.encodeSymbol(index_, it[0]);
    const std::int64_t d64 = static_cast<std::int64_t>(ld<std::uint64_t>(it + 1) - ld<std::uint64_t>(last_ + 1));
    std::uint32_t kind = 3;
    if (fits32(d64)) kind = d64 == 0 ? 0 : static_cast<std::int32_t>(d64) == ld<std::int32_t>(last_ + 9) ? 1 : 2;
    e_.encodeSymbol(kind_[lastKind_], kind);
    lastKind_ = kind;
    if (kind == 2) {
      offsetDiff_.compress(lastDiff_, static_cast<std::int32_t>(d64));
      lastDiff_ = static_cast<std::int32_t>(d64);
    } else if (kind == 3) {
      e_.writeInt64(ld<std::uint64_t>(it + 1));
    }
    size_.compress(ld<std::int32_t>(last_ + 9), ld<std::int32_t>(it + 9));
    returnPoint_.compress(ld<std::int32_t>(last_ + 13), ld<std::int32_t>(it + 13));
    for (std::uint32_t c = 0; c < 3; ++c) xyz_.compress(ld<std::int32_t>(last_ + 17 + 4 * c), ld<std::int32_t>(it + 17 + 4 * c), c);
    std::memcpy(last_, it, 29);
  }

 private:
  ArithEncoder& e_;
  SymbolModel index_;
  std::array<SymbolModel, 4> kind_;
  IntegerCompressor offsetDiff_, size_, returnPoint_, xyz_;
  std::int32_t lastDiff_ = 0;
  std::uint32_t lastKind_ = 0;
  unsigned char last_[29] = {};
};

std::unique_ptr<Item> makeItem(ArithEncoder& e, const LazItemSpec& it) {
  const bool v1 = it.version == 1;
  switch (it.type) {
    case 0: return v1 ? std::unique_ptr<Item>(std::make_unique<BytesV1>(e, it.size)) : std::make_unique<BytesV2>(e, it.size);
    case 6: return v1 ? std::unique_ptr<Item>(std::make_unique<Point10V1>(e)) : std::make_unique<Point10V2>(e);
    case 7: return v1 ? std::unique_ptr<Item>(std::make_unique<GpsTime11V1>(e)) : std::make_unique<GpsTime11V2>(e);
    case 8: return v1 ? std::unique_ptr<Item>(std::make_unique<Rgb12V1>(e)) : std::make_unique<Rgb12V2>(e);
    case 9: return std::make_unique<Wave13V1>(e);
    default: throw std::logic_error("PointwiseEncoder: item type " + std::to_string(it.type));
  }
}

template <class T>
void put(std::string& s, std::size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof(T));
}
template <class T>
void append(std::string& s, T v) {
  s.append(sizeof(T), '\0');
  put(s, s.size() - sizeof(T), v);
}

}  // namespace

PointwiseEncoder::PointwiseEncoder(ArithEncoder& enc, const std::vector<LazItemSpec>& items) {
  std::size_t at = 0;
  for (const LazItemSpec& it : items) {
    items_.push_back(makeItem(enc, it));
    offsets_.push_back(at);
    at += it.size;
  }
}
PointwiseEncoder::~PointwiseEncoder() = default;

void PointwiseEncoder::init(const unsigned char* record) {
  for (std::size_t i = 0; i < items_.size(); ++i) items_[i]->init(record + offsets_[i]);
}
void PointwiseEncoder::write(const unsigned char* record) {
  for (std::size_t i = 0; i < items_.size(); ++i) items_[i]->write(record + offsets_[i]);
}

std::vector<LazItemSpec> pointwiseItems(int pointFormat, std::uint16_t extra, std::uint16_t version) {
  std::vector<LazItemSpec> v = {{6, 20, version}};
  if (pointFormat == 1 || pointFormat >= 3) v.push_back({7, 8, version});
  if (pointFormat == 2 || pointFormat == 3 || pointFormat == 5) v.push_back({8, 6, version});
  if (pointFormat >= 4) v.push_back({9, 29, 1});  // (its one coding: version 1, laz-rs says 2)
  if (extra > 0) v.push_back({0, extra, version});
  return v;
}

EncodedPoints encodePoints(const std::string& records, std::size_t rl, const LazLayout& layout, std::uint64_t dataStart) {
  EncodedPoints out;
  const std::size_t n = records.size() / rl;
  const bool chunked = layout.compressor == 2;
  const std::size_t per = chunked ? layout.chunkSize : std::max<std::size_t>(n, 1);
  for (std::size_t first = 0; first < n; first += per) {
    ArithEncoder enc;
    PointwiseEncoder pe(enc, layout.items);
    const auto* r = reinterpret_cast<const unsigned char*>(records.data()) + first * rl;
    pe.init(r);
    for (std::size_t i = 1; i < std::min(per, n - first); ++i) pe.write(r + i * rl);
    out.chunks.push_back(records.substr(first * rl, rl) + enc.done(layout.tail));
  }
  if (chunked) out.data.assign(8, '\0');
  std::vector<std::uint32_t> bytes;
  for (const std::string& c : out.chunks) {
    out.data += c;
    bytes.push_back(static_cast<std::uint32_t>(c.size()));
  }
  if (chunked) {
    put<std::int64_t>(out.data, 0, static_cast<std::int64_t>(dataStart + out.data.size()));
    out.data += chunkTable({}, bytes, layout.tail);
  }
  return out;
}

std::string laszipVlrBody(const LazLayout& layout) {
  std::string b;
  append<std::uint16_t>(b, layout.compressor);
  append<std::uint16_t>(b, 0);  // arithmetic coder
  b.push_back(static_cast<char>(layout.versionMajor));
  b.push_back(static_cast<char>(layout.versionMinor));
  append<std::uint16_t>(b, 0);  // revision
  append<std::uint32_t>(b, 0);  // options
  append<std::uint32_t>(b, layout.compressor == 2 ? layout.chunkSize : 0);
  append<std::int64_t>(b, -1);  // special EVLRs: none
  append<std::int64_t>(b, -1);
  append<std::uint16_t>(b, static_cast<std::uint16_t>(layout.items.size()));
  for (const LazItemSpec& it : layout.items) {
    append<std::uint16_t>(b, it.type);
    append<std::uint16_t>(b, it.size);
    append<std::uint16_t>(b, it.version);
  }
  return b;
}

std::string lasPointRecords(const std::string& las) {
  const auto pointOffset = getAt<std::uint32_t>(las, 96);
  const auto rl = getAt<std::uint16_t>(las, 105);
  const auto n = getAt<std::uint32_t>(las, 107);
  return las.substr(pointOffset, static_cast<std::size_t>(n) * rl);
}

std::string lazFromLas(const std::string& las, const LazLayout& layout, const std::string& records, int format,
                       std::uint16_t rl) {
  if (las[25] >= 4) throw std::logic_error("lazFromLas: LAS 1.4 is not written");
  const auto headerSize = getAt<std::uint16_t>(las, 94);
  const auto vlrs = getAt<std::uint32_t>(las, 100);
  std::size_t end = headerSize;  // the end of the VLRs (padding after them is dropped)
  for (std::uint32_t v = 0; v < vlrs; ++v) end += 54 + getAt<std::uint16_t>(las, end + 20);
  const std::string body = laszipVlrBody(layout);
  std::string vlr(54, '\0');
  std::memcpy(vlr.data() + 2, "laszip encoded", 14);
  put<std::uint16_t>(vlr, 18, 22204);
  put<std::uint16_t>(vlr, 20, static_cast<std::uint16_t>(body.size()));
  std::string head = las.substr(0, end) + vlr + body;
  const std::string& recs = records.empty() ? lasPointRecords(las) : records;
  if (format < 0) format = static_cast<unsigned char>(las[104]);
  if (rl == 0) rl = getAt<std::uint16_t>(las, 105);
  put<std::uint32_t>(head, 96, static_cast<std::uint32_t>(head.size()));
  put<std::uint32_t>(head, 100, vlrs + 1);
  head[104] = static_cast<char>(format | 0x80);
  put<std::uint16_t>(head, 105, rl);
  put<std::uint32_t>(head, 107, static_cast<std::uint32_t>(recs.size() / rl));
  return head + encodePoints(recs, rl, layout, head.size()).data;
}

std::string withWavePackets(const std::string& f3, int format, std::uint16_t extra) {
  const std::size_t n = f3.size() / 34, rl = (format == 4 ? 57 : 63) + extra;
  std::string out(n * rl, '\0');
  std::uint64_t offset = 60;  // after the waveform data EVLR's header
  std::uint32_t lastSize = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const char* p = f3.data() + 34 * i;
    char* o = out.data() + rl * i;
    std::memcpy(o, p, 28);  // format 1: POINT10 and GPS time
    std::size_t at = 28;
    if (format == 5) {
      std::memcpy(o + 28, p + 28, 6);  // RGB
      at = 34;
    }
    const auto ret = static_cast<unsigned>(p[14] & 7), scan = static_cast<unsigned>(static_cast<unsigned char>(p[16]));
    const auto z = getAt<std::int32_t>(f3, 34 * i + 8);
    o[at] = static_cast<char>(ret > 1 ? 2 : 1);  // descriptor by return
    // a later return shares its pulse's waveform; a gap every 997 points; a 64-bit jump once
    if (i > 0 && ret <= 1) offset += lastSize;
    if (i % 997 == 500) offset += 1000 + i % 13;
    if (i == n / 2) offset += std::uint64_t{1} << 33;
    const auto size = static_cast<std::uint32_t>(2 * (60 + (scan * 7 + i % 5) % 140));
    if (ret <= 1) lastSize = size;
    const float angle = static_cast<float>(static_cast<std::int8_t>(p[16])) * 3.14159265f / 180.0f;
    const float rp = 1000.0f + 10.0f * static_cast<float>(ret) + static_cast<float>(std::abs(z) % 100) / 8.0f;
    const float dx = std::sin(angle) * 1.5e-4f, dy = 2e-6f * static_cast<float>(i % 7), dz = -std::cos(angle) * 1.5e-4f;
    std::memcpy(o + at + 1, &offset, 8);
    std::memcpy(o + at + 9, ret <= 1 ? &size : &lastSize, 4);
    std::memcpy(o + at + 13, &rp, 4);
    std::memcpy(o + at + 17, &dx, 4);
    std::memcpy(o + at + 21, &dy, 4);
    std::memcpy(o + at + 25, &dz, 4);
    for (std::uint16_t e = 0; e < extra; ++e) o[at + 29 + e] = static_cast<char>(e == 0 ? p[12] : p[15] + (i % 3 == 0 ? 1 : 0));
  }
  return out;
}

std::vector<std::string> pointwiseSeeds() {
  const auto p10 = sharedData("laz_samples/point10.las"), extra = sharedData("laz_samples/extrabytes.las"),
             autzen = sharedData("laz_samples/autzen_trim.las");
  if (!p10 || !extra || !autzen) return {};
  std::vector<std::string> seeds;
  LazLayout one{1, 0, pointwiseItems(0, 0, 1)};
  one.versionMajor = 1;
  one.versionMinor = 0;
  seeds.push_back(lazFromLas(readFile(*p10), one));
  const std::string e = readFile(*extra);
  LazLayout chunks{2, 300, pointwiseItems(3, static_cast<std::uint16_t>(getAt<std::uint16_t>(e, 105) - 34), 1)};
  seeds.push_back(lazFromLas(e, chunks));
  const std::string a = readFile(*autzen);
  LazLayout wave{2, 700, pointwiseItems(5, 2, 2)};
  seeds.push_back(lazFromLas(a, wave, withWavePackets(lasPointRecords(a).substr(0, 1500 * 34), 5, 2), 5, 65));
  return seeds;
}

}  // namespace tg::test
