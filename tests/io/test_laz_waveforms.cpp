// Layered LAZ with wave packets (LAS 1.4 point formats 9 and 10), which no file in
// ../shared/data has and no tool here writes: made from the IGN LiDAR HD file (format 8: POINT14,
// RGBNIR14, BYTE14) by taking its chunks apart and adding a WAVEPACKET14 layer, coded by the
// tests' encoder (laz_layered_encoder.hpp) as LASzip's writer codes it, for wave packets chosen here
// (every kind of offset step: the same packet, the next one, a 32-bit jump, a raw 64-bit offset).
// Format 10 keeps every layer of the file; format 9 drops its RGB and NIR layers (layers are
// separate streams). The reader must give the IGN twin's records with the wave packets in their
// place, every byte, and skip the wave layer when it is not wanted.
#include <gtest/gtest.h>

#include <array>

#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_encoder.hpp"
#include "laz_layered_encoder.hpp"
#include "laz_mutants.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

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
    // the wave layer, coded in the scanner channel contexts POINT14 hands on (laz_layered_encoder.hpp)
    const auto point14 = makeLayeredItemEncoder({10, 30, 3}), wave = makeLayeredItemEncoder({13, 29, 3});
    std::uint32_t context = 0;
    auto w = wavePacket(i, offset, lastSize);
    point14->init(first, context);
    wave->init(w.data(), context);
    c.first = reshape(first, w);
    made.records += c.first;
    for (std::uint32_t p = 1; p < c.count; ++p) {
      const auto* rec = reinterpret_cast<const unsigned char*>(twin.data() + (i + p) * rl);
      made.channelSwitches += ((rec[15] ^ rec[15 - rl]) & 0x30) != 0 ? 1 : 0;
      w = wavePacket(i + p, offset, lastSize);
      context = 0;
      point14->write(rec, context);
      wave->write(w.data(), context);
      made.records += reshape(rec, w);
    }
    std::string layer = c.count > 1 ? wave->layers().front() : std::string();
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
    const std::string got = decodeLazRecords(made.laz);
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
    const std::string skipped = decodeLazRecords(made.laz, noWaves);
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
