// Quality measures (graph/quality.hpp) on small data whose answers are known by construction.
#include <gtest/gtest.h>

#include <cmath>

#include "graph/quality.hpp"

using namespace tg;

namespace {

std::shared_ptr<ElevationRaster> ramp(int w, int h, double dx, float offset = 0) {
  auto r = std::make_shared<ElevationRaster>();
  r->grid = GridGeometry{w, h, 1000.0, 2000.0, dx, -dx};
  r->crs = Crs::fromUser("EPSG:32613");
  for (int row = 0; row < h; ++row)
    for (int col = 0; col < w; ++col) r->z.push_back(static_cast<float>(col * dx) + offset);  // 1 m per m eastwards
  return r;
}

}  // namespace

TEST(Quality, RasterMeasuresAndComparisonWithATrustedRaster) {
  auto a = ramp(20, 10, 2.0);
  a->z[0] = std::nanf("");
  a->z[1] = std::nanf("");
  QualityInputs in;
  in.bbox = Extent{1000, 1980, 1040, 2000};  // the whole grid
  auto trusted = ramp(20, 10, 2.0, 0.5f);      // 0.5 m higher everywhere
  in.trusted = {{"T", trusted}};
  const Json q = measureQuality(DataValue(std::shared_ptr<const ElevationRaster>(a)), in);
  EXPECT_DOUBLE_EQ(q["resolution"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(q["nodata_share"].get<double>(), 2.0 / 200.0);
  EXPECT_DOUBLE_EQ(q["coverage"].get<double>(), 198.0 / 200.0);
  EXPECT_DOUBLE_EQ(q["min"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(q["max"].get<double>(), 38.0);
  EXPECT_EQ(q["crs_accuracy"], 0.0);
  EXPECT_NEAR(qualityValue(q, "bias_vs:T"), -0.5, 1e-6);
  EXPECT_NEAR(qualityValue(q, "rmse_vs:T"), 0.5, 1e-6);
  EXPECT_NEAR(qualityValue(q, "max_diff_vs:T"), 0.5, 1e-6);
  EXPECT_DOUBLE_EQ(qualityValue(q, "compared_share_vs:T"), 198.0 / 200.0);
  EXPECT_TRUE(std::isnan(qualityValue(q, "rmse_vs:Other")));

  // a 1 m eastward shift of the grid on a 1 m/m ramp: every height 1 m off, inside the overlap
  auto shifted = ramp(20, 10, 2.0);
  shifted->grid.x0 += 1.0;
  const RasterComparison c = compareRasters(*shifted, *ramp(20, 10, 2.0));
  EXPECT_NEAR(c.bias, -1.0, 1e-5);
  EXPECT_NEAR(c.rmse, 1.0, 1e-5);
  EXPECT_LT(c.comparedShare, 1.0);  // the last column's centres fall outside the trusted grid's cells
  EXPECT_GT(c.comparedShare, 0.9);

  // a ballpark reprojection is "unknown", NaN in expressions
  OperationInfo ballpark;
  ballpark.name = "Ballpark geographic offset";
  ballpark.ballpark = true;
  in.reprojection = ballpark;
  in.trusted.clear();
  const Json qb = measureQuality(DataValue(std::shared_ptr<const ElevationRaster>(a)), in);
  EXPECT_EQ(qb["crs_accuracy"], "unknown");
  EXPECT_TRUE(std::isnan(qualityValue(qb, "crs_accuracy")));
}

TEST(Quality, FeaturesCountInvalidGeometriesAndAttributeShares) {
  auto f = std::make_shared<FeatureSet>();
  f->fields = {Field{}, Field{}};
  f->fields[0].name = "height";
  f->fields[1].name = "name";
  auto square = [](double x) {
    Geometry g;
    g.type = Geometry::Type::Polygon;
    g.polygons.push_back(Polygon{{Ring{{x, 0, 0}, {x + 1, 0, 0}, {x + 1, 1, 0}, {x, 1, 0}}}});
    return g;
  };
  for (int i = 0; i < 4; ++i) {
    Feature ft;
    ft.geometry = square(i * 2);
    ft.attributes = {i < 3 ? AttributeValue(10.0 + i) : AttributeValue(), AttributeValue(std::string(i == 0 ? "a" : ""))};
    f->features.push_back(ft);
  }
  f->features[3].geometry.polygons[0].rings[0].resize(2);  // degenerate
  QualityInputs in;
  in.usedAttributes = {"height", "levels"};
  const Json q = measureQuality(DataValue(std::shared_ptr<const FeatureSet>(f)), in);
  EXPECT_EQ(q["count"], 4);
  EXPECT_EQ(q["invalid"], 1);
  EXPECT_DOUBLE_EQ(qualityValue(q, "invalid_share"), 0.25);
  EXPECT_DOUBLE_EQ(qualityValue(q, "attribute_share:height"), 0.75);
  EXPECT_DOUBLE_EQ(qualityValue(q, "attribute_share:name"), 0.25);
  EXPECT_DOUBLE_EQ(qualityValue(q, "attribute_share:levels"), 0.0);  // named by an operation, absent
}

TEST(Quality, PointCloudDensityClassesAndCoverage) {
  auto p = std::make_shared<PointCloud>();
  // 100 x 100 m, points on the western half only: 2 per m2 there
  for (int i = 0; i < 10000; ++i) {
    p->x.push_back((i % 50) + 0.5);
    p->y.push_back((i / 50) % 100 + 0.5);
    p->z.push_back(0);
    p->classification.push_back(i % 4 == 0 ? 6 : 2);
  }
  p->extent = Extent{0, 0, 100, 100};
  QualityInputs in;
  in.bbox = Extent{0, 0, 100, 100};
  const Json q = measureQuality(DataValue(std::shared_ptr<const PointCloud>(p)), in);
  EXPECT_EQ(q["count"], 10000);
  EXPECT_DOUBLE_EQ(q["points_per_m2"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(q["coverage"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(qualityValue(q, "class_share:2"), 0.75);
  EXPECT_DOUBLE_EQ(qualityValue(q, "class_share:6"), 0.25);
  EXPECT_EQ(q["classes"]["6"], 2500);
}

// crs_accuracy of a projection change on one datum is 0 m (PROJ gives -1 for conversions), a
// datum shift's is PROJ's figure, a ballpark's "unknown".
TEST(Quality, CrsAccuracyOfConversionsIsZeroAndOfBallparkUnknown) {
  auto accuracyOf = [](const std::string& from, const std::string& to, Extent area = {}) {
    QualityInputs in;
    in.reprojection = Transformer::best(Crs::fromUser(from), Crs::fromUser(to), false, area).operation();
    const Json q = measureQuality(DataValue(std::shared_ptr<const ElevationRaster>(ramp(4, 4, 2.0))), in);
    return std::make_pair(q["crs_accuracy"], in.reprojection->name);
  };
  // WGS 84 to UTM 32N, Lambert-93 to its own geographic CRS (RGF93 v1): conversions
  auto [utm, utmName] = accuracyOf("EPSG:4326", "EPSG:32632", Extent{8, 45, 9, 46});
  EXPECT_EQ(utm, 0.0) << utmName;
  EXPECT_EQ(utmName, "UTM zone 32N");
  auto [l93, l93Name] = accuracyOf("EPSG:2154", "EPSG:4171", Extent{650000, 6860000, 660000, 6870000});
  EXPECT_EQ(l93, 0.0) << l93Name;
  EXPECT_EQ(l93Name, "Inverse of Lambert-93");
  // Lambert-93 to WGS 84 goes through RGF93 v1 to WGS 84 (1), 1 m: not a mere conversion
  auto [wgs, wgsName] = accuracyOf("EPSG:2154", "EPSG:4326", Extent{650000, 6860000, 660000, 6870000});
  EXPECT_EQ(wgs, 1.0) << wgsName;
  // an unknown datum: a ballpark offset, "unknown"
  auto [bp, bpName] = accuracyOf("+proj=longlat +ellps=intl +no_defs +type=crs", "EPSG:4326");
  EXPECT_EQ(bp, "unknown") << bpName;
  const Transformer conv = Transformer::best(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:32632"), false, Extent{8, 45, 9, 46});
  EXPECT_TRUE(conv.operation().conversion);
  EXPECT_EQ(conv.operation().accuracyText(), "0 m");
}
