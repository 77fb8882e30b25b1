// Layered LAZ with wave packets (LAS 1.4 point formats 9 and 10), which no file in
// ../shared/data has and no tool here writes: made from the IGN LiDAR HD file (format 8: POINT14,
// RGBNIR14, BYTE14) by taking its chunks apart and adding a WAVEPACKET14 layer, coded by the
// tests' encoder (laz_encoder.hpp) as LASzip's writer codes it, for wave packets chosen here
// (every kind of offset step: the same packet, the next one, a 32-bit jump, a raw 64-bit offset).
// Format 10 keeps every layer of the file; format 9 drops its RGB and NIR layers (layers are
// separate streams). The reader must give the IGN twin's records with the wave packets in their
// place, every byte, and skip the wave layer when it is not wanted.
#include <gtest/gtest.h>

#include <array>
#include <optional>

#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_encoder.hpp"
#include "laz_mutants.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

using io::laz::ArithEncoder;
using io::laz::IntegerCompressor;
using io::laz::SymbolModel;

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

std::size_t layersOf(const io::LazItem& it) { return it.type == 10 ? 9 : it.type == 12 ? 2 : it.type == 14 ? it.size : 1; }

Layered takeApart(const std::string& laz) {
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
    EXPECT_EQ(data, c + 1 < r.chunkCount() ? r.chunkStart(c + 1) : table);
    f.chunks.push_back(std::move(ch));
  }
  return f;
}

// The LAZ file of `f` with point format `format` (records of `recordLength` bytes); no EVLRs.
std::string putTogether(Layered f, int format, std::uint16_t recordLength) {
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
std::array<unsigned char, 29> wavePacket(std::size_t i, std::uint64_t& offset, std::uint32_t& lastSize) {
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

// WAVEPACKET14's coder for one scanner channel: the mirror of the reader's.
struct WaveCoder {
  explicit WaveCoder(ArithEncoder& e, const unsigned char* from)
      : index(256), kind(4, SymbolModel(4)), offsetDiff(e, 32), size(e, 32), returnPoint(e, 32), xyz(e, 32, 3) {
    std::memcpy(last.data(), from, 29);
  }
  void code(ArithEncoder& e, const unsigned char* w) {
    e.encodeSymbol(index, w[0]);
    const std::uint64_t off = getAt<std::uint64_t>(std::string(reinterpret_cast<const char*>(w), 29), 1);
    const std::string l(reinterpret_cast<const char*>(last.data()), 29);
    const std::uint64_t lastOff = getAt<std::uint64_t>(l, 1);
    const auto diff = static_cast<std::int64_t>(off - lastOff);
    const auto diff32 = static_cast<std::int32_t>(diff);
    const std::uint32_t k = diff != diff32 ? 3 : diff32 == 0 ? 0 : diff32 == static_cast<std::int32_t>(getAt<std::uint32_t>(l, 9)) ? 1 : 2;
    e.encodeSymbol(kind[lastKind], k);
    lastKind = k;
    if (k == 2) {
      offsetDiff.compress(lastDiff, diff32);
      lastDiff = diff32;
    } else if (k == 3) {
      e.writeInt64(off);
    }
    const std::string c(reinterpret_cast<const char*>(w), 29);
    size.compress(getAt<std::int32_t>(l, 9), getAt<std::int32_t>(c, 9));
    returnPoint.compress(getAt<std::int32_t>(l, 13), getAt<std::int32_t>(c, 13));
    for (std::uint32_t a = 0; a < 3; ++a) xyz.compress(getAt<std::int32_t>(l, 17 + 4 * a), getAt<std::int32_t>(c, 17 + 4 * a), a);
    std::memcpy(last.data(), w, 29);
  }
  SymbolModel index;
  std::vector<SymbolModel> kind;
  IntegerCompressor offsetDiff, size, returnPoint, xyz;
  std::int32_t lastDiff = 0;
  std::uint32_t lastKind = 0;
  std::array<unsigned char, 29> last{};
};

struct Made {
  std::string laz, records;  // the file, and the records it must decode to
  std::size_t points = 0, waveLayerBytes = 0, channelSwitches = 0;
};

// Format 10 (or 9 without RGB/NIR) from the IGN file and its twin's records.
Made withWavePackets(const std::string& ign, const std::string& twin, int format) {
  Layered f = takeApart(ign);
  EXPECT_EQ(f.items.size(), 3u);  // POINT14, RGBNIR14, BYTE14
  const std::size_t extra = f.items[2].size, rl = 38 + extra;
  const bool rgb = format == 10;
  // the record: POINT14 (30), [RGB + NIR (8)], wave packet (29), extra bytes
  auto reshape = [&](const unsigned char* rec, const std::array<unsigned char, 29>& w) {
    std::string out(reinterpret_cast<const char*>(rec), rgb ? 38 : 30);
    out.append(reinterpret_cast<const char*>(w.data()), 29);
    out.append(reinterpret_cast<const char*>(rec) + 38, extra);
    return out;
  };
  Made made;
  std::uint64_t offset = 60;
  std::uint32_t lastSize = 0;
  std::size_t i = 0;
  for (auto& c : f.chunks) {
    const auto* first = reinterpret_cast<const unsigned char*>(twin.data() + i * rl);
    EXPECT_EQ(std::memcmp(first, c.first.data(), rl), 0) << "the chunk's first record is the twin's";
    ArithEncoder enc;
    std::array<std::optional<WaveCoder>, 4> coders;
    auto channel = [](const unsigned char* rec) { return (rec[15] >> 4) & 3u; };
    std::uint32_t cur = channel(first);
    auto w = wavePacket(i, offset, lastSize);
    coders[cur].emplace(enc, w.data());
    c.first = reshape(first, w);
    made.records += c.first;
    for (std::uint32_t p = 1; p < c.count; ++p) {
      const auto* rec = reinterpret_cast<const unsigned char*>(twin.data() + (i + p) * rl);
      const std::uint32_t ch = channel(rec);
      if (ch != cur) {
        ++made.channelSwitches;
        if (!coders[ch]) coders[ch].emplace(enc, coders[cur]->last.data());
        cur = ch;
      }
      w = wavePacket(i + p, offset, lastSize);
      coders[cur]->code(enc, w.data());
      made.records += reshape(rec, w);
    }
    std::string layer = c.count > 1 ? enc.done() : std::string();
    made.waveLayerBytes += layer.size();
    // layers: POINT14 9, RGB + NIR 2, then the wave packet's, then the extra bytes'
    auto at = c.layers.begin() + 11;
    c.layers.insert(at, std::move(layer));
    if (!rgb) c.layers.erase(c.layers.begin() + 9, c.layers.begin() + 11);
    i += c.count;
  }
  made.points = i;
  f.items.insert(f.items.begin() + 2, io::LazItem{13, 29, 3});
  if (!rgb) f.items.erase(f.items.begin() + 1);
  made.laz = putTogether(std::move(f), format, static_cast<std::uint16_t>((rgb ? 38 : 30) + 29 + extra));
  return made;
}

std::string decodeRecords(const std::string& laz, const io::LazFields& fields = {}) {
  io::LasMemoryBytes m(laz.data(), laz.size());
  const io::LasHeader h = io::readLasHeader(m, "waves.laz");
  io::LazPointReader r(m, h, "waves.laz", fields);
  std::string out(static_cast<std::size_t>(h.pointCount) * h.recordLength, '\0');
  const std::size_t n = r.read(reinterpret_cast<unsigned char*>(out.data()), static_cast<std::size_t>(h.pointCount));
  out.resize(n * h.recordLength);
  return out;
}

constexpr const char* kIgnLaz = "ign_lidarhd/lidarhd_870000_6618000_subset.laz";
constexpr const char* kIgnLas = "ign_lidarhd/lidarhd_870000_6618000_subset.las";

TEST(LazWaveforms, Formats9And10DecodeToTheirRecords) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string ign = readFile(laz), twin = lasRecords(readFile(las));
  for (const int format : {10, 9}) {
    SCOPED_TRACE("point format " + std::to_string(format));
    const Made made = withWavePackets(ign, twin, format);
    io::LasMemoryBytes m(made.laz.data(), made.laz.size());
    const io::LasHeader h = io::readLasHeader(m, "waves.laz");
    ASSERT_EQ(h.pointFormat, format);
    ASSERT_EQ(h.recordLength, (format == 10 ? 67 : 59) + 56);
    EXPECT_EQ(made.points, 70840u);
    EXPECT_EQ(made.records.size(), made.points * h.recordLength);
    const std::string got = decodeRecords(made.laz);
    EXPECT_EQ(got.size(), made.records.size());
    EXPECT_EQ(firstDifference(got, made.records, h.recordLength), "");
    // compressed: the wave layer takes a small share of the packets' 29 bytes a point (measured:
    // 5.5 bytes, the float steps that cycle cost most)
    EXPECT_LT(made.waveLayerBytes, made.points * 29 / 4) << made.waveLayerBytes << " bytes";
    RecordProperty("wave_layer_bytes_f" + std::to_string(format), std::to_string(made.waveLayerBytes));
    RecordProperty("channel_switches", std::to_string(made.channelSwitches));
    // without the wave packets: those 29 bytes are 0, every other byte is the twin's
    io::LazFields noWaves;
    noWaves.wavePacket = false;
    const std::string skipped = decodeRecords(made.laz, noWaves);
    ASSERT_EQ(skipped.size(), got.size());
    const std::size_t waveAt = format == 10 ? 38 : 30;
    std::size_t wrong = 0;
    for (std::size_t r = 0; r < made.points; ++r)
      for (std::size_t b = 0; b < h.recordLength; ++b) {
        const std::size_t k = r * h.recordLength + b;
        const char want = b >= waveAt && b < waveAt + 29 ? '\0' : made.records[k];
        wrong += skipped[k] != want;
      }
    EXPECT_EQ(wrong, 0u);
    // the cloud: the same points as the format 8 file's
    io::LasMemoryBytes im(ign.data(), ign.size());
    const io::LasHeader ih = io::readLasHeader(im, "ign.laz");
    const PointCloud a = io::readLasPoints(m, h, {}, "waves.laz"), b = io::readLasPoints(im, ih, {}, "ign.laz");
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.z, b.z);
    EXPECT_EQ(a.classification, b.classification);
    EXPECT_EQ(a.intensity, b.intensity);
    if (format == 10) EXPECT_EQ(a.r, b.r);
    else EXPECT_TRUE(a.r.empty());
  }
}

// Damaged wave packet files (a cut of each format: 40 points of one chunk, every layer): errors
// naming the file, never a crash or a hang.
TEST(LazWaveforms, MutantsGiveErrorsNeverCrashesOrHangs) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string ign = readFile(laz), twin = lasRecords(readFile(las));
  std::vector<std::string> seeds;
  for (const int format : {10, 9}) {
    const LayeredCut cut = cutLayered(withWavePackets(ign, twin, format).laz, 40, 1);
    EXPECT_EQ(errorOfRead(cut.laz, "cut.laz"), "") << "the cut reads";
    seeds.push_back(cut.laz);
  }
  expectMutantsRejectedClearly(seeds, 19, "wave packet");
}

}  // namespace
}  // namespace tg::test
