// The cache's binary encoding of every data kind (data/codec.hpp): exact round trips, and
// damaged buffers refused with an exception, never read out of bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "data/codec.hpp"

using namespace tg;

namespace {

template <class T> std::shared_ptr<const T> roundTrip(const std::shared_ptr<const T>& v) {
  std::string bytes;
  encodeValue(DataValue(v), bytes);
  const DataValue back = decodeValue(bytes.data(), bytes.size());
  const auto* p = std::get_if<std::shared_ptr<const T>>(&back);
  EXPECT_NE(p, nullptr) << "decoded another kind";
  return p ? *p : nullptr;
}

std::shared_ptr<const FeatureSet> sampleFeatures() {
  auto fs = std::make_shared<FeatureSet>();
  fs->layer = "buildings";
  fs->crs = Crs::fromUser("EPSG:3946");
  fs->fields = {{Field::Type::Integer, "levels"}, {Field::Type::Real, "height"}, {Field::Type::String, "name"}};
  Feature f;
  f.fid = 42;
  f.geometry.type = Geometry::Type::Polygon;
  f.geometry.polygons.push_back({{{{0, 0, 1}, {10, 0, 2}, {10, 10, std::nan("")}}, {{{2, 2}, {3, 2}, {3, 3}}}}});
  f.attributes = {std::int64_t{3}, 9.5, std::string("Hall")};
  fs->features.push_back(f);
  Feature g;
  g.fid = -1;
  g.geometry.type = Geometry::Type::Line;
  g.geometry.lines = {{{1, 2}, {3, 4}}};
  g.attributes = {std::monostate{}, std::monostate{}, std::string()};
  fs->features.push_back(g);
  fs->extent = Extent{0, 0, 10, 10};
  return fs;
}

}  // namespace

TEST(Codec, ElevationRasterRoundTripsBitForBitWithNaNNoData) {
  auto r = std::make_shared<ElevationRaster>();
  r->grid = {3, 2, 1840000.5, 5172000.25, 1.41044, -1.41044};
  r->crs = Crs::fromUser("EPSG:3946");
  r->verticalUnit = 0.3048006;
  r->z = {1.5f, std::nanf(""), -0.0f, 1e30f, 2.25f, 7.0f};
  const auto b = roundTrip(std::shared_ptr<const ElevationRaster>(r));
  ASSERT_TRUE(b);
  EXPECT_EQ(std::memcmp(&b->grid, &r->grid, sizeof r->grid), 0);
  EXPECT_EQ(b->crs.definition(), "EPSG:3946");
  EXPECT_EQ(b->verticalUnit, r->verticalUnit);
  ASSERT_EQ(b->z.size(), r->z.size());
  EXPECT_EQ(std::memcmp(b->z.data(), r->z.data(), r->z.size() * sizeof(float)), 0);
}

TEST(Codec, FeaturesPointCloudsImagesAndModelsRoundTrip) {
  const auto fs = roundTrip(sampleFeatures());
  ASSERT_TRUE(fs);
  EXPECT_EQ(fs->layer, "buildings");
  ASSERT_EQ(fs->fields.size(), 3u);
  EXPECT_EQ(fs->fields[1].type, Field::Type::Real);
  ASSERT_EQ(fs->features.size(), 2u);
  EXPECT_EQ(fs->features[0].fid, 42);
  EXPECT_EQ(fs->features[0].geometry.polygons[0].rings[1].size(), 3u);
  EXPECT_TRUE(std::isnan(fs->features[0].geometry.polygons[0].rings[0][2].z));
  EXPECT_EQ(std::get<std::int64_t>(fs->features[0].attributes[0]), 3);
  EXPECT_EQ(std::get<std::string>(fs->features[0].attributes[2]), "Hall");
  EXPECT_TRUE(std::holds_alternative<std::monostate>(fs->features[1].attributes[0]));
  EXPECT_EQ(fs->features[1].geometry.type, Geometry::Type::Line);

  auto pc = std::make_shared<PointCloud>();
  pc->x = {1, 2}, pc->y = {3, 4}, pc->z = {5, 6};
  pc->classification = {2, 6};
  pc->intensity = {100, 200};
  pc->verticalUnit = 0.3048;
  const auto pc2 = roundTrip(std::shared_ptr<const PointCloud>(pc));
  ASSERT_TRUE(pc2);
  EXPECT_EQ(pc2->x, pc->x);
  EXPECT_EQ(pc2->classification, pc->classification);
  EXPECT_TRUE(pc2->r.empty());
  EXPECT_TRUE(pc2->crs.empty());

  auto img = std::make_shared<Image>();
  img->grid = {2, 1, 0, 1, 1, -1};
  img->georeferenced = true;
  img->channels = 4;
  img->pixels = {1, 2, 3, 4, 5, 6, 7, 8};
  img->encoding = "jpeg";
  img->encodingQuality = 77;

  auto model = std::make_shared<Model>();
  model->frame.crs = Crs::fromUser("EPSG:3946");
  model->frame.origin = {1840000, 5170000, 100};
  model->frame.vunit = 0.5;
  Mesh m;
  m.name = "Town";
  m.role = MeshRole::Buildings;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  m.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1};
  m.uvs = {0, 0, 1, 0, 0, 1};
  m.indices = {0, 1, 2};
  m.lines = {0, 1};
  m.featureIds = {0, 0, 0};
  m.texture = img;
  auto table = std::make_shared<PropertyTable>();
  table->name = "building";
  table->fields = {{Field::Type::String, "name"}};
  table->rows = {{std::string("A")}};
  m.table = table;
  auto net = std::make_shared<RoadNetworkData>();
  net->spacing = 1.5;
  RoadCentreline rc;
  rc.feature = 3, rc.name = "Rue \"A\"", rc.roadClass = "residential", rc.halfWidth = 2.75, rc.priority = 5055;
  rc.pts = {{0, 0}, {1.5, 0.1}}, rc.s = {0, 1.5033}, rc.z = {10, 10.25}, rc.tilt = {0.01, -0.02};
  net->roads.push_back(rc);
  m.roadNetwork = net;
  model->meshes.push_back(m);
  model->terrain.mode = "adaptive";
  model->terrain.maxError = 0.25;
  auto flat = std::make_shared<ElevationRaster>();
  flat->grid = {3, 2, 1840000, 5170000, 1, -1};
  flat->z = {1, 2, std::numeric_limits<float>::quiet_NaN(), 4, 5, 6};
  model->terrain.raster = flat;
  model->terrain.keepBelow = {0, 1, 0, 0, 1, 1};
  const auto mo = roundTrip(std::shared_ptr<const Model>(model));
  ASSERT_TRUE(mo);
  ASSERT_EQ(mo->meshes.size(), 1u);
  const Mesh& b = mo->meshes[0];
  EXPECT_EQ(b.name, "Town");
  EXPECT_EQ(b.role, MeshRole::Buildings);
  EXPECT_EQ(b.positions, m.positions);
  EXPECT_EQ(b.uvs, m.uvs);
  EXPECT_EQ(b.lines, m.lines);
  EXPECT_EQ(b.featureIds, m.featureIds);
  ASSERT_TRUE(b.texture);
  EXPECT_EQ(b.texture->pixels, img->pixels);
  EXPECT_EQ(b.texture->encoding, "jpeg");
  EXPECT_EQ(b.texture->encodingQuality, 77);
  ASSERT_TRUE(b.table);
  EXPECT_EQ(std::get<std::string>(b.table->rows[0][0]), "A");
  // the road network a road mesh was built from (OPENDRIVE reads it)
  ASSERT_TRUE(b.roadNetwork);
  EXPECT_EQ(b.roadNetwork->spacing, 1.5);
  ASSERT_EQ(b.roadNetwork->roads.size(), 1u);
  const RoadCentreline& rb = b.roadNetwork->roads[0];
  EXPECT_EQ(rb.feature, 3u);
  EXPECT_EQ(rb.name, rc.name);
  EXPECT_EQ(rb.roadClass, "residential");
  EXPECT_EQ(rb.halfWidth, 2.75);
  EXPECT_EQ(rb.priority, 5055);
  EXPECT_EQ(rb.pts, rc.pts);
  EXPECT_EQ(rb.s, rc.s);
  EXPECT_EQ(rb.z, rc.z);
  EXPECT_EQ(rb.tilt, rc.tilt);
  EXPECT_EQ(mo->frame.origin, model->frame.origin);
  EXPECT_EQ(mo->frame.vunit, 0.5);
  EXPECT_EQ(mo->terrain.mode, "adaptive");
  EXPECT_EQ(mo->terrain.maxError, 0.25);
  ASSERT_TRUE(mo->terrain.raster);
  EXPECT_EQ(mo->terrain.raster->grid.width, 3);
  EXPECT_EQ(mo->terrain.raster->z[1], 2.0f);
  EXPECT_TRUE(std::isnan(mo->terrain.raster->z[2]));
  EXPECT_EQ(mo->terrain.keepBelow, model->terrain.keepBelow);
  // a model without a re-derived raster stays without one
  model->terrain.raster = nullptr;
  model->terrain.keepBelow.clear();
  const auto plain = roundTrip(std::shared_ptr<const Model>(model));
  ASSERT_TRUE(plain);
  EXPECT_FALSE(plain->terrain.raster);
  EXPECT_TRUE(plain->terrain.keepBelow.empty());
}

TEST(Codec, TruncatedOrDamagedBuffersAreRefusedNotOverread) {
  std::string bytes;
  encodeValue(DataValue(sampleFeatures()), bytes);
  // Every truncation is refused.
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut = bytes.substr(0, n);  // its own allocation: ASan sees any over-read
    EXPECT_ANY_THROW(decodeValue(cut.data(), cut.size())) << "prefix of " << n << " bytes";
  }
  // Random byte damage: refused or decoded, never a crash or an over-read (ASan).
  std::mt19937 rng(5);
  int refused = 0;
  for (int i = 0; i < 2000; ++i) {
    std::string d = bytes;
    d[rng() % d.size()] = static_cast<char>(rng());
    try {
      decodeValue(d.data(), d.size());
    } catch (const std::exception&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
}
