// Tiled outputs (issue 5): 3D Tiles 1.1 tilesets and N x M GLB splits.
//
// What is checked, on the synthetic region: the glTF validator on every tile; the structure of
// tileset.json (required 3D Tiles 1.1 properties, boxes containing their content and their
// children, geometric error not increasing downwards, every uri present); the georeference
// (every vertex, through the root transform, within 5 cm of where PROJ puts its ground point
// in ECEF); bitwise-identical shared border vertices of same-level tiles with no T-junction;
// skirts deep enough to cover the step between neighbours of different levels; the N x M split
// (files, index, union of extents, heights equal to the DEM); resuming an interrupted build.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "geo/ecef.hpp"
#include "support/implicit.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"
#include "tiles/tiles.hpp"

namespace {
namespace fs = std::filesystem;
using tg::test::readGltf;
using Json = nlohmann::json;

tg::RegionOptions regionOptions() {
  tg::RegionOptions o;
  o.width = 400;
  o.height = 300;
  o.resolution = 1.0;
  o.orthoResolution = 1.0;
  o.lasDensity = 0;
  o.seed = 3;
  return o;
}

// The region of the end-to-end tests: large enough for the generator's town (buildings).
tg::RegionOptions appRegion() {
  tg::RegionOptions o = regionOptions();
  o.width = 640;
  o.height = 560;
  o.orthoResolution = 2.0;
  return o;
}

// A description tiling the region (terrain + buildings + orthophoto).
fs::path writeDescription(const fs::path& dir, const std::string& outputs) {
  const fs::path file = dir / "tiles.json";
  std::ofstream(file) << R"({
  "Sources": [
    { "id": "Dem", "type": "localAccess", "path": "region/dem.tif" },
    { "id": "Ortho", "type": "localAccess", "path": "region/ortho.tif" },
    { "id": "Bld", "type": "localAccess", "path": "region/buildings.gpkg" }
  ],
  "Populate": [ { "source": "Dem", "id": "H" }, { "source": "Ortho", "id": "O" }, { "source": "Bld", "id": "B" } ],
  "Build": [
    { "operation": "HeightMapToMesh", "input": "H", "id": "T", "args": { "mode": "adaptive", "max_error": 0.5 } },
    { "operation": "addBuildingsToMesh", "input": "T", "id": "TB", "args": { "features": "B" } }
  ],
  "Outputs": [ )" << outputs << R"( ]
})";
  return file;
}

struct Region {
  fs::path dir;
  tg::RegionFiles files;
};

Region makeRegion(const std::string& name) {
  Region r;
  r.dir = tg::test::scratchDir(name);
  r.files = tg::generateRegion(appRegion(), r.dir / "region");
  return r;
}

tg::App::BuildReport build(const fs::path& description, const fs::path& out, tg::App::BuildOptions opts = {}) {
  tg::App app;
  tg::Diagnostics d;
  return app.build(description, out, {}, d, opts);
}

// glTF (x = east, y = up, z = -north) -> tile frame (east, north, up)
std::array<double, 3> zUp(const std::vector<double>& p, std::size_t v) { return {p[3 * v], -p[3 * v + 2], p[3 * v + 1]}; }

// Every tile of a tileset, depth first, with its parent's index.
struct TileRef {
  const Json* tile;
  int parent;
  int depth;
};
void collect(const Json& t, int parent, int depth, std::vector<TileRef>& out) {
  const int me = static_cast<int>(out.size());
  out.push_back({&t, parent, depth});
  if (t.contains("children"))
    for (const auto& c : t["children"]) collect(c, me, depth + 1, out);
}
std::vector<std::string> urisOf(const Json& t) {
  std::vector<std::string> u;
  if (t.contains("content")) u.push_back(t["content"]["uri"].get<std::string>());
  if (t.contains("contents"))
    for (const auto& c : t["contents"]) u.push_back(c["uri"].get<std::string>());
  return u;
}
bool inBox(const Json& box, const std::array<double, 3>& p, double eps) {
  for (int k = 0; k < 3; ++k) {
    const double c = box[std::size_t(k)].get<double>(), h = box[std::size_t(3 + 4 * k)].get<double>();
    if (std::fabs(p[std::size_t(k)] - c) > h + eps) return false;
  }
  return true;
}

// Every mesh's positions of a GLB (all primitives), in the tile frame.
std::vector<std::array<double, 3>> allPositions(const tg::test::Gltf& g) {
  std::vector<std::array<double, 3>> out;
  for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
    const auto p = g.positions(static_cast<int>(m), 0);
    for (std::size_t v = 0; v < p.size() / 3; ++v) out.push_back(zUp(p, v));
  }
  return out;
}

// tileset.json against the official 3D Tiles 1.1 JSON Schemas (../shared/schemas/3d-tiles-1.1,
// tools/validate-tileset.py with python3-jsonschema); a note when the schemas are absent.
// `subtree`: a subtree JSON file (its schema: Subtree/subtree.schema.json).
void expectSchemaValid(const fs::path& tilesetFile, bool subtree = false) {
  const auto schemas = tg::test::sharedData("../schemas/3d-tiles-1.1");
  if (!schemas || !fs::exists(*schemas / "tileset.schema.json")) {
    std::cout << "note: 3D Tiles 1.1 schemas not found beside the shared data: tileset.json not schema-checked\n";
    return;
  }
  std::string out;
  std::vector<std::string> argv{"python3", (tg::test::sourceDir() / "tools/validate-tileset.py").string(), schemas->string()};
  if (subtree) argv.push_back("--subtree");
  argv.push_back(tilesetFile.string());
  const int rc = tg::test::run(argv, &out);
  ASSERT_TRUE(rc == 0 || rc == 1) << "schema check could not run: " << out.substr(0, 2000);
  const Json report = Json::parse(out);
  ASSERT_EQ(report.size(), 1u);
  EXPECT_TRUE(report[0]["errors"].empty()) << tilesetFile << " breaks the 3D Tiles 1.1 schemas: " << report[0]["errors"].dump(1);
}

// The structural check of a 3D Tiles 1.1 tileset.json; returns the number of contents checked.
std::size_t checkTileset(const fs::path& tilesetFile) {
  expectSchemaValid(tilesetFile);
  std::ifstream in(tilesetFile);
  const fs::path dir = tilesetFile.parent_path();
  const Json ts = tg::test::explicitTileset(Json::parse(in), dir);  // an implicit tileset: the tiles it stands for
  EXPECT_EQ(ts.at("asset").at("version"), "1.1");
  EXPECT_TRUE(ts.at("geometricError").is_number());
  const Json& root = ts.at("root");
  EXPECT_GE(ts["geometricError"].get<double>(), root.at("geometricError").get<double>());
  EXPECT_EQ(root.at("transform").size(), 16u);
  EXPECT_TRUE(root.contains("refine"));
  std::vector<TileRef> tiles;
  collect(root, -1, 0, tiles);
  std::size_t contents = 0;
  for (const auto& ref : tiles) {
    const Json& t = *ref.tile;
    EXPECT_TRUE(t.contains("boundingVolume") && t["boundingVolume"].contains("box"));
    const Json& box = t["boundingVolume"]["box"];
    EXPECT_EQ(box.size(), 12u);
    EXPECT_GE(t.at("geometricError").get<double>(), 0.0);
    if (t.contains("refine")) {
      EXPECT_TRUE(t["refine"] == "REPLACE" || t["refine"] == "ADD");
    }
    EXPECT_FALSE(t.contains("contents")) << "one content per tile (cesium-native reads no contents arrays)";
    if (ref.parent >= 0) {
      const Json& p = *tiles[std::size_t(ref.parent)].tile;
      EXPECT_LE(t["geometricError"].get<double>(), p["geometricError"].get<double>()) << "geometric error grows downwards";
      // the child's box corners are inside the parent's box (axis-aligned boxes)
      for (int corner = 0; corner < 8; ++corner) {
        std::array<double, 3> q{};
        for (int k = 0; k < 3; ++k)
          q[std::size_t(k)] = box[std::size_t(k)].get<double>() + ((corner >> k) & 1 ? 1 : -1) * box[std::size_t(3 + 4 * k)].get<double>();
        EXPECT_TRUE(inBox(p["boundingVolume"]["box"], q, 1e-3)) << "child box outside its parent's";
      }
    }
    for (const auto& uri : urisOf(t)) {
      ++contents;
      EXPECT_TRUE(fs::exists(dir / uri)) << uri;
      if (!fs::exists(dir / uri)) continue;
      const auto g = readGltf(dir / uri);
      std::size_t outside = 0;
      for (const auto& p : allPositions(g)) outside += inBox(box, p, 1e-3) ? 0 : 1;
      EXPECT_EQ(outside, 0u) << uri << " has vertices outside its tile's box";
    }
  }
  return contents;
}

std::vector<fs::path> glbFiles(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().extension() == ".glb") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

void validateAll(const std::vector<fs::path>& files) {
  ASSERT_FALSE(files.empty());
  std::vector<std::string> argv{"node", (tg::test::sourceDir() / "tools/validate-gltf-many.mjs").string()};
  for (const auto& f : files) argv.push_back(f.string());
  std::string out;
  const int rc = tg::test::run(argv, &out);
  ASSERT_TRUE(rc == 0 || rc == 1) << "validator could not run: " << out.substr(0, 2000);
  const Json report = Json::parse(out);
  ASSERT_EQ(report.size(), files.size());
  for (const auto& r : report) EXPECT_EQ(r["errors"].get<int>(), 0) << r.dump();
}

// The index of the buildings' mesh of a GLB (feature ids and the "buildings" material), -1 if none.
int buildingMeshOf(const tg::test::Gltf& g) {
  for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
    const Json& prim = g.json["meshes"][m]["primitives"][0];
    if (!prim["attributes"].contains("_FEATURE_ID_0") || !prim.contains("material")) continue;
    if (g.json["materials"][prim["material"].get<std::size_t>()].value("name", "") == "buildings") return int(m);
  }
  return -1;
}

TEST(Tiles, TilesetIsValid3DTiles11WithBuildingsAndTextures) {
  const Region region = makeRegion("tiles_valid");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "3DTILES", "data": ["TB", "O"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128, "texture_max_size": 256 } },
                     { "format": "3DTILES", "data": ["T", "O"], "file": "lit/tileset.json", "constraints": { "levels": 2, "texture_max_size": 64, "unlit": false } })");
  const auto rep = build(desc, region.dir / "out");
  ASSERT_EQ(rep.outputs.size(), 2u);
  const fs::path tileset = region.dir / "out/tiles/tileset.json";
  ASSERT_TRUE(fs::exists(tileset));
  const std::size_t contents = checkTileset(tileset);
  const auto files = glbFiles(region.dir / "out/tiles");
  EXPECT_EQ(contents, files.size());
  // 640 x 560 cells, 128-cell leaves: 4 levels, 5 x 5 leaves (the last row partial)
  std::ifstream in(tileset);
  const Json ts = Json::parse(in);
  EXPECT_EQ(ts["extras"]["levels"], 4);
  std::size_t textured = 0, withFeatures = 0, skirtsTextured = 0, skirts = 0, skirtTops = 0, skirtTopsOff = 0;
  std::map<int, std::size_t> buildingTilesPerLevel;
  for (const auto& f : files) {
    const auto g = readGltf(f);
    std::map<std::string, const Json*> meshes;
    for (const auto& m : g.json["meshes"]) meshes[m["name"].get<std::string>()] = &m;
    if (buildingMeshOf(g) >= 0) {
      ++buildingTilesPerLevel[g.json["asset"]["extras"]["tile"]["level"].get<int>()];
      const std::string text = g.json.dump();
      if (text.find("EXT_mesh_features") != std::string::npos && text.find("EXT_structural_metadata") != std::string::npos) ++withFeatures;
      const Json& bprim = g.json["meshes"][std::size_t(buildingMeshOf(g))]["primitives"][0];
      EXPECT_FALSE(g.json["materials"][bprim["material"].get<std::size_t>()].contains("extensions")) << "buildings stay lit: " << f;
    }
    if (g.json.contains("textures") && !g.json["textures"].empty()) {
      ++textured;
      // unlit by default: the orthophoto's own colours (KHR_materials_unlit), mipmapped sampler
      std::size_t unlit = 0;
      for (const auto& m : g.json["materials"])
        if (m.contains("extensions") && m["extensions"].contains("KHR_materials_unlit")) {
          ++unlit;
          EXPECT_TRUE(m["pbrMetallicRoughness"].contains("baseColorTexture")) << "only the textured terrain is unlit: " << f;
        }
      EXPECT_EQ(unlit, 1u) << f;
      const Json used = g.json.value("extensionsUsed", Json::array());
      EXPECT_NE(std::find(used.begin(), used.end(), "KHR_materials_unlit"), used.end()) << f;
      EXPECT_EQ(g.json["samplers"][0]["minFilter"], 9987) << f;
      for (const auto& m : g.json["materials"]) EXPECT_FALSE(m.contains("alphaMode")) << "the synthetic orthophoto is RGB: opaque " << f;
    }
    if (meshes.count("skirt") && meshes.count("terrain")) {
      ++skirts;
      const Json& sp = (*meshes["skirt"])["primitives"][0];
      const Json& tp = (*meshes["terrain"])["primitives"][0];
      if (sp["attributes"].contains("TEXCOORD_0") && sp.value("material", -1) == tp.value("material", -2)) ++skirtsTextured;
      // each skirt vertex at the top of the wall has the texture coordinates of the terrain vertex
      // it hangs from (the same position), so the wall shows the ground's colour there
      if (sp["attributes"].contains("TEXCOORD_0") && tp["attributes"].contains("TEXCOORD_0")) {
        int si = -1, ti = -1;
        for (std::size_t m = 0; m < g.json["meshes"].size(); ++m) {
          if (g.json["meshes"][m]["name"] == "skirt") si = int(m);
          if (g.json["meshes"][m]["name"] == "terrain") ti = int(m);
        }
        const auto tpos = g.positions(ti, 0), spos = g.positions(si, 0);
        const auto tuv = g.accessor(tp["attributes"]["TEXCOORD_0"].get<int>()), suv = g.accessor(sp["attributes"]["TEXCOORD_0"].get<int>());
        std::map<std::array<double, 3>, std::array<double, 2>> uvAt;
        for (std::size_t v = 0; v < tpos.size() / 3; ++v) uvAt[{tpos[3 * v], tpos[3 * v + 1], tpos[3 * v + 2]}] = {tuv[2 * v], tuv[2 * v + 1]};
        for (std::size_t v = 0; v < spos.size() / 3; ++v) {
          auto it = uvAt.find({spos[3 * v], spos[3 * v + 1], spos[3 * v + 2]});
          if (it == uvAt.end()) continue;
          ++skirtTops;
          if (std::fabs(it->second[0] - suv[2 * v]) + std::fabs(it->second[1] - suv[2 * v + 1]) > 1e-6) ++skirtTopsOff;
        }
      }
    }
  }
  std::size_t buildingTiles = 0;
  for (const auto& [level, n] : buildingTilesPerLevel) buildingTiles += n;
  EXPECT_GT(buildingTilesPerLevel[3], 0u) << "the leaves draw buildings";
  EXPECT_GT(buildingTilesPerLevel[0] + buildingTilesPerLevel[1], 0u) << "coarse tiles draw the large buildings";
  EXPECT_EQ(withFeatures, buildingTiles) << "building tiles keep their metadata";
  EXPECT_EQ(textured, files.size()) << "every tile carries its crop of the orthophoto";
  EXPECT_GT(skirts, 0u);
  EXPECT_EQ(skirtsTextured, skirts) << "skirts are textured with their terrain's material (no white seams)";
  EXPECT_GT(skirtTops, 100u);
  EXPECT_EQ(skirtTopsOff, 0u) << "skirt vertices take their border vertex's texture coordinates (no dashes of other colours)";
  validateAll(files);
  // "unlit": false: the terrain tiles are lit (PBR) as before, no trace of the extension.
  const auto lit = glbFiles(region.dir / "out/lit");
  EXPECT_EQ(lit.size(), 5u);  // 2 levels: the root and its 4 children
  for (const auto& f : lit) {
    const auto g = readGltf(f);
    EXPECT_EQ(g.json.dump().find("KHR_materials_unlit"), std::string::npos) << f;
    EXPECT_TRUE(g.json.contains("textures")) << f;
  }
}

// Issue 12, item 2: the same tiles listed with 3D Tiles 1.1 implicit tiling. The implicit
// tileset, read back by the test's own reader (support/implicit.cpp), stands for exactly the
// explicit one's tiles: the same content files, boxes and geometric errors (from the tile
// metadata semantics); the boxes implicit subdivision gives lie on them, and the errors it gives
// are never smaller. tileset.json and every subtree pass the official schemas.
TEST(Tiles, ImplicitTilesetStandsForTheExplicitOne) {
  const Region region = makeRegion("tiles_implicit");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "3DTILES", "data": ["TB", "O"], "file": "explicit/tileset.json", "constraints": { "tile_size": 64, "tiling": "explicit" } },
                     { "format": "3DTILES", "data": ["TB", "O"], "file": "implicit/tileset.json", "constraints": { "tile_size": 64, "tiling": "implicit" } })");
  build(desc, region.dir / "out");
  const fs::path ex = region.dir / "out/explicit/tileset.json", im = region.dir / "out/implicit/tileset.json";
  ASSERT_TRUE(fs::exists(ex) && fs::exists(im));
  EXPECT_EQ(checkTileset(im), checkTileset(ex));
  const Json exJson = Json::parse(std::ifstream(ex)), imJson = Json::parse(std::ifstream(im));
  EXPECT_EQ(imJson["extras"]["tiling"], "implicit");
  EXPECT_EQ(exJson["extras"]["tiling"], "explicit");
  const Json expanded = tg::test::explicitTileset(imJson, im.parent_path());
  // every tile: content, box, error as in the explicit tileset; implicit box and error bounds
  std::map<std::string, const Json*> byUri;
  std::vector<TileRef> exTiles, imTiles;
  collect(exJson["root"], -1, 0, exTiles);
  collect(expanded["root"], -1, 0, imTiles);
  EXPECT_EQ(imTiles.size(), exTiles.size());
  EXPECT_GT(imTiles.size(), 21u);
  std::size_t matched = 0;
  double offBox = 0;  // how far a tile's exact box reaches out of its implicit one, metres
  for (const auto& r : exTiles)
    if (r.tile->contains("content")) byUri[(*r.tile)["content"]["uri"].get<std::string>()] = r.tile;
  for (const auto& r : imTiles) {
    const Json& t = *r.tile;
    const Json& x = t["extras"];
    EXPECT_GE(x["implicit_error"].get<double>(), t["geometricError"].get<double>() - 1e-9) << "implicit error below the measured one";
    if (!t.contains("content")) continue;
    const std::string uri = t["content"]["uri"];
    auto it = byUri.find(uri);
    ASSERT_NE(it, byUri.end()) << uri << " is not a tile of the explicit tileset";
    EXPECT_EQ(uri, "t/" + std::to_string(x["level"].get<int>()) + "/" + std::to_string(x["x"].get<long long>()) + "/" +
                       std::to_string(x["y"].get<long long>()) + ".glb");
    EXPECT_EQ(t["geometricError"], (*it->second)["geometricError"]) << uri;
    EXPECT_EQ(t["boundingVolume"]["box"], (*it->second)["boundingVolume"]["box"]) << uri;
    // the exact (axis-aligned) box's corners against the implicit (oriented) box
    const Json& b = t["boundingVolume"]["box"];
    const Json& ib = x["implicit_box"];
    for (int corner = 0; corner < 4; ++corner) {  // horizontal corners
      const double p[2] = {b[0].get<double>() + ((corner & 1) ? 1 : -1) * b[3].get<double>(),
                           b[1].get<double>() + ((corner & 2) ? 1 : -1) * b[7].get<double>()};
      for (int axis = 0; axis < 2; ++axis) {
        const double ax = ib[std::size_t(3 + 3 * axis)].get<double>(), ay = ib[std::size_t(4 + 3 * axis)].get<double>();
        const double len = std::hypot(ax, ay);
        const double along = ((p[0] - ib[0].get<double>()) * ax + (p[1] - ib[1].get<double>()) * ay) / len;
        offBox = std::max(offBox, std::fabs(along) - len);
      }
    }
    ++matched;
  }
  EXPECT_EQ(matched, byUri.size()) << "every explicit content is listed by the implicit tileset";
  std::cout << "implicit tiling: " << matched << " contents in " << imTiles.size() << " tiles; tileset.json " << fs::file_size(im)
            << " bytes (explicit " << fs::file_size(ex) << "); exact boxes reach out of the implicit ones by at most " << offBox << " m\n";
  // the implicit boxes follow the grid: a tile's content (with its skirts and buildings) reaches
  // beyond its subdivided box by at most the buildings that straddle its border
  EXPECT_LT(offBox, 40.0);
  EXPECT_LT(fs::file_size(im), fs::file_size(ex));
  std::size_t subtrees = 0;
  for (const auto& e : fs::recursive_directory_iterator(im.parent_path() / "subtrees")) {
    if (e.path().extension() != ".subtree") continue;
    ++subtrees;
    const fs::path json = region.dir / ("subtree_" + std::to_string(subtrees) + ".json");
    std::ofstream(json) << tg::test::subtreeJson(e.path()).dump();
    expectSchemaValid(json, true);
  }
  EXPECT_GE(subtrees, 1u);
}

// The terrain mesh of a tile GLB, for heights at any (east, north) of the tile frame.
struct TileGround {
  std::vector<std::array<double, 3>> v;
  std::vector<std::uint32_t> idx;
  // The terrain's height at (e, n); NaN outside every triangle.
  [[nodiscard]] double at(double e, double n) const {
    for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
      const auto &a = v[idx[t]], &b = v[idx[t + 1]], &c = v[idx[t + 2]];
      const double det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
      if (det == 0) continue;
      const double wa = ((b[1] - c[1]) * (e - c[0]) + (c[0] - b[0]) * (n - c[1])) / det;
      const double wb = ((c[1] - a[1]) * (e - c[0]) + (a[0] - c[0]) * (n - c[1])) / det;
      if (wa >= -1e-9 && wb >= -1e-9 && 1 - wa - wb >= -1e-9) return wa * a[2] + wb * b[2] + (1 - wa - wb) * c[2];
    }
    return std::nan("");
  }
};

struct Grounding {
  std::size_t tiles = 0, buildings = 0, baseVertices = 0, above = 0, offTerrain = 0, onNeighbour = 0;
  std::set<int> levels;
  double worst = -1e9;  // largest base height above the terrain drawn under it, metres
};

// Every building of every tile GLB against the terrain drawn under each base vertex (the
// vertices at the building's lowest height): its tile's own terrain, or where the building
// reaches over the tile's border, the terrain of the tile of the same level drawn there.
// offTerrain: base vertices over no tile's terrain of their level.
Grounding groundingOf(const fs::path& dir) {
  Grounding out;
  struct Tile {
    tg::test::Gltf g;
    int level = 0, terrainMesh = -1, buildingMesh = -1;
    TileGround ground;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;  // the terrain's horizontal box
  };
  std::vector<Tile> tiles;
  for (const auto& f : glbFiles(dir)) {
    Tile t;
    t.g = readGltf(f);
    t.level = t.g.json["asset"]["extras"]["tile"]["level"].get<int>();
    for (std::size_t m = 0; m < t.g.json["meshes"].size(); ++m)
      if (t.g.json["meshes"][m]["name"] == "terrain") t.terrainMesh = int(m);
    t.buildingMesh = buildingMeshOf(t.g);
    if (t.buildingMesh >= 0) {
      EXPECT_GE(t.terrainMesh, 0) << f << ": buildings without terrain";
    }
    if (t.terrainMesh >= 0) {
      const auto tp = t.g.positions(t.terrainMesh, 0);
      for (std::size_t v = 0; v < tp.size() / 3; ++v) {
        t.ground.v.push_back(zUp(tp, v));
        t.x0 = std::min(t.x0, t.ground.v.back()[0]), t.x1 = std::max(t.x1, t.ground.v.back()[0]);
        t.y0 = std::min(t.y0, t.ground.v.back()[1]), t.y1 = std::max(t.y1, t.ground.v.back()[1]);
      }
      for (double i : t.g.indices(t.terrainMesh, 0)) t.ground.idx.push_back(static_cast<std::uint32_t>(i));
    }
    tiles.push_back(std::move(t));
  }
  for (const Tile& t : tiles) {
    if (t.buildingMesh < 0 || t.terrainMesh < 0) continue;
    ++out.tiles;
    out.levels.insert(t.level);
    const Json& prim = t.g.json["meshes"][std::size_t(t.buildingMesh)]["primitives"][0];
    const auto bp = t.g.positions(t.buildingMesh, 0);
    const auto fid = t.g.accessor(prim["attributes"]["_FEATURE_ID_0"].get<int>());
    // a feature's base: its vertices at its lowest height, allowing for the Earth's curvature (a
    // base flat in the map drops by d^2 / 2R at a distance d from the ENU origin)
    std::map<int, double> lowest, near2, far2;
    for (std::size_t v = 0; v < fid.size(); ++v) {
      const auto p = zUp(bp, v);
      const double d2 = p[0] * p[0] + p[1] * p[1];
      auto [it, fresh] = lowest.emplace(int(fid[v]), p[2]);
      if (!fresh) it->second = std::min(it->second, p[2]);
      near2[int(fid[v])] = fresh ? d2 : std::min(near2[int(fid[v])], d2);
      far2[int(fid[v])] = std::max(far2[int(fid[v])], d2);
    }
    out.buildings += lowest.size();
    for (std::size_t v = 0; v < fid.size(); ++v) {
      const auto p = zUp(bp, v);
      const int f = int(fid[v]);
      if (p[2] > lowest[f] + 1e-3 + (far2[f] - near2[f]) / (2 * 6.3e6)) continue;
      ++out.baseVertices;
      double z = t.ground.at(p[0], p[1]);
      for (std::size_t k = 0; std::isnan(z) && k < tiles.size(); ++k)
        if (tiles[k].level == t.level && &tiles[k] != &t && tiles[k].terrainMesh >= 0 && p[0] >= tiles[k].x0 && p[0] <= tiles[k].x1 &&
            p[1] >= tiles[k].y0 && p[1] <= tiles[k].y1) {
          z = tiles[k].ground.at(p[0], p[1]);
          out.onNeighbour += std::isnan(z) ? 0 : 1;
        }
      if (std::isnan(z)) {
        ++out.offTerrain;
        continue;
      }
      out.worst = std::max(out.worst, p[2] - z);
      if (p[2] > z + 1e-3) ++out.above;
    }
  }
  return out;
}

TEST(Tiles, BuildingsAreDrawnAtCoarseLevelsAndGroundedInEveryTile) {
  const Region region = makeRegion("tiles_grounded");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "3DTILES", "data": ["TB"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128 } })");
  build(desc, region.dir / "out");
  const Grounding g = groundingOf(region.dir / "out/tiles");
  std::cout << "synthetic town: " << g.buildings << " building copies in " << g.tiles << " tiles of " << g.levels.size()
            << " levels, " << g.baseVertices << " base vertices, " << g.onNeighbour << " over a neighbour's terrain, " << g.offTerrain
            << " over no terrain, worst base " << g.worst << " m above\n";
  EXPECT_GE(g.levels.size(), 3u) << "buildings are drawn at several levels of detail";
  EXPECT_GT(g.baseVertices, 0u);
  EXPECT_EQ(g.above, 0u) << "a building base floats above the terrain of a tile that draws it (by " << g.worst << " m)";
}

// Issue 10, item 7: a degree DEM is tiled in its UTM zone, and the buildings over it (meshed
// into the model's frame) are drawn and grounded at every level, as over a projected DEM.
TEST(Tiles, BuildingsOverADegreeDemAreTiledAndGrounded) {
  const Region region = makeRegion("tiles_grounded_degrees");
  const fs::path file = region.dir / "degrees.json";
  std::ofstream(file) << R"({
  "Sources": [
    { "id": "Dem", "type": "localAccess", "path": "region/dem.tif" },
    { "id": "Bld", "type": "localAccess", "path": "region/buildings.gpkg" }
  ],
  "Populate": [ { "source": "Dem", "id": "H", "crs": "EPSG:4326" }, { "source": "Bld", "id": "B", "crs": "EPSG:4326" } ],
  "Build": [
    { "operation": "HeightMapToMesh", "input": "H", "id": "T", "args": { "mode": "adaptive", "max_error": 0.5 } },
    { "operation": "addBuildingsToMesh", "input": "T", "id": "TB", "args": { "features": "B" } }
  ],
  "Outputs": [ { "format": "3DTILES", "data": ["TB"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128 } },
               { "format": "GLTF", "data": ["TB"], "file": "whole.glb" } ]
})";
  build(file, region.dir / "out");
  ASSERT_TRUE(fs::exists(region.dir / "out/tiles/tileset.json"));
  const auto whole = readGltf(region.dir / "out/whole.glb");
  const int bm = buildingMeshOf(whole);
  ASSERT_GE(bm, 0) << "the single GLB has the buildings";
  const auto fid = whole.accessor(whole.json["meshes"][std::size_t(bm)]["primitives"][0]["attributes"]["_FEATURE_ID_0"].get<int>());
  const std::set<double> ids(fid.begin(), fid.end());
  const Grounding g = groundingOf(region.dir / "out/tiles");
  std::cout << "degree DEM: " << ids.size() << " buildings in the GLB; " << g.buildings << " building copies in " << g.tiles << " tiles of "
            << g.levels.size() << " levels, " << g.baseVertices << " base vertices, " << g.onNeighbour << " over a neighbour's terrain, "
            << g.offTerrain << " over no terrain, worst base " << g.worst << " m above\n";
  EXPECT_GE(g.buildings, ids.size()) << "every building of the model is in the tiles";
  EXPECT_GE(g.levels.size(), 3u) << "buildings are drawn at several levels of detail";
  EXPECT_EQ(g.offTerrain, 0u);
  EXPECT_EQ(g.above, 0u) << "a building base floats above the terrain of a tile that draws it (by " << g.worst << " m)";
  std::ifstream in(region.dir / "out/tiles/tileset.json");
  const Json ts = Json::parse(in);
  EXPECT_NE(ts.dump().find("UTM"), std::string::npos) << "the tileset names the UTM zone the degrees were projected to";
}

TEST(Tiles, RealBuildingsAreGroundedInEveryTile) {
  TG_REQUIRE_SHARED(dtm, "taunton/dtm.tif");
  TG_REQUIRE_SHARED(shp, "taunton/buildings.shp");
  const fs::path dir = tg::test::scratchDir("tiles_grounded_taunton");
  const fs::path file = dir / "taunton.json";
  std::ofstream(file) << R"({
  "Sources": [
    { "id": "Dem", "type": "localAccess", "path": ")" << dtm.string() << R"(", "crs": "EPSG:27700" },
    { "id": "Bld", "type": "localAccess", "path": ")" << shp.string() << R"(", "crs": "EPSG:27700" }
  ],
  "Populate": [ { "source": "Dem", "id": "H", "bbox": [321000, 129000, 322000, 130000], "crs": "EPSG:27700" },
                { "source": "Bld", "id": "B", "bbox": [321000, 129000, 322000, 130000], "crs": "EPSG:27700" } ],
  "Build": [
    { "operation": "HeightMapToMesh", "input": "H", "id": "T", "args": { "mode": "adaptive", "max_error": 0.25 } },
    { "operation": "addBuildingsToMesh", "input": "T", "id": "TB", "args": { "features": "B", "default_height": 7.5 } }
  ],
  "Outputs": [ { "format": "3DTILES", "data": ["TB"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128 } } ]
})";
  build(file, dir / "out");
  const Grounding g = groundingOf(dir / "out/tiles");
  std::cout << "taunton: " << g.buildings << " building copies in " << g.tiles << " tiles of " << g.levels.size() << " levels, "
            << g.baseVertices << " base vertices, " << g.onNeighbour << " over a neighbour's terrain, " << g.offTerrain
            << " over no terrain, worst base " << g.worst << " m above\n";
  EXPECT_GT(g.buildings, 100u);
  EXPECT_GE(g.levels.size(), 2u);
  EXPECT_EQ(g.above, 0u) << "a building base floats above the terrain of a tile that draws it (by " << g.worst << " m)";
}

// Tiles read back into map coordinates (EPSG:3946), with their level and position.
struct MapTile {
  int level = 0, x = 0, y = 0;  // y: the row, from the north
  std::vector<std::array<double, 3>> terrain;  // map x, y, height
  std::vector<std::uint32_t> indices;
  std::vector<std::array<double, 3>> skirt;
  std::vector<std::array<float, 3>> rawTerrain;  // the stored floats (glTF order)
};

using tg::test::applyTransform;

std::vector<MapTile> readTiles(const fs::path& tilesetFile, const std::string& crs) {
  std::ifstream in(tilesetFile);
  const Json ts = Json::parse(in);
  const Json& m = ts["root"]["transform"];
  tg::Transformer back(tg::Crs::fromUser("EPSG:4978"), tg::Crs::fromUser(crs));
  std::vector<MapTile> out;
  for (const auto& f : glbFiles(tilesetFile.parent_path())) {
    if (f.filename().string().find("_b") != std::string::npos) continue;
    const auto g = readGltf(f);
    MapTile t;
    t.level = g.json["asset"]["extras"]["tile"]["level"];
    t.x = g.json["asset"]["extras"]["tile"]["x"];
    t.y = (1 << t.level) - 1 - g.json["asset"]["extras"]["tile"]["y"].get<int>();  // the row (from the north) of the implicit y
    for (std::size_t mi = 0; mi < g.json["meshes"].size(); ++mi) {
      const bool skirt = g.json["meshes"][mi]["name"] == "skirt";
      const auto p = g.positions(static_cast<int>(mi), 0);
      for (std::size_t v = 0; v < p.size() / 3; ++v) {
        const auto e = applyTransform(m, zUp(p, v));
        const auto q = back.transform(e[0], e[1], e[2]);
        (skirt ? t.skirt : t.terrain).push_back(q);
        if (!skirt) t.rawTerrain.push_back({float(p[3 * v]), float(p[3 * v + 1]), float(p[3 * v + 2])});
      }
      if (!skirt) {
        const auto& prim = g.json["meshes"][mi]["primitives"][0];
        for (double i : g.accessor(prim["indices"].get<int>())) t.indices.push_back(static_cast<std::uint32_t>(i));
      }
    }
    out.push_back(std::move(t));
  }
  return out;
}

TEST(Tiles, RootTransformPlacesVerticesWithin5cmOfProj) {
  // A 20 km x 20 km raster at 100 m cells: the far tiles are 10 km from the origin, where a
  // flat-earth frame would be ~8 m off (curvature) and a grid-north one ~100 m (convergence).
  auto raster = std::make_shared<tg::ElevationRaster>();
  raster->crs = tg::Crs::fromUser("EPSG:3946");
  raster->grid = {201, 201, 1830000.0, 5190000.0, 100.0, -100.0};
  raster->z.resize(raster->grid.cells());
  for (int r = 0; r < 201; ++r)
    for (int c = 0; c < 201; ++c)
      raster->z[std::size_t(r) * 201 + std::size_t(c)] = static_cast<float>(300 + 80 * std::sin(c * 0.05) * std::cos(r * 0.07));
  const tg::MemoryHeightSampler dem(raster);
  // uncompressed, then compressed: there each vertex may move by its tile's quantization too (at
  // most half a step on each axis: sqrt(3) / 2 steps, the step being the node's scale)
  for (const bool compress : {false, true}) {
  tg::TilesetOptions o;
  o.tileCells = 25;
  o.maxError = 0.5;
  o.gltf.compress = compress;
  const fs::path dir = tg::test::scratchDir(compress ? "tiles_georef_compressed" : "tiles_georef");
  tg::writeTileset(dem, o, dir);
  std::ifstream in(dir / "tileset.json");
  const Json ts = Json::parse(in);
  const Json& m = ts["root"]["transform"];
  tg::Transformer fwd(tg::Crs::fromUser("EPSG:3946"), tg::Crs::fromUser("EPSG:4978"));
  tg::Transformer back(tg::Crs::fromUser("EPSG:4978"), tg::Crs::fromUser("EPSG:3946"));
  std::size_t checked = 0;
  double worst = -1e300, worstQuantization = 0, farthest = 0;
  for (const auto& f : glbFiles(dir)) {
    const auto g = readGltf(f);
    ASSERT_EQ(g.json["meshes"][0]["name"], "terrain");
    const auto p = g.positions(0, 0);
    const double quantization = std::sqrt(3.0) / 2 * g.json["nodes"][0].value("scale", Json::array({0.0}))[0].get<double>();
    EXPECT_EQ(quantization > 0, compress) << f;
    worstQuantization = std::max(worstQuantization, quantization);
    for (std::size_t v = 0; v < p.size() / 3; ++v) {
      const auto e = applyTransform(m, zUp(p, v));
      // the ground point this vertex stands for: its cell centre and the DEM height there
      const auto q = back.transform(e[0], e[1], e[2]);
      const int c = static_cast<int>(std::lround((q[0] - 1830000.0) / 100.0 - 0.5));
      const int r = static_cast<int>(std::lround((5190000.0 - q[1]) / 100.0 - 0.5));
      ASSERT_TRUE(c >= 0 && c < 201 && r >= 0 && r < 201);
      const auto truth = fwd.transform(1830000.0 + (c + 0.5) * 100.0, 5190000.0 - (r + 0.5) * 100.0, raster->at(c, r));
      const double d = std::hypot(e[0] - truth[0], e[1] - truth[1], e[2] - truth[2]);
      worst = std::max(worst, d - quantization);
      farthest = std::max(farthest, d);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
  EXPECT_LT(worst, 0.05) << "worst vertex " << worst << " m from PROJ's ECEF position, beyond the quantization (compress " << compress << ")";
  std::cout << "compress " << compress << ": worst vertex " << farthest << " m from PROJ's ECEF position, " << worst
            << " m beyond its tile's quantization bound (at most " << worstQuantization << " m: the root's)\n";
  }
}

tg::TilesetOptions crackOptions() {
  tg::TilesetOptions o;
  o.tileCells = 64;
  o.maxError = 0.3;
  return o;
}

std::shared_ptr<tg::ElevationRaster> regionRaster(int w, int h) {
  const tg::RegionOptions ro = regionOptions();
  auto raster = std::make_shared<tg::ElevationRaster>();
  raster->crs = tg::Crs::fromUser(ro.crs);
  raster->grid = {w, h, ro.x0, ro.y0 + h, 1.0, -1.0};
  raster->z.resize(raster->grid.cells());
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) raster->z[std::size_t(r) * std::size_t(w) + std::size_t(c)] = static_cast<float>(tg::regionHeight(ro, ro.x0 + c + 0.5, ro.y0 + h - r - 0.5));
  return raster;
}

int colOf(double x) { return static_cast<int>(std::lround(x - regionOptions().x0 - 0.5)); }
int rowOf(double y, int h) { return static_cast<int>(std::lround(regionOptions().y0 + h - y - 0.5)); }

TEST(Tiles, SameLevelNeighboursShareBitwiseIdenticalBorders) {
  const int W = 300, H = 200;
  const tg::MemoryHeightSampler dem(regionRaster(W, H));
  const fs::path dir = tg::test::scratchDir("tiles_cracks");
  tg::writeTileset(dem, crackOptions(), dir);
  const auto tiles = readTiles(dir / "tileset.json", "EPSG:3946");
  std::map<std::array<int, 3>, const MapTile*> byKey;
  for (const auto& t : tiles) byKey[{t.level, t.x, t.y}] = &t;
  std::size_t pairs = 0;
  for (const auto& t : tiles)
    for (int dir2 = 0; dir2 < 2; ++dir2) {  // east and south neighbours
      auto it = byKey.find({t.level, t.x + (dir2 == 0), t.y + (dir2 == 1)});
      if (it == byKey.end()) continue;
      const MapTile& n = *it->second;
      const int s = 1 << (3 - t.level);  // 4 levels (300 cells / 64 -> 8 leaves across)
      const int shared = dir2 == 0 ? (t.x + 1) * 64 * s : (t.y + 1) * 64 * s;
      // border vertices of each: those on the shared column (east) or row (south)
      const auto border = [&](const MapTile& m) {
        std::set<std::array<float, 3>> out;
        std::vector<std::pair<int, std::uint32_t>> along;
        for (std::size_t v = 0; v < m.terrain.size(); ++v) {
          const int c = colOf(m.terrain[v][0]), r = rowOf(m.terrain[v][1], H);
          if ((dir2 == 0 ? c : r) == shared) {
            out.insert(m.rawTerrain[v]);
            along.push_back({dir2 == 0 ? r : c, static_cast<std::uint32_t>(v)});
          }
        }
        // no T-junction: consecutive border vertices are joined by a triangle edge
        std::sort(along.begin(), along.end());
        std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
        for (std::size_t i = 0; i + 2 < m.indices.size(); i += 3)
          for (int k = 0; k < 3; ++k) {
            const auto a = m.indices[i + std::size_t(k)], b = m.indices[i + std::size_t((k + 1) % 3)];
            edges.insert({std::min(a, b), std::max(a, b)});
          }
        for (std::size_t i = 0; i + 1 < along.size(); ++i) {
          const auto a = along[i].second, b = along[i + 1].second;
          EXPECT_TRUE(edges.count({std::min(a, b), std::max(a, b)})) << "border vertices not joined by an edge (T-junction)";
        }
        return out;
      };
      const auto a = border(t), b = border(n);
      EXPECT_GE(a.size(), 2u);
      EXPECT_EQ(a, b) << "level " << t.level << " tiles (" << t.x << "," << t.y << ") and (" << n.x << "," << n.y << ")";
      ++pairs;
    }
  EXPECT_GT(pairs, 20u);
}

// Issue 12, item 1: a compressed tileset (the default) holds the uncompressed one's vertices on
// its level's grid, exactly round(p / step) * step with step = tilePositionStep(the level's tile
// side), the same number of triangles, and the quantization error (half a step at most) lies far
// below every tile's geometric error; the files are a fraction of the bytes.
TEST(Tiles, CompressedTilesHoldTheVerticesOnTheirLevelsGrid) {
  const tg::MemoryHeightSampler dem(regionRaster(300, 200));
  const fs::path dir = tg::test::scratchDir("tiles_compressed");
  tg::TilesetOptions o = crackOptions();
  o.maxError = 0;  // full-grid leaves: tiles of thousands of vertices (a few dozen are mostly JSON)
  EXPECT_TRUE(o.gltf.compress) << "tilesets are compressed by default";
  const auto packed = tg::writeTileset(dem, o, dir / "packed");
  o.gltf.compress = false;
  const auto plain = tg::writeTileset(dem, o, dir / "plain");
  std::map<std::string, double> errorOf;  // content uri -> the tile's geometric error
  std::vector<TileRef> refs;
  const Json ts = Json::parse(std::ifstream(dir / "packed/tileset.json"));
  collect(ts["root"], -1, 0, refs);
  for (const auto& r : refs)
    for (const auto& u : urisOf(*r.tile)) errorOf[u] = (*r.tile)["geometricError"].get<double>();
  double worst = 0, worstRatio = 0;
  std::size_t vertices = 0;
  for (const auto& f : glbFiles(dir / "plain")) {
    const std::string uri = fs::relative(f, dir / "plain").generic_string();
    const auto a = readGltf(f), b = readGltf(dir / "packed" / uri);
    const int level = a.json["asset"]["extras"]["tile"]["level"].get<int>();
    const double step = tg::tilePositionStep(std::ldexp(plain.leafSizeMetres, plain.levels - 1 - level));
    ASSERT_EQ(a.json["meshes"].size(), b.json["meshes"].size()) << uri;
    for (std::size_t m = 0; m < a.json["meshes"].size(); ++m) {
      EXPECT_EQ(b.json["nodes"][m]["scale"][0].get<double>(), step) << uri << ": one grid per level";
      const auto pa = a.positions(int(m), 0), pb = b.positions(int(m), 0);
      std::multiset<std::array<double, 3>> want, got;
      for (std::size_t v = 0; v < pa.size() / 3; ++v) {
        std::array<double, 3> q{};
        for (std::size_t k = 0; k < 3; ++k) {
          q[k] = std::round(pa[3 * v + k] / step) * step;
          worst = std::max(worst, std::fabs(q[k] - pa[3 * v + k]));
        }
        want.insert(q);
        got.insert({pb[3 * v], pb[3 * v + 1], pb[3 * v + 2]});
      }
      EXPECT_TRUE(want == got) << uri << " mesh " << m << ": not the uncompressed vertices on the grid";
      EXPECT_EQ(a.indices(int(m), 0).size(), b.indices(int(m), 0).size()) << uri;
      vertices += pa.size() / 3;
    }
    ASSERT_TRUE(errorOf.count(uri)) << uri;
    if (errorOf[uri] > 0) worstRatio = std::max(worstRatio, step / 2 / errorOf[uri]);
  }
  EXPECT_GT(vertices, 10000u);
  EXPECT_LE(worstRatio, 1.0 / 50) << "half a step is at most 2 % of the tile's geometric error";
  EXPECT_LT(packed.bytes * 4, plain.bytes) << "compressed tiles are under a quarter of the bytes";
  std::printf("measured: %ju -> %ju bytes (%.3fx), leaf step %.5f m, worst position error %.5f m, half a step <= %.4f x the tile's geometric error\n",
              std::uintmax_t(plain.bytes), std::uintmax_t(packed.bytes), double(packed.bytes) / double(plain.bytes),
              tg::tilePositionStep(plain.leafSizeMetres), worst, worstRatio);
}

TEST(Tiles, SkirtsCoverTheStepBetweenLevels) {
  const int W = 300, H = 200;
  const tg::MemoryHeightSampler dem(regionRaster(W, H));
  const fs::path dir = tg::test::scratchDir("tiles_skirts");
  tg::writeTileset(dem, crackOptions(), dir);
  const auto tiles = readTiles(dir / "tileset.json", "EPSG:3946");
  std::map<std::array<int, 3>, const MapTile*> byKey;
  for (const auto& t : tiles) byKey[{t.level, t.x, t.y}] = &t;
  // skirt depth of a tile: the smallest drop below any of its border vertices
  const auto depth = [](const MapTile& t) {
    std::map<std::pair<long, long>, std::pair<double, double>> z;  // (x, y) in mm -> (min, max)
    for (const auto& p : t.skirt) {
      auto k = std::make_pair(std::lround(p[0] * 100), std::lround(p[1] * 100));
      auto it = z.find(k);
      if (it == z.end()) z[k] = {p[2], p[2]};
      else it->second = {std::min(it->second.first, p[2]), std::max(it->second.second, p[2])};
    }
    double d = 1e30;
    for (const auto& [k, v] : z) d = std::min(d, v.second - v.first);
    return d;
  };
  // A coarse tile next to a finer one (mixed levels): along their shared border the finer
  // tile's border heights differ from the coarse tile's border line by less than the skirt of
  // the two, so the wall closes the gap.
  std::size_t checked = 0;
  for (const auto& fine : tiles) {
    if (fine.level == 0) continue;
    ASSERT_FALSE(fine.skirt.empty());
    const int s = 1 << (3 - fine.level);
    // its east neighbour one level up (when the fine tile is a western child at the border)
    if (fine.x % 2 != 1) continue;
    auto it = byKey.find({fine.level - 1, (fine.x + 1) / 2, fine.y / 2});
    if (it == byKey.end()) continue;
    const MapTile& coarse = *it->second;
    const int shared = (fine.x + 1) * 64 * s;
    std::vector<std::pair<int, double>> line;  // coarse border: row -> height
    for (const auto& p : coarse.terrain)
      if (colOf(p[0]) == shared) line.push_back({rowOf(p[1], H), p[2]});
    std::sort(line.begin(), line.end());
    ASSERT_GE(line.size(), 2u);
    const double cover = std::min(depth(fine), depth(coarse));
    for (const auto& p : fine.terrain) {
      if (colOf(p[0]) != shared) continue;
      const int r = rowOf(p[1], H);
      auto hi = std::lower_bound(line.begin(), line.end(), std::make_pair(r, -1e30));
      if (hi == line.end() || (hi == line.begin() && hi->first != r)) continue;
      double hc = hi->second;
      if (hi->first != r) {
        auto lo = std::prev(hi);
        hc = lo->second + (hi->second - lo->second) * (r - lo->first) / double(hi->first - lo->first);
      }
      EXPECT_LT(std::fabs(hc - p[2]), cover) << "level " << fine.level << " tile (" << fine.x << "," << fine.y << ") row " << r;
      ++checked;
    }
  }
  EXPECT_GT(checked, 20u);
}

TEST(Tiles, GlbSplitIntoNxMTilesWithIndex) {
  const Region region = makeRegion("tiles_split");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "GLTF", "data": ["TB"], "file": "split/theater.glb", "constraints": { "tiles": [4, 3] } })");
  build(desc, region.dir / "out");
  const fs::path index = region.dir / "out/split/theater_index.json";
  ASSERT_TRUE(fs::exists(index));
  std::ifstream in(index);
  const Json j = Json::parse(in);
  EXPECT_EQ(j["crs"], "EPSG:3946");
  ASSERT_EQ(j["tiles"].size(), 12u);
  // the DEM as written, cell centres
  const tg::RegionOptions ro = appRegion();
  double area = 0;
  tg::Extent all;
  std::size_t checked = 0, buildings = 0;
  std::vector<fs::path> files;
  for (const auto& t : j["tiles"]) {
    const fs::path f = region.dir / "out/split" / t["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(f)) << f;
    files.push_back(f);
    const tg::Extent e{t["extent"][0], t["extent"][1], t["extent"][2], t["extent"][3]};
    area += e.width() * e.height();
    all.expand(e);
    const auto g = readGltf(f);
    const auto& origin = g.json["asset"]["extras"]["origin"];
    // one georeference for the whole split (issue 10, item 6): the index's, in every file
    ASSERT_TRUE(j.contains("georeference")) << "the index names the PROJ operation";
    EXPECT_EQ(g.json["asset"]["extras"]["georeference"], j["georeference"]) << f;
    EXPECT_FALSE(j["georeference"]["operation"].get<std::string>().empty());
    EXPECT_EQ(j["georeference"]["origin_lon_lat"].size(), 2u);
    for (std::size_t mi = 0; mi < g.json["meshes"].size(); ++mi) {
      if (g.json["meshes"][mi]["name"] != "terrain") {
        ++buildings;
        continue;
      }
      const auto p = g.positions(static_cast<int>(mi), 0);
      for (std::size_t v = 0; v < p.size() / 3; v += 3) {
        const double x = p[3 * v] + origin[0].get<double>(), y = -p[3 * v + 2] + origin[1].get<double>(), z = p[3 * v + 1];
        EXPECT_TRUE(e.contains(tg::Extent{x, y, x, y}, 1e-3));
        EXPECT_NEAR(z, tg::regionHeight(ro, x, y), 2e-3) << "terrain heights are the DEM's at the cell centres";
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100u);
  EXPECT_GT(buildings, 0u);
  // the union of the tiles covers the DEM's cell centres (adjacent tiles share their border)
  EXPECT_NEAR(all.xmin, ro.x0 + 0.5, 1e-6);
  EXPECT_NEAR(all.ymin, ro.y0 + 0.5, 1e-6);
  EXPECT_NEAR(all.xmax, ro.x0 + ro.width - 0.5, 1e-6);
  EXPECT_NEAR(all.ymax, ro.y0 + ro.height - 0.5, 1e-6);
  EXPECT_NEAR(area, all.width() * all.height(), 1e-6) << "tiles do not overlap";
  validateAll(files);
}

TEST(Tiles, InterruptedBuildResumesWithCompleteTiles) {
  const int W = 300, H = 200;
  const tg::MemoryHeightSampler dem(regionRaster(W, H));
  const fs::path dir = tg::test::scratchDir("tiles_resume");
  tg::TilesetOptions o = crackOptions();
  o.identity = "dem-1";
  const auto first = tg::writeTileset(dem, o, dir);
  EXPECT_EQ(first.reused, 0u);
  const std::string before = tg::test::readFile(dir / "tileset.json");
  // "interrupt": the tileset and a few tiles are gone, one tile left half-written
  fs::remove(dir / "tileset.json");
  fs::remove(dir / "t/3/0/7.json");  // the north-west leaf (y from the south: 2^3 - 1)
  fs::remove(dir / "t/3/1/7.glb");
  std::ofstream(dir / "t/2/0/3.json") << "{ \"settings\": ";
  std::size_t calls = 0;
  o.progress = [&](const tg::TileProgress&) { ++calls; };
  const auto second = tg::writeTileset(dem, o, dir);
  EXPECT_EQ(second.reused, first.tiles - 3) << "every complete tile is reused";
  EXPECT_EQ(tg::test::readFile(dir / "tileset.json"), before) << "the resumed tileset is the same";
  EXPECT_GT(calls, 0u);
  // other settings: nothing is reused
  o.maxError = 0.6;
  const auto third = tg::writeTileset(dem, o, dir);
  EXPECT_EQ(third.reused, 0u);
  // the same settings made of other data (another identity), or of unknown data: nothing is reused
  const auto again = tg::writeTileset(dem, o, dir);
  EXPECT_EQ(again.reused, again.tiles);
  o.identity = "dem-2";
  EXPECT_EQ(tg::writeTileset(dem, o, dir).reused, 0u);
  o.identity.clear();
  EXPECT_EQ(tg::writeTileset(dem, o, dir).reused, 0u);
}

// Every output file of a folder, by relative path, with its bytes: not the build cache, nor the
// tiles' resume records (they hold the output's cache key, which names its folder).
std::map<std::string, std::string> filesOf(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    const bool record = rel.rfind("tiles/t/", 0) == 0 && e.path().extension() == ".json";
    if (e.is_regular_file() && rel.rfind(".theatergen-cache", 0) != 0 && e.path().extension() != ".lat" && !record)
      out[rel] = tg::test::readFile(e.path());
  }
  return out;
}

// The paths whose bytes differ between two folders' files (or that only one has).
std::vector<std::string> differing(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  std::vector<std::string> out;
  for (const auto& [k, v] : a)
    if (!b.count(k) || b.at(k) != v) out.push_back(k);
  for (const auto& [k, v] : b)
    if (!a.count(k)) out.push_back(k);
  return out;
}

// Issue 12, item 5: a build spread over shares (--shard K/N, then a build without it) and over
// MPI ranks (mpirun -n 2) writes exactly the files one process writes; a share that never ran
// (a rank that died) is built by the final build.
TEST(Tiles, ShardsAndMpiRanksBuildTheSameTileset) {
  const Region region = makeRegion("tiles_shards");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "3DTILES", "data": ["TB", "O"], "file": "tiles/tileset.json", "constraints": { "tile_size": 64 } },
                     { "format": "GLTF", "data": ["TB"], "file": "whole.glb" })");
  const std::string exe = tg::test::theatergenExe().string();
  std::string out;
  const auto build = [&](const std::string& folder, std::vector<std::string> extra) {
    std::vector<std::string> argv{exe, "build", desc.string(), "-o", (region.dir / folder).string(), "--threads", "1", "--no-progress"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return tg::test::run(argv, &out);
  };
  for (const char* f : {"one", "shards", "died", "mpi"}) fs::remove_all(region.dir / f);
  ASSERT_EQ(build("one", {}), 0) << out;
  const auto one = filesOf(region.dir / "one");
  std::size_t glbs = 0;
  for (const auto& [rel, bytes] : one) glbs += rel.size() > 4 && rel.substr(rel.size() - 4) == ".glb" && rel.rfind("tiles/", 0) == 0;
  ASSERT_GT(glbs, 40u);
  // two shares: each builds its tiles only, nothing else; together every tile below the split
  ASSERT_EQ(build("shards", {"--shard", "0/2"}), 0) << out;
  EXPECT_NE(out.find("share 0 of 2"), std::string::npos) << out;
  const std::size_t first = filesOf(region.dir / "shards").size();
  EXPECT_FALSE(fs::exists(region.dir / "shards/tiles/tileset.json")) << "a share writes no tileset.json";
  EXPECT_FALSE(fs::exists(region.dir / "shards/whole.glb")) << "a share writes only its tiles";
  ASSERT_EQ(build("shards", {"--shard", "1/2"}), 0) << out;
  EXPECT_GT(filesOf(region.dir / "shards").size(), first + 10) << "the second share adds its own tiles";
  ASSERT_EQ(build("shards", {}), 0) << out;
  EXPECT_NE(out.find("tiles reused from an interrupted build"), std::string::npos) << "the final build reuses the shares: " << out;
  // every leaf's record (tiles/t/<deepest level>/x/y.json) gives its NoData: the DEM is not read again
  int deepest = 0;
  for (const auto& e : fs::directory_iterator(region.dir / "one/tiles/t")) deepest = std::max(deepest, std::stoi(e.path().filename().string()));
  std::size_t leafRecords = 0;
  for (const auto& e : fs::recursive_directory_iterator(region.dir / "one/tiles/t" / std::to_string(deepest)))
    leafRecords += e.is_regular_file() && e.path().extension() == ".json";
  ASSERT_GT(leafRecords, 20u);
  EXPECT_NE(out.find("the NoData of " + std::to_string(leafRecords) + " leaves known from their records, not read again"), std::string::npos)
      << "the final build takes every leaf's NoData from the shares' records (" << leafRecords << " leaves): " << out;
  EXPECT_EQ(differing(filesOf(region.dir / "shards"), one), std::vector<std::string>{}) << "shares + final build differ from one build";
  // a share that never ran: the final build makes its tiles
  ASSERT_EQ(build("died", {"--shard", "1/3"}), 0) << out;
  ASSERT_EQ(build("died", {}), 0) << out;
  EXPECT_EQ(differing(filesOf(region.dir / "died"), one), std::vector<std::string>{}) << "a missing share is not built by the final build";
  // bad shares are refused before anything is built
  EXPECT_EQ(build("bad", {"--shard", "2/2"}), 2) << out;
  EXPECT_EQ(build("bad", {"--shard", "1/2", "--no-cache"}), 1) << out;
  EXPECT_NE(out.find("needs the build cache"), std::string::npos) << out;
  // MPI ranks (when the CLI was built with MPI and mpirun is here)
  std::string version;
  tg::test::run({exe, "--version"}, &version);
  if (version.find("MPI 3") == std::string::npos || tg::test::run({"sh", "-c", "command -v mpirun"}, &out) != 0) {
    std::cout << "note: no MPI build or no mpirun: the MPI part of this test did not run\n";
    return;
  }
  // OpenMPI leaks its own allocations at exit (LeakSanitizer finds them in libmpi and its
  // plugins): under the sanitizer the ranks check memory errors but not leaks
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string asanOptions = "ASAN_OPTIONS=" + std::string(asan ? asan : "") + (asan && *asan ? ":" : "") + "detect_leaks=0";
  std::vector<std::string> mpi{"env", asanOptions, "mpirun", "-n", "2", "--oversubscribe", "-x", "ASAN_OPTIONS"};
  if (geteuid() == 0) mpi.push_back("--allow-run-as-root");
  for (const std::string& a : {exe, std::string("build"), desc.string(), std::string("-o"), (region.dir / "mpi").string(),
                               std::string("--threads"), std::string("1"), std::string("--no-progress")})
    mpi.push_back(a);
  ASSERT_EQ(tg::test::run(mpi, &out), 0) << out;
  EXPECT_NE(out.find("share 1 of 2"), std::string::npos) << out;
  EXPECT_EQ(differing(filesOf(region.dir / "mpi"), one), std::vector<std::string>{}) << "mpirun -n 2 differs from one build";
}

// Issue 12, item 4: one process builds each leaf knowing only its own NoData and builds again
// the leaves beside NoData once every leaf is known; a share reads every leaf window before it
// meshes one. On a DEM with NoData along its border, both give the same files, and the leaves
// built again are counted (devils_tower: 8 x 8 leaves of 32 cells).
TEST(Tiles, LeavesBuiltAgainBesideNoDataGiveTheFilesOfShares) {
  TG_REQUIRE_SHARED(dem, "devils_tower/devils_tower_ground_2m.tif");
  const fs::path dir = tg::test::scratchDir("tiles_nodata_again");
  const Json desc = {
      {"Sources", {{{"id", "Dem"}, {"type", "localAccess"}, {"path", dem.string()}}}},
      {"Populate", {{{"source", "Dem"}, {"id", "H"}}}},
      {"Build", {{{"operation", "HeightMapToMesh"}, {"input", "H"}, {"id", "T"}, {"args", {{"mode", "adaptive"}, {"max_error", 0.5}}}}}},
      {"Outputs", {{{"format", "3DTILES"}, {"data", {"T"}}, {"file", "tiles/tileset.json"}, {"constraints", {{"tile_size", 64}}}}}}};
  const fs::path file = dir / "d.json";
  std::ofstream(file) << desc.dump(2);
  std::string out;
  const auto build = [&](const std::string& folder, std::vector<std::string> extra) {
    std::vector<std::string> argv{tg::test::theatergenExe().string(), "build", file.string(), "-o", (dir / folder).string(), "--threads", "2",
                                  "--no-progress"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return tg::test::run(argv, &out);
  };
  ASSERT_EQ(build("one", {}), 0) << out;
  const std::size_t at = out.find(" leaves beside NoData built again");
  ASSERT_NE(at, std::string::npos) << out;
  const std::size_t from = out.rfind('(', at);
  const int again = std::stoi(out.substr(from + 1, at - from - 1));
  EXPECT_GT(again, 0) << out;
  EXPECT_LT(again, 64) << "only leaves beside NoData: " << out;
  ASSERT_EQ(build("shards", {"--shard", "0/2"}), 0) << out;
  ASSERT_EQ(build("shards", {"--shard", "1/2"}), 0) << out;
  ASSERT_EQ(build("shards", {}), 0) << out;
  EXPECT_EQ(out.find("built again"), std::string::npos) << "the shares' leaves knew their neighbours: " << out;
  EXPECT_EQ(differing(filesOf(dir / "shards"), filesOf(dir / "one")), std::vector<std::string>{});
}

TEST(Tiles, CliBuildsWithThreadsLogsProgressAndResumes) {
  const Region region = makeRegion("tiles_cli");
  const fs::path desc = writeDescription(
      region.dir, R"({ "format": "3DTILES", "data": ["T"], "file": "tiles/tileset.json", "constraints": { "tile_size": 128 } })");
  const std::string exe = tg::test::theatergenExe().string();
  std::string out;
  ASSERT_EQ(tg::test::run({exe, "build", desc.string(), "-o", (region.dir / "out").string(), "--threads", "2", "--report",
                           (region.dir / "report.json").string()},
                          &out),
            0)
      << out;
  // not a terminal: plain log lines, the last one with every tile done
  EXPECT_NE(out.find("tiles/tileset.json: 39/39 tiles (0 reused)"), std::string::npos) << out;
  EXPECT_EQ(out.find('\r'), std::string::npos) << "no progress bar redraws in a log";
  ASSERT_TRUE(fs::exists(region.dir / "out/tiles/tileset.json"));
  // a second build reuses every tile
  ASSERT_EQ(tg::test::run({exe, "build", desc.string(), "-o", (region.dir / "out").string(), "--threads", "1"}, &out), 0) << out;
  EXPECT_NE(out.find("39/39 tiles (39 reused)"), std::string::npos) << out;
  EXPECT_NE(out.find("tiles reused from an interrupted build"), std::string::npos) << out;
  // the DEM changes (same size, other heights): no tile of the earlier build is reused
  tg::RegionOptions other = appRegion();
  other.seed += 1;
  tg::generateRegion(other, region.dir / "region");
  ASSERT_EQ(tg::test::run({exe, "build", desc.string(), "-o", (region.dir / "out").string(), "--threads", "1"}, &out), 0) << out;
  EXPECT_NE(out.find("tiles/tileset.json: 39/39 tiles (0 reused)"), std::string::npos) << out;
  // without the cache nothing tells what the old tiles were made of: nothing is reused
  ASSERT_EQ(tg::test::run({exe, "build", desc.string(), "-o", (region.dir / "out").string(), "--no-cache"}, &out), 0) << out;
  EXPECT_NE(out.find("tiles/tileset.json: 39/39 tiles (0 reused)"), std::string::npos) << out;
}

TEST(Tiles, OutputDoesNotDependOnTheThreadCount) {
  const tg::MemoryHeightSampler dem(regionRaster(300, 200));
  tg::TilesetOptions o = crackOptions();
  o.resume = false;
  const fs::path a = tg::test::scratchDir("tiles_threads_1"), b = tg::test::scratchDir("tiles_threads_3");
  o.threads = 1;
  tg::writeTileset(dem, o, a);
  o.threads = 3;
  tg::writeTileset(dem, o, b);
  EXPECT_EQ(tg::test::readFile(a / "tileset.json"), tg::test::readFile(b / "tileset.json"));
  const auto fa = glbFiles(a), fb = glbFiles(b);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t i = 0; i < fa.size(); ++i)
    EXPECT_EQ(tg::test::readFile(fa[i]), tg::test::readFile(fb[i])) << fa[i].filename();
}

TEST(Tiles, ConstraintsAreValidated) {
  const fs::path dir = tg::test::scratchDir("tiles_constraints");
  const fs::path file = dir / "d.json";
  std::ofstream(file) << R"({
  "Sources": [ { "id": "Dem", "type": "localAccess", "path": "dem.tif" } ],
  "Populate": [ { "source": "Dem", "id": "H" } ],
  "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
  "Outputs": [ { "format": "3DTILES", "data": ["T"], "file": "tiles/tileset.json", "constraints": { "tile_sise": 128 } },
               { "format": "3dtiles", "data": ["T"], "file": "tiles/tileset.glb" } ]
})";
  tg::App app;
  tg::Diagnostics d;
  app.check(file, {}, d, false);
  const std::string text = d.format();
  EXPECT_NE(text.find("/Outputs/0/constraints/tile_sise"), std::string::npos) << text;
  EXPECT_NE(text.find("did you mean 'tile_size'"), std::string::npos) << text;
  EXPECT_NE(text.find("/Outputs/1/file"), std::string::npos) << text;
}

}  // namespace

// Heights in a compound CRS's vertical datum (EGM96 here) are placed on the globe through the
// geoid: the whole tileset sits one undulation (~50 m near Lyon) higher along the vertical than
// the same heights taken as ellipsoidal, and tileset.json names the vertical CRS. Without the
// grid (NGF-IGN69) the build says the placement is approximate.
TEST(Tiles, CompoundCrsHeightsGoThroughTheGeoid) {
  auto plain = regionRaster(130, 130);
  auto egm = std::make_shared<tg::ElevationRaster>(*plain);
  egm->crs = tg::Crs::fromUser("EPSG:3946+5773");
  auto ngf = std::make_shared<tg::ElevationRaster>(*plain);
  ngf->crs = tg::Crs::fromUser("EPSG:3946+5720");
  tg::TilesetOptions o = crackOptions();
  const fs::path a = tg::test::scratchDir("tiles_plain_heights"), b = tg::test::scratchDir("tiles_egm96_heights"),
                 c = tg::test::scratchDir("tiles_ngf_heights");
  const auto ra = tg::writeTileset(tg::MemoryHeightSampler(plain), o, a);
  const auto rb = tg::writeTileset(tg::MemoryHeightSampler(egm), o, b);
  const auto rc = tg::writeTileset(tg::MemoryHeightSampler(ngf), o, c);
  EXPECT_TRUE(ra.warning.empty());
  EXPECT_TRUE(rb.warning.empty()) << rb.warning;
  EXPECT_NE(rc.warning.find("NGF-IGN69"), std::string::npos) << rc.warning;
  const Json ta = Json::parse(tg::test::readFile(a / "tileset.json")), tb = Json::parse(tg::test::readFile(b / "tileset.json"));
  EXPECT_FALSE(ta["extras"].contains("vertical_crs"));
  EXPECT_EQ(tb["extras"]["vertical_crs"], "EGM96 height");
  const auto& ma = ta["root"]["transform"];
  const auto& mb = tb["root"]["transform"];
  // the origin moved along the up axis (column 2) by the undulation, the axes stayed
  const double d[3] = {mb[12].get<double>() - ma[12].get<double>(), mb[13].get<double>() - ma[13].get<double>(),
                       mb[14].get<double>() - ma[14].get<double>()};
  const double up = d[0] * ma[8].get<double>() + d[1] * ma[9].get<double>() + d[2] * ma[10].get<double>();
  EXPECT_GT(up, 45.0);
  EXPECT_LT(up, 55.0);
  EXPECT_NEAR(std::hypot(d[0], d[1], d[2]), up, 0.01);
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(ma[std::size_t(k)].get<double>(), mb[std::size_t(k)].get<double>(), 1e-6);
}

// The same on Delft (../shared/data/delft): a 0.5 m ground DEM made from AHN3 LiDAR, roofs from
// the LiDAR, 0.1 m adaptive terrain in the GLB and 0.5 m leaves (the tiles' own terrain, not
// the GLB's).
TEST(Tiles, DelftBuildingsAreGroundedInEveryTile) {
  TG_REQUIRE_SHARED(las, "delft/ahn3_cropped_1.las");
  TG_REQUIRE_SHARED(geojson, "delft/buildings_bgt_pand.geojson");
  const fs::path dir = tg::test::scratchDir("tiles_grounded_delft");
  const fs::path file = dir / "delft.json";
  std::ofstream(file) << R"({
  "Sources": [
    { "id": "Lidar", "type": "localAccess", "path": ")" << (las.parent_path() / "ahn3_cropped_*.las").string() << R"(", "format": "LAS", "crs": "EPSG:28992" },
    { "id": "Bld", "type": "localAccess", "path": ")" << geojson.string() << R"(", "format": "GeoJSON", "crs": "EPSG:28992" }
  ],
  "Populate": [ { "source": "Lidar", "id": "P", "bbox": [84810, 447415, 85070, 447640], "crs": "EPSG:28992" },
                { "source": "Bld", "id": "B", "bbox": [84810, 447415, 85070, 447640], "crs": "EPSG:28992" } ],
  "Build": [
    { "operation": "PointCloudToDEM", "input": "P", "id": "G", "args": { "resolution": 0.5, "classes": [2, 9], "method": "mean", "fill": 20 } },
    { "operation": "HeightMapToMesh", "input": "G", "id": "T", "args": { "mode": "adaptive", "max_error": 0.1 } },
    { "operation": "addBuildingsToMesh", "input": "T", "id": "TB",
      "args": { "features": "B", "pointcloud": "P", "height_source": "pointcloud", "percentile": 90 } }
  ],
  "Outputs": [ { "format": "3DTILES", "data": ["TB"], "file": "tiles/tileset.json", "constraints": { "tile_size": 64 } } ]
})";
  build(file, dir / "out");
  const Grounding g = groundingOf(dir / "out/tiles");
  std::cout << "delft: " << g.buildings << " building copies in " << g.tiles << " tiles of " << g.levels.size() << " levels, "
            << g.baseVertices << " base vertices, " << g.onNeighbour << " over a neighbour's terrain, " << g.offTerrain
            << " over no terrain, worst base " << g.worst << " m above\n";
  EXPECT_GT(g.buildings, 100u);
  EXPECT_GE(g.levels.size(), 2u);
  EXPECT_EQ(g.above, 0u) << "a building base floats above the terrain of a tile that draws it (by " << g.worst << " m)";
}
