// The point-wise LAZ variants (src/io/laz_items_v1.cpp; compressor 1 in laz_decoder.cpp), checked
// through the tests' LASzip encoder (laz_pointwise_encoder.hpp), since no LAZ of LASzip 1.x or of
// point formats 4 and 5 is at hand and nothing here writes one:
//  - the encoder's version-2 items write every point-wise sample of ../shared/data/laz_samples
//    from its LAS twin byte for byte as LASzip did (whole files: header, chunks, chunk table), so
//    its coder, models and choices are LASzip's;
//  - its version-1 items and wave packets then make LAZ files (compressor 1: one stream, longer
//    than the reader's window; compressor 2: chunks of 5,000) of the twins' records and of
//    autzen's records as formats 4 and 5 that decode to exactly those records, smaller than them;
//  - damaged ones give errors naming the file and the stream or chunk.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_mutants.hpp"
#include "laz_pointwise_encoder.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

using io::laz::ArithEncoder;

// LasMemoryBytes that records its largest single read.
class CountingBytes final : public io::LasBytes {
 public:
  explicit CountingBytes(const std::string& s) : m_(s.data(), s.size()) {}
  [[nodiscard]] std::uint64_t size() const override { return m_.size(); }
  bool read(std::uint64_t offset, void* dst, std::size_t n) override {
    largest = std::max(largest, n);
    return m_.read(offset, dst, n);
  }
  std::size_t largest = 0;

 private:
  io::LasMemoryBytes m_;
};

// Every record of a LAZ in memory, in batches of `batch`; `largestRead`: the largest single read.
std::string decodeRecords(const std::string& laz, std::size_t batch, std::size_t* largestRead) {
  CountingBytes m(laz);
  std::string out = decodeLazRecords(m, "enc.laz", batch);
  *largestRead = m.largest;
  return out;
}

struct Pair {
  const char *laz, *las;
};
constexpr Pair kPairs[] = {{"autzen_trim.laz", "autzen_trim.las"},         {"1815.laz", "1815.las"},
                           {"extrabytes.laz", "extrabytes.las"},           {"point-color-time.las.laz", "point-color-time.las"},
                           {"point-color.las.laz", "point-color.las"},     {"point-time.las.laz", "point-time.las"},
                           {"point10.las.laz", "point10.las"}};

TEST(LazPointwiseEncoder, WritesTheSamplesByteForByteAsLaszip) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  int same = 0;
  for (const Pair& p : kPairs) {
    SCOPED_TRACE(p.laz);
    const std::string laz = readFile(dir / p.laz), las = readFile(dir / p.las);
    io::LasMemoryBytes m(laz.data(), laz.size());
    const io::LasHeader h = io::readLasHeader(m, p.laz);
    const io::LazVlr vlr = io::parseLazVlr(h.laszip, p.laz);
    LazLayout layout{vlr.compressor, vlr.chunkSize, {}};
    for (const io::LazItem& it : vlr.items) layout.items.push_back({it.type, it.size, it.version});
    const std::string head = laz.substr(0, h.pointOffset), records = lasPointRecords(las);
    // ours: header, chunks and chunk table; a file may hold bytes after its chunk table (the
    // .las.laz samples: 32), which are no part of the point data
    bool matched = false;
    std::string report;
    for (const auto tail : {ArithEncoder::Tail::Laszip2, ArithEncoder::Tail::Laszip3}) {
      layout.tail = tail;
      const EncodedPoints e = encodePoints(records, h.recordLength, layout, h.pointOffset);
      const std::string ours = head + e.data;
      std::size_t i = 0;
      while (i < ours.size() && i < laz.size() && ours[i] == laz[i]) ++i;
      const bool identical = i == ours.size();
      report += std::string(tail == ArithEncoder::Tail::Laszip2 ? " [LASzip 2 tail: " : " [LASzip 3 tail: ") +
                std::to_string(e.chunks.size()) + " chunks, " + std::to_string(ours.size()) + " bytes, " +
                (identical ? "identical" + (laz.size() > i ? ", then " + std::to_string(laz.size() - i) + " bytes more in the file" : "")
                      : "differs at byte " + std::to_string(i)) +
                "]";
      matched = matched || identical;
    }
    std::cout << "[ encoder ] " << p.laz << " (LASzip " << vlr.versionMajor << "." << vlr.versionMinor << "r" << vlr.versionRevision
              << ", " << h.pointCount << " points, " << laz.size() << " bytes):" << report << "\n";
    EXPECT_TRUE(matched) << report;
    same += matched ? 1 : 0;
  }
  EXPECT_EQ(same, static_cast<int>(std::size(kPairs)));
}

// A LAZ of `records` (or the twin's own) with `layout`, decoded: the same records, smaller.
void expectRoundTrip(const std::string& las, const LazLayout& layout, const std::string& what, const std::string& records = {},
                     int format = -1, std::uint16_t rl = 0) {
  SCOPED_TRACE(what);
  const std::string laz = lazFromLas(las, layout, records, format, rl);
  const std::string want = records.empty() ? lasPointRecords(las) : records;
  const std::size_t recordLength = rl ? rl : getAt<std::uint16_t>(las, 105);
  std::size_t largest = 0;
  const std::string got = decodeRecords(laz, 777, &largest);
  EXPECT_EQ(firstDifference(got, want, recordLength), "");
  const std::size_t data = laz.size() - getAt<std::uint32_t>(laz, 96);
  EXPECT_LT(data, want.size() * 3 / 4) << "not compressed";
  std::cout << "[ round trip ] " << what << ": " << want.size() / recordLength << " points, " << want.size() << " record bytes -> "
            << data << " bytes of point data (" << 100.0 * static_cast<double>(data) / static_cast<double>(want.size())
            << " %), largest read " << largest << " bytes\n";
  // the same cloud through readLasPoints as from the raw records
  io::LasMemoryBytes zm(laz.data(), laz.size());
  const io::LasHeader hz = io::readLasHeader(zm, "rt.laz");
  io::LasReadOptions o;
  o.chunkPoints = 333;
  const PointCloud c = io::readLasPoints(zm, hz, o, "rt.laz");
  ASSERT_EQ(c.size(), want.size() / recordLength);
  std::size_t wrongZ = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    wrongZ += c.z[i] != getAt<std::int32_t>(want, i * recordLength + 8) * hz.scale[2] + hz.offset[2];
  EXPECT_EQ(wrongZ, 0u);
}

LazLayout layoutOf(std::uint16_t compressor, std::uint32_t chunk, std::vector<LazItemSpec> items) {
  LazLayout l{compressor, chunk, std::move(items)};
  if (l.items.front().version == 1) {  // LASzip 1.0 wrote one stream, 1.2 added chunks
    l.versionMajor = 1;
    l.versionMinor = compressor == 1 ? 0 : 2;
  }
  return l;
}

TEST(LazPointwise, Version1ItemsDecodeToTheTwins) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  for (const char* f : {"autzen_trim.las", "point10.las", "extrabytes.las"}) {
    const std::string las = readFile(dir / f);
    const int format = las[104];
    const auto extra = static_cast<std::uint16_t>(getAt<std::uint16_t>(las, 105) - io::lasMinRecordLength(format));
    const auto items = pointwiseItems(format, extra, 1);
    // several chunks: of 5,000 points for autzen, of 300 for the small ones
    const std::uint32_t chunk = getAt<std::uint32_t>(las, 107) > 20000 ? 5000 : 300;
    expectRoundTrip(las, layoutOf(1, 0, items), std::string(f) + ", v1 items, compressor 1");
    expectRoundTrip(las, layoutOf(2, chunk, items), std::string(f) + ", v1 items, compressor 2, chunks of " + std::to_string(chunk));
    expectRoundTrip(las, layoutOf(1, 0, pointwiseItems(format, extra, 2)), std::string(f) + ", v2 items, compressor 1");
  }
}

// GPS times that take every code of GPSTIME11 versions 1 and 2: unchanged, regular, multiples
// (2-9, 10-49, 50-508, >= 509), smaller differences (multiple 0), negative ones, 64-bit jumps and
// (version 2) returns to an earlier sequence; on point-time's format-1 records.
TEST(LazPointwise, GpsTimeCodesDecode) {
  TG_REQUIRE_SHARED(las, "laz_samples/point-time.las");
  const std::string f = readFile(las);
  std::string records = lasPointRecords(f);
  const std::size_t n = records.size() / 28;
  ASSERT_GT(n, 1000u);
  double t = 250000.0, other = 9.5e8;
  const double step = 1e-5;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t phase = i % 40;
    if (phase < 5) t += step;                              // regular
    else if (phase < 7) { /* unchanged */ }
    else if (phase == 7) t += 3 * step;                    // multiple 3
    else if (phase == 8) t += 20 * step;                   // 10-49
    else if (phase == 9) t += 300 * step;                  // 50-508
    else if (phase == 10) t += 5000 * step;                // >= 509
    else if (phase == 11) t += 0.1 * step;                 // multiple 0
    else if (phase == 12) t -= 2 * step;                   // negative
    else if (phase == 13) std::swap(t, other);             // a 64-bit jump (to another sequence)
    else if (phase < 20) t += step * static_cast<double>(phase % 3 + 1);
    else if (phase == 20) std::swap(t, other);             // and back
    else t += step * (phase % 2 ? 1.0 : 1.5);
    std::memcpy(records.data() + i * 28 + 20, &t, 8);
  }
  for (const std::uint16_t v : {std::uint16_t{1}, std::uint16_t{2}}) {
    expectRoundTrip(f, layoutOf(1, 0, pointwiseItems(1, 0, v)), "GPS codes, v" + std::to_string(v) + " items, compressor 1", records);
    expectRoundTrip(f, layoutOf(2, 250, pointwiseItems(1, 0, v)), "GPS codes, v" + std::to_string(v) + " items, chunks of 250",
                    records);
  }
}

// Compressor 1's one stream longer than the reader's window (1 MiB): read through it, never whole.
TEST(LazPointwise, UnchunkedStreamIsReadThroughAWindow) {
  TG_REQUIRE_SHARED(autzen, "laz_samples/autzen_trim.las");
  const std::string las = readFile(autzen), rec = lasPointRecords(las);
  const std::string records = rec + rec + rec;  // 330,000 points
  const std::string laz = lazFromLas(las, layoutOf(1, 0, pointwiseItems(3, 0, 1)), records);
  ASSERT_GT(laz.size(), 3u << 19);  // 1.5 MiB: the window slides
  std::size_t largest = 0;
  EXPECT_EQ(firstDifference(decodeRecords(laz, 4096, &largest), records, 34), "");
  EXPECT_LE(largest, (1u << 20) + 64) << "the stream was not read through the window";
  std::cout << "[ window ] " << records.size() / 34 << " points, " << laz.size() << " bytes, largest read " << largest << "\n";
}

// How often each way of coding a wave packet's byte offset occurs (same, after the last packet,
// a 32-bit difference, 64 bits): all four, so the test exercises every one.
std::array<std::size_t, 4> offsetKinds(const std::string& records, std::size_t rl, std::size_t at) {
  std::array<std::size_t, 4> k{};
  for (std::size_t i = 1; i < records.size() / rl; ++i) {
    const auto o = getAt<std::uint64_t>(records, i * rl + at + 1), last = getAt<std::uint64_t>(records, (i - 1) * rl + at + 1);
    const auto d = static_cast<std::int64_t>(o - last);
    const auto size = getAt<std::int32_t>(records, (i - 1) * rl + at + 9);
    ++k[d != static_cast<std::int32_t>(d) ? 3 : d == 0 ? 0 : d == size ? 1 : 2];
  }
  return k;
}

TEST(LazPointwise, WavePacketsOfFormats4And5Decode) {
  TG_REQUIRE_SHARED(autzen, "laz_samples/autzen_trim.las");
  const std::string las = readFile(autzen), f3 = lasPointRecords(las);
  for (const auto& [format, extra] : {std::pair{4, 0}, std::pair{5, 2}}) {
    const std::string records = withWavePackets(f3, format, static_cast<std::uint16_t>(extra));
    const auto rl = static_cast<std::uint16_t>((format == 4 ? 57 : 63) + extra);
    ASSERT_EQ(records.size(), 110000u * rl);
    const auto kinds = offsetKinds(records, rl, format == 4 ? 28 : 34);
    for (std::size_t k = 0; k < 4; ++k) EXPECT_GT(kinds[k], 0u) << "offset kind " << k;
    const std::string name = "format " + std::to_string(format) + (extra ? " + 2 extra bytes" : "");
    const auto x = static_cast<std::uint16_t>(extra);
    expectRoundTrip(las, layoutOf(1, 0, pointwiseItems(format, x, 1)), name + ", v1 items, compressor 1", records, format, rl);
    expectRoundTrip(las, layoutOf(2, 5000, pointwiseItems(format, x, 1)), name + ", v1 items, chunks of 5000", records, format, rl);
    expectRoundTrip(las, layoutOf(2, 5000, pointwiseItems(format, x, 2)), name + ", v2 items + WAVEPACKET13 v1, chunks of 5000",
                    records, format, rl);
    // laz-rs labels WAVEPACKET13 version 2 (the same coding as LASzip's version 1)
    auto lazrs = pointwiseItems(format, x, 2);
    for (auto& it : lazrs)
      if (it.type == 9) it.version = 2;
    expectRoundTrip(las, layoutOf(2, 5000, lazrs), name + ", v2 items + WAVEPACKET13 labelled v2 (laz-rs)", records, format, rl);
  }
}

TEST(LazPointwise, DamagedUnchunkedStreamsNameTheFileAndTheStream) {
  const std::vector<std::string> seeds = pointwiseSeeds();
  if (seeds.empty()) GTEST_SKIP() << "laz_samples not in the shared data";
  const std::string& one = seeds[0];  // point10, compressor 1
  EXPECT_EQ(errorOfRead(one, "p.laz"), "");
  // cut in the middle of the stream: it runs past its end
  const std::string cut = errorOfRead(one.substr(0, one.size() * 2 / 3), "p.laz");
  EXPECT_NE(cut.find("'p.laz'"), std::string::npos) << cut;
  EXPECT_NE(cut.find("the point stream (unchunked, compressor 1) is damaged"), std::string::npos) << cut;
  // cut before the first point's end
  const auto pointOffset = getAt<std::uint32_t>(one, 96);
  const std::string first = errorOfRead(one.substr(0, pointOffset + 10), "p.laz");
  EXPECT_NE(first.find("does not hold the first point"), std::string::npos) << first;
  // more points declared than the stream holds
  std::string more = one;
  putAt<std::uint32_t>(more, 107, getAt<std::uint32_t>(one, 107) * 4);
  const std::string m = errorOfRead(more, "p.laz");
  EXPECT_NE(m.find("the point stream (unchunked, compressor 1) is damaged"), std::string::npos) << m;
}

// What stays unread is refused clearly, naming the item and its version.
TEST(LazPointwise, UnreadVariantsAreClearErrors) {
  const std::vector<std::string> seeds = pointwiseSeeds();
  if (seeds.empty()) GTEST_SKIP() << "laz_samples not in the shared data";
  const std::string& f = seeds[2];  // format 5: POINT10, GPSTIME11, RGB12 v2, WAVEPACKET13 v1, BYTE v2
  std::size_t body = getAt<std::uint16_t>(f, 94);
  while (getAt<std::uint16_t>(f, body + 18) != 22204) body += 54 + getAt<std::uint16_t>(f, body + 20);
  body += 54;
  const auto with = [&](std::size_t at, std::uint16_t v) {
    std::string s = f;
    putAt<std::uint16_t>(s, at, v);
    return s;
  };
  const std::size_t item = body + 34;
  for (const auto& [bytes, what] :
       {std::pair{with(item + 4, 4), "POINT10 version 4 (20 bytes) of the point-wise compressor is not read"},
        std::pair{with(item + 18 + 4, 3), "WAVEPACKET13 version 3 (29 bytes) of the point-wise compressor is not read"},
        std::pair{with(item + 6, 20), "item type 20 version 2"}, std::pair{with(item + 18, 12), "RGBNIR14 version 1"},
        std::pair{with(body, 4), "LASzip compressor 4 is not read"}}) {
    const std::string err = errorOfRead(bytes, "p.laz");
    EXPECT_NE(err.find("'p.laz'"), std::string::npos) << err;
    EXPECT_NE(err.find(what), std::string::npos) << err;
  }
}

}  // namespace
}  // namespace tg::test
