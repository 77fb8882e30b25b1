// LASzip's layered item encoders (versions 3 and 4) and layered LAZ writer for the tests, after
// the LASzip specification (Isenburg 2013; LASzip/design/specification.rst) and LASzip's writers'
// decisions (laswriteitemcompressed_v3.cpp, _v4.cpp): see laz_layered_encoder.hpp. Each mirrors
// the decoder of io/laz_point14.cpp or io/laz_items14.cpp on the same models; the scanner
// channel contexts are written here on their own, after the writers, not shared with the reader.
#include "laz_layered_encoder.hpp"

#include <array>
#include <cstring>

#include "io/laz_common.hpp"
#include "laz_item_coders.hpp"

namespace tg::test {

using io::laz::ArithEncoder;
using io::laz::IntegerCompressor;
using io::laz::ld;
using io::laz::SymbolModel;

namespace {

std::int32_t i32(std::uint32_t v) { return static_cast<std::int32_t>(v); }

// The per-channel contexts of an item beside POINT14 (LASwriteItemCompressed_*_v3/_v4::write):
// `last` is what the point is predicted from and written into. A context first used in the chunk
// starts from the last item in use; switching to one already used keeps (version 3) the last
// item in use for that point, or (version 4) takes the context's own.
template <class Context>
class ChannelContexts {
 public:
  explicit ChannelContexts(bool v4) : v4_(v4) {}
  template <class Make>
  void init(std::uint32_t context, const unsigned char* item, Make&& make) {
    current_ = context;
    contexts_[current_] = make(item);
  }
  template <class Make>
  Context& at(std::uint32_t context, Make&& make, unsigned char*& last) {
    last = contexts_[current_]->last.data();
    if (current_ != context) {
      current_ = context;
      if (contexts_[current_] == nullptr) {
        contexts_[current_] = make(last);
        last = contexts_[current_]->last.data();
      } else if (v4_) {
        last = contexts_[current_]->last.data();
      }
    }
    return *contexts_[current_];
  }

 private:
  bool v4_;
  std::uint32_t current_ = 0;
  std::array<std::unique_ptr<Context>, 4> contexts_;
};

// Layers finished: each stream, or empty where its field never changed in the chunk.
std::vector<std::string> finish(std::vector<ArithEncoder>& enc, const std::vector<bool>& keep) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < enc.size(); ++i) {
    std::string s = enc[i].done();
    out.push_back(keep[i] ? std::move(s) : std::string());
  }
  return out;
}

enum Layer14 : std::size_t { kXY, kZ, kClass, kFlags, kIntensity, kAngle, kUser, kSource, kGps, kLayers14 };

// The fields of a LAS 1.4 point record (bytes 0-29) as POINT14 codes them.
struct Fields14 {
  std::int32_t x = 0, y = 0, z = 0;
  std::int32_t intensity = 0, angle = 0, source = 0;  // u16, i16, u16
  std::uint32_t ret = 0, num = 0, flags = 0, channel = 0, cls = 0, user = 0;
  std::uint64_t gps = 0;
  bool gpsChange = false;
  explicit Fields14(const unsigned char* r)
      : x(ld<std::int32_t>(r)), y(ld<std::int32_t>(r + 4)), z(ld<std::int32_t>(r + 8)), intensity(ld<std::uint16_t>(r + 12)),
        angle(ld<std::int16_t>(r + 18)), source(ld<std::uint16_t>(r + 20)), ret(r[14] & 15u), num(r[14] >> 4u),
        flags((r[15] & 15u) | ((r[15] >> 2u) & 0x30u)), channel((r[15] >> 4u) & 3u), cls(r[16]), user(r[17]),
        gps(ld<std::uint64_t>(r + 22)) {}
};

bool timesDiffer(std::uint64_t a, std::uint64_t b) {  // as doubles, as LASzip compares them
  double x = 0, y = 0;
  std::memcpy(&x, &a, 8);
  std::memcpy(&y, &b, 8);
  return x != y;
}

// Every model and prediction of one scanner channel (createAndInitModelsAndCompressors).
struct Point14Context {
  Point14Context(std::vector<ArithEncoder>& e, const Fields14& from)
      : last(from), changed(8, SymbolModel(128)), channel(3), returnsGpsSame(13), dx(e[kXY], 32, 2), dy(e[kXY], 32, 22),
        z(e[kZ], 32, 20), intensity(e[kIntensity], 16, 4), angle(e[kAngle], 16, 2), source(e[kSource], 16, 1),
        gps(e[kGps], true) {
    last.gpsChange = false;
    lastZ.fill(from.z);
    lastIntensity.fill(from.intensity);
    gps.init(static_cast<std::int64_t>(from.gps));
  }
  Fields14 last;
  std::vector<SymbolModel> changed;  // by the last point's return context
  SymbolModel channel, returnsGpsSame;
  io::laz::LazyModels<16> numberOfReturns{16}, returnNumber{16};
  IntegerCompressor dx, dy, z, intensity, angle, source;
  std::array<io::laz::Median5, 12> mx{}, my{};
  std::array<std::int32_t, 8> lastZ{};
  std::array<std::int32_t, 8> lastIntensity{};
  io::laz::LazyModels<64> classification{256}, flagModels{64}, userData{256};
  GpsTimeEncoder gps;
};

class Point14Encoder final : public LayeredItemEncoder {
 public:
  explicit Point14Encoder(bool v4) : v4_(v4), enc_(kLayers14), keep_(kLayers14, false) { keep_[kXY] = keep_[kZ] = true; }
  void init(const unsigned char* item, std::uint32_t& context) override {
    const Fields14 first(item);
    current_ = context = first.channel;
    contexts_[current_] = std::make_unique<Point14Context>(enc_, first);
  }
  void write(const unsigned char* item, std::uint32_t& context) override;
  std::vector<std::string> layers() override { return finish(enc_, keep_); }

 private:
  void writeLayers(Point14Context& c, const Fields14& last, const Fields14& p, std::uint32_t cpr, bool gpsChange);
  bool v4_;
  std::vector<ArithEncoder> enc_;
  std::vector<bool> keep_;
  std::uint32_t current_ = 0;
  std::array<std::unique_ptr<Point14Context>, 4> contexts_;
};

void Point14Encoder::write(const unsigned char* item, std::uint32_t& context) {
  const Fields14 p(item);
  Point14Context* c = contexts_[current_].get();
  const Fields14* last = &c->last;
  const std::uint32_t lpr = (last->ret == 1 ? 1u : 0u) + (last->ret >= last->num ? 2u : 0u) + (last->gpsChange ? 4u : 0u);
  if (p.channel != current_ && contexts_[p.channel]) last = &contexts_[p.channel]->last;
  const bool gpsChange = timesDiffer(p.gps, last->gps);
  std::uint32_t changed = (p.channel != current_ ? 64u : 0u) | (p.source != last->source ? 32u : 0u) | (gpsChange ? 16u : 0u) |
                          (p.angle != last->angle ? 8u : 0u) | (p.num != last->num ? 4u : 0u);
  if (p.ret != last->ret) changed |= p.ret == ((last->ret + 1) & 15u) ? 1u : p.ret == ((last->ret + 15) & 15u) ? 2u : 3u;
  ArithEncoder& e = enc_[kXY];
  e.encodeSymbol(c->changed[lpr], changed);
  if (changed & 64) {
    const int diff = static_cast<int>(p.channel) - static_cast<int>(current_);
    e.encodeSymbol(c->channel, static_cast<std::uint32_t>(diff > 0 ? diff - 1 : diff + 3));
    if (!contexts_[p.channel]) {
      contexts_[p.channel] = std::make_unique<Point14Context>(enc_, c->last);
      last = &contexts_[p.channel]->last;
    }
    current_ = p.channel;
    c = contexts_[current_].get();
    context = current_;
  } else if (v4_) {
    context = current_;  // version 3: the writer's context stays 0
  }
  if (changed & 4) e.encodeSymbol(c->numberOfReturns.at(last->num), p.num);
  if ((changed & 3) == 3) {
    const int diff = static_cast<int>(p.ret) - static_cast<int>(last->ret);
    if (gpsChange) e.encodeSymbol(c->returnNumber.at(last->ret), p.ret);
    else e.encodeSymbol(c->returnsGpsSame, static_cast<std::uint32_t>(diff > 1 ? diff - 2 : diff + 14));
  }
  const std::uint32_t n = p.num, r = p.ret, single = n == 1 ? 1 : 0;
  const std::size_t m = static_cast<std::size_t>(io::laz::kReturnMap6[n][r] << 1) | (gpsChange ? 1u : 0u);
  const std::int32_t dx = i32(static_cast<std::uint32_t>(p.x) - static_cast<std::uint32_t>(last->x));
  c->dx.compress(c->mx[m].get(), dx, single);
  c->mx[m].add(dx);
  const std::int32_t dy = i32(static_cast<std::uint32_t>(p.y) - static_cast<std::uint32_t>(last->y));
  c->dy.compress(c->my[m].get(), dy, single + io::laz::evenFloor(c->dx.k(), 20));
  c->my[m].add(dy);
  const std::uint32_t l = io::laz::returnLevel(n, r), kz = (c->dx.k() + c->dy.k()) / 2;
  c->z.compress(c->lastZ[l], p.z, single + io::laz::evenFloor(kz, 18));
  c->lastZ[l] = p.z;
  writeLayers(*c, *last, p, (r == 1 ? 1u : 0u) + (r >= n ? 2u : 0u), gpsChange);
  c->last = p;
  c->last.gpsChange = gpsChange;
}

// The fields of the other layers, each coded whether or not it changed; a layer is kept when its
// field changed on some point of the chunk (the scan angle, point source and GPS time are coded
// only when they change).
void Point14Encoder::writeLayers(Point14Context& c, const Fields14& last, const Fields14& p, std::uint32_t cpr, bool gpsChange) {
  keep_[kClass] = keep_[kClass] || p.cls != last.cls;
  enc_[kClass].encodeSymbol(c.classification.at(((last.cls & 0x1fu) << 1) + (cpr == 3 ? 1u : 0u)), p.cls);
  keep_[kFlags] = keep_[kFlags] || p.flags != last.flags;
  enc_[kFlags].encodeSymbol(c.flagModels.at(last.flags), p.flags);
  keep_[kIntensity] = keep_[kIntensity] || p.intensity != last.intensity;
  auto& li = c.lastIntensity[(cpr << 1) | (gpsChange ? 1u : 0u)];
  c.intensity.compress(li, p.intensity, cpr);
  li = p.intensity;
  if (p.angle != last.angle) {
    keep_[kAngle] = true;
    c.angle.compress(last.angle, p.angle, gpsChange ? 1 : 0);
  }
  keep_[kUser] = keep_[kUser] || p.user != last.user;
  enc_[kUser].encodeSymbol(c.userData.at(last.user / 4), p.user);
  if (p.source != last.source) {
    keep_[kSource] = true;
    c.source.compress(last.source, p.source);
  }
  if (gpsChange) {
    keep_[kGps] = true;
    c.gps.write(static_cast<std::int64_t>(p.gps));
  }
}

// RGB14 (6 bytes, 1 layer) and RGBNIR14 (8 bytes, 2 layers).
struct RgbContext {
  RgbContext(std::size_t size, const unsigned char* from) : used(128), diff(6, SymbolModel(256)), nirUsed(4), nir(2, SymbolModel(256)) {
    std::memcpy(last.data(), from, size);
  }
  SymbolModel used;
  std::vector<SymbolModel> diff;
  SymbolModel nirUsed;
  std::vector<SymbolModel> nir;
  std::array<unsigned char, 8> last{};
};

class RgbNir14Encoder final : public LayeredItemEncoder {
 public:
  RgbNir14Encoder(bool nir, bool v4) : size_(nir ? 8 : 6), enc_(nir ? 2 : 1), keep_(enc_.size(), false), ch_(v4) {}
  void init(const unsigned char* item, std::uint32_t& context) override { ch_.init(context, item, [this](const unsigned char* f) { return fresh(f); }); }
  void write(const unsigned char* item, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    RgbContext& c = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    if (encodeRgb(enc_[0], c.used, c.diff, last, item) != 0) keep_[0] = true;
    if (size_ == 8) {
      const std::uint32_t sym = (last[6] != item[6] ? 1u : 0u) | (last[7] != item[7] ? 2u : 0u);
      enc_[1].encodeSymbol(c.nirUsed, sym);
      for (std::size_t b = 0; b < 2; ++b)
        if (sym & (1u << b)) enc_[1].encodeSymbol(c.nir[b], static_cast<std::uint8_t>(item[6 + b] - last[6 + b]));
      if (sym != 0) keep_[1] = true;
    }
    std::memcpy(last, item, size_);
  }
  std::vector<std::string> layers() override { return finish(enc_, keep_); }

 private:
  std::unique_ptr<RgbContext> fresh(const unsigned char* from) { return std::make_unique<RgbContext>(size_, from); }
  std::size_t size_;
  std::vector<ArithEncoder> enc_;
  std::vector<bool> keep_;
  ChannelContexts<RgbContext> ch_;
};

// BYTE14: n extra bytes, each its own layer.
struct BytesContext {
  BytesContext(std::size_t n, const unsigned char* from) : models(n, SymbolModel(256)), last(from, from + n) {}
  std::vector<SymbolModel> models;
  std::vector<unsigned char> last;
};

class Bytes14Encoder final : public LayeredItemEncoder {
 public:
  Bytes14Encoder(std::size_t n, bool v4) : enc_(n), keep_(n, false), ch_(v4) {}
  void init(const unsigned char* item, std::uint32_t& context) override { ch_.init(context, item, [this](const unsigned char* f) { return fresh(f); }); }
  void write(const unsigned char* item, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    BytesContext& c = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    for (std::size_t i = 0; i < enc_.size(); ++i) {
      const auto diff = static_cast<std::uint8_t>(item[i] - last[i]);
      enc_[i].encodeSymbol(c.models[i], diff);
      if (diff != 0) keep_[i] = true;
      last[i] = item[i];
    }
  }
  std::vector<std::string> layers() override { return finish(enc_, keep_); }

 private:
  std::unique_ptr<BytesContext> fresh(const unsigned char* from) { return std::make_unique<BytesContext>(enc_.size(), from); }
  std::vector<ArithEncoder> enc_;
  std::vector<bool> keep_;
  ChannelContexts<BytesContext> ch_;
};

// WAVEPACKET14 (29 bytes: descriptor index, u64 offset, u32 size, f32 return point, x, y, z).
struct WaveContext {
  WaveContext(ArithEncoder& e, const unsigned char* from)
      : index(256), kind(4, SymbolModel(4)), offsetDiff(e, 32), size(e, 32), returnPoint(e, 32), xyz(e, 32, 3) {
    std::memcpy(last.data(), from, 29);
  }
  SymbolModel index;
  std::vector<SymbolModel> kind;  // by the last point's kind
  IntegerCompressor offsetDiff, size, returnPoint, xyz;
  std::int32_t lastDiff = 0;
  std::uint32_t lastKind = 0;
  std::array<unsigned char, 29> last{};
};

class Wave14Encoder final : public LayeredItemEncoder {
 public:
  explicit Wave14Encoder(bool v4) : enc_(1), keep_(1, false), ch_(v4) {}
  void init(const unsigned char* item, std::uint32_t& context) override { ch_.init(context, item, [this](const unsigned char* f) { return fresh(f); }); }
  void write(const unsigned char* w, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    WaveContext& c = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    ArithEncoder& e = enc_[0];
    if (std::memcmp(w, last, 29) != 0) keep_[0] = true;
    e.encodeSymbol(c.index, w[0]);
    const auto diff = static_cast<std::int64_t>(ld<std::uint64_t>(w + 1) - ld<std::uint64_t>(last + 1));
    const auto diff32 = static_cast<std::int32_t>(diff);
    // the offset: the same (0), the last's end (1), a 32-bit step (2) or raw 64 bits (3)
    const std::uint32_t k = diff != diff32 ? 3 : diff32 == 0 ? 0 : diff32 == ld<std::int32_t>(last + 9) ? 1 : 2;
    e.encodeSymbol(c.kind[c.lastKind], k);
    c.lastKind = k;
    if (k == 2) {
      c.offsetDiff.compress(c.lastDiff, diff32);
      c.lastDiff = diff32;
    } else if (k == 3) {
      e.writeInt64(ld<std::uint64_t>(w + 1));
    }
    c.size.compress(ld<std::int32_t>(last + 9), ld<std::int32_t>(w + 9));
    c.returnPoint.compress(ld<std::int32_t>(last + 13), ld<std::int32_t>(w + 13));
    for (std::uint32_t a = 0; a < 3; ++a) c.xyz.compress(ld<std::int32_t>(last + 17 + 4 * a), ld<std::int32_t>(w + 17 + 4 * a), a);
    std::memcpy(last, w, 29);
  }
  std::vector<std::string> layers() override { return finish(enc_, keep_); }

 private:
  std::unique_ptr<WaveContext> fresh(const unsigned char* from) { return std::make_unique<WaveContext>(enc_[0], from); }
  std::vector<ArithEncoder> enc_;
  std::vector<bool> keep_;
  ChannelContexts<WaveContext> ch_;
};

}  // namespace

std::unique_ptr<LayeredItemEncoder> makeLayeredItemEncoder(const io::LazItem& item) {
  const bool v4 = item.version == 4;
  switch (item.type) {
    case 10: return std::make_unique<Point14Encoder>(v4);
    case 11: return std::make_unique<RgbNir14Encoder>(false, v4);
    case 12: return std::make_unique<RgbNir14Encoder>(true, v4);
    case 13: return std::make_unique<Wave14Encoder>(v4);
    case 14: return std::make_unique<Bytes14Encoder>(item.size, v4);
    default: throw std::logic_error("makeLayeredItemEncoder: item type " + std::to_string(item.type) + " is not layered");
  }
}

EncodedChunks encodeChunks(const std::string& records, std::size_t rl, const std::vector<io::LazItem>& items,
                           const std::vector<std::uint32_t>& chunkPoints) {
  EncodedChunks out;
  std::size_t at = 0;
  for (const std::uint32_t n : chunkPoints) {
    if ((at + n) * rl > records.size()) throw std::logic_error("encodeChunks: the chunks ask for more than the records");
    std::vector<std::unique_ptr<LayeredItemEncoder>> enc;
    for (const auto& it : items) enc.push_back(makeLayeredItemEncoder(it));
    const auto* rec = reinterpret_cast<const unsigned char*>(records.data()) + at * rl;
    std::uint32_t context = 0;
    std::size_t off = 0;
    for (std::size_t j = 0; j < items.size(); off += items[j++].size) enc[j]->init(rec + off, context);
    for (std::uint32_t p = 1; p < n; ++p) {
      const unsigned char* r = rec + p * rl;
      out.channelSwitches += ((r[15] ^ r[15 - rl]) & 0x30) != 0 ? 1 : 0;
      context = 0;  // LASwritePoint::write: every point starts from context 0
      off = 0;
      for (std::size_t j = 0; j < items.size(); off += items[j++].size) enc[j]->write(r + off, context);
    }
    Layered::Chunk c;
    c.first.assign(reinterpret_cast<const char*>(rec), rl);
    c.count = n;
    for (auto& e : enc)
      for (std::string& l : e->layers()) c.layers.push_back(std::move(l));
    out.chunks.push_back(std::move(c));
    at += n;
  }
  return out;
}

}  // namespace tg::test
