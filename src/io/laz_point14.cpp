// LASzip POINT14 item decompressor, versions 3 and 4 (layered, LAS 1.4 point formats 6-10), after
// the LASzip specification (M. Isenburg, "LASzip: lossless compression of LiDAR data", PE&RS
// 79(2), 2013; LASzip/design/specification.rst; LASzip 3's "native LAS 1.4 extension"): see
// laz_layered.hpp. Written from the published description of the layers, models and contexts,
// not from LASzip's code. Per point, in layer 0 a 7-bit mask of what changed, coded in the
// context of the last point's return (single/first/last/intermediate) and whether its GPS time
// changed: bits 0-1 the return number (same, +1, -1, coded), 2 the number of returns, 3 the
// scan angle, 4 the GPS time, 5 the point source, 6 the scanner channel; then x and y as
// corrections to the median of the last 5 differences per return context; the other fields in
// their own layers, each predicted from the same channel's last point. The two versions decode
// POINT14 alike; they differ in the channel handed on to the items after it (laz_layered.hpp).
#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "io/laz_common.hpp"
#include "io/laz_fields.hpp"
#include "io/laz_layered.hpp"

namespace tg::io::laz {

namespace {

enum LayerId : std::size_t { kXY, kZ, kClass, kFlags, kIntensity, kAngle, kUser, kSource, kGps, kLayers };

// The fields of a LAS 1.4 point record (formats 6-10, bytes 0-29).
struct P14 {
  std::int32_t x = 0, y = 0, z = 0;
  std::uint16_t intensity = 0;
  std::uint32_t ret = 0, num = 0;  // return number, number of returns (0-15)
  std::uint32_t flags = 0;         // LASzip's flag symbol: edge << 5 | scan direction << 4 | classification flags
  std::uint32_t channel = 0;       // scanner channel (0-3)
  std::uint8_t cls = 0, user = 0;
  std::int16_t angle = 0;
  std::uint16_t source = 0;
  std::uint64_t gps = 0;
  bool gpsChange = false;          // the point's GPS time differed from its predecessor's

  static P14 unpack(const unsigned char* r) {
    P14 p;
    p.x = ld<std::int32_t>(r);
    p.y = ld<std::int32_t>(r + 4);
    p.z = ld<std::int32_t>(r + 8);
    p.intensity = ld<std::uint16_t>(r + 12);
    p.ret = r[14] & 15u;
    p.num = r[14] >> 4;
    p.flags = (r[15] & 15u) | ((r[15] >> 2) & 0x30u);
    p.channel = (r[15] >> 4) & 3u;
    p.cls = r[16];
    p.user = r[17];
    p.angle = ld<std::int16_t>(r + 18);
    p.source = ld<std::uint16_t>(r + 20);
    p.gps = ld<std::uint64_t>(r + 22);
    return p;
  }
  void pack(unsigned char* r) const {
    st(r, x);
    st(r + 4, y);
    st(r + 8, z);
    st(r + 12, intensity);
    r[14] = static_cast<unsigned char>(ret | (num << 4));
    r[15] = static_cast<unsigned char>((flags & 15u) | (channel << 4) | ((flags & 0x30u) << 2));
    r[16] = cls;
    r[17] = user;
    st(r + 18, angle);
    st(r + 20, source);
    st(r + 22, gps);
  }
};

// Every model and prediction of one scanner channel.
struct Channel {
  explicit Channel(std::array<ArithDecoder, kLayers>& d)
      : changed(8, SymbolModel(128)), channel(3), returnsGpsSame(13), dx(d[kXY], 32, 2), dy(d[kXY], 32, 22),
        z(d[kZ], 32, 20), intensity(d[kIntensity], 16, 4), angle(d[kAngle], 16, 2), source(d[kSource], 16, 1),
        gps(d[kGps], true) {}
  void start(const P14& from) {
    last = from;
    last.gpsChange = false;
    lastZ.fill(from.z);
    lastIntensity.fill(from.intensity);
    gps.init(from.gps);
  }

  P14 last;
  std::vector<SymbolModel> changed;  // by the last point's return context (8)
  SymbolModel channel, returnsGpsSame;
  LazyModels<16> numberOfReturns{16}, returnNumber{16};  // by the last value
  IntegerDecompressor dx, dy, z, intensity, angle, source;
  std::array<Median5, 12> mx{}, my{};  // by m << 1 | GPS time changed
  std::array<std::int32_t, 8> lastZ{};
  std::array<std::uint16_t, 8> lastIntensity{};  // by return context << 1 | GPS time changed
  LazyModels<64> classification{256}, flagModels{64}, userData{256};
  GpsTimeDecoder gps;
};

class Point14 final : public LayeredItemDecoder {
 public:
  Point14(bool v4, const LazFields& f)
      : keep_(v4 ? 3u : 0u), wants_{{true, f.z, f.classification, f.flags, f.intensity, f.scanAngle, f.userData, f.pointSourceId, f.gpsTime}} {}

  [[nodiscard]] std::size_t layers() const override { return kLayers; }
  [[nodiscard]] bool wants(std::size_t layer) const override { return layer < kLayers && wants_[layer]; }
  [[nodiscard]] std::uint64_t overrun() const override {
    std::uint64_t n = 0;
    for (const auto& d : dec_) n += d.overrun();
    return n;
  }
  void init(unsigned char* item, const Layer* layer, std::uint32_t& context) override;
  void read(unsigned char* item, std::uint32_t& context) override;

 private:
  Channel& open(std::uint32_t ch, const P14& from) {
    if (!ch_[ch]) {
      ch_[ch] = std::make_unique<Channel>(dec_);
      ch_[ch]->start(from);
    }
    return *ch_[ch];
  }
  // The first layer's decoder is `d`, a local copy during a point (see IntegerDecompressor::decompress).
  Channel& switchChannel(ArithDecoder& d, Channel& c);
  void readReturns(ArithDecoder& d, Channel& c, std::uint32_t changed, bool gpsChange);
  void readXYZ(ArithDecoder& d, Channel& c, bool gpsChange);
  void readLayers(Channel& c, std::uint32_t changed, bool gpsChange);

  std::uint32_t keep_;  // the channel handed on when it did not change: version 4 the channel, 3 none (0)
  std::array<bool, kLayers> wants_;
  std::array<bool, kLayers> active_{};  // wanted and not empty in this chunk
  std::array<ArithDecoder, kLayers> dec_;
  std::array<std::unique_ptr<Channel>, 4> ch_;
  std::uint32_t cur_ = 0;
};

void clearSkipped(unsigned char* r, const std::array<bool, kLayers>& wants) {
  const auto zero = [&](std::size_t at, std::size_t n) { std::memset(r + at, 0, n); };
  if (!wants[kZ]) zero(8, 4);
  if (!wants[kIntensity]) zero(12, 2);
  if (!wants[kFlags]) r[15] &= 0x30u;  // the scanner channel stays
  if (!wants[kClass]) zero(16, 1);
  if (!wants[kUser]) zero(17, 1);
  if (!wants[kAngle]) zero(18, 2);
  if (!wants[kSource]) zero(20, 2);
  if (!wants[kGps]) zero(22, 8);
}

void Point14::init(unsigned char* item, const Layer* layer, std::uint32_t& context) {
  clearSkipped(item, wants_);
  for (std::size_t i = 0; i < kLayers; ++i) {
    active_[i] = wants_[i] && layer[i].data != nullptr && layer[i].size > 0;
    dec_[i].setInput(layer[i].data, active_[i] ? layer[i].size : 0);
    if (active_[i]) dec_[i].init();
  }
  for (auto& c : ch_) c.reset();
  const P14 first = P14::unpack(item);
  cur_ = first.channel;
  context = cur_;
  open(cur_, first);
}

Channel& Point14::switchChannel(ArithDecoder& d, Channel& c) {
  const std::uint32_t diff = d.decodeSymbol(c.channel);  // the new channel is the last + diff + 1 (mod 4)
  const std::uint32_t ch = (cur_ + diff + 1) & 3u;
  Channel& next = open(ch, c.last);
  cur_ = ch;
  next.last.channel = ch;
  return next;
}

TG_LAZ_INLINE void Point14::readReturns(ArithDecoder& d, Channel& c, std::uint32_t changed, bool gpsChange) {
  P14& p = c.last;
  if (changed & 4) p.num = d.decodeSymbol(c.numberOfReturns.at(p.num));
  switch (changed & 3) {
    case 0: break;
    case 1: p.ret = (p.ret + 1) & 15u; break;
    case 2: p.ret = (p.ret + 15) & 15u; break;
    default:
      if (gpsChange) p.ret = d.decodeSymbol(c.returnNumber.at(p.ret));
      else p.ret = (p.ret + d.decodeSymbol(c.returnsGpsSame) + 2) & 15u;
  }
}

TG_LAZ_INLINE void Point14::readXYZ(ArithDecoder& d, Channel& c, bool gpsChange) {
  P14& p = c.last;
  const std::uint32_t n = p.num, r = p.ret, single = n == 1 ? 1 : 0;
  const std::size_t m = static_cast<std::size_t>(kReturnMap6[n][r] << 1) | (gpsChange ? 1u : 0u);
  const std::int32_t ddx = c.dx.decompress(d, c.mx[m].get(), single);
  p.x = static_cast<std::int32_t>(static_cast<std::uint32_t>(p.x) + static_cast<std::uint32_t>(ddx));
  c.mx[m].add(ddx);
  const std::int32_t ddy = c.dy.decompress(d, c.my[m].get(), single + evenFloor(c.dx.k(), 20));
  p.y = static_cast<std::int32_t>(static_cast<std::uint32_t>(p.y) + static_cast<std::uint32_t>(ddy));
  c.my[m].add(ddy);
  if (active_[kZ]) {
    const std::uint32_t l = returnLevel(n, r), kz = (c.dx.k() + c.dy.k()) / 2;
    ArithDecoder dz = dec_[kZ];
    p.z = c.lastZ[l] = c.z.decompress(dz, c.lastZ[l], single + evenFloor(kz, 18));
    dec_[kZ] = dz;
  }
}

void Point14::readLayers(Channel& c, std::uint32_t changed, bool gpsChange) {
  P14& p = c.last;
  const std::uint32_t cpr = (p.ret == 1 ? 1u : 0u) + (p.ret >= p.num ? 2u : 0u);  // single 3, first 1, last 2, else 0
  if (active_[kClass]) {
    const std::size_t ctx = ((p.cls & 0x1fu) << 1) + (cpr == 3 ? 1u : 0u);
    p.cls = static_cast<std::uint8_t>(dec_[kClass].decodeTable(c.classification.at(ctx)));
  }
  if (active_[kFlags]) p.flags = dec_[kFlags].decodeTable(c.flagModels.at(p.flags));
  if (active_[kIntensity]) {
    auto& last = c.lastIntensity[(cpr << 1) | (gpsChange ? 1u : 0u)];
    ArithDecoder di = dec_[kIntensity];
    last = static_cast<std::uint16_t>(c.intensity.decompress(di, last, cpr));
    dec_[kIntensity] = di;
    p.intensity = last;
  }
  if (active_[kAngle] && (changed & 8)) p.angle = static_cast<std::int16_t>(c.angle.decompress(p.angle, gpsChange ? 1 : 0));
  if (active_[kUser]) p.user = static_cast<std::uint8_t>(dec_[kUser].decodeTable(c.userData.at(p.user / 4u)));
  if (active_[kSource] && (changed & 32)) p.source = static_cast<std::uint16_t>(c.source.decompress(p.source));
  if (active_[kGps] && gpsChange) p.gps = c.gps.read();
}

void Point14::read(unsigned char* item, std::uint32_t& context) {
  Channel* c = ch_[cur_].get();
  const P14& prev = c->last;
  const std::uint32_t lpr = (prev.ret == 1 ? 1u : 0u) + (prev.ret >= prev.num ? 2u : 0u) + (prev.gpsChange ? 4u : 0u);
  ArithDecoder d = dec_[kXY];
  const std::uint32_t changed = d.decodeTable(c->changed[lpr]);
  if (changed & 64) {
    c = &switchChannel(d, *c);
    context = cur_;
  } else {
    context = cur_ & keep_;  // LASzip's v3 reader hands on 0 (LASreadPoint::read), v4 the channel
  }
  const bool gpsChange = (changed & 16) != 0;
  readReturns(d, *c, changed, gpsChange);
  readXYZ(d, *c, gpsChange);
  dec_[kXY] = d;
  readLayers(*c, changed, gpsChange);
  c->last.pack(item);
  c->last.gpsChange = gpsChange;
}

}  // namespace

std::unique_ptr<LayeredItemDecoder> makePoint14Decoder(bool v4, const LazFields& fields) { return std::make_unique<Point14>(v4, fields); }

}  // namespace tg::io::laz
