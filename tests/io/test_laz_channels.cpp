// Layered LAZ with several scanner channels, items of versions 3 and 4 (laz_layered.hpp): the
// tests' layered encoder (laz_layered_encoder.hpp) first writes the shared IGN file (one channel)
// byte for byte as LASzip did, which proves it LASzip's; then it writes the IGN twin's records
// with the scanner channel rewritten into runs over 2-4 channels (returning to channels already
// used within a chunk, chunks starting on channel 2), as LASzip's version-3 and version-4 writers
// would, and the reader must give those records back, every byte (RGB, NIR, the 56 extra bytes,
// wave packets); the two versions differ after POINT14, and the test sees it.
#include <gtest/gtest.h>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_layered_encoder.hpp"
#include "laz_mutants.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

constexpr const char* kIgnLaz = "ign_lidarhd/lidarhd_870000_6618000_subset.laz";
constexpr const char* kIgnLas = "ign_lidarhd/lidarhd_870000_6618000_subset.las";

// `records` (of `rl` bytes) with the scanner channel rewritten into runs of 1-40 points over
// `channels` channels, the first run on `first`, each next run on another channel (so runs
// come back to channels already used).
std::string withChannelRuns(std::string records, std::size_t rl, std::uint32_t channels, std::uint32_t first) {
  std::uint32_t state = 2024 + channels;
  const auto next = [&] {
    state = state * 1103515245u + 12345u;
    return state >> 16;
  };
  std::uint32_t ch = first, left = 0;
  for (std::size_t i = 0; i * rl < records.size(); ++i) {
    if (left == 0) {
      left = 1 + next() % 40;
      if (i > 0) ch = (ch + 1 + next() % (channels - 1)) % channels;
    }
    char& b = records[i * rl + 15];
    b = static_cast<char>((static_cast<unsigned char>(b) & 0xcfu) | (ch << 4));
    --left;
  }
  return records;
}

// The IGN records as point format 10: a wave packet (test_laz_waveforms' generator) after the
// RGB and NIR, then the extra bytes.
std::string withWaves(const std::string& records, std::size_t extra) {
  std::string out;
  std::uint64_t offset = 60;
  std::uint32_t lastSize = 0;
  for (std::size_t i = 0; i * (38 + extra) < records.size(); ++i) {
    const std::size_t at = i * (38 + extra);
    const auto w = wavePacket(i, offset, lastSize);
    out.append(records, at, 38);
    out.append(reinterpret_cast<const char*>(w.data()), w.size());
    out.append(records, at + 38, extra);
  }
  return out;
}

// A LAZ file of `records` (point format `format`, `rl` bytes), of `items` all of `version`, in
// variable chunks of `chunkPoints`, from the IGN file's header and VLRs.
struct Made {
  std::string laz;
  std::size_t channelSwitches = 0;
};
Made layeredFile(const Layered& ign, std::vector<io::LazItem> items, std::uint16_t version, int format, const std::string& records,
                 const std::vector<std::uint32_t>& chunkPoints) {
  Layered f = ign;
  std::uint16_t rl = 0;
  for (auto& it : items) {
    it.version = version;
    rl = static_cast<std::uint16_t>(rl + it.size);
  }
  f.items = items;
  f.variable = true;
  putAt<std::uint32_t>(f.vlrs[f.laszip], 54 + 12, 0xffffffffu);
  EncodedChunks e = encodeChunks(records, rl, items, chunkPoints);
  f.chunks = std::move(e.chunks);
  return {putTogether(std::move(f), format, rl), e.channelSwitches};
}

// `laz` with every LASzip item relabelled `version`.
std::string relabelled(std::string laz, std::uint16_t version) {
  std::size_t body = getAt<std::uint16_t>(laz, 94);
  while (getAt<std::uint16_t>(laz, body + 18) != 22204) body += 54 + getAt<std::uint16_t>(laz, body + 20);
  body += 54;
  for (std::size_t i = 0; i < getAt<std::uint16_t>(laz, body + 32); ++i) putAt<std::uint16_t>(laz, body + 34 + 6 * i + 4, version);
  return laz;
}

// The records of `laz` decoded 500 at a time until the end or an error (`error`).
std::string decodeUntilError(const std::string& laz, std::string& error) {
  io::LasMemoryBytes m(laz.data(), laz.size());
  const io::LasHeader h = io::readLasHeader(m, "test.laz");
  io::LazPointReader r(m, h, "test.laz");
  std::string out, batch(500 * std::size_t{h.recordLength}, '\0');
  try {
    while (std::size_t n = r.read(reinterpret_cast<unsigned char*>(batch.data()), 500)) out.append(batch, 0, n * h.recordLength);
  } catch (const Error& e) {
    error = e.what();
  }
  return out;
}

// Bytes of records of `rl` bytes that differ from `want`, and the records with a difference at
// [from, to) of the record.
std::pair<std::size_t, std::size_t> differences(const std::string& got, const std::string& want, std::size_t rl, std::size_t from,
                                                std::size_t to) {
  std::size_t bytes = 0, records = 0;
  for (std::size_t r = 0; r * rl < std::min(got.size(), want.size()); ++r) {
    std::size_t d = 0;
    for (std::size_t b = from; b < to; ++b) d += got[r * rl + b] != want[r * rl + b];
    bytes += d;
    records += d > 0;
  }
  return {bytes, records};
}

TEST(LazChannels, EncoderWritesTheIgnFileByteForByte) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string ign = readFile(laz), twin = lasRecords(readFile(las));
  const Layered f = takeApart(ign);
  std::vector<std::uint32_t> points;
  for (const auto& c : f.chunks) points.push_back(c.count);
  const EncodedChunks e = encodeChunks(twin, 94, f.items, points);
  EXPECT_EQ(e.channelSwitches, 0u);  // one scanner channel
  ASSERT_EQ(e.chunks.size(), f.chunks.size());
  std::size_t layers = 0, equal = 0, bytes = 0;
  for (std::size_t c = 0; c < f.chunks.size(); ++c) {
    EXPECT_EQ(e.chunks[c].first, f.chunks[c].first);
    EXPECT_EQ(e.chunks[c].count, f.chunks[c].count);
    ASSERT_EQ(e.chunks[c].layers.size(), f.chunks[c].layers.size());
    for (std::size_t l = 0; l < f.chunks[c].layers.size(); ++l) {
      ++layers;
      bytes += f.chunks[c].layers[l].size();
      const bool same = e.chunks[c].layers[l] == f.chunks[c].layers[l];
      equal += same;
      EXPECT_TRUE(same) << "chunk " << c << " layer " << l << ": " << e.chunks[c].layers[l].size() << " bytes, LASzip wrote "
                        << f.chunks[c].layers[l].size() << ", first difference at "
                        << firstDifference(e.chunks[c].layers[l], f.chunks[c].layers[l], 1);
    }
  }
  EXPECT_EQ(equal, layers);
  // the whole file: header, VLRs, chunks and chunk table as LASzip wrote them
  Layered g = f;
  g.chunks = e.chunks;
  const std::string again = putTogether(std::move(g), 8, 94);
  EXPECT_EQ(again.size(), ign.size());
  EXPECT_TRUE(again == ign) << "first difference at byte " << firstDifference(again, ign, 1);
  std::cout << "[ ign ] " << f.chunks.size() << " chunks, " << layers << " layers (" << bytes << " bytes), " << equal
            << " byte for byte; file of " << ign.size() << " bytes " << (again == ign ? "identical" : "different") << "\n";
}

struct Case {
  int format;
  std::uint32_t channels;
};

TEST(LazChannels, SeveralScannerChannelsDecodeAsVersions3And4WroteThem) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string ign = readFile(laz), twin = lasRecords(readFile(las));
  const Layered f = takeApart(ign);
  ASSERT_EQ(f.items.size(), 3u);  // POINT14, RGBNIR14, BYTE14 (56)
  const std::size_t extra = f.items[2].size;
  const std::vector<std::uint32_t> chunks = {7000, 13000, 20000, 30840};
  for (const Case k : {Case{8, 2}, Case{8, 4}, Case{10, 3}}) {
    std::vector<io::LazItem> items = f.items;
    std::string records = withChannelRuns(twin, 38 + extra, k.channels, 2);
    if (k.format == 10) {
      items.insert(items.begin() + 2, io::LazItem{13, 29, 3});
      records = withWaves(records, extra);
    }
    const std::size_t rl = records.size() / 70840;
    std::string decoded[2];
    for (const std::uint16_t version : {3, 4}) {
      SCOPED_TRACE("point format " + std::to_string(k.format) + ", " + std::to_string(k.channels) + " channels, version " +
                   std::to_string(version));
      const Made made = layeredFile(f, items, version, k.format, records, chunks);
      EXPECT_GT(made.channelSwitches, 70840u / 40);
      const std::string got = decodeLazRecords(made.laz);
      ASSERT_EQ(got.size(), records.size());
      EXPECT_EQ(firstDifference(got, records, rl), "");
      // read as the other version: POINT14 is the same, the items after it are not
      // (until a layer runs past its bytes, within the first chunk: an error naming the file)
      std::string otherError;
      const std::string other = decodeUntilError(relabelled(made.laz, version == 3 ? 4 : 3), otherError);
      EXPECT_GE(other.size(), 500 * rl);
      const auto [p14, p14Records] = differences(other, records, rl, 0, 30);
      const auto [rest, restRecords] = differences(other, records, rl, 30, rl);
      EXPECT_EQ(p14, 0u);
      EXPECT_GT(restRecords, other.size() / rl / 2) << rest << " bytes";
      if (!otherError.empty()) {
        EXPECT_NE(otherError.find("'test.laz'"), std::string::npos) << otherError;
      }
      // version 2 is read as 3 (LASzip: "version == 2 from lasproto"), but WAVEPACKET14
      if (version == 3 && k.format == 8) {
        EXPECT_TRUE(decodeLazRecords(relabelled(made.laz, 2)) == records);
      }
      // fields skipped: exactly their bytes are 0
      io::LazFields some;
      some.z = some.intensity = some.gpsTime = some.rgb = some.extraBytes = false;
      io::LazFields others;
      others.flags = others.userData = others.scanAngle = others.nir = others.classification = others.pointSourceId = false;
      others.wavePacket = false;
      for (const io::LazFields& fields : {some, others}) {
        std::string want = records;
        const auto zero = [&](bool on, std::size_t at, std::size_t n) {
          for (std::size_t r = 0; !on && r < 70840; ++r) std::fill_n(want.begin() + static_cast<std::ptrdiff_t>(r * rl + at), n, '\0');
        };
        zero(fields.z, 8, 4);
        zero(fields.intensity, 12, 2);
        zero(fields.classification, 16, 1);
        zero(fields.userData, 17, 1);
        zero(fields.scanAngle, 18, 2);
        zero(fields.pointSourceId, 20, 2);
        zero(fields.gpsTime, 22, 8);
        zero(fields.rgb, 30, 6);
        zero(fields.nir, 36, 2);
        if (k.format == 10) zero(fields.wavePacket, 38, 29);
        zero(fields.extraBytes, rl - extra, extra);
        for (std::size_t r = 0; !fields.flags && r < 70840; ++r) want[r * rl + 15] = static_cast<char>(want[r * rl + 15] & 0x30);
        EXPECT_EQ(firstDifference(decodeLazRecords(made.laz, fields), want, rl), "");
      }
      decoded[version - 3] = got;
      RecordProperty("switches_f" + std::to_string(k.format) + "_c" + std::to_string(k.channels), std::to_string(made.channelSwitches));
      std::cout << "[ channels ] format " << k.format << ", " << k.channels << " channels, version " << version << ": "
                << made.channelSwitches << " channel switches in " << chunks.size() << " chunks, " << made.laz.size()
                << " bytes; read as version " << (version == 3 ? 4 : 3) << ": " << restRecords << " records (" << rest
                << " bytes) of the first " << other.size() / rl << " differ after POINT14"
                << (otherError.empty() ? "" : ", then: " + otherError) << "\n";
    }
    EXPECT_EQ(decoded[0], decoded[1]);
  }
}

// Damaged multi-channel files (40 points of two chunks, versions 3 and 4): errors naming the
// file, never a crash or a hang.
TEST(LazChannels, MutantsGiveErrorsNeverCrashesOrHangs) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string ign = readFile(laz), twin = lasRecords(readFile(las));
  const Layered f = takeApart(ign);
  const std::string records = withChannelRuns(twin, 94, 4, 2);
  std::vector<std::string> seeds;
  for (const std::uint16_t version : {3, 4}) {
    const Made made = layeredFile(f, f.items, version, 8, records, {7000, 63840});
    const LayeredCut cut = cutLayered(made.laz, 40, 2);
    const std::string want = records.substr(0, 40 * 94) + records.substr(7000 * 94, 40 * 94);
    EXPECT_EQ(firstDifference(decodeLazRecords(cut.laz), want, 94), "") << "the cut reads";
    std::size_t switches = 0;
    for (std::size_t i = 1; i < 80; ++i) switches += i != 40 && ((want[i * 94 + 15] ^ want[i * 94 - 94 + 15]) & 0x30) != 0;
    EXPECT_GE(switches, 2u);
    seeds.push_back(cut.laz);
  }
  expectMutantsRejectedClearly(seeds, 23, "multi-channel layered");
}

}  // namespace
}  // namespace tg::test
