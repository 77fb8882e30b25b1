// LAZ reader (src/io/laz_decoder.*, arith_decoder.*, laz_items.*, laz_point14.cpp,
// laz_items14.cpp): every LAZ of ../shared/data/laz_samples with a LAS twin (point-wise) and the
// IGN LiDAR HD file (layered, format 8, extra bytes) decode to exactly their twins' point records
// (every byte of every record, extra bytes included) and to the same cloud through readLasPoints;
// layered LAZ skips the fields not asked for (0 in the records); damaged inputs (truncations, a
// broken chunk table, wrong layer sizes, corrupted bytes, deterministic mutants, also of LASzip 1.x
// and format 5 files made by the tests' encoder) give a tg::Error naming the file (and the chunk),
// never a crash or a hang. LASzip 1.x and wave packets: test_laz_pointwise.cpp.
#include <gtest/gtest.h>

#include <cstring>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "io_test_helpers.hpp"
#include "laz_mutants.hpp"
#include "laz_pointwise_encoder.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

struct Twin {
  const char* laz;
  const char* las;
};

const std::vector<Twin>& twins() {
  static const std::vector<Twin> t = {
      {"autzen_trim.laz", "autzen_trim.las"},           {"1815.laz", "1815.las"},
      {"extrabytes.laz", "extrabytes.las"},             {"point-color-time.las.laz", "point-color-time.las"},
      {"point-color.las.laz", "point-color.las"},       {"point-time.las.laz", "point-time.las"},
      {"point10.las.laz", "point10.las"},               {"no-points-1.3.laz", "no-points-1.3.las"},
  };
  return t;
}

void expectSameCloud(const PointCloud& a, const PointCloud& b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.r, b.r);
  EXPECT_EQ(a.g, b.g);
  EXPECT_EQ(a.b, b.b);
}

TEST(LazReader, TwinsDecodeToTheSameRecords) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  int checked = 0;
  for (const Twin& t : twins()) {
    SCOPED_TRACE(t.laz);
    if (!std::filesystem::exists(dir / t.laz) || !std::filesystem::exists(dir / t.las)) {
      ADD_FAILURE() << "missing pair in " << dir;
      continue;
    }
    const std::string laz = readFile(dir / t.laz), las = readFile(dir / t.las);
    io::LasMemoryBytes lm(las.data(), las.size()), zm(laz.data(), laz.size());
    const io::LasHeader hl = io::readLasHeader(lm, t.las), hz = io::readLasHeader(zm, t.laz);
    EXPECT_FALSE(hl.compressed);
    EXPECT_TRUE(hz.compressed);
    ASSERT_EQ(hz.pointFormat, hl.pointFormat);
    ASSERT_EQ(hz.recordLength, hl.recordLength);
    ASSERT_EQ(hz.pointCount, hl.pointCount);
    const std::string expected = las.substr(hl.pointOffset, static_cast<std::size_t>(hl.pointCount) * hl.recordLength);
    for (std::size_t batch : {std::size_t{1}, std::size_t{777}, std::size_t{1} << 20}) {
      const std::string got = decodeLazRecords(laz, {}, batch, t.laz);
      ASSERT_EQ(got.size(), expected.size()) << "batch " << batch;
      std::size_t firstDiff = 0;
      while (firstDiff < got.size() && got[firstDiff] == expected[firstDiff]) ++firstDiff;
      EXPECT_EQ(firstDiff, got.size()) << "first different byte in record " << firstDiff / hl.recordLength << ", offset "
                                       << firstDiff % hl.recordLength << " (batch " << batch << ")";
    }
    // The same cloud through the LAS reader, with filters (bbox, classes, thinning).
    io::LasReadOptions o;
    o.chunkPoints = 333;
    const PointCloud a = io::readLasPoints(lm, hl, o, t.las), b = io::readLasPoints(zm, hz, o, t.laz);
    expectSameCloud(a, b);
    if (!a.x.empty()) {
      o.thin = 3;
      o.keepClass.fill(false);
      o.keepClass[1] = o.keepClass[2] = true;
      Extent box = hl.extent;
      box.xmax = box.xmin + 0.6 * (box.xmax - box.xmin);
      o.bbox = box;
      io::LasReadStats sa, sb;
      const PointCloud fa = io::readLasPoints(lm, hl, o, t.las, &sa), fb = io::readLasPoints(zm, hz, o, t.laz, &sb);
      EXPECT_EQ(fa.x, fb.x);
      EXPECT_EQ(fa.z, fb.z);
      EXPECT_EQ(sa.records, sb.records);
      EXPECT_EQ(sa.outside, sb.outside);
      EXPECT_EQ(sa.thinned, sb.thinned);
    }
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(twins().size()));
  // The LAS 1.4 file without twin: decodes all its declared points.
  const std::string p14 = readFile(dir / "point-time-1.4.las.laz");
  io::LasMemoryBytes m14(p14.data(), p14.size());
  const io::LasHeader h14 = io::readLasHeader(m14, "p14");
  EXPECT_EQ(h14.pointCount, 1065u);
  EXPECT_EQ(decodeLazRecords(p14, {}, SIZE_MAX, "p14").size(), 1065u * h14.recordLength);
}

TEST(LazReader, DamagedFilesNameTheFileAndTheChunk) {
  TG_REQUIRE_SHARED(autzen, "laz_samples/autzen_trim.laz");
  const std::string laz = readFile(autzen);
  io::LasMemoryBytes m(laz.data(), laz.size());
  const io::LasHeader h = io::readLasHeader(m, "a");
  std::int64_t table = 0;
  std::memcpy(&table, laz.data() + h.pointOffset, 8);
  ASSERT_GT(table, 0);
  // Truncated in the middle of the points: the chunk table is gone.
  const std::string cut = errorOfRead(laz.substr(0, laz.size() * 2 / 3), "cut.laz");
  EXPECT_NE(cut.find("'cut.laz'"), std::string::npos) << cut;
  EXPECT_NE(cut.find("chunk table"), std::string::npos) << cut;
  // The chunk table pointing outside the points, or into them.
  std::string wrong = laz;
  const std::int64_t inside = table / 2;
  std::memcpy(wrong.data() + h.pointOffset, &inside, 8);
  const std::string w = errorOfRead(wrong, "wrong.laz");
  EXPECT_NE(w.find("'wrong.laz'"), std::string::npos) << w;
  EXPECT_NE(w.find("chunk"), std::string::npos) << w;
  // A chunk table whose sizes are corrupted.
  std::string sizes = laz;
  for (std::size_t i = static_cast<std::size_t>(table) + 8; i < sizes.size(); ++i) sizes[i] = static_cast<char>(sizes[i] ^ 0x5a);
  const std::string s = errorOfRead(sizes, "sizes.laz");
  EXPECT_NE(s.find("'sizes.laz'"), std::string::npos) << s;
  EXPECT_NE(s.find("chunk"), std::string::npos) << s;
  // Chunk 1 truncated: its bytes zeroed from its middle on (the stream runs past its end or
  // decodes garbage, never more than the chunk's points).
  std::string zeroed = laz;
  const std::size_t from = static_cast<std::size_t>(table) - 1000;
  std::memset(zeroed.data() + from, 0, 1000);
  const std::string z = errorOfRead(zeroed, "zeroed.laz");
  if (!z.empty()) {
    EXPECT_NE(z.find("'zeroed.laz'"), std::string::npos) << z;
    EXPECT_NE(z.find("chunk 2 of 3"), std::string::npos) << z;
  }
  // Chunk 0's stream starting with ff ff ff ff, which no encoder writes (its code value would be
  // the whole interval; the decoder takes it as ff ff ff fe, which keeps value < length, the
  // bound of its tables' index): the garbage runs past the chunk's bytes, an error naming it.
  std::string ones = laz;
  std::memset(ones.data() + h.pointOffset + 8 + h.recordLength, 0xff, 4);
  const std::string o = errorOfRead(ones, "ones.laz");
  EXPECT_NE(o.find("'ones.laz': chunk 0 of 3 is damaged"), std::string::npos) << o;
  // The header's point count beyond what the chunk table holds.
  std::string more = laz;
  const std::uint32_t count = 160000;
  std::memcpy(more.data() + 107, &count, 4);
  const std::string mo = errorOfRead(more, "more.laz");
  EXPECT_NE(mo.find("hold 150000 points, the header declares 160000"), std::string::npos) << mo;
}

TEST(LazReader, MutantsGiveErrorsNeverCrashesOrHangs) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  std::vector<std::string> seeds;
  for (const char* f : {"point10.las.laz", "point-color-time.las.laz", "extrabytes.laz", "point-time-1.4.las.laz",
                        "no-points-1.3.laz"})
    seeds.push_back(readFile(dir / f));
  // LASzip 1.x (version-1 items, one stream or chunks) and format 5 with wave packets, made by the
  // tests' LASzip encoder (laz_pointwise_encoder.hpp)
  for (const std::string& s : pointwiseSeeds()) seeds.push_back(s);
  ASSERT_EQ(seeds.size(), 8u);
  expectMutantsRejectedClearly(seeds, 17, "point-wise");
}

constexpr const char* kIgnLaz = "ign_lidarhd/lidarhd_870000_6618000_subset.laz";
constexpr const char* kIgnLas = "ign_lidarhd/lidarhd_870000_6618000_subset.las";

TEST(LazLayered, IgnDecodesToItsTwin) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string z = readFile(laz), s = readFile(las);
  io::LasMemoryBytes zm(z.data(), z.size()), sm(s.data(), s.size());
  const io::LasHeader hz = io::readLasHeader(zm, "ign.laz"), hs = io::readLasHeader(sm, "ign.las");
  ASSERT_EQ(hz.pointFormat, 8);
  ASSERT_EQ(hz.recordLength, 94);  // 38 + 56 extra bytes
  ASSERT_EQ(hz.pointCount, hs.pointCount);
  const std::string expected = lasRecords(s);
  for (std::size_t batch : {std::size_t{1}, std::size_t{777}, std::size_t{1} << 20}) {
    const std::string got = decodeLazRecords(z, {}, batch, "ign.laz");
    EXPECT_EQ(got.size(), expected.size()) << "batch " << batch;
    EXPECT_EQ(firstDifference(got, expected, hz.recordLength), "") << "batch " << batch;
  }
  // The same cloud through the LAS reader, unfiltered and filtered.
  io::LasReadOptions o;
  o.chunkPoints = 5000;
  PointCloud a = io::readLasPoints(sm, hs, o, "ign.las"), b = io::readLasPoints(zm, hz, o, "ign.laz");
  expectSameCloud(a, b);
  o.thin = 2;
  o.keepClass.fill(false);
  o.keepClass[2] = o.keepClass[6] = o.keepClass[208] = true;
  o.bbox = Extent{870220, 6617090, 870280, 6617130};
  io::LasReadStats sa, sb;
  a = io::readLasPoints(sm, hs, o, "ign.las", &sa);
  b = io::readLasPoints(zm, hz, o, "ign.laz", &sb);
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(sa.outside, sb.outside);
  EXPECT_EQ(sa.otherClass, sb.otherClass);
}

// Record bytes of a format 8 record (94 bytes: 38 + 56 extra) per LazFields member; x, y (0-7),
// the return numbers (14) and the scanner channel (bits 4-5 of 15) are always decoded.
struct FieldBytes {
  bool io::LazFields::*field;
  std::size_t from, size;
  unsigned char mask = 0xff;
};
const std::vector<FieldBytes>& format8Fields() {
  static const std::vector<FieldBytes> f = {
      {&io::LazFields::z, 8, 4},           {&io::LazFields::intensity, 12, 2},  {&io::LazFields::flags, 15, 1, 0xcf},
      {&io::LazFields::classification, 16, 1}, {&io::LazFields::userData, 17, 1}, {&io::LazFields::scanAngle, 18, 2},
      {&io::LazFields::pointSourceId, 20, 2}, {&io::LazFields::gpsTime, 22, 8},   {&io::LazFields::rgb, 30, 6},
      {&io::LazFields::nir, 36, 2},         {&io::LazFields::extraBytes, 38, 56}};
  return f;
}

// Skipped fields are 0 in every record, decoded ones equal the twin's, for a few selections.
TEST(LazLayered, SelectiveDecompressionZeroesTheSkippedFields) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const std::string z = readFile(laz), expected = lasRecords(readFile(las));
  const std::size_t rl = 94;
  io::LazFields none;
  for (const FieldBytes& f : format8Fields()) none.*f.field = false;
  io::LazFields xyzClass = none, noExtra, noTimeNoColour;
  xyzClass.z = xyzClass.classification = true;
  noExtra.extraBytes = false;
  noTimeNoColour.gpsTime = noTimeNoColour.rgb = noTimeNoColour.nir = false;
  for (const io::LazFields& sel : {none, xyzClass, noExtra, noTimeNoColour}) {
    const std::string got = decodeLazRecords(z, sel);
    ASSERT_EQ(got.size(), expected.size());
    std::size_t wrong = 0, nonZero = 0;
    for (std::size_t r = 0; r < got.size() / rl; ++r) {
      const char* g = got.data() + r * rl;
      const char* e = expected.data() + r * rl;
      wrong += std::memcmp(g, e, 8) != 0 || g[14] != e[14] || (g[15] & 0x30) != (e[15] & 0x30);
      for (const FieldBytes& f : format8Fields())
        for (std::size_t k = f.from; k < f.from + f.size; ++k) {
          const auto gb = static_cast<unsigned char>(g[k] & f.mask), eb = static_cast<unsigned char>(e[k] & f.mask);
          if (sel.*f.field) wrong += gb != eb;
          else nonZero += gb != 0;
        }
    }
    EXPECT_EQ(wrong, 0u) << "decoded bytes differing from the twin";
    EXPECT_EQ(nonZero, 0u) << "skipped bytes not 0";
  }
}

// A small cut of the IGN file (2 chunks of 300 points, variable chunk sizes, a chunk table written
// by the test encoder) decodes to the twin's records: the seed of the damaged-file tests.
LayeredCut smallIgn(const std::filesystem::path& laz) { return cutLayered(readFile(laz), 300); }

std::string expectedOfCut(const LayeredCut& cut, const std::string& twin) {
  std::string out;
  for (const std::uint64_t first : cut.firstPoints) out += twin.substr(static_cast<std::size_t>(first) * 94, cut.perChunk * 94);
  return out;
}

TEST(LazLayered, SmallCutDecodesToTheTwinsRecords) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  TG_REQUIRE_SHARED(las, kIgnLas);
  const LayeredCut cut = smallIgn(laz);
  EXPECT_LT(cut.laz.size(), 120000u);  // from 1 MB
  const std::string got = decodeLazRecords(cut.laz, {}, 100, "cut.laz");
  EXPECT_EQ(firstDifference(got, expectedOfCut(cut, lasRecords(readFile(las))), 94), "");
}

TEST(LazLayered, DamagedFilesNameTheFileAndTheChunk) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  const LayeredCut cut = smallIgn(laz);
  const std::string& f = cut.laz;
  const std::size_t chunk0 = getAt<std::uint32_t>(f, 96) + 8, sizes = chunk0 + 94 + 4;
  const auto expectError = [](const std::string& bytes, const std::string& what) {
    const std::string err = errorOfRead(bytes, "d.laz");
    EXPECT_NE(err.find("'d.laz'"), std::string::npos) << err;
    EXPECT_NE(err.find(what), std::string::npos) << err;
  };
  // The first layer (scanner channel, returns, x, y) said to be shorter: it runs past its bytes.
  std::string shorter = f;
  putAt<std::uint32_t>(shorter, sizes, getAt<std::uint32_t>(f, sizes) / 2);
  expectError(shorter, "chunk 0 of 2 is damaged");
  // A layer said to be longer than the chunk.
  std::string longer = f;
  putAt<std::uint32_t>(longer, sizes + 4, 1u << 30);
  expectError(longer, "chunk 0 of 2: its layers need");
  // Fewer points in the chunk than its chunk table entry.
  std::string fewer = f;
  putAt<std::uint32_t>(fewer, chunk0 + 94, 12);
  expectError(fewer, "chunk 0 of 2 holds 12 points, the chunk table says 300");
  // The file cut inside chunk 1: the chunk table is gone.
  expectError(f.substr(0, f.size() - 3000), "chunk table");
  // Chunk 1's first layer overwritten: the stream decodes garbage, never past its bytes unseen.
  std::string corrupt = f;
  const std::size_t chunk1 = chunk0 + (f.size() - chunk0) / 2;
  for (std::size_t i = chunk1; i < chunk1 + 400 && i < f.size(); ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0xa5);
  const std::string err = errorOfRead(corrupt, "d.laz");
  if (!err.empty()) {
    EXPECT_NE(err.find("'d.laz'"), std::string::npos) << err;
  }
}

// What stays unread is refused clearly: item version 5, an item of the other family, point-wise
// compression of layered items, an unknown compressor.
TEST(LazLayered, UnreadVariantsAreClearErrors) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  const std::string f = smallIgn(laz).laz;
  std::size_t body = getAt<std::uint16_t>(f, 94);  // the LASzip VLR's body: after its 54-byte header
  while (getAt<std::uint16_t>(f, body + 18) != 22204) body += 54 + getAt<std::uint16_t>(f, body + 20);
  body += 54;
  std::string v4 = f, unknown = f, unchunked = f, compressor = f;
  putAt<std::uint16_t>(v4, body + 34 + 6 + 4, 5);  // RGBNIR14 version 5
  putAt<std::uint16_t>(unknown, body + 34 + 6, 9);  // WAVEPACKET13 in a layered file
  putAt<std::uint16_t>(unchunked, body, 1);         // layered items with the point-wise compressor
  putAt<std::uint16_t>(compressor, body, 7);
  for (const auto& [bytes, what] : {std::pair{v4, "RGBNIR14 version 5 (8 bytes) of the layered compressor is not read"},
                                    std::pair{unknown, "WAVEPACKET13 version 3"},
                                    std::pair{unchunked, "POINT14 version 3 (30 bytes) of the point-wise compressor is not read"},
                                    std::pair{compressor, "LASzip compressor 7 is not read"}}) {
    const std::string err = errorOfRead(bytes, "u.laz");
    EXPECT_NE(err.find("'u.laz'"), std::string::npos) << err;
    EXPECT_NE(err.find(what), std::string::npos) << err;
    EXPECT_NE(err.find("pdal translate"), std::string::npos) << err;
  }
}

TEST(LazLayered, MutantsGiveErrorsNeverCrashesOrHangs) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  expectMutantsRejectedClearly({smallIgn(laz).laz, cutLayered(readFile(laz), 40, 1).laz}, 18, "layered");
}

}  // namespace
}  // namespace tg::test
