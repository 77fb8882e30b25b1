// Format names, probing, acquisition options and the errors users see.
#include <algorithm>
#include <thread>

#include "io_test_helpers.hpp"

namespace tg::test {
namespace {

TEST(Formats, CommonNamesMapToGdalDrivers) {
  EXPECT_EQ(gdalDriverFor("GeoTIFF"), "GTiff");
  EXPECT_EQ(gdalDriverFor("gtiff"), "GTiff");
  EXPECT_EQ(gdalDriverFor("TIF"), "GTiff");
  EXPECT_EQ(gdalDriverFor("xyz"), "XYZ");
  EXPECT_EQ(gdalDriverFor("png"), "PNG");
  EXPECT_EQ(gdalDriverFor("jpg"), "JPEG");
  EXPECT_EQ(gdalDriverFor("Shapefile"), "ESRI Shapefile");
  EXPECT_EQ(gdalDriverFor("SHP"), "ESRI Shapefile");
  EXPECT_EQ(gdalDriverFor("gml"), "GML");
  EXPECT_EQ(gdalDriverFor("geojson"), "GeoJSON");
  EXPECT_EQ(gdalDriverFor("GeoPackage"), "GPKG");
  EXPECT_EQ(gdalDriverFor("osm"), "OSM");
  EXPECT_EQ(gdalDriverFor("las"), "LAS");
  EXPECT_EQ(gdalDriverFor("HFA"), "HFA");  // any GDAL driver by its short name
  EXPECT_EQ(gdalDriverFor("GeoTif"), "");
  EXPECT_EQ(gdalDriverFor(""), "");
  const auto known = knownFormats();
  for (const char* f : {"GTiff", "GeoTIFF", "XYZ", "PNG", "JPEG", "Shapefile", "GML", "GeoJSON", "GPKG", "OSM", "LAS"})
    EXPECT_NE(std::find(known.begin(), known.end(), f), known.end()) << f;
  for (const auto& f : known) EXPECT_FALSE(gdalDriverFor(f).empty()) << f;
}

TEST(Formats, UnknownFormatSuggests) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const std::string err = errorOf([&] { probeSource(localSource("dem", dtm, {}, "GeoTif")); });
  EXPECT_NE(err.find("did you mean 'GeoTIFF'"), std::string::npos) << err;
  EXPECT_NE(err.find("'dem'"), std::string::npos) << err;
  EXPECT_NE(err.find("dtm.tif"), std::string::npos) << err;
  // Wrong driver for the file.
  const std::string wrong = errorOf([&] { probeSource(localSource("dem", dtm, {}, "GeoJSON")); });
  EXPECT_NE(wrong.find("GeoJSON"), std::string::npos) << wrong;
}

TEST(Probe, TauntonDtm) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const SourceInfo info = probeSource(localSource("dem", dtm));
  EXPECT_EQ(info.kind, DataKind::Elevation);
  EXPECT_EQ(info.crs, "EPSG:27700");
  EXPECT_EQ(info.driver, "GTiff");
  EXPECT_NEAR(info.extent.xmin, 320999.997, 1e-3);
  EXPECT_NEAR(info.extent.xmax, 322799.997, 1e-3);
  EXPECT_NEAR(info.extent.ymin, 129000.000, 1e-3);
  EXPECT_NEAR(info.extent.ymax, 130800.000, 1e-3);
  // The declared CRS wins over the file's.
  EXPECT_EQ(probeSource(localSource("dem", dtm, "EPSG:7405")).crs, "EPSG:7405");
  // "kind" in the source's args overrides the guess.
  SourceDecl asImage = localSource("dem", dtm);
  asImage.args = {{"kind", "image"}};
  EXPECT_EQ(probeSource(asImage).kind, DataKind::Image);
}

TEST(Probe, MissingFileSuggestsSibling) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const std::string err = errorOf([&] { probeSource(localSource("dem", dtm.parent_path() / "dtm.tiff")); });
  EXPECT_NE(err.find("not found"), std::string::npos) << err;
  EXPECT_NE(err.find("'dem'"), std::string::npos) << err;
  EXPECT_NE(err.find("did you mean"), std::string::npos) << err;
  EXPECT_NE(err.find("dtm.tif'"), std::string::npos) << err;
  const std::string err2 = errorOf([&] { probeSource(localSource("x", "/nonexistent/folder/a.tif")); });
  EXPECT_NE(err2.find("does not exist"), std::string::npos) << err2;
}

TEST(Probe, NoGeoreferencing) {
  const auto dir = scratchDir("io_nogeoref");
  runOk({"gdal_create", "-q", "-of", "PNG", "-outsize", "8", "8", "-bands", "3", (dir / "plain.png").string()});
  std::filesystem::remove(dir / "plain.png.aux.xml");
  const std::string err = errorOf([&] { probeSource(localSource("img", dir / "plain.png", "EPSG:2994")); });
  EXPECT_NE(err.find("no georeferencing"), std::string::npos) << err;
  EXPECT_NE(err.find("world file"), std::string::npos) << err;
  EXPECT_NE(err.find("'img'"), std::string::npos) << err;
}

TEST(Probe, UnreadableFile) {
  const auto dir = scratchDir("io_garbage");
  { std::ofstream(dir / "x.tif") << "this is not a raster"; }
  const std::string err = errorOf([&] { probeSource(localSource("g", dir / "x.tif")); });
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
}

TEST(Probe, LasHeaders) {
  TG_REQUIRE_SHARED(autzen, "autzen/autzen_trim.las");
  TG_REQUIRE_SHARED(liberty, "las_liberty/statue_of_liberty_utm18n.las");
  TG_REQUIRE_SHARED(warsaw, "las_warsaw/warsaw_small.las");
  TG_REQUIRE_SHARED(stbarth, "ign_stbarth/St_Barth_RGAF09_UTM20N_IGN_1988_SB_subset_100m.las");
  TG_REQUIRE_SHARED(ign, "ign_lidarhd/lidarhd_870000_6618000_subset.las");
  const SourceInfo a = probeSource(localSource("autzen", autzen));
  EXPECT_EQ(a.kind, DataKind::PointCloud);
  EXPECT_EQ(a.driver, "LAS");
  EXPECT_NEAR(a.extent.xmin, 636001.76, 0.01);
  EXPECT_NEAR(a.extent.xmax, 637179.22, 0.01);
  EXPECT_NEAR(a.extent.ymin, 848935.20, 0.01);
  EXPECT_NEAR(a.extent.ymax, 849497.90, 0.01);
  EXPECT_FALSE(a.crs.empty());
  EXPECT_EQ(probeSource(localSource("l", liberty)).crs, "EPSG:32618");
  // No usable CRS record and no "crs": refused when probed, as build refuses it (issue 11, item 18).
  EXPECT_NE(errorOf([&] { probeSource(localSource("w", warsaw)); }).find("an OGC WKT record of only 2 bytes, so its coordinates cannot be placed"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { probeSource(localSource("s", stbarth)); }).find("cannot be placed"), std::string::npos);
  EXPECT_EQ(probeSource(localSource("s", stbarth, "EPSG:5490")).crs, "EPSG:5490");
  const SourceInfo i = probeSource(localSource("ign", ign));
  EXPECT_NE(i.crs.find("Lambert-93"), std::string::npos) << i.crs.substr(0, 200);
  EXPECT_NEAR(i.extent.xmin, 870200.01, 0.01);
  const auto pc = as<PointCloud>(acquire(acquisition("autzen", "pc"), localSource("autzen", autzen)));
  ASSERT_TRUE(pc);
  EXPECT_EQ(pc->size(), 110000u);  // the reader itself is tested in test_las.cpp
}

TEST(Acquire, BboxOutsideSourceNamesBothExtents) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const auto src = localSource("taunton_dtm", dtm);
  const std::string err =
      errorOf([&] { acquire(acquisition("taunton_dtm", "far", {}, std::array<double, 4>{0, 0, 100, 100}), src); });
  EXPECT_NE(err.find("'far'"), std::string::npos) << err;
  EXPECT_NE(err.find("'taunton_dtm'"), std::string::npos) << err;
  EXPECT_NE(err.find("[0, 0, 100, 100]"), std::string::npos) << err;
  EXPECT_NE(err.find("320999"), std::string::npos) << err;
  // In another CRS: the hint gives the source extent in the acquisition's CRS.
  const std::string err2 = errorOf(
      [&] { acquire(acquisition("taunton_dtm", "far", {}, std::array<double, 4>{2, 40, 3, 41}, "EPSG:4326"), src); });
  EXPECT_NE(err2.find("EPSG:4326"), std::string::npos) << err2;
  EXPECT_NE(err2.find("-3.1"), std::string::npos) << err2;
  // An inverted bbox.
  const std::string err3 =
      errorOf([&] { acquire(acquisition("taunton_dtm", "inv", {}, std::array<double, 4>{322000, 130000, 321000, 129000}), src); });
  EXPECT_NE(err3.find("inverted"), std::string::npos) << err3;
}

TEST(Acquire, OptionsAreValidated) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  const auto src = localSource("taunton_dtm", dtm);
  const std::string err = errorOf([&] { acquire(acquisition("taunton_dtm", "a", {{"resampling", "bilinaer"}}), src); });
  EXPECT_NE(err.find("bilinear"), std::string::npos) << err;
  const std::string err2 = errorOf([&] { acquire(acquisition("taunton_dtm", "a", {{"bandd", 1}}), src); });
  EXPECT_NE(err2.find("band"), std::string::npos) << err2;
  const std::string err3 = errorOf([&] { acquire(acquisition("taunton_dtm", "a", {{"band", 2}}), src); });
  EXPECT_NE(err3.find("no band 2"), std::string::npos) << err3;
  const std::string err4 = errorOf([&] { acquire(acquisition("taunton_dtm", "a", {{"kind", "features"}}), src); });
  EXPECT_NE(err4.find("no vector layer"), std::string::npos) << err4;
  // XYZ without CRS cannot be reprojected.
  TG_REQUIRE_SHARED(xyz, "devils_tower/devils_tower_ground_2m.xyz");
  const std::string err5 = errorOf([&] { acquire(acquisition("x", "a", {}, std::nullopt, "EPSG:4326"), localSource("x", xyz)); });
  EXPECT_NE(err5.find("declare \"crs\""), std::string::npos) << err5;

  const auto specs = acquisitionOptions();
  for (const char* name : {"kind", "layer", "where", "band", "bands", "nodata", "resampling", "resolution", "margin"})
    EXPECT_TRUE(std::any_of(specs.begin(), specs.end(), [&](const OptionSpec& s) { return s.name == name; })) << name;
  for (const auto& s : specs) EXPECT_FALSE(s.description.empty()) << s.name;
}

// Acquisitions from several threads at once (GDAL registered once; error capture per thread).
TEST(Acquire, ConcurrentAcquisitions) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  TG_REQUIRE_SHARED(b, "taunton/buildings.shp");
  std::vector<std::size_t> cells(4, 0), features(4, 0);
  std::vector<std::string> errors(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      try {
        const double x = 321200 + t * 300;
        auto r = as<ElevationRaster>(acquire(acquisition("d", "d", {{"margin", 0}}, std::array<double, 4>{x, 129500, x + 200, 129700}),
                                             localSource("d", dtm)));
        cells[static_cast<std::size_t>(t)] = r->z.size();
        auto f = as<FeatureSet>(acquire(acquisition("b", "b"), localSource("b", b)));
        features[static_cast<std::size_t>(t)] = f->features.size();
        // An error in one thread stays in that thread's tg::Error.
        errors[static_cast<std::size_t>(t)] = errorOf([&] { acquire(acquisition("b", "bad", {{"where", "nope = "}}), localSource("b", b)); });
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(t)] = std::string("unexpected: ") + e.what();
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(cells[static_cast<std::size_t>(t)], 201u * 201u);  // the grid origin is 3 mm off whole metres
    EXPECT_EQ(features[static_cast<std::size_t>(t)], 401u);
    EXPECT_NE(errors[static_cast<std::size_t>(t)].find("'bad'"), std::string::npos) << errors[static_cast<std::size_t>(t)];
  }
}

}  // namespace
}  // namespace tg::test
