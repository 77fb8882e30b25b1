// The tests' LAZ encoder (laz_encoder.hpp), which makes the LAZ files no tool here can write:
// its streams decode back through io::laz::ArithDecoder to what was coded (adaptive bit and
// symbol models, raw bits, integers of 1-32 bits in several contexts), and it writes the chunk
// tables of the real LAZ files in ../shared/data byte for byte as LASzip wrote them, so its coder
// and integer compressor are LASzip's.
#include <gtest/gtest.h>

#include <random>

#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_encoder.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

using io::laz::ArithDecoder;
using io::laz::ArithEncoder;
using io::laz::BitModel;
using io::laz::IntegerCompressor;
using io::laz::IntegerDecompressor;
using io::laz::SymbolModel;

struct Op {
  int kind;  // 0 bit, 1 symbol (model m), 2 raw bits, 3 integer (context c)
  std::uint32_t a, b;
  std::int32_t pred, value;
};

TEST(LazEncoder, StreamsDecodeToWhatWasCoded) {
  std::mt19937 rng(17);
  const std::uint32_t alphabets[] = {2, 5, 16, 17, 256, 2048};
  std::vector<Op> ops;
  for (int i = 0; i < 60000; ++i) {
    const int kind = static_cast<int>(rng() % 4);
    Op o{kind, 0, 0, 0, 0};
    if (kind == 0) o.a = (rng() % 10) < 8 ? 0u : 1u;  // skewed: the model adapts
    if (kind == 1) {
      o.b = static_cast<std::uint32_t>(rng() % std::size(alphabets));
      const std::uint32_t n = alphabets[o.b];
      o.a = (rng() % 4) != 0 ? static_cast<std::uint32_t>(rng() % 3) % n : static_cast<std::uint32_t>(rng() % n);
    }
    if (kind == 2) {
      o.b = 1 + static_cast<std::uint32_t>(rng() % 32);
      o.a = static_cast<std::uint32_t>(rng()) & (o.b == 32 ? 0xffffffffu : (1u << o.b) - 1);
    }
    if (kind == 3) {
      o.b = static_cast<std::uint32_t>(rng() % 3);
      o.pred = static_cast<std::int32_t>(rng() % 100000) - 50000;
      const int spread = 1 << (rng() % 24);
      o.value = o.pred + static_cast<std::int32_t>(rng() % static_cast<std::uint32_t>(2 * spread)) - spread;
    }
    ops.push_back(o);
  }
  ArithEncoder enc;
  BitModel eb;
  std::vector<SymbolModel> es;
  for (const std::uint32_t n : alphabets) es.emplace_back(n);
  IntegerCompressor ic(enc, 32, 3), ic16(enc, 16, 1);
  for (const Op& o : ops) {
    if (o.kind == 0) enc.encodeBit(eb, o.a);
    if (o.kind == 1) enc.encodeSymbol(es[o.b], o.a);
    if (o.kind == 2) enc.writeBits(o.b, o.a);
    if (o.kind == 3) ic.compress(o.pred, o.value, o.b);
    if (o.kind == 3) ic16.compress(o.pred & 0xffff, o.value & 0xffff);
  }
  std::string s = enc.done();
  const std::size_t n = s.size();
  s.append(ArithDecoder::kPadding, '\0');
  ArithDecoder dec;
  dec.setInput(reinterpret_cast<const unsigned char*>(s.data()), n);
  dec.init();
  BitModel db;
  std::vector<SymbolModel> ds;
  for (const std::uint32_t a : alphabets) ds.emplace_back(a);
  IntegerDecompressor id(dec, 32, 3), id16(dec, 16, 1);
  std::size_t wrong = 0;
  for (const Op& o : ops) {
    if (o.kind == 0) wrong += dec.decodeBit(db) != o.a;
    if (o.kind == 1) wrong += dec.decodeSymbol(ds[o.b]) != o.a;
    if (o.kind == 2) wrong += dec.readBits(o.b) != o.a;
    if (o.kind == 3) wrong += id.decompress(o.pred, o.b) != o.value;
    if (o.kind == 3) wrong += id16.decompress(o.pred & 0xffff) != (o.value & 0xffff);
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(dec.overrun(), 0u) << "the decoder read past the stream's " << n << " bytes";
  // compressed: the skewed bits and small symbols take fewer bytes than their raw form
  EXPECT_LT(n, 60000u * 4);
}

// Every LAZ of the shared data with points: the chunk table from the reader's chunk sizes,
// encoded again, equals the file's bytes.
TEST(LazEncoder, WritesTheChunkTablesOfRealFilesAsLaszip) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  std::vector<std::filesystem::path> files;
  for (const char* f : {"autzen_trim.laz", "1815.laz", "extrabytes.laz", "point-color-time.las.laz", "point-color.las.laz",
                        "point-time.las.laz", "point10.las.laz", "point-time-1.4.las.laz"})
    files.push_back(dir / f);
  const std::filesystem::path ign = dir.parent_path() / "ign_lidarhd/lidarhd_870000_6618000_subset.laz";
  if (std::filesystem::exists(ign)) files.push_back(ign);
  int checked = 0;
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    ASSERT_TRUE(std::filesystem::exists(f));
    const std::string z = readFile(f);
    io::LasMemoryBytes m(z.data(), z.size());
    const io::LasHeader h = io::readLasHeader(m, f.string());
    io::LazPointReader r(m, h, f.string());
    const auto table = static_cast<std::size_t>(getAt<std::int64_t>(z, h.pointOffset));
    const io::LazVlr vlr = io::parseLazVlr(h.laszip, f.string());
    std::vector<std::uint32_t> points, bytes;
    for (std::size_t c = 0; c < r.chunkCount(); ++c) {
      if (vlr.chunkSize == 0xffffffffu) points.push_back(static_cast<std::uint32_t>(r.chunkPoints(c)));
      const std::uint64_t end = c + 1 < r.chunkCount() ? r.chunkStart(c + 1) : table;
      bytes.push_back(static_cast<std::uint32_t>(end - r.chunkStart(c)));
    }
    ASSERT_GT(bytes.size(), 0u);
    // LASzip 3 ends a stream with zero bytes up to 4 after the last symbol, LASzip 2 with 3
    const std::string ours = chunkTable(points, bytes), ours2 = chunkTable(points, bytes, ArithEncoder::Tail::Laszip2);
    const std::string theirs = z.substr(table, std::max(ours.size(), ours2.size()));
    const bool same = theirs.substr(0, ours.size()) == ours || theirs.substr(0, ours2.size()) == ours2;
    EXPECT_TRUE(same) << bytes.size() << " chunks, " << ours.size() << " bytes";
    checked += same ? 1 : 0;
  }
  EXPECT_EQ(checked, static_cast<int>(files.size()));
}

}  // namespace
}  // namespace tg::test
