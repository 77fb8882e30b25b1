// COPC (src/io/copc.*, readLasPoints' node selection): no COPC sample is in ../shared/data and
// the npm `copc` package carries no test file, so a COPC file is built here from the shared IGN
// LAZ (layered, format 8): a cut of its two chunks (laz_test_helpers.hpp), each chunk made a
// hierarchy node whose key is the deepest octree cell holding all of its points, with the COPC
// info VLR first and the hierarchy EVLR after the chunk table. Read as LAZ it gives every point;
// with a bbox, only the nodes whose cubes intersect it are decoded and the points are exactly the
// bbox filter of the full decode.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "core/diagnostics.hpp"
#include "io/copc.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

namespace tg::test {
namespace {

constexpr const char* kIgnLaz = "ign_lidarhd/lidarhd_870000_6618000_subset.laz";

struct Key {
  std::int32_t d = 0, x = 0, y = 0, z = 0;
  bool operator==(const Key&) const = default;
};

struct Copc {
  std::string bytes;
  std::vector<Key> keys;           // per chunk
  std::vector<Extent> chunkBoxes;  // per chunk, of its points
  double cx = 0, cy = 0, cz = 0, half = 0;
};

void appendText(std::string& b, const std::string& s, std::size_t n) {
  std::string t = s;
  t.resize(n, '\0');
  b += t;
}

// `laz` (layered, variable chunks) made COPC: the info VLR inserted first, the hierarchy EVLR
// (one page: the root, and one node per chunk) appended.
Copc makeCopc(const std::string& laz) {
  Copc out;
  io::LasMemoryBytes m(laz.data(), laz.size());
  const io::LasHeader h = io::readLasHeader(m, "cut.laz");
  io::LazPointReader r(m, h, "cut.laz");
  std::vector<unsigned char> rec(h.recordLength);
  std::vector<std::array<double, 2>> zs;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t c = 0; c < r.chunkCount(); ++c) {
    Extent box;
    double zlo = 1e300, zhi = -1e300;
    for (std::uint64_t i = 0; i < r.chunkPoints(c); ++i) {
      EXPECT_EQ(r.read(rec.data(), 1), 1u);
      const io::LasPoint p = io::decodeLasRecord(rec.data(), h);
      box.expand(p.x, p.y);
      zlo = std::min(zlo, p.z);
      zhi = std::max(zhi, p.z);
    }
    out.chunkBoxes.push_back(box);
    zs.push_back({zlo, zhi});
    const double l[3] = {box.xmin, box.ymin, zlo}, u[3] = {box.xmax, box.ymax, zhi};
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], l[k]);
      hi[k] = std::max(hi[k], u[k]);
    }
  }
  // The cube: from the points' minimum corner, of the first half size (from just above the
  // largest half extent up) that puts the chunks in different cells.
  const double ext = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  for (double grow = 1; grow < 4 && (out.keys.empty() || out.keys[0] == out.keys[1]); grow += 0.125) {
    out.half = 0.5 * (ext + 1) * grow;
    out.cx = lo[0] - 0.5 + out.half;
    out.cy = lo[1] - 0.5 + out.half;
    out.cz = lo[2] - 0.5 + out.half;
    out.keys.clear();
    for (std::size_t c = 0; c < r.chunkCount(); ++c) {
      const Extent& box = out.chunkBoxes[c];
      Key best;
      for (std::int32_t d = 1; d <= 12; ++d) {  // the deepest cell holding the chunk's points
        const double side = 2 * out.half / std::ldexp(1.0, d);
        const auto cell = [&](double v, double base) { return static_cast<std::int32_t>(std::floor((v - base) / side)); };
        const double bx = out.cx - out.half, by = out.cy - out.half, bz = out.cz - out.half;
        const Key a{d, cell(box.xmin, bx), cell(box.ymin, by), cell(zs[c][0], bz)};
        const Key b{d, cell(box.xmax, bx), cell(box.ymax, by), cell(zs[c][1], bz)};
        if (!(a == b)) break;
        best = a;
      }
      out.keys.push_back(best);
    }
  }
  // The info VLR after the public header, as the first VLR.
  const auto headerSize = getAt<std::uint16_t>(laz, 94);
  const auto pointOffset = getAt<std::uint32_t>(laz, 96);
  std::string info(160, '\0');
  putAt<double>(info, 0, out.cx);
  putAt<double>(info, 8, out.cy);
  putAt<double>(info, 16, out.cz);
  putAt<double>(info, 24, out.half);
  putAt<double>(info, 32, 1.0);
  std::string vlr(2, '\0');
  appendText(vlr, "copc", 16);
  vlr += std::string(2, '\0') + std::string(2, '\0');
  putAt<std::uint16_t>(vlr, 18, 1);
  putAt<std::uint16_t>(vlr, 20, 160);
  appendText(vlr, "copc info", 32);
  const std::size_t shift = vlr.size() + info.size();  // 54 + 160
  std::string f = laz.substr(0, headerSize) + vlr + info + laz.substr(headerSize);
  putAt<std::uint32_t>(f, 96, static_cast<std::uint32_t>(pointOffset + shift));
  putAt<std::uint32_t>(f, 100, getAt<std::uint32_t>(f, 100) + 1);
  const std::size_t tableAt = pointOffset + shift;  // the chunk table offset moves with the data
  putAt<std::int64_t>(f, tableAt, getAt<std::int64_t>(f, tableAt) + static_cast<std::int64_t>(shift));
  // The hierarchy EVLR: the root node (no points) and the chunks' nodes.
  std::vector<std::uint64_t> starts;
  std::uint64_t at = tableAt + 8;
  for (std::size_t c = 0; c < r.chunkCount(); ++c) {
    starts.push_back(at);
    at += (c + 1 < r.chunkCount() ? r.chunkStart(c + 1) : getAt<std::int64_t>(laz, pointOffset)) - r.chunkStart(c);
  }
  std::string page;
  const auto entry = [&](const Key& k, std::uint64_t offset, std::int32_t bytes, std::int32_t points) {
    std::string e(32, '\0');
    putAt(e, 0, k.d);
    putAt(e, 4, k.x);
    putAt(e, 8, k.y);
    putAt(e, 12, k.z);
    putAt(e, 16, offset);
    putAt(e, 24, bytes);
    putAt(e, 28, points);
    page += e;
  };
  if (std::find(out.keys.begin(), out.keys.end(), Key{}) == out.keys.end()) entry(Key{}, 0, 0, 0);
  for (std::size_t c = 0; c < r.chunkCount(); ++c) {
    const std::uint64_t next = c + 1 < starts.size() ? starts[c + 1] : static_cast<std::uint64_t>(getAt<std::int64_t>(f, tableAt));
    entry(out.keys[c], starts[c], static_cast<std::int32_t>(next - starts[c]), static_cast<std::int32_t>(r.chunkPoints(c)));
  }
  const std::uint64_t evlrAt = f.size();
  std::string evlr(2, '\0');
  appendText(evlr, "copc", 16);
  evlr += std::string(2, '\0');
  putAt<std::uint16_t>(evlr, 18, 1000);
  evlr += std::string(8, '\0');
  putAt<std::uint64_t>(evlr, 20, page.size());
  appendText(evlr, "EPT hierarchy", 32);
  f += evlr + page;
  putAt<std::uint64_t>(f, headerSize + 54 + 40, evlrAt + 60);  // root page offset and size
  putAt<std::uint64_t>(f, headerSize + 54 + 48, page.size());
  putAt<std::uint64_t>(f, 235, evlrAt);
  putAt<std::uint32_t>(f, 243, 1);
  out.bytes = std::move(f);
  return out;
}

PointCloud read(const std::string& bytes, const io::LasReadOptions& o = {}, io::LasReadStats* st = nullptr) {
  io::LasMemoryBytes m(bytes.data(), bytes.size());
  const io::LasHeader h = io::readLasHeader(m, "c.copc.laz");
  return io::readLasPoints(m, h, o, "c.copc.laz", st);
}

TEST(Copc, ReadsAsLazAndDecodesOnlyTheNodesInTheBbox) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  const LayeredCut cut = cutLayered(readFile(laz), 3000);
  const Copc copc = makeCopc(cut.laz);
  ASSERT_EQ(copc.keys.size(), 2u);
  for (std::size_t c = 0; c < 2; ++c)
    std::printf("[ copc ] chunk %zu: node %d-%d-%d-%d, points in %s\n", c, copc.keys[c].d, copc.keys[c].x, copc.keys[c].y, copc.keys[c].z,
                copc.chunkBoxes[c].str().c_str());
  ASSERT_FALSE(copc.keys[0] == copc.keys[1]) << "the two chunks share an octree cell: no node can be skipped";
  {
    io::LasMemoryBytes m(copc.bytes.data(), copc.bytes.size());
    const io::LasHeader h = io::readLasHeader(m, "c.copc.laz");
    ASSERT_FALSE(h.copcInfo.empty());
    const auto nodes = io::readCopcHierarchy(m, io::parseCopcInfo(h.copcInfo, "c"), "c");
    EXPECT_EQ(nodes.size(), 2u);  // the root holds no points
  }
  // Without a bbox: every point, as the LAZ it was made from.
  io::LasReadStats all;
  const PointCloud full = read(copc.bytes, {}, &all), plain = read(cut.laz);
  EXPECT_EQ(full.x, plain.x);
  EXPECT_EQ(full.z, plain.z);
  EXPECT_EQ(full.x.size(), 6000u);
  EXPECT_EQ(all.chunksDecoded, 2u);
  // With a bbox: a corner of one chunk's points, outside the other's node; the points equal
  // the bbox filter of the full decode, and one chunk of two is decoded.
  int tried = 0;
  for (std::size_t c = 0; c < 2; ++c) {
    const Extent b = copc.chunkBoxes[c];
    const Key& other = copc.keys[1 - c];
    const double side = 2 * copc.half / std::ldexp(1.0, other.d);
    const Extent otherCube{copc.cx - copc.half + other.x * side, copc.cy - copc.half + other.y * side,
                           copc.cx - copc.half + (other.x + 1) * side, copc.cy - copc.half + (other.y + 1) * side};
    // The part of the chunk's box beyond the other node's cube (right of it, or above it).
    const double eps = 0.01;
    Extent box{std::max(b.xmin, otherCube.xmax + eps), b.ymin, b.xmax, b.ymax};
    if (!box.valid()) box = {b.xmin, std::max(b.ymin, otherCube.ymax + eps), b.xmax, b.ymax};
    if (!box.valid() || box.intersects(otherCube)) continue;
    ++tried;
    io::LasReadOptions o;
    o.bbox = box;
    io::LasReadStats st;
    const PointCloud got = read(copc.bytes, o, &st);
    EXPECT_EQ(st.chunksDecoded, 1u);
    EXPECT_EQ(st.chunksSkipped, 1u);
    std::vector<double> ex, ey, ez;
    for (std::size_t i = 0; i < full.x.size(); ++i)
      if (full.x[i] >= box.xmin && full.x[i] <= box.xmax && full.y[i] >= box.ymin && full.y[i] <= box.ymax) {
        ex.push_back(full.x[i]);
        ey.push_back(full.y[i]);
        ez.push_back(full.z[i]);
      }
    EXPECT_GT(ex.size(), 10u);
    EXPECT_EQ(got.x, ex);
    EXPECT_EQ(got.y, ey);
    EXPECT_EQ(got.z, ez);
    EXPECT_LT(got.x.size(), 3000u);
    std::printf("[ copc ] bbox %s: %zu points of %zu, %llu chunk(s) decoded, %llu skipped\n", box.str().c_str(), got.x.size(),
                full.x.size(), static_cast<unsigned long long>(st.chunksDecoded), static_cast<unsigned long long>(st.chunksSkipped));
  }
  EXPECT_GT(tried, 0) << "no chunk's corner lies outside the other chunk's node";
}

TEST(Copc, DamagedHierarchiesAreClearErrors) {
  TG_REQUIRE_SHARED(laz, kIgnLaz);
  const Copc copc = makeCopc(cutLayered(readFile(laz), 300).laz);
  io::LasReadOptions o;
  o.bbox = Extent{0, 0, 1e9, 1e9};
  const auto errorOf = [&](const std::string& bytes) -> std::string {
    try {
      read(bytes, o);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(errorOf(copc.bytes), "");
  const auto page = getAt<std::uint64_t>(copc.bytes, getAt<std::uint16_t>(copc.bytes, 94) + 54 + 40);
  std::string b = copc.bytes;
  putAt<std::uint64_t>(b, b.size() - 32 + 16, 12345);  // a node not at a chunk
  EXPECT_NE(errorOf(b).find("is not the start of a chunk"), std::string::npos) << errorOf(b);
  b = copc.bytes;
  putAt<std::int32_t>(b, b.size() - 32 + 28, -1);  // a child page ...
  putAt<std::uint64_t>(b, b.size() - 32 + 16, page);  // ... that is its own page: a loop
  putAt<std::int32_t>(b, b.size() - 32 + 24, static_cast<std::int32_t>(b.size() - page));
  EXPECT_NE(errorOf(b).find("met twice"), std::string::npos) << errorOf(b);
  b = copc.bytes;
  putAt<std::uint64_t>(b, b.size() - 32 + 16, b.size() + 64);  // a child page beyond the end
  putAt<std::int32_t>(b, b.size() - 32 + 28, -1);
  EXPECT_NE(errorOf(b).find("outside the file"), std::string::npos) << errorOf(b);
  b = copc.bytes;
  putAt<std::int32_t>(b, b.size() - 32 + 4, 1 << 30);  // key x beyond depth d's cells
  const std::string e = errorOf(b);
  EXPECT_NE(e.find("node key"), std::string::npos) << e;
  EXPECT_NE(e.find("'c.copc.laz'"), std::string::npos) << e;
}

}  // namespace
}  // namespace tg::test
