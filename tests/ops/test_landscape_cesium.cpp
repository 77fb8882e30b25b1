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

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "cli/app.hpp"
#include "io/writers.hpp"
#include "support/cesium.hpp"
#include "support/implicit.hpp"
#include "support/landcover_read.hpp"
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
// land cover, trees in the forest; outputs a GLB and (compressed) 3D Tiles. `soil`: a second
// land cover layer "soil" (1 m texels, clay south of n = 96, sand north of n = 104) applied after
// the land use (2 m texels), from another source with another class table.
fs::path describe(const fs::path& dir, bool soil = false) {
  const Crs crs = Crs::fromUser("EPSG:32632");
  ElevationRaster dem;
  dem.grid = {kW, kH, kX0, kY0 + kH, 1.0, -1.0};
  dem.crs = crs;
  dem.z.resize(dem.grid.cells());
  for (int row = 0; row < kH; ++row)
    for (int c = 0; c < kW; ++c)
      dem.z[std::size_t(row) * kW + std::size_t(c)] = float(300.0 + 0.04 * c + 0.03 * (kH - row) + 0.5 * std::sin(c / 9.0) * std::cos(row / 11.0));
  writeElevationGeoTiff(dem, dir / "dem.tif");

  auto layer = [&crs](const char* name, std::vector<Field> fields) {  // an empty layer in the DEM's CRS
    FeatureSet f;
    f.layer = name;
    f.crs = crs;
    f.fields = std::move(fields);
    return f;
  };
  FeatureSet water = layer("water", {{Field::Type::String, "name"}, {Field::Type::String, "waterway"}, {Field::Type::String, "natural"}});
  std::vector<std::array<double, 2>> lake;
  for (int k = 0; k < 16; ++k) lake.push_back({175 + 30 * std::cos(2 * M_PI * k / 16), 140 + 25 * std::sin(2 * M_PI * k / 16)});
  water.features.push_back(polygon(1, lake, {std::string("Test Lake"), AttributeValue(), std::string("water")}));
  water.features.push_back(line(2, {{235, 60}, {160, 55}, {80, 62}, {5, 58}}, {std::string("Test River"), std::string("river"), AttributeValue()}));
  writeFeatures(water, dir / "water.geojson");

  FeatureSet roads = layer("roads", {{Field::Type::String, "highway"}});
  roads.features.push_back(line(10, {{120, 0}, {120, 200}}, {std::string("residential")}));
  writeFeatures(roads, dir / "roads.geojson");

  FeatureSet cover = layer("cover", {{Field::Type::String, "landuse"}});
  cover.features.push_back(polygon(20, box(0, 80, 110, 200), {std::string("forest")}));
  cover.features.push_back(polygon(21, box(130, 0, 240, 110), {std::string("meadow")}));
  writeFeatures(cover, dir / "cover.geojson");

  FeatureSet soils = layer("soil", {{Field::Type::String, "soil"}});
  soils.features.push_back(polygon(30, box(0, 0, 240, 96), {std::string("clay")}));
  soils.features.push_back(polygon(31, box(0, 104, 240, 200), {std::string("sand")}));
  writeFeatures(soils, dir / "soil.geojson");

  auto src = [&](const char* id, const char* file, const char* format) {
    return json{{"id", id}, {"type", "localAccess"}, {"path", (dir / file).string()}, {"format", format}, {"crs", "EPSG:32632"}};
  };
  json d;
  d["Sources"] = json::array({src("Dem", "dem.tif", "GTiff"), src("W", "water.geojson", "GeoJSON"), src("R", "roads.geojson", "GeoJSON"),
                              src("C", "cover.geojson", "GeoJSON"), src("S", "soil.geojson", "GeoJSON")});
  d["Populate"] = json::array({{{"source", "Dem"}, {"id", "Height"}}, {{"source", "W"}, {"id", "Water"}},
                               {{"source", "R"}, {"id", "Roads"}}, {{"source", "C"}, {"id", "Cover"}}, {{"source", "S"}, {"id", "Soil"}}});
  json trees = {{"operation", "addVegetation"}, {"id", "Landscape"},
                {"args", {{"features", "Cover"}, {"exclude", {"Water"}}, {"seed", 3}, {"classes", {{"forest", {{"density", 60}}}}}}}};
  json cover_ = {{"operation", "addLandCover"}, {"id", "Covered"},
                 {"args", {{"features", "Cover"}, {"texel_size", 2},
                           {"classes", {{"forest", {{"trafficability", 0.3}}}, {"meadow", {{"trafficability", 0.8}}}}}}}};
  if (soil) {
    json soilOp = {{"operation", "addLandCover"}, {"id", "Soiled"},
                   {"args", {{"features", "Soil"}, {"layer", "soil"}, {"class_attributes", "soil"}, {"texel_size", 1},
                             {"classes", {{"clay", {{"permeability", 0.1}, {"bearing_kpa", 150}}},
                                          {"sand", {{"permeability", 0.9}, {"bearing_kpa", 250}}}}}}}};
    soilOp["then"] = json::array({trees});
    cover_["then"] = json::array({soilOp});
  } else {
    cover_["then"] = json::array({trees});
  }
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

namespace {

// The classes the two layers give a point (metres from the SW corner): land use (forest, meadow,
// none) and soil (clay, sand, none); "" within `margin` metres of a border of the layer.
std::string landUseAt(double e, double n, double margin) {
  auto in = [&](double x0, double y0, double x1, double y1) { return e > x0 + margin && e < x1 - margin && n > y0 + margin && n < y1 - margin; };
  auto near = [&](double x0, double y0, double x1, double y1) { return e > x0 - margin && e < x1 + margin && n > y0 - margin && n < y1 + margin; };
  if (in(0, 80, 110, 200)) return "forest";
  if (in(130, 0, 240, 110)) return "meadow";
  if (near(0, 80, 110, 200) || near(130, 0, 240, 110)) return "";
  return "none";
}
std::string soilAt(double n, double margin) {
  if (n < 96 - margin) return "clay";
  if (n > 104 + margin) return "sand";
  if (n > 96 + margin && n < 104 - margin) return "none";
  return "";
}

// One file's two layers: the land use in channel 0, the soil in channel 1 of one property texture.
void expectTwoLayers(const test::LandCoverRead& c, const fs::path& file) {
  ASSERT_EQ(c.layers.size(), 2u) << file;
  EXPECT_EQ(c.layers[0].property, "landcover_class");
  EXPECT_EQ(c.layers[1].property, "soil_class");
  EXPECT_EQ(c.layers[0].channel, 0);
  EXPECT_EQ(c.layers[1].channel, 1);
  EXPECT_EQ(c.channels, 3) << file << ": an RGB PNG (a grey + alpha one decodes to L, L, L, A in a browser)";
  EXPECT_FALSE(c.layers[0].table.is_null());
  EXPECT_FALSE(c.layers[1].table.is_null());
}

}  // namespace

// Two addLandCover results in one output (land use, 2 m texels; soil from another source with
// another class table, 1 m): one property texture with a property per layer on one texture
// coordinate set, read back per layer at sample points from the written GLB and tiles, and drawn
// by CesiumJS coloured by each layer.
TEST(LandscapeCesium, TwoLandCoverLayersInOneFile) {
  const fs::path dir = test::scratchDir("landscape_two_layers");
  App app;
  Diagnostics diags;
  const auto report = app.build(describe(dir, true), dir / "out", {}, diags);
  ASSERT_EQ(report.outputs.size(), 2u) << diags.format();
  const fs::path glb = dir / "out" / "landscape.glb";
  EXPECT_GE(checkTexcoords(glb), 1u);
  const auto rep = test::validateGltf(glb);
  EXPECT_EQ(rep.errors, 0) << rep.json.dump().substr(0, 2000);

  // the GLB: every 4 m of the area, both layers' class (enum name) and a property of its row
  const test::LandCoverRead c = test::readLandCover(glb);
  expectTwoLayers(c, glb);
  ASSERT_FALSE(c.layers.empty());
  const auto& ex = c.g.json["asset"]["extras"];
  const double oE = ex["origin"][0], oN = ex["origin"][1];
  std::size_t checked[2] = {0, 0};
  std::set<std::string> seen[2];
  for (double e = 2; e < kW; e += 4)
    for (double n = 2; n < kH; n += 4) {
      const std::string want[2] = {landUseAt(e, n, 2.5), soilAt(n, 1.5)};
      for (std::size_t l = 0; l < 2 && c.layers.size() == 2; ++l) {
        if (want[l].empty()) continue;
        const int k = c.classAt(kX0 + e - oE, kY0 + n - oN, l);
        ASSERT_GE(k, 0) << "no terrain under " << e << "," << n;
        EXPECT_EQ(c.layers[l].names.at(k), want[l]) << "layer " << c.layers[l].property << " at " << e << "," << n;
        EXPECT_EQ(c.text("class", k, l), want[l]);
        if (l == 1 && want[l] != "none") {
          EXPECT_DOUBLE_EQ(c.number("permeability", k, l), want[l] == "clay" ? 0.1 : 0.9);
        }
        if (l == 0 && want[l] != "none") {
          EXPECT_DOUBLE_EQ(c.number("trafficability", k, l), want[l] == "forest" ? 0.3 : 0.8);
        }
        ++checked[l];
        seen[l].insert(want[l]);
      }
    }
  EXPECT_EQ(seen[0], (std::set<std::string>{"forest", "meadow", "none"}));
  EXPECT_EQ(seen[1], (std::set<std::string>{"clay", "sand", "none"}));

  // the tiles: points across every terrain triangle, through the root transform and PROJ back to UTM
  const fs::path tileset = dir / "out" / "tiles" / "tileset.json";
  std::ifstream tin(tileset);
  const json ts = test::explicitTileset(json::parse(tin), tileset.parent_path());
  const json& transform = ts.at("root").at("transform");
  const Transformer toUtm(Crs::fromUser("EPSG:4978"), Crs::fromUser("EPSG:32632"));  // ECEF -> UTM (geo/crs.hpp)
  std::vector<fs::path> files;
  int D = 0;
  for (const auto& e : fs::recursive_directory_iterator(tileset.parent_path()))
    if (e.path().extension() == ".glb") {
      files.push_back(e.path());
      D = std::max(D, test::readGltf(e.path()).json["asset"]["extras"]["tile"]["level"].get<int>());
    }
  std::size_t tilePoints = 0, tileAgree = 0;
  for (const fs::path& file : files) {
    EXPECT_GE(checkTexcoords(file), 1u) << file;
    const test::LandCoverRead t = test::readLandCover(file);
    expectTwoLayers(t, file);
    if (t.layers.size() != 2) continue;
    const double s = double(1 << (D - t.g.json["asset"]["extras"]["tile"]["level"].get<int>()));  // the level's texel, m
    test::forEachSample(t, [&](const std::array<double, 3>& p, double u, double v) {
      const auto ecef = test::applyTransform(transform, p);
      const auto q = toUtm.transform(ecef[0], ecef[1], ecef[2]);
      const std::string want[2] = {landUseAt(q[0] - kX0, q[1] - kY0, 1.5 * std::max(2.0, s) + 0.5), soilAt(q[1] - kY0, 1.5 * s + 0.5)};
      for (std::size_t l = 0; l < 2; ++l) {
        if (want[l].empty()) continue;
        ++tilePoints;
        tileAgree += t.layers[l].names.at(t.texel(u, v, l)) == want[l];
      }
    });
  }
  EXPECT_EQ(test::validateGltf(files.front()).errors, 0) << files.front();
  std::cout << "note: GLB " << checked[0] << " land use and " << checked[1] << " soil points; " << files.size() << " tiles, "
            << tilePoints << " layer samples, " << tileAgree << " agree\n";
  EXPECT_GT(tilePoints, 2000u);
  EXPECT_EQ(tileAgree, tilePoints);

  TG_REQUIRE_CESIUM();
  // the GLB and the tileset, each coloured by the land use then by the soil (one page load each)
  for (const fs::path& target : {glb, tileset}) {
    test::CesiumCheckOptions o;
    o.backdrop = false;
    o.landcoverColours = true;
    o.landcoverProperty = "landcover_class,soil_class";
    o.landcoverScreenshot = dir / (target.stem().string() + "_layers.png");
    const auto r = test::cesiumCheck(target, o);
    ASSERT_TRUE(r.ran) << r.output;
    EXPECT_TRUE(r.report["ok"]) << r.output;
    EXPECT_TRUE(r.report["renderErrors"].empty()) << r.output;
    const json& by = r.report["landcoverPixelsBy"];
    ASSERT_TRUE(by.contains("landcover_class") && by.contains("soil_class")) << r.output;
    const json& use = by["landcover_class"];
    const json& soil = by["soil_class"];
    std::cout << "CesiumJS " << target.filename() << " (" << r.report["seconds"] << " s): land use " << use.dump() << "; soil " << soil.dump() << "\n";
    EXPECT_GT(use[1]["count"].get<double>(), 2000) << target;  // forest
    EXPECT_GT(use[2]["count"].get<double>(), 5000) << target;  // meadow
    EXPECT_LT(use[1]["meanX"].get<double>() + 100, use[2]["meanX"].get<double>()) << target;  // forest west of the meadow
    EXPECT_GT(soil[1]["count"].get<double>(), 5000) << target;  // clay
    EXPECT_GT(soil[2]["count"].get<double>(), 5000) << target;  // sand
    EXPECT_GT(soil[1]["meanY"].get<double>(), soil[2]["meanY"].get<double>() + 40) << target;  // clay south (lower on screen) of the sand
  }
}

// Centroids (east, north, up) of every `every`-th upward-facing triangle of mesh `mi` of `g` (the
// road surface, not its curb skirts; glTF x east, y up, z south).
std::vector<std::array<double, 3>> upwardCentroids(const test::Gltf& g, int mi, std::size_t every) {
  std::vector<std::array<double, 3>> out;
  const auto pos = g.positions(mi);
  const auto idx = g.indices(mi);
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3 * every) {
    std::array<std::array<double, 3>, 3> p{};
    std::array<double, 3> c{};
    for (std::size_t k = 0; k < 3; ++k) {
      const auto v = std::size_t(idx[t + k]);
      p[k] = {pos[3 * v], -pos[3 * v + 2], pos[3 * v + 1]};
      for (std::size_t a = 0; a < 3; ++a) c[a] += p[k][a] / 3;
    }
    const double ax = p[1][0] - p[0][0], ay = p[1][1] - p[0][1], az = p[1][2] - p[0][2];
    const double bx = p[2][0] - p[0][0], by = p[2][1] - p[0][1], bz = p[2][2] - p[0][2];
    const double nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
    if (std::abs(nz) > 0.9 * std::sqrt(nx * nx + ny * ny + nz * nz)) out.push_back(c);
  }
  return out;
}

// Of `points`, at most 8 at least 30 m (plan) from every tree and 20 m from each other, farthest
// from the trees first, as the harness's --click-world list (ECEF through `transform`).
std::string clickListClearOf(const std::vector<std::array<double, 3>>& points, const std::vector<std::array<double, 3>>& trees, const json& transform) {
  std::vector<std::pair<double, std::array<double, 3>>> by;
  for (const auto& c : points) {
    double near = 1e30;
    for (const auto& t : trees) near = std::min(near, std::hypot(t[0] - c[0], t[1] - c[1]));
    by.push_back({near, c});
  }
  std::sort(by.begin(), by.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::array<double, 3>> chosen;
  for (const auto& [near, c] : by) {
    if (chosen.size() == 8 || near < 30) break;
    if (std::none_of(chosen.begin(), chosen.end(), [&c = c](const auto& o) { return std::hypot(o[0] - c[0], o[1] - c[1]) < 20; })) chosen.push_back(c);
  }
  std::string out;
  for (const auto& c : chosen) {
    const auto ecef = test::applyTransform(transform, c);
    out += (out.empty() ? "" : ";") + std::to_string(ecef[0]) + "," + std::to_string(ecef[1]) + "," + std::to_string(ecef[2]);
  }
  return out;
}

// examples/landscape_balzers.json (land cover, water, forests, roads on a synthetic terrain placed at
// Balzers) cropped by its own description to 500 x 400 m around the Grosser Kanal (a forest, a
// farmyard, the canal and a stream, tracks and an unclassified road): only its bbox, variables and
// outputs (3D Tiles alone) changed. CesiumJS draws the tileset: no render error, the water's
// blue, the trees' green, both land cover classes in the --landcover-colours pass; a road picked
// where it is drawn, far from the trees, with its own row (feature_kind road: the file's one feature
// table, export/gltf_feature_table.hpp), and a tree picked at its crown with its own row.
TEST(LandscapeCesium, BalzersCropTilesetDraws) {
  TG_REQUIRE_SHARED(osm, "balzers_osm/liechtenstein-2013-08-03.osm.pbf");
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path dir = test::scratchDir("landscape_balzers_crop");
  const double bbox[4] = {538100, 5211700, 538600, 5212100};
  std::string out;
  ASSERT_EQ(test::run({test::theatergenExe().string(), "synth", (dir / "region").string(), "--size", "500", "--height", "400", "--crs",
                       "EPSG:32632", "--x0", "538100", "--y0", "5211700", "--las-density", "0"},
                      &out),
            0)
      << out;
  std::ifstream in(test::sourceDir() / "examples" / "landscape_balzers.json");
  json d = json::parse(in);
  for (auto& p : d["Populate"])
    if (p.contains("bbox")) p["bbox"] = {bbox[0], bbox[1], bbox[2], bbox[3]};
  json outputs = json::array();
  for (const auto& o : d["Outputs"])
    if (o["format"] == "3DTILES") outputs.push_back(o);
  ASSERT_EQ(outputs.size(), 1u);
  d["Outputs"] = outputs;
  std::ofstream(dir / "balzers.json") << d.dump(1);
  App app;
  Diagnostics diags;
  const auto report = app.build(dir / "balzers.json", dir / "out", {{"osm", osm.string()}, {"terrain", (dir / "region").string()}}, diags);
  ASSERT_EQ(report.outputs.size(), 1u);
  const auto built = std::chrono::steady_clock::now();

  // from the tiles: the road triangles, the trees (count and positions) and the forest's and
  // farmyard's class values
  const fs::path tileset = dir / "out" / "tiles" / "tileset.json";
  std::ifstream tin(tileset);
  const json ts = test::explicitTileset(json::parse(tin), tileset.parent_path());
  const json& transform = ts.at("root").at("transform");
  std::size_t trees = 0, tiles = 0;
  std::map<std::string, int> value;
  // every tile's content is in the root transform's frame (x east, y up, z south)
  std::vector<std::array<double, 3>> roadAt;  // east, north, up of road surface triangles
  std::vector<std::array<double, 3>> treeAt;  // east, north, up
  for (const auto& e : fs::recursive_directory_iterator(tileset.parent_path())) {
    if (e.path().extension() != ".glb") continue;
    ++tiles;
    const test::Gltf g = test::readGltf(e.path());
    for (const auto& n : g.json["nodes"])
      if (n.contains("extensions") && n["extensions"].contains("EXT_mesh_gpu_instancing")) {
        const auto tr = g.accessor(n["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]["TRANSLATION"].get<int>());
        const json at = n.value("translation", json::array({0.0, 0.0, 0.0}));
        for (std::size_t k = 0; k + 2 < tr.size(); k += 3)
          treeAt.push_back({tr[k] + at[0].get<double>(), -(tr[k + 2] + at[2].get<double>()), tr[k + 1] + at[1].get<double>()});
        if (g.json["asset"]["extras"]["tile"].value("level", -1) >= 0) trees += tr.size() / 3;
      }
    for (std::size_t mi = 0; mi < g.json["meshes"].size(); ++mi)
      if (g.json["meshes"][mi].value("name", "").find("Roads") != std::string::npos) {
        const auto c = upwardCentroids(g, int(mi), 5);
        roadAt.insert(roadAt.end(), c.begin(), c.end());
      }
    if (value.empty()) {
      const test::LandCoverRead lc = test::readLandCover(e.path());
      if (!lc.layers.empty())
        for (const auto& [v, name] : lc.layers[0].names) value[name] = v;
    }
  }
  ASSERT_GT(roadAt.size(), 20u) << "no roads in the tiles";
  ASSERT_FALSE(treeAt.empty());
  const std::string roads = clickListClearOf(roadAt, treeAt, transform);
  ASSERT_FALSE(roads.empty()) << "every sampled road triangle is within 30 m of a tree";
  std::string crowns;  // 8 m above the base of one tree in 37
  for (std::size_t k = 0; k < treeAt.size() && k < 8 * 37; k += 37) {
    const auto ecef = test::applyTransform(transform, {treeAt[k][0], treeAt[k][1], treeAt[k][2] + 8.0});
    crowns += (crowns.empty() ? "" : ";") + std::to_string(ecef[0]) + "," + std::to_string(ecef[1]) + "," + std::to_string(ecef[2]);
  }
  ASSERT_TRUE(value.count("forest") && value.count("farmyard"));
  std::cout << "note: " << tiles << " tiles, " << trees << " tree instances (all levels), built in "
            << std::chrono::duration<double>(built - t0).count() << " s\n";
  EXPECT_GT(trees, 100u);

  TG_REQUIRE_CESIUM();
  test::CesiumCheckOptions o;
  o.backdrop = false;
  o.screenshot = dir / "plain.png";
  o.landcoverColours = true;
  o.landcoverScreenshot = dir / "landcover.png";
  o.clickWorld = roads;
  o.timeoutMs = 100000;
  const auto r = test::cesiumCheck(tileset, o);
  ASSERT_TRUE(r.ran) << r.output;
  EXPECT_TRUE(r.report["renderErrors"].empty()) << r.output;
  EXPECT_TRUE(r.report["ok"]) << r.output;
  int w = 0, h = 0;
  const auto px = test::pixelsOf(o.screenshot, w, h);
  std::size_t blue = 0, green = 0;
  for (std::size_t i = 0; i + 2 < px.size(); i += 3) {
    if (px[i + 2] > px[i] + 40 && px[i + 2] > px[i + 1] + 10) ++blue;   // the water material (0.12, 0.35, 0.55) lit
    if (px[i + 1] > px[i] + 15 && px[i + 1] > px[i + 2] + 15) ++green;  // the trees' crowns
  }
  const json& lc = r.report["landcoverPixels"];
  ASSERT_TRUE(lc.is_array() && lc.size() >= 7) << r.output;
  auto colour = [](int v) { return std::size_t(1 + (v - 1) % 6); };  // tools/cesium-check.mjs PALETTE index of class value v
  const double forest = lc[colour(value["forest"])]["count"], farmyard = lc[colour(value["farmyard"])]["count"];
  std::cout << "CesiumJS (" << r.report["seconds"] << " s, test " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s): " << blue << " water-blue and " << green << " tree-green pixels of " << w * h << "; forest " << forest << ", farmyard "
            << farmyard << " land cover pixels\n";
  EXPECT_GT(blue, 100u);
  EXPECT_GT(green, 100u);
  EXPECT_GT(forest, 500);
  EXPECT_GT(farmyard, 500);
  ASSERT_TRUE(r.report["picked"].is_object()) << "no road picked at " << roads << ": " << r.output;
  EXPECT_EQ(r.report["picked"].value("feature_kind", ""), "road") << r.report["picked"].dump();
  EXPECT_TRUE(r.report["picked"].contains("road_class")) << r.report["picked"].dump();

  test::CesiumCheckOptions o2;  // a tree at its crown: its own row (species class, height, land cover)
  o2.backdrop = false;
  o2.clickWorld = crowns;
  o2.timeoutMs = 100000;
  const auto r2 = test::cesiumCheck(tileset, o2);
  ASSERT_TRUE(r2.ran) << r2.output;
  ASSERT_TRUE(r2.report["picked"].is_object()) << "no tree picked at " << crowns << ": " << r2.output;
  const json& tree = r2.report["picked"];
  std::cout << "picked: " << r.report["picked"].dump() << " and " << tree.dump() << "\n";
  EXPECT_EQ(tree.value("feature_kind", ""), "tree") << tree.dump();
  EXPECT_TRUE(tree.contains("class") && tree.contains("height_m") && tree.contains("landcover")) << tree.dump();
  if (tree.contains("height_m")) {
    EXPECT_GT(tree["height_m"].get<double>(), 2.0) << tree.dump();
  }
}
