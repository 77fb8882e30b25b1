// LAS reader: the shared LAS files (versions 1.2/1.4, formats 0/1/3/8, extra bytes, missing and
// empty CRS records, feet, degrees) against their READMEs' counts, bounds and class histograms;
// hand-built 1.4 files for the format 6-10 bit layouts, EVLRs and extra bytes; acquisitions with
// bbox, reprojection, classes and thinning; the errors users see (LAZ, no CRS, truncation).
#include <algorithm>
#include <fstream>
#include <map>

#include "geo/crs.hpp"
#include "io/las_reader.hpp"
#include "io_test_helpers.hpp"
#include "las_test_helpers.hpp"

namespace tg::test {
namespace {

namespace fs = std::filesystem;

struct Expected {
  const char* file;
  int minor, format;
  std::uint16_t recordLength;
  std::uint64_t count;
  double xmin, ymin, zmin, xmax, ymax, zmax, tol;
  std::map<int, std::uint64_t> classes;
};

const std::vector<Expected>& expectations() {
  static const std::vector<Expected> e = {
      {"autzen/autzen_trim.las", 2, 3, 34, 110000, 636001.76, 848935.20, 406.26, 637179.22, 849497.90, 520.51, 0.006,
       {{1, 83893}, {2, 26107}}},
      {"autzen/autzen-thin-srs.las", 2, 3, 34, 10653, 635589.01, 848886.45, 406.59, 638994.75, 853535.43, 593.73, 0.006,
       {{1, 7934}, {2, 2719}}},
      {"delft/ahn3_cropped_1.las", 2, 1, 28, 640510, 84808.300, 447412.800, -0.568, 84999.999, 447641.299, 19.398, 0.0006,
       {{1, 196137}, {2, 195988}, {6, 246753}, {9, 267}, {26, 1365}}},
      {"delft/ahn3_cropped_2.las", 2, 1, 28, 208432, 85000.001, 447412.800, -0.606, 85072.299, 447641.299, 26.329, 0.0006,
       {{1, 86308}, {2, 87130}, {6, 33312}, {9, 568}, {26, 1114}}},
      {"ign_lidarhd/lidarhd_870000_6618000_subset.las", 4, 8, 94, 70840, 870200.01, 6617083.28, 179.13, 870299.99,
       6617145.15, 194.36, 0.006, {{1, 29593}, {2, 34316}, {6, 6453}, {208, 468}, {214, 10}}},
      {"ign_stbarth/St_Barth_RGAF09_UTM20N_IGN_1988_SB_subset_100m.las", 2, 1, 28, 249120, 515000.00, 1981000.00, 0.72,
       515100.00, 1981100.00, 26.55, 0.006, {{1, 114784}, {2, 30825}, {5, 49196}, {6, 54277}, {7, 38}}},
      {"las_warsaw/warsaw_small.las", 2, 3, 34, 3000, 639913.26, 485143.14, 84.70, 639946.75, 485175.91, 104.55, 0.006,
       {{0, 433}, {2, 1381}, {3, 257}, {4, 27}, {5, 902}}},
      {"las_quebec/topography_mtm7.las", 2, 1, 28, 73403, 273357.145, 5274357.144, 788.99, 273642.856, 5274642.848,
       829.76, 0.006, {{1, 61347}, {2, 8159}, {9, 3897}}},
      {"las_liberty/statue_of_liberty_utm18n.las", 2, 3, 34, 98976, 580683.437, 4504648.517, 0.42, 580786.497,
       4504754.928, 92.03, 0.006, {{1, 87425}, {2, 11551}}},
      // The README's lon/lat bounds are rounded to ~0.0006 degree (the header has -94.6834654 ... 31.0473291).
      {"las_geographic/epsg_4326.las", 2, 0, 20, 5380, -94.6830, 31.0370, 39.08, -94.6612, 31.0470, 78.12, 0.0006,
       {{0, 5380}}},
  };
  return e;
}

TEST(LasReader, SharedFilesMatchTheirReadmes) {
  int checked = 0;
  for (const Expected& e : expectations()) {
    const auto path = sharedData(e.file);
    if (!path) continue;
    SCOPED_TRACE(e.file);
    io::LasFileBytes bytes(*path);
    const io::LasHeader h = io::readLasHeader(bytes, path->string());
    EXPECT_EQ(h.versionMinor, e.minor);
    EXPECT_EQ(h.pointFormat, e.format);
    EXPECT_EQ(h.recordLength, e.recordLength);
    EXPECT_EQ(h.pointCount, e.count);
    EXPECT_FALSE(h.compressed);
    io::LasReadStats stats;
    io::LasReadOptions o;
    o.chunkPoints = 10007;  // several chunks, the last one partial
    const PointCloud pc = io::readLasPoints(bytes, h, o, path->string(), &stats);
    ASSERT_EQ(pc.size(), e.count);
    EXPECT_EQ(stats.records, e.count);
    std::map<int, std::uint64_t> hist;
    for (std::size_t c = 0; c < stats.classes.size(); ++c)
      if (stats.classes[c]) hist[static_cast<int>(c)] = stats.classes[c];
    EXPECT_EQ(hist, e.classes);
    std::map<int, std::uint64_t> fromCloud;
    for (auto c : pc.classification) ++fromCloud[c];
    EXPECT_EQ(fromCloud, e.classes);
    EXPECT_NEAR(pc.extent.xmin, e.xmin, e.tol);
    EXPECT_NEAR(pc.extent.ymin, e.ymin, e.tol);
    EXPECT_NEAR(pc.extent.xmax, e.xmax, e.tol);
    EXPECT_NEAR(pc.extent.ymax, e.ymax, e.tol);
    const auto [zmin, zmax] = std::minmax_element(pc.z.begin(), pc.z.end());
    EXPECT_NEAR(*zmin, e.zmin, std::max(e.tol, 0.006));
    EXPECT_NEAR(*zmax, e.zmax, std::max(e.tol, 0.006));
    // The header bounds agree with the points (to the scale; Liberty's header is not rounded to it).
    EXPECT_NEAR(h.extent.xmin, pc.extent.xmin, h.scale[0]);
    EXPECT_NEAR(h.extent.ymax, pc.extent.ymax, h.scale[1]);
    EXPECT_EQ(pc.r.size(), io::lasFormatHasRgb(e.format) ? e.count : 0u);
    ++checked;
  }
  if (checked == 0) GTEST_SKIP() << "no shared LAS file found (set TG_SHARED_DATA)";
  EXPECT_EQ(checked, static_cast<int>(expectations().size()));
}

TEST(LasReader, ColoursAndCrsRecordsOfSharedFiles) {
  TG_REQUIRE_SHARED(autzen, "autzen/autzen_trim.las");
  TG_REQUIRE_SHARED(liberty, "las_liberty/statue_of_liberty_utm18n.las");
  TG_REQUIRE_SHARED(ign, "ign_lidarhd/lidarhd_870000_6618000_subset.las");
  TG_REQUIRE_SHARED(geo, "las_geographic/epsg_4326.las");
  TG_REQUIRE_SHARED(warsaw, "las_warsaw/warsaw_small.las");
  {
    io::LasFileBytes b(autzen);
    const auto h = io::readLasHeader(b, "autzen");
    const auto pc = io::readLasPoints(b, h, {}, "autzen");
    EXPECT_EQ(*std::max_element(pc.r.begin(), pc.r.end()), 236);  // 8-bit values in 16-bit fields, as stored
    EXPECT_GT(*std::max_element(pc.g.begin(), pc.g.end()), 100);
    EXPECT_EQ(h.geotiffEpsg, "");                                  // user-defined (32767) keys only
    EXPECT_DOUBLE_EQ(h.geotiffLinearUnit, 0.3048);                 // ProjLinearUnitsGeoKey 9002
    const auto crs = io::lasCrs(h, Crs());
    ASSERT_TRUE(crs);  // from the ESRI WKT
    EXPECT_NEAR(crs->linearUnitToMetre(), 0.3048, 1e-9);
    EXPECT_NEAR(io::lasVerticalUnit(h, *crs, false), 0.3048, 1e-9);  // z in the horizontal unit
  }
  {
    io::LasFileBytes b(liberty);
    const auto h = io::readLasHeader(b, "liberty");
    EXPECT_EQ(h.geotiffEpsg, "EPSG:32618");
    const auto pc = io::readLasPoints(b, h, {}, "liberty");
    EXPECT_EQ(*std::max_element(pc.r.begin(), pc.r.end()), 0);  // README: all RGB values are 0
    EXPECT_EQ(io::lasCrs(h, Crs())->epsgCode(), "EPSG:32618");
  }
  {
    io::LasFileBytes b(ign);
    const auto h = io::readLasHeader(b, "ign");
    EXPECT_EQ(h.legacyPointCount, 0u);  // 1.4 format 8: only the 64-bit count
    EXPECT_EQ(h.extraBytesDescribed, 56u);
    EXPECT_EQ(h.recordLength - io::lasMinRecordLength(8), 56);
    EXPECT_NE(h.wkt.find("Lambert-93"), std::string::npos);
    EXPECT_EQ(io::lasCrs(h, Crs())->epsgCode(), "EPSG:2154");
    // 16-bit RGB and NIR decoded from the 1.4 layout: the first record, checked field by field.
    std::vector<unsigned char> rec(h.recordLength);
    ASSERT_TRUE(b.read(h.pointOffset, rec.data(), rec.size()));
    const io::LasPoint p = io::decodeLasRecord(rec.data(), h);
    EXPECT_TRUE(p.hasRgb && p.hasNir);
    EXPECT_GE(p.returnNumber, 1);
    EXPECT_LE(p.returnNumber, p.numberOfReturns);
    EXPECT_GT(p.gpsTime, 0);
    EXPECT_GE(p.x, 870200.0);
  }
  {
    io::LasFileBytes b(geo);
    const auto h = io::readLasHeader(b, "geo");
    EXPECT_EQ(h.geotiffEpsg, "EPSG:4326");
    const auto crs = io::lasCrs(h, Crs());
    ASSERT_TRUE(crs);
    EXPECT_TRUE(crs->isGeographic());
    EXPECT_DOUBLE_EQ(io::lasVerticalUnit(h, *crs, false), 1.0);
  }
  {
    io::LasFileBytes b(warsaw);
    const auto h = io::readLasHeader(b, "warsaw");
    EXPECT_EQ(h.wkt, "''");
    std::string why;
    EXPECT_FALSE(io::lasCrs(h, Crs(), &why));
    EXPECT_NE(why.find("only 2 bytes"), std::string::npos) << why;
    EXPECT_EQ(io::lasCrs(h, Crs::fromUser("EPSG:2180"))->epsgCode(), "EPSG:2180");
  }
}

// A 1.4 record of format 6 (30 bytes) + RGB (7) + NIR (8), then `extra` bytes.
std::string record14(int format, std::int32_t X, std::int32_t Y, std::int32_t Z, int ret, int nret, int cls,
                     std::uint8_t flags, std::int16_t angle, double gps, std::uint16_t rgbBase, std::size_t extra) {
  std::string r;
  LasBuilder::append<std::int32_t>(r, X);
  LasBuilder::append<std::int32_t>(r, Y);
  LasBuilder::append<std::int32_t>(r, Z);
  LasBuilder::append<std::uint16_t>(r, 1234);
  LasBuilder::append<std::uint8_t>(r, static_cast<std::uint8_t>(ret | (nret << 4)));
  LasBuilder::append<std::uint8_t>(r, flags);
  LasBuilder::append<std::uint8_t>(r, static_cast<std::uint8_t>(cls));
  LasBuilder::append<std::uint8_t>(r, 7);  // user data
  LasBuilder::append<std::int16_t>(r, angle);
  LasBuilder::append<std::uint16_t>(r, 42);  // point source id
  LasBuilder::append<double>(r, gps);
  if (format == 7 || format == 8 || format == 10) {
    for (int k = 0; k < 3; ++k) LasBuilder::append<std::uint16_t>(r, static_cast<std::uint16_t>(rgbBase + k));
  }
  if (format == 8 || format == 10) LasBuilder::append<std::uint16_t>(r, static_cast<std::uint16_t>(rgbBase + 3));
  if (format == 9 || format == 10) r.append(29, '\x55');  // waveform packet, skipped
  r.append(extra, '\xAA');
  return r;
}

TEST(LasReader, Las14FormatsBitLayoutsExtraBytesAndEvlrCrs) {
  for (int format : {6, 7, 8, 9, 10}) {
    SCOPED_TRACE(format);
    LasBuilder b;
    b.format = format;
    b.recordLength = static_cast<std::uint16_t>(io::lasMinRecordLength(format) + 5);  // 5 extra bytes
    b.records.push_back(record14(format, 100, 200, 300, 9, 12, 200, 0x04 | 0x08 | (2 << 4) | 0x80, -15000, 123.5, 1000, 5));
    b.records.push_back(record14(format, -100, 50, -7, 1, 1, 2, 0x40, 500, 9.25, 65000, 5));
    // CRS only in an EVLR (LAS 1.4 allows the WKT there), with the WKT global-encoding bit.
    b.globalEncoding = 16;
    b.vlrs.push_back({"LASF_Projection", 2112, Crs::fromUser("EPSG:2154").wkt(), true});
    const std::string file = b.build();
    io::LasMemoryBytes bytes(file.data(), file.size());
    const io::LasHeader h = io::readLasHeader(bytes, "mem");
    EXPECT_EQ(h.pointFormat, format);
    EXPECT_EQ(h.pointCount, 2u);
    EXPECT_EQ(h.evlrCount, 1u);
    EXPECT_EQ(io::lasCrs(h, Crs())->epsgCode(), "EPSG:2154");
    std::vector<unsigned char> rec(h.recordLength);
    ASSERT_TRUE(bytes.read(h.pointOffset, rec.data(), rec.size()));
    const io::LasPoint p = io::decodeLasRecord(rec.data(), h);
    EXPECT_DOUBLE_EQ(p.x, 1001.0);
    EXPECT_DOUBLE_EQ(p.y, 2002.0);
    EXPECT_DOUBLE_EQ(p.z, 3.0);
    EXPECT_EQ(p.intensity, 1234);
    EXPECT_EQ(p.returnNumber, 9);      // 4 bits: impossible in formats 0-5
    EXPECT_EQ(p.numberOfReturns, 12);
    EXPECT_EQ(p.classification, 200);  // 8 bits
    EXPECT_TRUE(p.withheld);
    EXPECT_TRUE(p.overlap);
    EXPECT_FALSE(p.synthetic);
    EXPECT_EQ(p.scannerChannel, 2);
    EXPECT_TRUE(p.edgeOfFlightLine);
    EXPECT_FALSE(p.scanDirection);
    EXPECT_NEAR(p.scanAngle, -90.0, 1e-9);  // -15000 * 0.006 degree
    EXPECT_EQ(p.userData, 7);
    EXPECT_EQ(p.pointSourceId, 42);
    EXPECT_DOUBLE_EQ(p.gpsTime, 123.5);
    EXPECT_EQ(p.hasRgb, format == 7 || format == 8 || format == 10);
    EXPECT_EQ(p.hasNir, format == 8 || format == 10);
    if (p.hasRgb) {
      EXPECT_EQ(p.blue, 1002);
    }
    if (p.hasNir) {
      EXPECT_EQ(p.nir, 1003);
    }
    const PointCloud pc = io::readLasPoints(bytes, h, {}, "mem");
    ASSERT_EQ(pc.size(), 2u);
    EXPECT_DOUBLE_EQ(pc.x[1], 999.0);
    EXPECT_DOUBLE_EQ(pc.z[1], -0.07);
    EXPECT_EQ(pc.classification[1], 2);
    if (p.hasRgb) {
      EXPECT_EQ(pc.g[1], 65001);
    }
  }
}

TEST(LasReader, LegacyBitLayoutAndExtraBytes) {
  LasBuilder b;
  b.minor = 2;
  b.format = 3;
  b.recordLength = 34 + 6;
  std::string r;
  LasBuilder::append<std::int32_t>(r, 5);
  LasBuilder::append<std::int32_t>(r, 6);
  LasBuilder::append<std::int32_t>(r, 7);
  LasBuilder::append<std::uint16_t>(r, 99);
  LasBuilder::append<std::uint8_t>(r, 3 | (5 << 3) | 0x40);  // return 3 of 5, scan direction
  LasBuilder::append<std::uint8_t>(r, 9 | 0x20 | 0x80);      // water, synthetic, withheld
  LasBuilder::append<std::int8_t>(r, -12);
  LasBuilder::append<std::uint8_t>(r, 1);
  LasBuilder::append<std::uint16_t>(r, 77);
  LasBuilder::append<double>(r, 5.5);
  for (std::uint16_t c : {10, 20, 30}) LasBuilder::append<std::uint16_t>(r, c);
  r.append(6, '\xFF');
  b.records = {r, r, r};
  const std::string file = b.build();
  io::LasMemoryBytes bytes(file.data(), file.size());
  const auto h = io::readLasHeader(bytes, "mem");
  EXPECT_EQ(h.pointCount, 3u);
  const io::LasPoint p = io::decodeLasRecord(reinterpret_cast<const unsigned char*>(file.data()) + h.pointOffset, h);
  EXPECT_EQ(p.returnNumber, 3);
  EXPECT_EQ(p.numberOfReturns, 5);
  EXPECT_TRUE(p.scanDirection);
  EXPECT_EQ(p.classification, 9);
  EXPECT_TRUE(p.synthetic);
  EXPECT_TRUE(p.withheld);
  EXPECT_FALSE(p.keyPoint);
  EXPECT_DOUBLE_EQ(p.scanAngle, -12);
  EXPECT_EQ(p.pointSourceId, 77);
  EXPECT_DOUBLE_EQ(p.gpsTime, 5.5);
  EXPECT_EQ(p.green, 20);
  const PointCloud pc = io::readLasPoints(bytes, h, {}, "mem");
  ASSERT_EQ(pc.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(pc.x[i], 1000.05);
    EXPECT_EQ(pc.b[i], 30);
  }
}

TEST(LasReader, DamagedFilesAreClearErrors) {
  LasBuilder b;
  b.minor = 2;
  b.format = 0;
  b.recordLength = 20;
  b.records.assign(10, std::string(20, '\0'));
  std::string file = b.build();
  const auto headerError = [](const std::string& f) {
    return errorOf([&] {
      io::LasMemoryBytes m(f.data(), f.size());
      const auto h = io::readLasHeader(m, "f.las");
      (void)io::readLasPoints(m, h, {}, "f.las");
    });
  };
  EXPECT_NE(headerError(file.substr(0, file.size() - 5)).find("truncated"), std::string::npos);
  std::string shortRecords = file;
  LasBuilder::put<std::uint16_t>(shortRecords, 105, 19);
  EXPECT_NE(headerError(shortRecords).find("shorter than point format 0"), std::string::npos);
  std::string zero = file;
  LasBuilder::put<std::uint16_t>(zero, 105, 0);
  EXPECT_NE(headerError(zero).find("record length 0"), std::string::npos);
  std::string fmt = file;
  fmt[104] = 11;
  EXPECT_NE(headerError(fmt).find("unknown point data record format 11"), std::string::npos);
  std::string scale = file;
  LasBuilder::put<double>(scale, 131, 0.0);
  EXPECT_NE(headerError(scale).find("scale factor"), std::string::npos);
  EXPECT_NE(headerError("LASF").find("not a LAS file"), std::string::npos);
  std::string v2 = file;
  v2[24] = 2;
  EXPECT_NE(headerError(v2).find("LAS 2.2"), std::string::npos);
  std::string laz = file;  // marked compressed, but no LASzip VLR
  laz[104] = static_cast<char>(0x80 | 0);
  const std::string lazErr = headerError(laz);
  EXPECT_NE(lazErr.find("no LASzip VLR"), std::string::npos) << lazErr;
  laz[104] = static_cast<char>(0x80 | 6);  // layered formats 6-10 too
  LasBuilder::put<std::uint16_t>(laz, 105, 30);
  const std::string layered = headerError(laz);
  EXPECT_NE(layered.find("no LASzip VLR"), std::string::npos) << layered;
}

// --- acquisitions -------------------------------------------------------------------------

PointCloud acquireCloud(const SourceDecl& s, Json args = Json::object(), std::optional<std::array<double, 4>> bbox = std::nullopt,
                        const std::string& crs = {}) {
  const DataValue v = acquire(acquisition(s.id, "pc", std::move(args), bbox, crs), s);
  auto p = as<PointCloud>(v);
  EXPECT_TRUE(p);
  return p ? *p : PointCloud{};
}

TEST(LasAcquire, ClassesBboxThinAndUnits) {
  TG_REQUIRE_SHARED(autzen, "autzen/autzen_trim.las");
  const auto src = localSource("autzen", autzen);
  const PointCloud all = acquireCloud(src);
  ASSERT_EQ(all.size(), 110000u);
  EXPECT_NEAR(all.verticalUnit, 0.3048, 1e-9);  // Z in feet, like x/y
  EXPECT_NEAR(all.crs.linearUnitToMetre(), 0.3048, 1e-9);
  const PointCloud ground = acquireCloud(src, {{"classes", Json::array({2})}});
  EXPECT_EQ(ground.size(), 26107u);
  EXPECT_TRUE(std::all_of(ground.classification.begin(), ground.classification.end(), [](auto c) { return c == 2; }));
  EXPECT_EQ(ground.r.size(), ground.size());
  EXPECT_EQ(acquireCloud(src, {{"classes", "1, 2"}}).size(), 110000u);
  EXPECT_EQ(acquireCloud(src, {{"thin", 10}}).size(), 11000u);
  EXPECT_EQ(acquireCloud(src, {{"thin", 3}, {"classes", 2}}).size(), (26107u + 2) / 3);
  // bbox: exactly the points inside (borders included), counted independently.
  const std::array<double, 4> box{636400, 849000, 636800, 849300};
  std::size_t inside = 0;
  for (std::size_t i = 0; i < all.size(); ++i)
    inside += all.x[i] >= box[0] && all.x[i] <= box[2] && all.y[i] >= box[1] && all.y[i] <= box[3];
  const PointCloud cut = acquireCloud(src, {}, box);
  EXPECT_EQ(cut.size(), inside);
  EXPECT_GT(inside, 10000u);
  EXPECT_GE(cut.extent.xmin, box[0]);
  EXPECT_LE(cut.extent.ymax, box[3]);
  // Wrong arguments are reported by name.
  EXPECT_NE(errorOf([&] { acquireCloud(src, {{"classes", Json::array({2, 300})}}); }).find("'classes'"), std::string::npos);
  EXPECT_NE(errorOf([&] { acquireCloud(src, {{"classes", "2,x"}}); }).find("'classes'"), std::string::npos);
  EXPECT_NE(errorOf([&] { acquireCloud(src, {{"thin", 0}}); }).find("'thin'"), std::string::npos);
  const std::string none = errorOf([&] { acquireCloud(src, {{"classes", Json::array({17})}}); });
  EXPECT_NE(none.find("no point is left"), std::string::npos) << none;
  const std::string far = errorOf([&] { acquireCloud(src, {}, std::array<double, 4>{0, 0, 10, 10}); });
  EXPECT_NE(far.find("does not intersect"), std::string::npos) << far;
  EXPECT_NE(far.find("636001"), std::string::npos) << far;
}

TEST(LasAcquire, ReprojectsXyKeepsZ) {
  TG_REQUIRE_SHARED(liberty, "las_liberty/statue_of_liberty_utm18n.las");
  const auto src = localSource("liberty", liberty);
  const PointCloud utm = acquireCloud(src);
  ASSERT_EQ(utm.size(), 98976u);
  EXPECT_DOUBLE_EQ(utm.verticalUnit, 1.0);
  Transformer toGeo(utm.crs, Crs::fromUser("EPSG:4326"));
  // A lon/lat bbox over the western half of the island.
  const auto c = toGeo.transform(580735.0, 4504700.0);
  const std::array<double, 4> box{c[0] - 0.0006, c[1] - 0.0005, c[0], c[1] + 0.0005};
  const PointCloud geo = acquireCloud(src, {}, box, "EPSG:4326");
  EXPECT_TRUE(geo.crs.isGeographic());
  // Same selection computed here: transform every point, keep those inside.
  std::vector<double> x = utm.x, y = utm.y;
  toGeo.transform(x.data(), y.data(), nullptr, x.size());
  std::vector<std::size_t> expected;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i] >= box[0] && x[i] <= box[2] && y[i] >= box[1] && y[i] <= box[3]) expected.push_back(i);
  ASSERT_EQ(geo.size(), expected.size());
  EXPECT_GT(geo.size(), 5000u);
  for (std::size_t k = 0; k < expected.size(); k += 97) {
    EXPECT_NEAR(geo.x[k], x[expected[k]], 1e-9);
    EXPECT_NEAR(geo.y[k], y[expected[k]], 1e-9);
    EXPECT_DOUBLE_EQ(geo.z[k], utm.z[expected[k]]);  // heights untouched
  }
}

TEST(LasAcquire, CrsMissingEmptyOrDeclared) {
  TG_REQUIRE_SHARED(stbarth, "ign_stbarth/St_Barth_RGAF09_UTM20N_IGN_1988_SB_subset_100m.las");
  TG_REQUIRE_SHARED(warsaw, "las_warsaw/warsaw_small.las");
  TG_REQUIRE_SHARED(delft, "delft/ahn3_cropped_2.las");
  TG_REQUIRE_SHARED(autzen, "autzen/autzen_trim.las");
  for (const auto& p : {stbarth, warsaw, delft}) {
    const std::string err = errorOf([&] { acquireCloud(localSource("s", p)); });
    EXPECT_NE(err.find("declare \"crs\""), std::string::npos) << err;
    EXPECT_NE(err.find("'pc'"), std::string::npos) << err;
  }
  const PointCloud s = acquireCloud(localSource("s", stbarth, "EPSG:5490"), {{"classes", "2"}});
  EXPECT_EQ(s.size(), 30825u);
  EXPECT_EQ(s.crs.epsgCode(), "EPSG:5490");
  const PointCloud w = acquireCloud(localSource("w", warsaw, "EPSG:2180"));
  EXPECT_EQ(w.size(), 3000u);
  const PointCloud d = acquireCloud(localSource("d", delft, "EPSG:28992"), {{"classes", Json::array({2, 9})}});
  EXPECT_EQ(d.size(), 87130u + 568u);
  // A compound CRS gives the vertical unit (NAP metres); the declared crs wins over the file's.
  EXPECT_DOUBLE_EQ(acquireCloud(localSource("d", delft, "EPSG:7415"), {{"thin", 1000}}).verticalUnit, 1.0);
  const PointCloud am = acquireCloud(localSource("a", autzen, "EPSG:2994"), {{"thin", 1000}});
  EXPECT_EQ(am.crs.epsgCode(), "EPSG:2994");
  EXPECT_NEAR(am.verticalUnit, 0.3048, 1e-9);
}

TEST(LasAcquire, LazAndProbeErrors) {
  TG_REQUIRE_SHARED(warsaw, "las_warsaw/warsaw_small.las");
  const auto dir = scratchDir("las_laz");
  std::string bytes = readFile(warsaw);
  bytes[104] = static_cast<char>(bytes[104] | 0x80);  // LAS 1.4 compression bit, but no LASzip VLR
  { std::ofstream(dir / "packed.las", std::ios::binary) << bytes; }
  fs::copy_file(warsaw, dir / "w.laz");  // an uncompressed LAS named .laz: read by its header
  const auto packed = localSource("z", dir / "packed.las", "EPSG:2180");
  for (const std::string& err : {errorOf([&] { probeSource(packed); }), errorOf([&] { acquireCloud(packed); })}) {
    EXPECT_NE(err.find("packed.las"), std::string::npos) << err;
    EXPECT_NE(err.find("no LASzip VLR"), std::string::npos) << err;
  }
  EXPECT_EQ(acquireCloud(localSource("w", dir / "w.laz", "EPSG:2180")).size(), 3000u);
}

// A LAZ is accepted wherever a LAS is: probe and acquisition (bbox, classes, thinning) give the
// same as its LAS twin, point-wise (autzen, format 3) and layered (IGN, format 8).
void expectSameAcquisition(const std::filesystem::path& laz, const std::filesystem::path& las, const std::string& crs,
                           const Json& args, const std::array<double, 4>& box, std::size_t atLeast) {
  SCOPED_TRACE(laz.filename().string());
  const auto z = localSource("z", laz, crs), s = localSource("s", las, crs);
  EXPECT_EQ(probeSource(z).extent.xmin, probeSource(s).extent.xmin);
  EXPECT_EQ(probeSource(z).extent.ymax, probeSource(s).extent.ymax);
  const PointCloud a = acquireCloud(z, args, box), b = acquireCloud(s, args, box);
  EXPECT_GT(a.size(), atLeast);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.r, b.r);
  EXPECT_EQ(a.g, b.g);
}

TEST(LasAcquire, LazReadsLikeItsTwin) {
  TG_REQUIRE_SHARED(dir, "laz_samples");
  expectSameAcquisition(dir / "autzen_trim.laz", dir / "autzen_trim.las", "EPSG:2994",
                        {{"classes", Json::array({2})}, {"thin", 2}}, {636200, 849000, 636800, 849400}, 1000);
  if (auto ign = sharedData("ign_lidarhd/lidarhd_870000_6618000_subset.laz"))
    expectSameAcquisition(*ign, *sharedData("ign_lidarhd/lidarhd_870000_6618000_subset.las"), "EPSG:2154",
                          {{"classes", Json::array({2, 6})}}, {870210, 6617090, 870260, 6617140}, 5000);
}

}  // namespace
}  // namespace tg::test
