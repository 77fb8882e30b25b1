#include <gtest/gtest.h>

#include <cmath>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "geo/ecef.hpp"
#include "geo/local_frame.hpp"

using namespace tg;

TEST(Crs, ParsesAuthorityCodesAndKnowsItsUnits) {
  const Crs lambert = Crs::fromUser("EPSG:3946");
  EXPECT_TRUE(lambert.isProjected());
  EXPECT_EQ(lambert.epsgCode().value_or(""), "EPSG:3946");
  EXPECT_DOUBLE_EQ(lambert.linearUnitToMetre(), 1.0);
  const Crs feet = Crs::fromUser("EPSG:2994");  // NAD83(HARN) / Oregon GIC Lambert (ft)
  EXPECT_NEAR(feet.linearUnitToMetre(), 0.3048, 1e-6);
  const Crs wgs = Crs::fromUser("EPSG:4326");
  EXPECT_TRUE(wgs.isGeographic());
  EXPECT_TRUE(std::isnan(wgs.linearUnitToMetre()));
  EXPECT_TRUE(Crs::fromUser(wgs.wkt()).equivalentTo(wgs));
  EXPECT_THROW(Crs::fromUser("EPSG:99999999"), Error);
  EXPECT_FALSE(Crs::tryFromUser("not a crs"));
}

TEST(Transformer, UsesGisOrderAndRoundTrips) {
  // Lyon's Place Bellecour in CC46 vs WGS 84 (lon, lat order whatever EPSG says).
  const Transformer fwd(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:3946"));
  const auto p = fwd.transform(4.8320, 45.7578);
  EXPECT_NEAR(p[0], 1842000, 2000);  // easting first
  EXPECT_NEAR(p[1], 5174000, 3000);
  const Transformer back(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:4326"));
  const auto q = back.transform(p[0], p[1]);
  EXPECT_NEAR(q[0], 4.8320, 1e-9);
  EXPECT_NEAR(q[1], 45.7578, 1e-9);
  const Extent e = fwd.transformExtent({4.8, 45.7, 4.9, 45.8});
  EXPECT_TRUE(e.valid());
  EXPECT_GT(e.width(), 7000);
  EXPECT_TRUE(Transformer(Crs::fromUser("EPSG:3946"), Crs::fromUser("EPSG:3946")).isIdentity());
}

TEST(Geo, UtmZoneAndLocalFrame) {
  EXPECT_EQ(utmCrsFor(100.57, 13.72).epsgCode().value_or(""), "EPSG:32647");
  EXPECT_EQ(utmCrsFor(-104.7, 44.6).epsgCode().value_or(""), "EPSG:32613");
  EXPECT_EQ(utmCrsFor(-70, -33).epsgCode().value_or(""), "EPSG:32719");
  LocalFrame f;
  f.origin = {1000, 2000, 0};
  f.unit = 0.3048;
  const auto l = f.toLocal(1010, 1990, 5);
  EXPECT_NEAR(l[0], 3.048, 1e-12);
  EXPECT_NEAR(l[1], -3.048, 1e-12);
  const auto m = f.toMap(l[0], l[1], l[2]);
  EXPECT_NEAR(m[0], 1010, 1e-9);
  EXPECT_NEAR(m[1], 1990, 1e-9);
}

// A compound CRS keeps its horizontal part for planimetry and its vertical part for placing
// heights on the globe: EGM96 heights (Debian's proj-data has the grid) land one geoid
// undulation (~50 m around Lyon) above the same numbers taken as ellipsoidal heights; a vertical
// CRS whose grid is not installed is reported as approximate, not silently applied.
TEST(Crs, CompoundHeightsArePlacedWithTheirGeoid) {
  const tg::Crs plain = tg::Crs::fromUser("EPSG:3946");
  const tg::Crs egm = tg::Crs::fromUser("EPSG:3946+5773");
  EXPECT_TRUE(egm.isProjected());
  EXPECT_TRUE(egm.equivalentTo(plain));  // the same plane coordinates
  EXPECT_EQ(egm.epsgCode().value_or(""), "EPSG:3946");
  EXPECT_EQ(egm.verticalName(), "EGM96 height");
  EXPECT_TRUE(plain.verticalName().empty());
  // the compound WKT (what glTF extras record) reads back as the same compound CRS
  EXPECT_EQ(plain.wktWithHeights(), plain.wkt());
  EXPECT_EQ(tg::Crs::fromUser(egm.wktWithHeights()).verticalName(), "EGM96 height");

  const double x = 1842000, y = 5172000, h = 100;
  const tg::Crs geo3d = tg::Crs::fromUser("EPSG:4979");
  const auto a = tg::Transformer(plain, geo3d, true).transform(x, y, h);
  const tg::Transformer viaGeoid(egm, geo3d, true);
  const auto b = viaGeoid.transform(x, y, h);
  EXPECT_FALSE(viaGeoid.heightsApproximate());
  EXPECT_NEAR(a[2], h, 1e-6) << "a 2D CRS: heights taken as ellipsoidal";
  EXPECT_GT(b[2] - h, 45.0) << "EGM96 undulation near Lyon is about +50 m";
  EXPECT_LT(b[2] - h, 55.0);
  EXPECT_NEAR(a[0], b[0], 1e-9);
  EXPECT_NEAR(a[1], b[1], 1e-9);
  // without heightsFromVerticalCrs (every planimetric use) the vertical part is ignored
  EXPECT_NEAR(tg::Transformer(egm, geo3d).transform(x, y, h)[2], h, 1e-6);

  // the ENU frame of tiles: the origin moves up by the undulation
  const tg::EnuFrame fp(plain, x, y, h), fe(egm, x, y, h);
  const auto& p = fp.originEcef();
  const auto& e = fe.originEcef();
  EXPECT_NEAR(std::hypot(e[0] - p[0], e[1] - p[1], e[2] - p[2]), b[2] - h, 1e-3);
  EXPECT_FALSE(fe.heightsApproximate());

  // NGF-IGN69 heights need IGN's RAF grid, which proj-data does not ship
  const tg::Crs ngf = tg::Crs::fromUser("EPSG:3946+5720");
  EXPECT_FALSE(ngf.verticalName().empty());
  const tg::EnuFrame fn(ngf, x, y, h);
  EXPECT_TRUE(fn.heightsApproximate()) << "PROJ passes heights through without the grid: say so";
}

// Transformer::heights: Z between CRSs that say what their heights are (issue 13's queries).
TEST(Crs, HeightsMoveThroughTheGeoidOrNameTheMissingGrid) {
  EXPECT_TRUE(tg::Crs::fromUser("EPSG:4979").hasHeights()) << "3D geographic: ellipsoidal heights";
  EXPECT_TRUE(tg::Crs::fromUser("EPSG:32632+5773").hasHeights()) << "compound: EGM96 heights";
  EXPECT_FALSE(tg::Crs::fromUser("EPSG:4326").hasHeights());
  EXPECT_FALSE(tg::Crs::fromUser("EPSG:32632").hasHeights());
  const tg::Crs egm96 = tg::Crs::fromUser("EPSG:32632+5773"), ellipsoidal = tg::Crs::fromUser("EPSG:4979");
  const tg::Transformer down = tg::Transformer::heights(ellipsoidal, egm96), up = tg::Transformer::heights(egm96, ellipsoidal);
  const auto p = down.transform(9.0, 48.0, 500.0);
  EXPECT_NEAR(p[0], 500000.0, 1e-3) << "UTM 32N's central meridian";
  const double n = 500.0 - p[2];  // EGM96 is about 48 m above the ellipsoid at 9 E, 48 N
  EXPECT_GT(n, 45.0);
  EXPECT_LT(n, 51.0);
  const auto back = up.transform(p[0], p[1], p[2]);
  EXPECT_NEAR(back[0], 9.0, 1e-9);
  EXPECT_NEAR(back[2], 500.0, 1e-6);
  const auto again = down.clone().transform(9.0, 48.0, 500.0);
  EXPECT_DOUBLE_EQ(again[2], p[2]) << "a clone takes the same operation";
  EXPECT_THROW((void)tg::Transformer::heights(ellipsoidal, tg::Crs::fromUser("EPSG:32632")), tg::Error) << "no vertical datum";
  try {
    (void)tg::Transformer::heights(ellipsoidal, tg::Crs::fromUser("EPSG:32632+3855"));
    // (the grid is installed here: nothing to refuse)
  } catch (const tg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("us_nga_egm08_25.tif"), std::string::npos) << e.what();
  }
}
