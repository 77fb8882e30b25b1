#pragma once
// Small layered LAZ files for the tests and the fuzz seeds, cut from a real one (the shared IGN
// file; nothing of it is kept in the repository): the first points of each chunk, with a prefix
// of every layer long enough for them, and a new chunk table, written by the arithmetic encoder
// of laz_encoder.hpp.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/las_header.hpp"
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

}  // namespace tg::test
