#pragma once
// Layered LAZ for the tests and the fuzz seeds: small files cut from a real one (the shared IGN
// file; nothing of it is kept in the repository): the first points of each chunk, with a prefix
// of every layer long enough for them, and a new chunk table, written by the arithmetic encoder
// of laz_encoder.hpp; a layered file taken apart into its header, VLRs and chunks' layers and
// put together again; the records a file decodes to; the wave packets of test points.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/las_header.hpp"
#include "io/laz_decoder.hpp"
#include "laz_encoder.hpp"

namespace tg::test {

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

// A LASzip chunk table (version 0, the chunk count, then the integer-compressed point counts
// (when `points` is not empty: variable chunk sizes) and byte sizes, each against the chunk
// before), as LASzip writes it.
inline std::string chunkTable(const std::vector<std::uint32_t>& points, const std::vector<std::uint32_t>& bytes,
                              io::laz::ArithEncoder::Tail tail = io::laz::ArithEncoder::Tail::Laszip3) {
  io::laz::ArithEncoder enc;
  io::laz::IntegerCompressor ic(enc, 32, 2);  // contexts: 0 points, 1 bytes
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (!points.empty()) ic.compress(i > 0 ? static_cast<std::int32_t>(points[i - 1]) : 0, static_cast<std::int32_t>(points[i]), 0);
    ic.compress(i > 0 ? static_cast<std::int32_t>(bytes[i - 1]) : 0, static_cast<std::int32_t>(bytes[i]), 1);
  }
  std::string table(8, '\0');
  putAt<std::uint32_t>(table, 4, static_cast<std::uint32_t>(bytes.size()));
  return table + enc.done(tail);
}

// The first byte where `got` and `expected` (records of `rl` bytes) differ, as "record r, offset o".
inline std::string firstDifference(const std::string& got, const std::string& expected, std::size_t rl) {
  std::size_t i = 0;
  while (i < got.size() && i < expected.size() && got[i] == expected[i]) ++i;
  if (i == got.size() && i == expected.size()) return {};
  return "record " + std::to_string(i / rl) + ", offset " + std::to_string(i % rl);
}

// The point records of a LAS file.
inline std::string lasRecords(const std::string& las) {
  io::LasMemoryBytes m(las.data(), las.size());
  const io::LasHeader h = io::readLasHeader(m, "twin.las");
  return las.substr(h.pointOffset, static_cast<std::size_t>(h.pointCount) * h.recordLength);
}

// Every record of the LAZ in `m` (read as `name`), decoded with `fields` in batches of `batch`
// points (until the reader gives none).
inline std::string decodeLazRecords(io::LasBytes& m, const std::string& name, std::size_t batch, const io::LazFields& fields = {}) {
  const io::LasHeader h = io::readLasHeader(m, name);
  io::LazPointReader r(m, h, name, fields);
  std::string out(static_cast<std::size_t>(h.pointCount) * h.recordLength, '\0');
  std::size_t done = 0;
  while (done < h.pointCount) {
    const std::size_t n = r.read(reinterpret_cast<unsigned char*>(out.data()) + done * h.recordLength,
                                 std::min<std::size_t>(batch, static_cast<std::size_t>(h.pointCount) - done));
    if (n == 0) break;
    done += n;
  }
  out.resize(done * h.recordLength);
  return out;
}

// The same for a LAZ held in memory.
inline std::string decodeLazRecords(const std::string& laz, const io::LazFields& fields = {}, std::size_t batch = SIZE_MAX,
                                    const std::string& name = "test.laz") {
  io::LasMemoryBytes m(laz.data(), laz.size());
  return decodeLazRecords(m, name, batch, fields);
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
  std::vector<std::uint32_t> points(bytes.size(), static_cast<std::uint32_t>(n));
  const std::string table = chunkTable(points, bytes);
  const std::uint64_t total = n * bytes.size();
  putAt<std::uint64_t>(head, 235, 0);  // no EVLR kept
  putAt<std::uint32_t>(head, 243, 0);
  putAt<std::uint64_t>(head, 247, total);
  std::string offset(8, '\0');
  putAt<std::int64_t>(offset, 0, static_cast<std::int64_t>(pointOffset + 8 + body.size()));
  cut.laz = head + offset + body + table;
  return cut;
}

// A layered LAZ taken apart: the header and VLRs, the LASzip items, and each chunk's raw first
// record, point count and layers.
struct Layered {
  std::string header;                 // the public header block
  std::vector<std::string> vlrs;      // each whole (54-byte header and body); laszip: the LASzip one
  std::size_t laszip = 0;
  std::vector<io::LazItem> items;
  bool variable = false;
  struct Chunk {
    std::string first;
    std::uint32_t count = 0;
    std::vector<std::string> layers;
  };
  std::vector<Chunk> chunks;
};

inline std::size_t layersOf(const io::LazItem& it) { return it.type == 10 ? 9 : it.type == 12 ? 2 : it.type == 14 ? it.size : 1; }

inline Layered takeApart(const std::string& laz) {
  io::LasMemoryBytes m(laz.data(), laz.size());
  const io::LasHeader h = io::readLasHeader(m, "ign.laz");
  io::LazPointReader r(m, h, "ign.laz");
  Layered f;
  f.header = laz.substr(0, getAt<std::uint16_t>(laz, 94));
  std::size_t at = f.header.size();
  for (std::uint32_t v = 0; v < getAt<std::uint32_t>(laz, 100); ++v) {
    const std::size_t len = 54 + getAt<std::uint16_t>(laz, at + 20);
    if (getAt<std::uint16_t>(laz, at + 18) == 22204) f.laszip = f.vlrs.size();
    f.vlrs.push_back(laz.substr(at, len));
    at += len;
  }
  const io::LazVlr vlr = io::parseLazVlr(h.laszip, "ign.laz");
  f.items = vlr.items;
  f.variable = vlr.chunkSize == 0xffffffffu;
  std::size_t layers = 0;
  for (const auto& it : f.items) layers += layersOf(it);
  const auto table = static_cast<std::size_t>(getAt<std::int64_t>(laz, h.pointOffset));
  for (std::size_t c = 0; c < r.chunkCount(); ++c) {
    std::size_t p = r.chunkStart(c);
    Layered::Chunk ch;
    ch.first = laz.substr(p, h.recordLength);
    p += h.recordLength;
    ch.count = getAt<std::uint32_t>(laz, p);
    std::size_t data = p + 4 + 4 * layers;
    for (std::size_t j = 0; j < layers; ++j) {
      const auto n = getAt<std::uint32_t>(laz, p + 4 + 4 * j);
      ch.layers.push_back(laz.substr(data, n));
      data += n;
    }
    if (data != (c + 1 < r.chunkCount() ? r.chunkStart(c + 1) : table)) throw std::runtime_error("takeApart: the layers do not fill chunk " + std::to_string(c));
    f.chunks.push_back(std::move(ch));
  }
  return f;
}

// The LAZ file of `f` with point format `format` (records of `recordLength` bytes); no EVLRs.
inline std::string putTogether(Layered f, int format, std::uint16_t recordLength) {
  std::string& v = f.vlrs[f.laszip];
  v.resize(54 + 34);
  putAt<std::uint16_t>(v, 54 + 32, static_cast<std::uint16_t>(f.items.size()));
  for (const auto& it : f.items) {
    std::string e(6, '\0');
    putAt<std::uint16_t>(e, 0, it.type);
    putAt<std::uint16_t>(e, 2, it.size);
    putAt<std::uint16_t>(e, 4, it.version);
    v += e;
  }
  putAt<std::uint16_t>(v, 20, static_cast<std::uint16_t>(v.size() - 54));
  std::string head = f.header;
  for (const auto& x : f.vlrs) head += x;
  head[104] = static_cast<char>((head[104] & 0xc0) | format);
  putAt<std::uint16_t>(head, 105, recordLength);
  putAt<std::uint32_t>(head, 96, static_cast<std::uint32_t>(head.size()));
  putAt<std::uint64_t>(head, 235, 0);
  putAt<std::uint32_t>(head, 243, 0);
  std::string body;
  std::vector<std::uint32_t> points, bytes;
  for (const auto& c : f.chunks) {
    std::string out = c.first;
    out.append(4, '\0');
    putAt<std::uint32_t>(out, out.size() - 4, c.count);
    for (const auto& l : c.layers) {
      out.append(4, '\0');
      putAt<std::uint32_t>(out, out.size() - 4, static_cast<std::uint32_t>(l.size()));
    }
    for (const auto& l : c.layers) out += l;
    if (f.variable) points.push_back(c.count);
    bytes.push_back(static_cast<std::uint32_t>(out.size()));
    body += out;
  }
  std::string offset(8, '\0');
  putAt<std::int64_t>(offset, 0, static_cast<std::int64_t>(head.size() + 8 + body.size()));
  return head + offset + body + chunkTable(points, bytes);
}

// The wave packet of point i: descriptor index, byte offset, packet size, return point and the
// wave's x/y/z step (floats, coded as their bits), as a digitiser's: packets follow each other,
// a return shares its packet now and then, the offset jumps at times (a 32-bit step) and once in
// a long while beyond 32 bits.
inline std::array<unsigned char, 29> wavePacket(std::size_t i, std::uint64_t& offset, std::uint32_t& lastSize) {
  std::array<unsigned char, 29> w{};
  w[0] = static_cast<unsigned char>(i % 97 == 0 ? 2 : 1);
  if (i % 50 != 7) offset += lastSize;                  // kind 1: the next packet (0: the same)
  if (i % 83 == 5) offset += 4096 * (i % 5) + 24;       // kind 2
  if (i % 83 == 40) offset -= 1000;                      // kind 2, backwards
  if (i % 5000 == 4999) offset += std::uint64_t{3} << 33;  // kind 3
  lastSize = i % 11 == 0 ? 96 : 160;
  const float rp = 1000.0f + 12.5f * static_cast<float>(i % 7), dx = 1e-4f * static_cast<float>(i % 5), dy = -2e-4f,
              dz = -0.15f + 1e-3f * static_cast<float>(i % 3);
  std::memcpy(w.data() + 1, &offset, 8);
  std::memcpy(w.data() + 9, &lastSize, 4);
  std::memcpy(w.data() + 13, &rp, 4);
  std::memcpy(w.data() + 17, &dx, 4);
  std::memcpy(w.data() + 21, &dy, 4);
  std::memcpy(w.data() + 25, &dz, 4);
  return w;
}

}  // namespace tg::test
