// Vector acquisitions through OGR from real shared data (counts from the data READMEs) and from
// GML/GeoPackage fixtures made with ogr2ogr in scratch folders.
#include <map>

#include "geo/crs.hpp"
#include "io_test_helpers.hpp"

namespace tg::test {
namespace {

std::shared_ptr<const FeatureSet> readFs(const SourceDecl& s, Json args = Json::object(),
                                         std::optional<std::array<double, 4>> bbox = std::nullopt,
                                         const std::string& crs = {}) {
  auto fs = as<FeatureSet>(acquire(acquisition(s.id, s.id + "_a", std::move(args), bbox, crs), s));
  EXPECT_TRUE(fs) << "not a feature set";
  return fs;
}

std::size_t countWith(const FeatureSet& fs, const std::string& field, const std::string& value) {
  const int i = fs.fieldIndex(field);
  if (i < 0) return 0;
  std::size_t n = 0;
  for (const auto& f : fs.features) {
    const auto* s = std::get_if<std::string>(&f.attributes[static_cast<std::size_t>(i)]);
    n += (s && *s == value) ? 1 : 0;
  }
  return n;
}

TEST(VectorSources, TauntonBuildingsRoadsTrees) {
  TG_REQUIRE_SHARED(b, "taunton/buildings.shp");
  TG_REQUIRE_SHARED(r, "taunton/roads.shp");
  TG_REQUIRE_SHARED(t, "taunton/trees.shp");
  const auto bs = localSource("buildings", b, {}, "Shapefile");
  const SourceInfo info = probeSource(bs);
  EXPECT_EQ(info.kind, DataKind::Features);
  EXPECT_EQ(info.driver, "ESRI Shapefile");
  EXPECT_NEAR(info.extent.xmin, 320989.5, 0.1);
  EXPECT_NEAR(info.extent.ymax, 130817.2, 0.1);

  auto fs = readFs(bs);
  ASSERT_TRUE(fs);
  EXPECT_EQ(fs->features.size(), 401u);
  EXPECT_EQ(fs->layer, "buildings");
  EXPECT_EQ(fs->crs.epsgCode().value_or(""), "EPSG:27700");
  ASSERT_GE(fs->fieldIndex("building"), 0);
  ASSERT_GE(fs->fieldIndex("osm_id"), 0);
  EXPECT_EQ(countWith(*fs, "building", "yes"), 388u);
  EXPECT_EQ(countWith(*fs, "building", "house"), 11u);
  std::size_t holes = 0;
  for (const auto& f : fs->features) {
    EXPECT_EQ(f.geometry.type, Geometry::Type::Polygon);
    ASSERT_FALSE(f.geometry.polygons.empty());
    EXPECT_GE(f.geometry.polygons[0].rings[0].size(), 3u);
    EXPECT_TRUE(std::isnan(f.geometry.polygons[0].rings[0][0].z));  // 2D
    for (const auto& p : f.geometry.polygons) holes += p.rings.size() - 1;
  }
  EXPECT_EQ(holes, 0u);
  EXPECT_NEAR(fs->extent.xmin, 320989.5, 0.1);

  // The `where` filter (OGR SQL) and the bbox spatial filter.
  auto houses = readFs(bs, {{"where", "building = 'house'"}});
  EXPECT_EQ(houses->features.size(), 11u);
  const std::array<double, 4> bbox{321500, 129500, 322000, 130000};
  auto inBox = readFs(bs, {}, bbox);
  EXPECT_GT(inBox->features.size(), 0u);
  EXPECT_LT(inBox->features.size(), 401u);
  for (const auto& f : inBox->features) {
    Extent e;
    for (const auto& p : f.geometry.polygons[0].rings[0]) e.expand(p.x, p.y);
    EXPECT_TRUE(e.intersects(Extent{bbox[0], bbox[1], bbox[2], bbox[3]}));
  }
  // Every building whose outline lies inside the box is there.
  std::size_t inside = 0;
  for (const auto& f : fs->features) {
    Extent e;
    for (const auto& p : f.geometry.polygons[0].rings[0]) e.expand(p.x, p.y);
    inside += Extent{bbox[0], bbox[1], bbox[2], bbox[3]}.contains(e) ? 1 : 0;
  }
  EXPECT_GE(inBox->features.size(), inside);

  auto roads = readFs(localSource("roads", r));
  EXPECT_EQ(roads->features.size(), 139u);
  EXPECT_EQ(countWith(*roads, "highway", "service"), 75u);
  for (const auto& f : roads->features) EXPECT_EQ(f.geometry.type, Geometry::Type::Line);
  auto trees = readFs(localSource("trees", t));
  EXPECT_EQ(trees->features.size(), 52u);
  EXPECT_EQ(trees->features[0].geometry.type, Geometry::Type::Point);
  ASSERT_GE(trees->fieldIndex("Easting"), 0);
}

TEST(VectorSources, ReprojectedBuildingsRoundTrip) {
  TG_REQUIRE_SHARED(b, "taunton/buildings.shp");
  const auto bs = localSource("buildings", b);
  auto native = readFs(bs);
  auto geo = readFs(bs, {}, std::nullopt, "EPSG:4326");
  ASSERT_EQ(native->features.size(), geo->features.size());
  EXPECT_TRUE(geo->crs.isGeographic());
  EXPECT_GT(geo->extent.xmin, -3.2);
  EXPECT_LT(geo->extent.xmax, -3.0);
  EXPECT_GT(geo->extent.ymin, 51.0);
  EXPECT_LT(geo->extent.ymax, 51.1);
  Transformer back(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:27700"));
  double worst = 0;
  for (std::size_t i = 0; i < geo->features.size(); i += 10) {
    const auto& g = geo->features[i].geometry.polygons[0].rings[0][0];
    const auto& n = native->features[i].geometry.polygons[0].rings[0][0];
    const auto p = back.transform(g.x, g.y);
    worst = std::max({worst, std::abs(p[0] - n.x), std::abs(p[1] - n.y)});
  }
  EXPECT_LT(worst, 1e-3);
  // A bbox in the acquisition CRS filters in that CRS.
  Transformer fwd(Crs::fromUser("EPSG:27700"), Crs::fromUser("EPSG:4326"));
  const Extent box = fwd.transformExtent(Extent{321500, 129500, 322000, 130000});
  auto some = readFs(bs, {}, std::array<double, 4>{box.xmin, box.ymin, box.xmax, box.ymax}, "EPSG:4326");
  EXPECT_GT(some->features.size(), 0u);
  EXPECT_LT(some->features.size(), 401u);
}

TEST(VectorSources, BalzersOsmHighwaysAndBuildings) {
  TG_REQUIRE_SHARED(osm, "balzers_osm/balzers_2013.osm");
  const auto s = localSource("balzers", osm, {}, "OSM");
  const SourceInfo info = probeSource(s);
  EXPECT_EQ(info.kind, DataKind::Features);
  EXPECT_EQ(info.driver, "OSM");
  EXPECT_EQ(info.crs, "EPSG:4326");

  auto buildings = readFs(s, {{"layer", "multipolygons"}, {"where", "building IS NOT NULL"}});
  EXPECT_EQ(buildings->features.size(), 1056u);
  EXPECT_EQ(countWith(*buildings, "building", "church"), 1u);
  for (const auto& f : buildings->features) EXPECT_EQ(f.geometry.type, Geometry::Type::Polygon);
  auto highways = readFs(s, {{"layer", "lines"}, {"where", "highway IS NOT NULL"}});
  EXPECT_EQ(highways->features.size(), 198u);
  EXPECT_EQ(countWith(*highways, "highway", "residential"), 92u);
  EXPECT_GT(highways->extent.xmin, 9.4);
  EXPECT_LT(highways->extent.xmax, 9.6);  // lon/lat order
  // Native (degree) bbox: OGR's spatial filter in the OSM layers.
  auto boxed = readFs(s, {{"layer", "multipolygons"}, {"where", "building IS NOT NULL"}},
                      std::array<double, 4>{9.495, 47.055, 9.505, 47.065});
  EXPECT_GT(boxed->features.size(), 0u);
  EXPECT_LT(boxed->features.size(), 1056u);
  for (const auto& f : boxed->features) {
    Extent e;
    for (const auto& p : f.geometry.polygons[0].rings[0]) e.expand(p.x, p.y);
    EXPECT_TRUE(e.intersects(Extent{9.495, 47.055, 9.505, 47.065}));
  }
  // "where" over all layers applies to the layers having its fields.
  auto allBuildings = readFs(s, {{"where", "building IS NOT NULL"}});
  EXPECT_EQ(allBuildings->features.size(), 1056u);
  auto mp = readFs(s, {{"layer", "multipolygons"}});
  EXPECT_EQ(mp->features.size(), 1090u);

  // All layers at once: each feature says which layer it came from.
  auto all = readFs(s);
  const int li = all->fieldIndex("_layer");
  ASSERT_GE(li, 0);
  std::map<std::string, std::size_t> perLayer;
  for (const auto& f : all->features) ++perLayer[std::get<std::string>(f.attributes[static_cast<std::size_t>(li)])];
  EXPECT_EQ(perLayer["points"], 82u);
  EXPECT_EQ(perLayer["lines"], 243u);
  EXPECT_EQ(perLayer["multilinestrings"], 5u);
  EXPECT_EQ(perLayer["multipolygons"], 1090u);

  // Into UTM 32N with a bbox there: fewer buildings, metric coordinates.
  Transformer fwd(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:32632"));
  const auto c = fwd.transform(9.50, 47.06);
  auto utm = readFs(s, {{"layer", "multipolygons"}, {"where", "building IS NOT NULL"}},
                    std::array<double, 4>{c[0] - 300, c[1] - 300, c[0] + 300, c[1] + 300}, "EPSG:32632");
  EXPECT_GT(utm->features.size(), 0u);
  EXPECT_LT(utm->features.size(), 1056u);
  EXPECT_GT(utm->extent.xmin, 500000);
}

TEST(VectorSources, DelftGeoJsonHoles) {
  TG_REQUIRE_SHARED(b, "delft/buildings_bgt_pand.geojson");
  TG_REQUIRE_SHARED(r, "delft/roads_bgt_wegdeel.geojson");
  auto bs = readFs(localSource("b", b, {}, "GeoJSON"));
  EXPECT_EQ(bs->features.size(), 160u);
  EXPECT_EQ(bs->crs.epsgCode().value_or(""), "EPSG:28992");
  std::size_t withHoles = 0;
  for (const auto& f : bs->features)
    for (const auto& p : f.geometry.polygons) withHoles += p.rings.size() > 1 ? 1 : 0;
  EXPECT_EQ(withHoles, 1u);
  ASSERT_GE(bs->fieldIndex("identificatiebagpnd"), 0);
  auto rs = readFs(localSource("r", r));
  EXPECT_EQ(rs->features.size(), 151u);
  std::size_t holes = 0, polysWithHoles = 0;
  for (const auto& f : rs->features)
    for (const auto& p : f.geometry.polygons) {
      holes += p.rings.size() - 1;
      polysWithHoles += p.rings.size() > 1 ? 1 : 0;
    }
  EXPECT_EQ(holes, 38u);
  EXPECT_EQ(polysWithHoles, 20u);
  EXPECT_EQ(countWith(*rs, "function", "voetpad"), 78u);
}

TEST(VectorSources, IgnPolygonZKeepsZ) {
  TG_REQUIRE_SHARED(b, "ign_lidarhd/buildings_bduni_3d.shp");
  auto fs = readFs(localSource("bd", b));
  ASSERT_EQ(fs->features.size(), 40u);
  std::size_t sentinel = 0;
  for (const auto& f : fs->features) {
    ASSERT_EQ(f.geometry.polygons.size(), 1u);
    const auto& ring = f.geometry.polygons[0].rings[0];
    for (const auto& p : ring) ASSERT_FALSE(std::isnan(p.z));
    if (ring[0].z == -1000.0) ++sentinel;
    else {
      EXPECT_GE(ring[0].z, 182.0);
      EXPECT_LE(ring[0].z, 188.5);
    }
  }
  EXPECT_EQ(sentinel, 3u);
  const int pi = fs->fieldIndex("PRESENCE");
  ASSERT_GE(pi, 0);
  EXPECT_EQ(fs->fields[static_cast<std::size_t>(pi)].type, Field::Type::Integer);
  EXPECT_EQ(std::get<std::int64_t>(fs->features[0].attributes[static_cast<std::size_t>(pi)]), 1);
}

TEST(VectorSources, KhlongToeiMixedGeometry) {
  TG_REQUIRE_SHARED(w, "khlong_toei/water_overture.geojson");
  auto fs = readFs(localSource("water", w));
  ASSERT_EQ(fs->features.size(), 162u);
  std::size_t polys = 0, multi = 0, lines = 0, points = 0, holes = 0;
  for (const auto& f : fs->features) {
    switch (f.geometry.type) {
      case Geometry::Type::Polygon: ++polys; multi += f.geometry.polygons.size() > 1 ? 1 : 0; break;
      case Geometry::Type::Line: ++lines; break;
      case Geometry::Type::Point: ++points; break;
      default: break;
    }
    for (const auto& p : f.geometry.polygons) holes += p.rings.size() - 1;
  }
  EXPECT_EQ(polys, 93u);  // 87 Polygon + 6 MultiPolygon
  EXPECT_LE(multi, 6u);
  EXPECT_EQ(lines, 66u);
  EXPECT_EQ(points, 3u);
  EXPECT_EQ(holes, 343u);
  EXPECT_TRUE(fs->crs.isGeographic());
  ASSERT_GE(fs->fieldIndex("class"), 0);
  ASSERT_GE(fs->fieldIndex("sources"), 0);  // JSON-valued: kept as a string
}

TEST(VectorSources, GmlAndGeoPackageFixtures) {
  TG_REQUIRE_SHARED(b, "taunton/buildings.shp");
  const auto dir = scratchDir("io_vector_fixtures");
  runOk({"ogr2ogr", "-f", "GPKG", (dir / "b.gpkg").string(), b.string(), "-nln", "footprints"});
  runOk({"ogr2ogr", "-f", "GML", (dir / "b.gml").string(), b.string()});
  auto shp = readFs(localSource("shp", b));
  auto gpkg = readFs(localSource("gpkg", dir / "b.gpkg", {}, "GeoPackage"));
  auto gml = readFs(localSource("gml", dir / "b.gml", {}, "GML"));
  for (const auto* fs : {gpkg.get(), gml.get()}) {
    ASSERT_EQ(fs->features.size(), 401u);
    EXPECT_EQ(countWith(*fs, "building", "house"), 11u);
    EXPECT_EQ(fs->crs.epsgCode().value_or(""), "EPSG:27700");
    EXPECT_NEAR(fs->extent.xmin, shp->extent.xmin, 1e-6);
    EXPECT_NEAR(fs->extent.ymax, shp->extent.ymax, 1e-6);
  }
  EXPECT_EQ(gpkg->layer, "footprints");
  // GML 3 in EPSG:4326 (urn, lat/lon axis order in the file) comes out lon/lat like everything else.
  runOk({"ogr2ogr", "-f", "GML", "-dsco", "FORMAT=GML3", "-t_srs", "EPSG:4326", (dir / "b4326.gml").string(), b.string()});
  auto gml4326 = readFs(localSource("gml4326", dir / "b4326.gml"));
  auto shp4326 = readFs(localSource("shp", b), {}, std::nullopt, "EPSG:4326");
  ASSERT_EQ(gml4326->features.size(), 401u);
  EXPECT_NEAR(gml4326->extent.xmin, shp4326->extent.xmin, 1e-7);
  EXPECT_NEAR(gml4326->extent.ymin, shp4326->extent.ymin, 1e-7);
  EXPECT_LT(gml4326->extent.xmin, -3.0);
  auto some = readFs(localSource("gpkg", dir / "b.gpkg"), {{"layer", "footprints"}, {"where", "building = 'school'"}});
  EXPECT_EQ(some->features.size(), 1u);
  const std::string err = errorOf([&] { readFs(localSource("gpkg", dir / "b.gpkg"), {{"layer", "footprint"}}); });
  EXPECT_NE(err.find("did you mean 'footprints'"), std::string::npos) << err;
}

// Length of the part of segment a-b inside the box (Liang-Barsky), the test's own reference.
double insideLength(const Point3& a, const Point3& b, const Extent& e) {
  double t0 = 0, t1 = 1;
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - e.xmin, e.xmax - a.x, a.y - e.ymin, e.ymax - a.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return 0;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0) t0 = std::max(t0, t);
    else t1 = std::min(t1, t);
  }
  return t1 > t0 ? (t1 - t0) * std::hypot(dx, dy) : 0.0;
}

struct LineStats {
  double length = 0, inside = 0, worstOutside = 0;
  std::size_t crossing = 0;  // features with vertices on both sides of the box's edge
};

LineStats lineStats(const FeatureSet& fs, const Extent& box) {
  LineStats st;
  for (const auto& f : fs.features) {
    bool in = false, out = false;
    for (const auto& l : f.geometry.lines)
      for (std::size_t i = 0; i < l.size(); ++i) {
        const Point3& p = l[i];
        const double d = std::max({box.xmin - p.x, p.x - box.xmax, box.ymin - p.y, p.y - box.ymax, 0.0});
        st.worstOutside = std::max(st.worstOutside, d);
        (d > 0 ? out : in) = true;
        if (i > 0) {
          st.length += std::hypot(p.x - l[i - 1].x, p.y - l[i - 1].y);
          st.inside += insideLength(l[i - 1], p, box);
        }
      }
    st.crossing += (in && out) ? 1 : 0;
  }
  return st;
}

// "clip": lines end at the bbox's edge. Native CRS (Taunton, EPSG:27700): exactly the part of each
// road inside the box, measured against the test's own segment clipping; reprojected (Balzers OSM
// in degrees read in UTM 32N): within a few mm of the box, the inside length within 0.1 %.
TEST(VectorSources, ClipCutsLinesAndPolygonsToTheBbox) {
  TG_REQUIRE_SHARED(r, "taunton/roads.shp");
  const Extent box{321500, 129500, 322000, 130000};
  const std::array<double, 4> bbox{box.xmin, box.ymin, box.xmax, box.ymax};
  const auto roads = localSource("roads", r);
  auto whole = readFs(roads, {}, bbox);
  auto cut = readFs(roads, {{"clip", true}}, bbox);
  const LineStats w = lineStats(*whole, box), c = lineStats(*cut, box);
  EXPECT_GT(w.crossing, 3u) << "the box must cut some roads, or the test proves nothing";
  EXPECT_EQ(c.crossing, 0u);
  EXPECT_LT(c.worstOutside, 1e-9);
  EXPECT_NEAR(c.length, w.inside, 1e-6 * w.inside);
  EXPECT_LT(c.length, w.length - 1.0);
  EXPECT_LE(cut->features.size(), whole->features.size());
  for (const auto& f : cut->features) EXPECT_EQ(f.geometry.type, Geometry::Type::Line);

  TG_REQUIRE_SHARED(osm, "balzers_osm/balzers_2013.osm");
  const auto s = localSource("balzers", osm, {}, "OSM");
  Transformer fwd(Crs::fromUser("EPSG:4326"), Crs::fromUser("EPSG:32632"));
  const auto ctr = fwd.transform(9.50, 47.06);
  const Extent ubox{ctr[0] - 400, ctr[1] - 300, ctr[0] + 400, ctr[1] + 300};
  const std::array<double, 4> ub{ubox.xmin, ubox.ymin, ubox.xmax, ubox.ymax};
  auto hw = readFs(s, {{"layer", "lines"}, {"where", "highway IS NOT NULL"}}, ub, "EPSG:32632");
  auto hc = readFs(s, {{"layer", "lines"}, {"where", "highway IS NOT NULL"}, {"clip", true}}, ub, "EPSG:32632");
  const LineStats hws = lineStats(*hw, ubox), hcs = lineStats(*hc, ubox);
  EXPECT_GT(hws.crossing, 3u);
  EXPECT_LT(hcs.worstOutside, 0.005);
  EXPECT_NEAR(hcs.length, hws.inside, 1e-3 * hws.inside);
  // Polygons: every ring vertex in the box; rings crossing the edge now follow it.
  auto pc = readFs(s, {{"layer", "multipolygons"}, {"where", "building IS NOT NULL"}, {"clip", true}}, ub, "EPSG:32632");
  ASSERT_GT(pc->features.size(), 10u);
  double worst = 0;
  std::size_t onEdge = 0;
  for (const auto& f : pc->features) {
    EXPECT_EQ(f.geometry.type, Geometry::Type::Polygon);
    for (const auto& poly : f.geometry.polygons)
      for (const auto& ring : poly.rings)
        for (const auto& p : ring) {
          worst = std::max({worst, ubox.xmin - p.x, p.x - ubox.xmax, ubox.ymin - p.y, p.y - ubox.ymax});
          onEdge += std::min({std::abs(p.x - ubox.xmin), std::abs(p.x - ubox.xmax), std::abs(p.y - ubox.ymin),
                              std::abs(p.y - ubox.ymax)}) < 0.01 ? 1 : 0;
        }
  }
  EXPECT_LT(worst, 0.005);
  EXPECT_GT(onEdge, 0u) << "some building must be cut by the box";
}

TEST(VectorSources, BadWhereAndLayerErrors) {
  TG_REQUIRE_SHARED(b, "taunton/buildings.shp");
  const auto s = localSource("buildings", b);
  const std::string err = errorOf([&] { readFs(s, {{"where", "buildingg = 'house' AND"}}); });
  EXPECT_NE(err.find("where"), std::string::npos) << err;
  EXPECT_NE(err.find("buildings"), std::string::npos) << err;
  // A bbox far from the layer is an error naming both extents...
  const std::string far = errorOf([&] { readFs(s, {}, std::array<double, 4>{0, 0, 10, 10}); });
  EXPECT_NE(far.find("[0, 0, 10, 10]"), std::string::npos) << far;
  EXPECT_NE(far.find("320989"), std::string::npos) << far;
  EXPECT_NE(far.find("'buildings_a'"), std::string::npos) << far;
  // ...while a bbox inside the extent with no feature in it gives an empty set.
  TG_REQUIRE_SHARED(t, "taunton/trees.shp");
  auto none = readFs(localSource("trees", t), {}, std::array<double, 4>{321400, 129160, 321410, 129170});
  EXPECT_EQ(none->features.size(), 0u);
}

}  // namespace
}  // namespace tg::test
