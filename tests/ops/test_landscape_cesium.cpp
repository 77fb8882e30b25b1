// A combined landscape (roads, water, land cover, trees) in one glTF, as examples/landscape_balzers.json
// makes it, on a small synthetic slope (240 x 200 m, 1 m cells), and CesiumJS drawing it.
//
// CesiumJS (1.140, CesiumGS/cesium#11977) compiles every EXT_structural_metadata property texture of
// a glTF into the shader of every primitive, whatever the primitive lists; a primitive without the
// texture coordinate set it reads failed to compile ("'texCoord_0' : no such field in structure")
// and the page stopped rendering. The writer now gives every primitive of a file with land cover
// the sets 0..k the property texture reads (zero accessors without data: gltf_metadata.hpp
// FileLandCover) and writes one property texture per file. Checked:
//   - structure (always): every primitive of the GLB and of every tile has TEXCOORD_0..k, the
//     file has one property texture, only terrain primitives list it, the validator reports 0
//     errors;
//   - CesiumJS (when Chromium is installed): no render / shader error, the water's blue material
//     drawn (pixel count of its colour in the screenshot), and the property texture read per texel
//     (the harness colours the ground by `landcover_class`: the forest's colour west of the
//     meadow's, both present). The tileset's CesiumJS run is left out for time (the tiles are
//     checked for the same structure; tools/cesium-check.mjs draws them without error).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>

#include "cli/app.hpp"
#include "io/writers.hpp"
#include "support/cesium.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

constexpr double kX0 = 500000, kY0 = 5200000;  // south-west corner, EPSG:32632
constexpr int kW = 240, kH = 200;

Feature polygon(std::int64_t fid, const std::vector<std::array<double, 2>>& ring, std::vector<AttributeValue> attrs) {
  Feature f;
  f.fid = fid;
  f.geometry.type = Geometry::Type::Polygon;
  f.geometry.polygons.emplace_back();
  f.geometry.polygons[0].rings.emplace_back();
  for (const auto& p : ring) f.geometry.polygons[0].rings[0].push_back({kX0 + p[0], kY0 + p[1]});
  f.attributes = std::move(attrs);
  return f;
}

Feature line(std::int64_t fid, const std::vector<std::array<double, 2>>& pts, std::vector<AttributeValue> attrs) {
  Feature f;
  f.fid = fid;
  f.geometry.type = Geometry::Type::Line;
  f.geometry.lines.emplace_back();
  for (const auto& p : pts) f.geometry.lines[0].push_back({kX0 + p[0], kY0 + p[1]});
  f.attributes = std::move(attrs);
  return f;
}

std::vector<std::array<double, 2>> box(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }

// The inputs and the description: a lake and a river, a road, forest (west) and meadow (east)
// land cover, trees in the forest; outputs a GLB and (compressed) 3D Tiles.
fs::path describe(const fs::path& dir) {
  const Crs crs = Crs::fromUser("EPSG:32632");
  ElevationRaster dem;
  dem.grid = {kW, kH, kX0, kY0 + kH, 1.0, -1.0};
  dem.crs = crs;
  dem.z.resize(dem.grid.cells());
  for (int row = 0; row < kH; ++row)
    for (int c = 0; c < kW; ++c)
      dem.z[std::size_t(row) * kW + std::size_t(c)] = float(300.0 + 0.04 * c + 0.03 * (kH - row) + 0.5 * std::sin(c / 9.0) * std::cos(row / 11.0));
  writeElevationGeoTiff(dem, dir / "dem.tif");

  FeatureSet water;
  water.layer = "water";
  water.crs = crs;
  water.fields = {{Field::Type::String, "name"}, {Field::Type::String, "waterway"}, {Field::Type::String, "natural"}};
  std::vector<std::array<double, 2>> lake;
  for (int k = 0; k < 16; ++k) lake.push_back({175 + 30 * std::cos(2 * M_PI * k / 16), 140 + 25 * std::sin(2 * M_PI * k / 16)});
  water.features.push_back(polygon(1, lake, {std::string("Test Lake"), AttributeValue(), std::string("water")}));
  water.features.push_back(line(2, {{235, 60}, {160, 55}, {80, 62}, {5, 58}}, {std::string("Test River"), std::string("river"), AttributeValue()}));
  writeFeatures(water, dir / "water.geojson");

  FeatureSet roads;
  roads.layer = "roads";
  roads.crs = crs;
  roads.fields = {{Field::Type::String, "highway"}};
  roads.features.push_back(line(10, {{120, 0}, {120, 200}}, {std::string("residential")}));
  writeFeatures(roads, dir / "roads.geojson");

  FeatureSet cover;
  cover.layer = "cover";
  cover.crs = crs;
  cover.fields = {{Field::Type::String, "landuse"}};
  cover.features.push_back(polygon(20, box(0, 80, 110, 200), {std::string("forest")}));
  cover.features.push_back(polygon(21, box(130, 0, 240, 110), {std::string("meadow")}));
  writeFeatures(cover, dir / "cover.geojson");

  auto src = [&](const char* id, const char* file, const char* format) {
    return json{{"id", id}, {"type", "localAccess"}, {"path", (dir / file).string()}, {"format", format}, {"crs", "EPSG:32632"}};
  };
  json d;
  d["Sources"] = json::array({src("Dem", "dem.tif", "GTiff"), src("W", "water.geojson", "GeoJSON"), src("R", "roads.geojson", "GeoJSON"),
                              src("C", "cover.geojson", "GeoJSON")});
  d["Populate"] = json::array({{{"source", "Dem"}, {"id", "Height"}}, {{"source", "W"}, {"id", "Water"}},
                               {{"source", "R"}, {"id", "Roads"}}, {{"source", "C"}, {"id", "Cover"}}});
  json trees = {{"operation", "addVegetation"}, {"id", "Landscape"},
                {"args", {{"features", "Cover"}, {"exclude", {"Water"}}, {"seed", 3}, {"classes", {{"forest", {{"density", 60}}}}}}}};
  json cover_ = {{"operation", "addLandCover"}, {"id", "Covered"},
                 {"args", {{"features", "Cover"}, {"texel_size", 2},
                           {"classes", {{"forest", {{"trafficability", 0.3}}}, {"meadow", {{"trafficability", 0.8}}}}}}}};
  cover_["then"] = json::array({trees});
  json waterOp = {{"operation", "addWaterToMesh"}, {"id", "Wet"}, {"args", {{"features", "Water"}}}};
  waterOp["then"] = json::array({cover_});
  json roadOp = {{"operation", "addRoadsToMesh"}, {"id", "WithRoads"}, {"args", {{"features", "Roads"}}}};
  roadOp["then"] = json::array({waterOp});
  json mesh = {{"operation", "HeightMapToMesh"}, {"input", "Height"}, {"id", "Terrain"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.3}}}};
  mesh["then"] = json::array({roadOp});
  d["Build"] = json::array({mesh});
  d["Outputs"] = json::array({{{"format", "GLTF"}, {"data", {"Landscape"}}, {"file", "landscape.glb"}},
                              {{"format", "3DTILES"}, {"data", {"Landscape"}}, {"file", "tiles/tileset.json"},
                               {"constraints", {{"tile_size", 128}}}}});
  std::ofstream(dir / "landscape.json") << d.dump(1);
  return dir / "landscape.json";
}

// Structure of one file: every primitive has TEXCOORD_0..k (k: the highest set a property texture
// reads), one property texture, listed by terrain primitives only. Returns the primitives that list it.
std::size_t checkTexcoords(const fs::path& file) {
  const test::Gltf g = test::readGltf(file);
  const json& ext = g.json.at("extensions").at("EXT_structural_metadata");
  EXPECT_EQ(ext.at("propertyTextures").size(), 1u) << file;
  const int k = ext.at("propertyTextures")[0].at("properties").at("landcover_class").at("texCoord");
  std::size_t listing = 0;
  for (const auto& mesh : g.json.at("meshes"))
    for (const auto& p : mesh.at("primitives")) {
      for (int s = 0; s <= k; ++s)
        EXPECT_TRUE(p.at("attributes").contains("TEXCOORD_" + std::to_string(s))) << file << ": mesh " << mesh.value("name", "") << " lacks TEXCOORD_" << s;
      if (p.contains("extensions") && p["extensions"].contains("EXT_structural_metadata")) {
        ++listing;
        const std::string name = mesh.value("name", "");
        EXPECT_TRUE(name == "Wet" || name == "terrain" || name == "skirt") << name;  // the terrain (named by addWaterToMesh) and a tile's skirt
      }
    }
  return listing;
}

}  // namespace

TEST(LandscapeCesium, LandCoverBesideWaterRoadsAndTreesDraws) {
  const fs::path dir = test::scratchDir("landscape_cesium");
  App app;
  Diagnostics diags;
  const auto report = app.build(describe(dir), dir / "out", {}, diags);
  ASSERT_EQ(report.outputs.size(), 2u);
  const fs::path glb = dir / "out" / "landscape.glb";
  EXPECT_GE(checkTexcoords(glb), 1u);
  const auto rep = test::validateGltf(glb);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);
  std::size_t tiles = 0;
  fs::path someTile;
  for (const auto& e : fs::recursive_directory_iterator(dir / "out" / "tiles"))
    if (e.path().extension() == ".glb") {
      EXPECT_GE(checkTexcoords(e.path()), 1u) << e.path();
      ++tiles;
      someTile = e.path();
    }
  EXPECT_GE(tiles, 5u);
  EXPECT_EQ(test::validateGltf(someTile).errors, 0) << someTile;

  TG_REQUIRE_CESIUM();
  // the GLB as drawn: no render error, the water's blue; then the ground coloured by its land
  // cover class (forest = 1, meadow = 2: the class table's order), one page load
  test::CesiumCheckOptions o;
  o.backdrop = false;
  o.screenshot = dir / "plain.png";
  o.landcoverColours = true;
  o.landcoverScreenshot = dir / "landcover.png";
  const auto r = test::cesiumCheck(glb, o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_TRUE(r.report["ok"]) << r.output;
  EXPECT_TRUE(r.report["renderErrors"].empty()) << r.output;
  int w = 0, h = 0;
  const auto px = test::pixelsOf(o.screenshot, w, h);
  std::size_t blue = 0;
  for (std::size_t i = 0; i + 2 < px.size(); i += 3)  // the water material (0.12, 0.35, 0.55) lit: blue dominant
    if (px[i + 2] > px[i] + 40 && px[i + 2] > px[i + 1] + 10) ++blue;
  const json& lc = r.report["landcoverPixels"];
  ASSERT_TRUE(lc.is_array() && lc.size() >= 3) << r.output;
  std::cout << "CesiumJS (" << r.report["seconds"] << " s): " << blue << " water-blue pixels of " << w * h << "; land cover colours "
            << lc.dump() << "\n";
  EXPECT_GT(blue, 3000u);
  EXPECT_GT(lc[1]["count"].get<double>(), 2000);  // forest (between the trees)
  EXPECT_GT(lc[2]["count"].get<double>(), 5000);  // meadow
  EXPECT_LT(lc[1]["meanX"].get<double>() + 100, lc[2]["meanX"].get<double>());  // forest west of the meadow
}
