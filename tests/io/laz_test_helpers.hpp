#pragma once
// Small layered LAZ files for the tests and the fuzz seeds, cut from a real one (the shared IGN
// file; nothing of it is kept in the repository): the first points of each chunk, with a prefix
// of every layer long enough for them, and a new chunk table. The chunk table is written by a
// minimal arithmetic encoder (the mirror of io/arith_decoder.hpp) whose models never adapt:
// valid for the few symbols of a table of up to 4 chunks, which is all it is used for.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace tg::test {

class TableEncoder {
 public:
  // The integer compressor's coding of `value` predicted by `pred` in `context` (of 2), with
  // the fresh models of io::laz::IntegerDecompressor(32 bits, 2 contexts).
  void integer(std::uint32_t pred, std::uint32_t value) {
    const auto corr = static_cast<std::int32_t>(value - pred);
    const std::uint32_t mag = corr > 0 ? static_cast<std::uint32_t>(corr) - 1 : static_cast<std::uint32_t>(-static_cast<std::int64_t>(corr));
    std::uint32_t k = 0;
    while (k < 32 && (mag >> k) != 0) ++k;
    symbol(33, k);
    if (k == 0) return bit(static_cast<std::uint32_t>(corr));
    if (k >= 32) throw std::logic_error("TableEncoder: 32-bit corrections are not written");
    const std::uint32_t c = corr > 0 ? static_cast<std::uint32_t>(corr) - 1 : static_cast<std::uint32_t>(corr) + ((1u << k) - 1);
    if (k <= 8) return symbol(1u << k, c);
    symbol(256, c >> (k - 8));
    raw(k - 8, c & ((1u << (k - 8)) - 1));
  }
  // The stream: the coded symbols, then the 4 bytes the decoder still reads.
  std::string finish() {
    for (int i = 0; i < 4; ++i) {
      out_.push_back(static_cast<char>(base_ >> 24));
      base_ <<= 8;
    }
    return out_;
  }

 private:
  static std::uint32_t fresh(std::uint32_t symbols, std::uint32_t k) { return ((0x80000000u / symbols) * k) >> 16; }
  void symbol(std::uint32_t symbols, std::uint32_t sym) {
    const std::uint32_t l = length_ >> 15, x = fresh(symbols, sym) * l;
    const std::uint32_t y = sym + 1 == symbols ? length_ : fresh(symbols, sym + 1) * l;
    add(x, y - x);
  }
  void bit(std::uint32_t b) {
    const std::uint32_t x = (1u << 12) * (length_ >> 13);
    if (b == 0) add(0, x);
    else add(x, length_ - x);
  }
  void raw(std::uint32_t bits, std::uint32_t v) {
    if (bits > 19) throw std::logic_error("TableEncoder: raw values over 19 bits are not written");
    const std::uint32_t l = length_ >> bits;
    add(v * l, l);
  }
  void add(std::uint32_t x, std::uint32_t length) {
    const std::uint32_t before = base_;
    base_ += x;
    length_ = length;
    if (base_ < before)  // carry into the bytes already written
      for (std::size_t i = out_.size(); i-- > 0;) {
        if (static_cast<unsigned char>(out_[i]) != 0xff) {
          ++out_[i];
          break;
        }
        out_[i] = 0;
      }
    while (length_ < (1u << 24)) {
      out_.push_back(static_cast<char>(base_ >> 24));
      base_ <<= 8;
      length_ <<= 8;
    }
  }
  std::string out_;
  std::uint32_t base_ = 0, length_ = 0xffffffffu;
};

template <class T>
T getAt(const std::string& b, std::size_t at) {
  T v{};
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}
template <class T>
void putAt(std::string& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof(T));
}

struct LayeredCut {
  std::string laz;
  std::vector<std::uint64_t> firstPoints;  // per chunk, the index in the original of its first point
  std::size_t perChunk = 0;
};

// The first `n` points of each of the first `chunks` chunks of the layered LAZ `laz` (variable
// chunk sizes); for each layer, the prefix that `n` points need, with `slack` bytes beside.
inline LayeredCut cutLayered(const std::string& laz, std::size_t n, std::size_t chunks = 2, std::size_t slack = 512) {
  const auto headerSize = getAt<std::uint16_t>(laz, 94);
  const auto pointOffset = getAt<std::uint32_t>(laz, 96);
  const auto rl = getAt<std::uint16_t>(laz, 105);
  std::string head = laz.substr(0, pointOffset);
  // The LASzip VLR: chunk size -> variable; its items give the number of layers.
  std::size_t layers = 0, at = headerSize;
  std::uint32_t chunkSize = 0;
  for (std::uint32_t v = 0; v < getAt<std::uint32_t>(laz, 100); ++v) {
    const auto len = getAt<std::uint16_t>(laz, at + 20);
    if (getAt<std::uint16_t>(laz, at + 18) == 22204) {
      const std::size_t body = at + 54;
      chunkSize = getAt<std::uint32_t>(laz, body + 12);
      putAt<std::uint32_t>(head, body + 12, 0xffffffffu);
      for (std::size_t i = 0; i < getAt<std::uint16_t>(laz, body + 32); ++i) {
        const auto type = getAt<std::uint16_t>(laz, body + 34 + 6 * i), size = getAt<std::uint16_t>(laz, body + 36 + 6 * i);
        layers += type == 10 ? 9 : type == 12 ? 2 : type == 14 ? size : 1;
      }
    }
    at += 54 + len;
  }
  LayeredCut cut;
  cut.perChunk = n;
  std::string body;
  std::vector<std::uint32_t> bytes;
  std::size_t chunk = pointOffset + 8;
  for (std::size_t c = 0; c < chunks && chunk + rl + 4 < laz.size(); ++c) {
    const auto count = getAt<std::uint32_t>(laz, chunk + rl);
    std::string out = laz.substr(chunk, rl);
    out.append(4 + 4 * layers, '\0');
    putAt<std::uint32_t>(out, rl, static_cast<std::uint32_t>(n));
    std::size_t from = chunk + rl + 4 + 4 * layers;
    for (std::size_t j = 0; j < layers; ++j) {
      const auto size = getAt<std::uint32_t>(laz, chunk + rl + 4 + 4 * j);
      const auto keep = static_cast<std::uint32_t>(std::min<std::size_t>(size, 2 * size * n / count + slack));
      putAt<std::uint32_t>(out, rl + 4 + 4 * j, keep);
      out += laz.substr(from, keep);
      from += size;
    }
    cut.firstPoints.push_back(c * chunkSize);
    bytes.push_back(static_cast<std::uint32_t>(out.size()));
    body += out;
    chunk = from;
  }
  TableEncoder enc;
  std::uint32_t prevPoints = 0, prevBytes = 0;
  for (const std::uint32_t b : bytes) {  // contexts: 0 points, 1 bytes (separate models)
    enc.integer(prevPoints, static_cast<std::uint32_t>(n));
    prevPoints = static_cast<std::uint32_t>(n);
    enc.integer(prevBytes, b);
    prevBytes = b;
  }
  std::string table(8, '\0');
  putAt<std::uint32_t>(table, 4, static_cast<std::uint32_t>(bytes.size()));
  table += enc.finish();
  const std::uint64_t total = n * bytes.size();
  putAt<std::uint64_t>(head, 235, 0);  // no EVLR kept
  putAt<std::uint32_t>(head, 243, 0);
  putAt<std::uint64_t>(head, 247, total);
  std::string offset(8, '\0');
  putAt<std::int64_t>(offset, 0, static_cast<std::int64_t>(pointOffset + 8 + body.size()));
  cut.laz = head + offset + body + table;
  return cut;
}

}  // namespace tg::test
