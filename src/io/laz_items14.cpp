// LASzip layered item decompressors of versions 3 and 4 beside POINT14: RGB14, RGBNIR14, BYTE14
// and WAVEPACKET14, after the LASzip specification (M. Isenburg, "LASzip: lossless compression of
// LiDAR data", PE&RS 79(2), 2013; LASzip/design/specification.rst; LASzip 3's "native LAS 1.4
// extension"): see laz_layered.hpp. Written from the published description of the layers and
// models, not from LASzip's code; the scanner channel handling of the two versions (Channels)
// checked against LASzip's readers (lasreaditemcompressed_v3.cpp, _v4.cpp). Each keeps its models
// and its last item per scanner channel, the channel being what POINT14 hands on:
//  - RGB: as RGB12 (laz_fields.hpp) in its layer; NIR: a 2-bit mask of the changed bytes, then
//    per-byte corrections to the last NIR, in a second layer;
//  - BYTE14: each extra byte in a layer of its own, a correction to the last value of that byte;
//  - WAVEPACKET14: the descriptor index (a symbol), the packet's byte offset (same as the last,
//    the last's end, a 32-bit difference to the last, or raw 64 bits), then the packet size,
//    return point and x/y/z of the wave as integer corrections to the last.
#include <array>
#include <cstring>
#include <deque>
#include <vector>

#include "io/laz_common.hpp"
#include "io/laz_fields.hpp"
#include "io/laz_layered.hpp"

namespace tg::io::laz {

namespace {

// The per-channel states of an item following POINT14's scanner channel: a channel first met in
// a chunk starts from the last item of the channel before. `make(bytes)` builds a state whose
// last item is `bytes`. at() also gives the last item to predict from and update: the state's
// own, except (version 3, LASzip's LASreadItemCompressed_*_v3::read) on a switch to a channel
// already used in the chunk, where the previous channel's last item is kept for that point (the
// new channel's models predicting from it, and it taking the result); version 4 always takes the
// new channel's own.
template <class State>
class Channels {
 public:
  explicit Channels(bool v4) : v4_(v4) {}
  template <class Make>
  void start(std::uint32_t context, const unsigned char* first, Make&& make) {
    for (auto& s : s_) s.reset();
    cur_ = context & 3u;
    s_[cur_] = make(first);
  }
  template <class Make>
  State& at(std::uint32_t context, Make&& make, unsigned char*& last) {
    State* s = s_[cur_].get();
    last = s->last.data();
    if (context != cur_) [[unlikely]] {
      cur_ = context & 3u;
      if (!s_[cur_]) {
        s_[cur_] = make(last);
        last = s_[cur_]->last.data();
      } else if (v4_) {
        last = s_[cur_]->last.data();
      }
      s = s_[cur_].get();
    }
    return *s;
  }

 private:
  std::array<std::unique_ptr<State>, 4> s_;
  std::uint32_t cur_ = 0;
  bool v4_;
};

// The common part: the layers' decoders, which of them are wanted and active (wanted, not empty).
// Decoders and per-byte models are held in deques: no single allocation grows with the number of
// extra bytes (which the file size backs only a few bytes per layer).
class Layered : public LayeredItemDecoder {
 public:
  explicit Layered(std::vector<bool> wants) : wants_(std::move(wants)), active_(wants_.size()), dec_(wants_.size()) {}
  [[nodiscard]] std::size_t layers() const override { return wants_.size(); }
  [[nodiscard]] bool wants(std::size_t layer) const override { return layer < wants_.size() && wants_[layer]; }
  [[nodiscard]] std::uint64_t overrun() const override {
    std::uint64_t n = 0;
    for (const auto& d : dec_) n += d.overrun();
    return n;
  }

 protected:
  void open(const Layer* layer) {
    for (std::size_t i = 0; i < dec_.size(); ++i) {
      active_[i] = wants_[i] && layer[i].data != nullptr && layer[i].size > 0;
      dec_[i].setInput(layer[i].data, active_[i] ? layer[i].size : 0);
      if (active_[i]) dec_[i].init();
    }
  }
  std::vector<bool> wants_, active_;
  std::deque<ArithDecoder> dec_;
};

struct RgbNirState {
  RgbNirState(ArithDecoder& rgbDec, const unsigned char* from, std::size_t size)
      : rgb(rgbDec), nirUsed(4), nir{SymbolModel(256), SymbolModel(256)} {
    std::memcpy(last.data(), from, size);
  }
  RgbDecoder rgb;
  SymbolModel nirUsed;
  std::array<SymbolModel, 2> nir;
  std::array<unsigned char, 8> last{};
};

// RGB14 (6 bytes, 1 layer) and RGBNIR14 (8 bytes, 2 layers).
class RgbNir14 final : public Layered {
 public:
  RgbNir14(bool withNir, bool v4, const LazFields& f)
      : Layered(withNir ? std::vector<bool>{f.rgb, f.nir} : std::vector<bool>{f.rgb}), size_(withNir ? 8 : 6), ch_(v4) {}

  void init(unsigned char* item, const Layer* layer, std::uint32_t& context) override {
    if (!wants_[0]) std::memset(item, 0, 6);
    if (size_ == 8 && !wants_[1]) std::memset(item + 6, 0, 2);
    open(layer);
    ch_.start(context, item, [this](const unsigned char* f) { return fresh(f); });
  }

  void read(unsigned char* item, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    RgbNirState& s = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    if (active_[0]) {
      std::array<std::uint16_t, 3> v{ld<std::uint16_t>(last), ld<std::uint16_t>(last + 2), ld<std::uint16_t>(last + 4)};
      s.rgb.read(v.data(), v.data());
      for (std::size_t c = 0; c < 3; ++c) st(last + 2 * c, v[c]);
    }
    if (size_ == 8 && active_[1]) {
      ArithDecoder& d = dec_[1];
      const std::uint32_t sym = d.decodeSymbol(s.nirUsed);
      for (std::size_t b = 0; b < 2; ++b)
        if (sym & (1u << b)) last[6 + b] = static_cast<unsigned char>(last[6 + b] + d.decodeTable(s.nir[b]));
    }
    std::memcpy(item, last, size_);
  }

 private:
  std::unique_ptr<RgbNirState> fresh(const unsigned char* from) { return std::make_unique<RgbNirState>(dec_[0], from, size_); }
  std::size_t size_;
  Channels<RgbNirState> ch_;
};

struct BytesState {
  BytesState(std::size_t n, std::size_t decoded, const unsigned char* from) : models(decoded, SymbolModel(256)), last(from, from + n) {}
  std::vector<SymbolModel> models;  // one per decoded byte, in one array (each holds >= 1 byte of the file)
  std::vector<unsigned char> last;
};

// BYTE14: n extra bytes, a layer each. The active layers' decoders are copied into one array
// (lanes_) for the per-point loop: each byte is an independent stream, so the loop is bound by
// its instructions, not by a chain of symbols; no pointer is chased in it.
class Bytes14 final : public Layered {
 public:
  Bytes14(std::size_t n, bool v4, const LazFields& f) : Layered(std::vector<bool>(n, f.extraBytes)), ch_(v4) {}

  [[nodiscard]] std::uint64_t overrun() const override {
    std::uint64_t n = 0;
    for (const auto& l : lanes_) n += l.dec.overrun();
    return n;
  }

  void init(unsigned char* item, const Layer* layer, std::uint32_t& context) override {
    if (!wants_[0]) std::memset(item, 0, wants_.size());
    open(layer);
    lanes_.clear();
    for (std::size_t i = 0; i < active_.size(); ++i)
      if (active_[i]) lanes_.push_back({dec_[i], i});
    ch_.start(context, item, [this](const unsigned char* f) { return fresh(f); });
  }

  void read(unsigned char* item, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    BytesState& s = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    SymbolModel* models = s.models.data();
    Lane* lane = lanes_.data();
    for (std::size_t j = 0, n = lanes_.size(); j < n; ++j) {
      const std::uint32_t sym = lane[j].dec.decodeTable(models[j]);
      last[lane[j].at] = static_cast<unsigned char>(last[lane[j].at] + sym);
    }
    std::memcpy(item, last, s.last.size());
  }

 private:
  struct Lane {
    ArithDecoder dec;
    std::size_t at;  // the byte
  };
  std::unique_ptr<BytesState> fresh(const unsigned char* from) {
    return std::make_unique<BytesState>(wants_.size(), lanes_.size(), from);
  }
  std::vector<Lane> lanes_;  // the active layers
  Channels<BytesState> ch_;
};

struct WaveState {
  WaveState(ArithDecoder& d, const unsigned char* from)
      : index(256), offsetKind(4, SymbolModel(4)), offsetDiff(d, 32, 1), size(d, 32, 1), returnPoint(d, 32, 1), xyz(d, 32, 3) {
    std::memcpy(last.data(), from, last.size());
  }
  SymbolModel index;
  std::vector<SymbolModel> offsetKind;  // by the last point's kind
  IntegerDecompressor offsetDiff, size, returnPoint, xyz;
  std::int32_t lastDiff = 0;
  std::uint32_t lastKind = 0;
  std::array<unsigned char, 29> last{};  // descriptor index, u64 offset, u32 size, f32 return point, f32 x, y, z
};

// WAVEPACKET14 (29 bytes, 1 layer).
class Wave14 final : public Layered {
 public:
  Wave14(bool v4, const LazFields& f) : Layered({f.wavePacket}), ch_(v4) {}

  void init(unsigned char* item, const Layer* layer, std::uint32_t& context) override {
    if (!wants_[0]) std::memset(item, 0, 29);
    open(layer);
    ch_.start(context, item, [this](const unsigned char* f) { return fresh(f); });
  }

  void read(unsigned char* item, std::uint32_t& context) override {
    unsigned char* last = nullptr;
    WaveState& s = ch_.at(context, [this](const unsigned char* f) { return fresh(f); }, last);
    if (active_[0]) decode(s, last);
    std::memcpy(item, last, s.last.size());
  }

 private:
  void decode(WaveState& s, unsigned char* p) {
    ArithDecoder& d = dec_[0];
    p[0] = static_cast<unsigned char>(d.decodeTable(s.index));
    s.lastKind = d.decodeSymbol(s.offsetKind[s.lastKind]);
    const std::uint64_t offset = ld<std::uint64_t>(p + 1);
    const std::uint32_t bytes = ld<std::uint32_t>(p + 9);
    if (s.lastKind == 1) {
      st<std::uint64_t>(p + 1, offset + bytes);
    } else if (s.lastKind == 2) {
      s.lastDiff = s.offsetDiff.decompress(s.lastDiff);
      st<std::uint64_t>(p + 1, offset + static_cast<std::uint64_t>(static_cast<std::int64_t>(s.lastDiff)));
    } else if (s.lastKind == 3) {
      const std::uint64_t lo = d.readInt();
      st<std::uint64_t>(p + 1, lo | (static_cast<std::uint64_t>(d.readInt()) << 32));
    }
    st(p + 9, s.size.decompress(static_cast<std::int32_t>(bytes)));
    st(p + 13, s.returnPoint.decompress(ld<std::int32_t>(p + 13)));
    for (std::uint32_t k = 0; k < 3; ++k) st(p + 17 + 4 * k, s.xyz.decompress(ld<std::int32_t>(p + 17 + 4 * k), k));
  }
  std::unique_ptr<WaveState> fresh(const unsigned char* from) { return std::make_unique<WaveState>(dec_[0], from); }
  Channels<WaveState> ch_;
};

}  // namespace

bool layeredItemKnown(std::uint16_t type, std::uint16_t size, std::uint16_t version) {
  // LASzip reads version 2 ("from lasproto") as 3, except of WAVEPACKET14
  if (version != 3 && version != 4 && (version != 2 || type == 13)) return false;
  switch (type) {
    case 10: return size == 30;
    case 11: return size == 6;
    case 12: return size == 8;
    case 13: return size == 29;
    case 14: return size > 0;
    default: return false;
  }
}

std::unique_ptr<LayeredItemDecoder> makeLayeredItemDecoder(std::uint16_t type, std::uint16_t size, std::uint16_t version,
                                                           const LazFields& fields) {
  if (!layeredItemKnown(type, size, version)) return nullptr;
  const bool v4 = version == 4;
  switch (type) {
    case 10: return makePoint14Decoder(v4, fields);
    case 11: return std::make_unique<RgbNir14>(false, v4, fields);
    case 12: return std::make_unique<RgbNir14>(true, v4, fields);
    case 13: return std::make_unique<Wave14>(v4, fields);
    default: return std::make_unique<Bytes14>(size, v4, fields);
  }
}

}  // namespace tg::io::laz
