// Heights between vertical datums in the queries' answers (query/answers.hpp, issue 13): a
// terrain whose CRS says its heights are EGM96 heights, asked in EPSG:4979 (ellipsoidal heights),
// answers Z moved by the geoid undulation PROJ's EGM96 grid gives at that point, and back.
#include <gtest/gtest.h>
#include <proj.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "core/diagnostics.hpp"
#include "geo/crs.hpp"
#include "query/answers.hpp"
#include "synth/region.hpp"

namespace tg::test {
namespace {

// The synthetic region's heights placed at 9 E, 48 N on UTM 32N, in `crs`.
ElevationRaster placed(const std::string& crs) {
  ElevationRaster r = regionDem({}, 200, 200);
  r.crs = Crs::fromUser(crs);
  r.grid.x0 = 500000;
  r.grid.y0 = 5316000 + 200 * std::fabs(r.grid.dy);  // the top edge (rows go south)
  return r;
}

// EGM96's undulation N at (lon, lat) straight from PROJ's grid (bilinear, as PROJ reads it):
// ellipsoidal height = EGM96 height + N.
double undulation(double lon, double lat) {
  PJ_CONTEXT* ctx = proj_context_create();
  PJ* p = proj_create(ctx, "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=vgridshift +grids=egm96_15.gtx +multiplier=1");
  double n = std::numeric_limits<double>::quiet_NaN();
  if (p) {
    PJ_COORD c = proj_coord(lon, lat, 0, 0);
    n = proj_trans(p, PJ_FWD, c).xyz.z;
    proj_destroy(p);
  }
  proj_context_destroy(ctx);
  return n;
}

// Whether PROJ finds the grid (it opens it when it builds the step).
bool gridInstalled(const std::string& grid) {
  PJ_CONTEXT* ctx = proj_context_create();
  PJ* p = proj_create(ctx, ("+proj=vgridshift +grids=" + grid).c_str());
  const bool ok = p != nullptr;
  if (p) proj_destroy(p);
  proj_context_destroy(ctx);
  return ok;
}

TEST(QueryHeights, EllipsoidalHeightsAreTheTerrainsPlusTheGeoidUndulation) {
  if (!std::isfinite(undulation(9, 48))) GTEST_SKIP() << "PROJ's egm96_15.gtx is not installed (Debian's proj-data ships it)";
  const query::TerrainSurface s(placed("EPSG:32632+5773"));  // WGS 84 / UTM 32N + EGM96 height
  const ElevationRaster& r = s.raster();
  ASSERT_TRUE(r.crs.hasHeights());
  const query::Terrain t{"Dem", s};
  const Transformer toLonLat(r.crs, Crs::fromUser("EPSG:4326"));
  int checked = 0;
  for (const auto& [c, row] : {std::pair{17, 23}, std::pair{150, 99}, std::pair{3, 190}}) {
    const auto ll = toLonLat.transform(r.grid.cellX(c), r.grid.cellY(row));
    ASSERT_NEAR(ll[0], 9.0, 0.01);
    const double N = undulation(ll[0], ll[1]);
    ASSERT_GT(std::fabs(N), 30.0) << "EGM96 is about 48 m above WGS 84 here";
    // the height at a cell centre: the terrain's (EGM96), and h + N ellipsoidal in the asked CRS
    query::QueryParams q;
    q.kind = "height";
    q.crs = "EPSG:4979";
    q.at = {ll[0], ll[1]};
    Json a = query::answer(t, q).json;
    const double h = a.at("height").get<double>();
    EXPECT_NEAR(h, double(r.at(c, row)), 1e-6);
    EXPECT_NEAR(a.at("in_asked_crs").at("height").get<double>() - h, N, 1e-3);
    EXPECT_EQ(a.at("input").at("heights").get<std::string>().rfind("transformed", 0), 0u) << a.at("input").dump();
    std::printf("(%.5f, %.5f): N = %.3f m, height %.3f m, ellipsoidal %.3f m; %s\n", ll[0], ll[1], N, h,
                a.at("in_asked_crs").at("height").get<double>(), a.at("input").at("heights").get<std::string>().c_str());
    // a sight line from an ellipsoidal height: the terrain's Z is N lower, and comes back
    q.kind = "los";
    q.at.clear();
    const double zE = h + N + 25;
    q.from = {ll[0], ll[1], zE};
    const auto ll2 = toLonLat.transform(r.grid.cellX(100), r.grid.cellY(100));
    q.to = {ll2[0], ll2[1], 400.0};
    a = query::answer(t, q).json;
    EXPECT_NEAR(a.at("from")[2].get<double>(), zE - N, 1e-3) << "25 m above the ground";
    EXPECT_NEAR(a.at("from")[2].get<double>() - h, 25.0, 1e-3);
    EXPECT_NEAR(a.at("to")[2].get<double>(), 400.0 - undulation(ll2[0], ll2[1]), 1e-3);
    EXPECT_NEAR(a.at("in_asked_crs").at("from")[2].get<double>(), zE, 1e-6) << "round trip";
    EXPECT_NEAR(a.at("in_asked_crs").at("to")[2].get<double>(), 400.0, 1e-6);
    // above the ground: Z is not a height of any datum, and is not moved
    q.aboveGround = true;
    q.from = {ll[0], ll[1], 25.0};
    a = query::answer(t, q).json;
    EXPECT_NEAR(a.at("from")[2].get<double>(), h + 25, 1e-6);
    EXPECT_NEAR(a.at("in_asked_crs").at("from")[2].get<double>(), h + 25 + N, 1e-3);
    // a batch moves them the same way
    const std::vector<std::vector<double>> from = {{ll[0], ll[1], zE}}, to = {{ll2[0], ll2[1], 400.0}};
    q.aboveGround = false;
    const Json b = query::losBatch(t, from, to, q);
    EXPECT_NEAR(b.at("results")[0].at("from")[2].get<double>(), zE - N, 1e-3);
    EXPECT_NEAR(b.at("results")[0].at("in_asked_crs").at("from")[2].get<double>(), zE, 1e-6);
    // a CRS without heights (EPSG:4326): Z stays the terrain's, as before
    q.kind = "height";
    q.crs = "EPSG:4326";
    q.from.clear();
    q.to.clear();
    q.at = {ll[0], ll[1]};
    a = query::answer(t, q).json;
    EXPECT_FALSE(a.at("input").contains("heights"));
    EXPECT_FALSE(a.at("in_asked_crs").contains("height"));
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

TEST(QueryHeights, WithoutAVerticalDatumOrItsGridZIsKeptOrRefused) {
  // a terrain CRS without a vertical part: Z kept, and the answer says why
  {
    const query::TerrainSurface s(placed("EPSG:32632"));
    const query::Terrain t{"Dem", s};
    const auto ll = Transformer(s.raster().crs, Crs::fromUser("EPSG:4326")).transform(s.raster().grid.cellX(50), s.raster().grid.cellY(50));
    query::QueryParams q;
    q.kind = "los";
    q.crs = "EPSG:4979";
    q.from = {ll[0], ll[1], 500.0};
    q.to = {ll[0] + 0.001, ll[1], 500.0};
    const Json a = query::answer(t, q).json;
    EXPECT_DOUBLE_EQ(a.at("from")[2].get<double>(), 500.0);
    EXPECT_NE(a.at("input").at("heights").get<std::string>().find("no vertical datum"), std::string::npos);
  }
  // EGM2008 heights: Debian's proj-data lacks its grid; the error names it
  {
    const query::TerrainSurface s(placed("EPSG:32632+3855"));
    const query::Terrain t{"Dem", s};
    const auto ll = Transformer(s.raster().crs, Crs::fromUser("EPSG:4326")).transform(s.raster().grid.cellX(50), s.raster().grid.cellY(50));
    query::QueryParams q;
    q.kind = "height";
    q.crs = "EPSG:4979";
    q.at = {ll[0], ll[1]};
    if (gridInstalled("us_nga_egm08_25.tif")) {
      EXPECT_NO_THROW((void)query::answer(t, q)) << "the grid is installed here";
    } else {
      try {
        (void)query::answer(t, q);
        ADD_FAILURE() << "EGM2008 heights without the grid";
      } catch (const Error& e) {
        const std::string m = std::string(e.what()) + " / " + e.diagnostics().items().front().hint;
        std::printf("%s\n", m.c_str());
        EXPECT_NE(m.find("us_nga_egm08_25.tif"), std::string::npos) << m;
        EXPECT_NE(m.find("not installed"), std::string::npos) << m;
      }
    }
  }
}

}  // namespace
}  // namespace tg::test
