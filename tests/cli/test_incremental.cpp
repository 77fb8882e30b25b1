// Incremental builds (graph/node_cache.hpp, docs/incremental.md): what an unchanged rebuild,
// a changed argument, a changed source file and a damaged cache entry each recompute.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>

#include "cli/app.hpp"
#include "geo/crs.hpp"
#include "graph/node_cache.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using tg::test::readFile;

namespace {

RegionOptions smallRegion(std::uint64_t seed = 1) {
  RegionOptions o;
  o.width = o.height = 400;
  o.resolution = 2;
  o.ortho = false;
  o.lasDensity = 0;
  o.seed = seed;
  return o;
}

// DEM -> TerrainMesh -> TerrainMeshWithBuildings (+ buildings), two outputs.
void writeDescription(const fs::path& file, const fs::path& region, const Json& terrainArgs, const Json& buildingArgs) {
  const Json bbox = {1840000, 5170000, 1840400, 5170400};
  Json bargs = buildingArgs;
  bargs["features"] = "LoadedBuildings";
  const Json j = {
      {"Sources",
       {{{"id", "SourceHeightmap"}, {"type", "localAccess"}, {"path", (region / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
        {{"id", "SourceBuildings"}, {"type", "localAccess"}, {"path", (region / "buildings.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}}}},
      {"Populate",
       {{{"source", "SourceHeightmap"}, {"id", "LoadedHeightMap"}, {"bbox", bbox}},
        {{"source", "SourceBuildings"}, {"id", "LoadedBuildings"}, {"bbox", bbox}}}},
      {"Build",
       {{{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", terrainArgs}},
        {{"operation", "addBuildingsToMesh"}, {"input", "TerrainMesh"}, {"id", "TerrainMeshWithBuildings"}, {"args", bargs}}}},
      {"Outputs",
       {{{"format", "GLTF"}, {"data", {"TerrainMesh"}}, {"file", "terrain.glb"}},
        {{"format", "GLTF"}, {"data", {"TerrainMeshWithBuildings"}}, {"file", "buildings.glb"}}}}};
  std::ofstream(file) << j.dump(2);
}

struct Fixture {
  fs::path dir, region, desc, out;
};

Fixture makeFixture(const std::string& name) {
  Fixture f;
  f.dir = tg::test::scratchDir(name);
  f.region = f.dir / "region";
  generateRegion(smallRegion(), f.region);
  f.desc = f.dir / "theater.json";
  f.out = f.dir / "out";
  writeDescription(f.desc, f.region, {{"mode", "grid"}}, Json::object());
  return f;
}

App::BuildReport build(const Fixture& f, Diagnostics* warnings = nullptr, bool incremental = true, const fs::path& out = {}) {
  App app;
  Diagnostics d;
  App::BuildOptions o;
  o.incremental = incremental;
  auto r = app.build(f.desc, out.empty() ? f.out : out, {}, d, o);
  if (warnings) *warnings = d;
  return r;
}

std::map<std::string, App::NodeReport> byId(const App::BuildReport& r) {
  std::map<std::string, App::NodeReport> m;
  for (const auto& n : r.nodes) m[n.id] = n;
  return m;
}

std::map<std::string, bool> outputsReused(const App::BuildReport& r) {
  std::map<std::string, bool> m;
  for (const auto& o : r.outputs) m[o.file.filename().string()] = o.reused;
  return m;
}

const std::vector<std::string> kAll = {"LoadedHeightMap", "LoadedBuildings", "TerrainMesh", "TerrainMeshWithBuildings"};

}  // namespace

TEST(Incremental, FirstBuildComputesEverythingAndAnUnchangedRebuildReusesEverything) {
  const Fixture f = makeFixture("incr_unchanged");
  const auto first = build(f);
  ASSERT_EQ(first.nodes.size(), 4u);
  for (const auto& n : first.nodes) EXPECT_EQ(n.status, "rebuilt") << n.id;
  for (const auto& [file, reused] : outputsReused(first)) EXPECT_FALSE(reused) << file;
  EXPECT_TRUE(fs::is_directory(f.out / ".theatergen-cache" / "nodes"));
  const std::string terrain = readFile(f.out / "terrain.glb"), buildings = readFile(f.out / "buildings.glb");
  ASSERT_FALSE(terrain.empty());
  const auto mtime = fs::last_write_time(f.out / "buildings.glb");

  const auto second = build(f);
  for (const auto& id : kAll) {
    EXPECT_EQ(byId(second)[id].status, "reused") << id;
    EXPECT_FALSE(byId(second)[id].read) << id << ": nothing needed reading, every output was up to date";
  }
  for (const auto& [file, reused] : outputsReused(second)) EXPECT_TRUE(reused) << file;
  EXPECT_EQ(second.outputs[1].triangles, first.outputs[1].triangles);  // the kept report
  EXPECT_EQ(fs::last_write_time(f.out / "buildings.glb"), mtime) << "an up-to-date output must not be rewritten";
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);
  EXPECT_NE(second.toText().find("0 of 4 node(s) rebuilt"), std::string::npos) << second.toText();

  // Outputs deleted: rewritten from the cached nodes, byte-identical (the codec is exact).
  fs::remove(f.out / "terrain.glb");
  fs::remove(f.out / "buildings.glb");
  const auto third = build(f);
  EXPECT_TRUE(byId(third)["TerrainMesh"].read);
  EXPECT_TRUE(byId(third)["TerrainMeshWithBuildings"].read);
  for (const auto& n : third.nodes) EXPECT_EQ(n.status, "reused") << n.id;
  for (const auto& [file, reused] : outputsReused(third)) EXPECT_FALSE(reused) << file;
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);
  EXPECT_EQ(readFile(f.out / "buildings.glb"), buildings);

  // And the same bytes as a build without any cache.
  const fs::path plain = f.dir / "plain";
  const auto nocache = build(f, nullptr, false, plain);
  EXPECT_TRUE(nocache.cacheDir.empty());
  EXPECT_FALSE(fs::exists(plain / ".theatergen-cache"));
  EXPECT_EQ(readFile(plain / "buildings.glb"), buildings);
}

TEST(Incremental, ChangingOneOperationsArgumentsRecomputesItAndItsDependantsOnly) {
  const Fixture f = makeFixture("incr_args");
  build(f);
  const std::string terrain = readFile(f.out / "terrain.glb");

  // The leaf operation: only it and the output using it.
  writeDescription(f.desc, f.region, {{"mode", "grid"}}, {{"default_height", 25.0}, {"height_source", "auto"}});
  auto r = build(f);
  auto n = byId(r);
  EXPECT_EQ(n["TerrainMeshWithBuildings"].status, "rebuilt");
  EXPECT_EQ(n["TerrainMesh"].status, "reused");
  EXPECT_TRUE(n["TerrainMesh"].read) << "its dependant needed it, from the cache";
  EXPECT_TRUE(n["LoadedBuildings"].read);
  EXPECT_FALSE(n["LoadedHeightMap"].read) << "TerrainMesh came from the cache, so its input was not needed";
  EXPECT_EQ(n["LoadedHeightMap"].status, "reused");
  EXPECT_TRUE(outputsReused(r)["terrain.glb"]);
  EXPECT_FALSE(outputsReused(r)["buildings.glb"]);
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);

  // A middle operation: it and everything below it; the acquisitions stay.
  writeDescription(f.desc, f.region, {{"mode", "adaptive"}, {"max_error", 0.5}}, {{"default_height", 25.0}, {"height_source", "auto"}});
  r = build(f);
  n = byId(r);
  EXPECT_EQ(n["TerrainMesh"].status, "rebuilt");
  EXPECT_EQ(n["TerrainMeshWithBuildings"].status, "rebuilt");
  EXPECT_EQ(n["LoadedHeightMap"].status, "reused");
  EXPECT_TRUE(n["LoadedHeightMap"].read);
  EXPECT_EQ(n["LoadedBuildings"].status, "reused");
  EXPECT_FALSE(outputsReused(r)["terrain.glb"]);
  EXPECT_FALSE(outputsReused(r)["buildings.glb"]);
  EXPECT_NE(readFile(f.out / "terrain.glb"), terrain) << "adaptive meshing must give another file";

  // Back to the first arguments: everything is still in the cache.
  writeDescription(f.desc, f.region, {{"mode", "grid"}}, Json::object());
  r = build(f);
  for (const auto& node : r.nodes) EXPECT_EQ(node.status, "reused") << node.id;
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);
}

TEST(Incremental, ChangingASourceFilesContentsInvalidatesWhatReadsIt) {
  const Fixture f = makeFixture("incr_source");
  build(f);
  const std::string terrain = readFile(f.out / "terrain.glb");

  // Same contents, new mtime: re-hashed, still reused.
  fs::last_write_time(f.region / "dem.tif", fs::last_write_time(f.region / "dem.tif") + std::chrono::seconds(5));
  auto r = build(f);
  for (const auto& n : r.nodes) EXPECT_EQ(n.status, "reused") << n.id;

  // Other contents (another seed), only the DEM: its lineage is rebuilt.
  generateRegion(smallRegion(7), f.dir / "region7");
  fs::copy_file(f.dir / "region7" / "dem.tif", f.region / "dem.tif", fs::copy_options::overwrite_existing);
  r = build(f);
  auto n = byId(r);
  EXPECT_EQ(n["LoadedHeightMap"].status, "rebuilt");
  EXPECT_EQ(n["TerrainMesh"].status, "rebuilt");
  EXPECT_EQ(n["TerrainMeshWithBuildings"].status, "rebuilt");
  EXPECT_EQ(n["LoadedBuildings"].status, "reused");
  EXPECT_NE(readFile(f.out / "terrain.glb"), terrain);

  // A sidecar counts as part of its source (e.g. an .aux.xml overriding metadata).
  std::ofstream(f.region / "buildings.gpkg.note") << "sidecar";
  r = build(f);
  EXPECT_EQ(byId(r)["LoadedBuildings"].status, "rebuilt");
  EXPECT_EQ(byId(r)["LoadedHeightMap"].status, "reused");
}

TEST(Incremental, ADamagedCacheEntryIsDetectedAndRebuilt) {
  const Fixture f = makeFixture("incr_corrupt");
  const auto first = build(f);
  const std::string terrain = readFile(f.out / "terrain.glb");
  const fs::path entry = f.out / ".theatergen-cache" / "nodes" / (byId(first)["TerrainMesh"].key + ".tgc");
  ASSERT_TRUE(fs::exists(entry));

  // One flipped byte in the middle of the payload.
  {
    std::fstream io(entry, std::ios::in | std::ios::out | std::ios::binary);
    io.seekg(static_cast<std::streamoff>(fs::file_size(entry) / 2));
    char c = 0;
    io.read(&c, 1);
    io.seekp(static_cast<std::streamoff>(fs::file_size(entry) / 2));
    c = static_cast<char>(c ^ 0x20);
    io.write(&c, 1);
  }
  fs::remove(f.out / "terrain.glb");
  Diagnostics warnings;
  auto r = build(f, &warnings);
  EXPECT_EQ(byId(r)["TerrainMesh"].status, "rebuilt");
  EXPECT_NE(warnings.format().find("checksum mismatch"), std::string::npos) << warnings.format();
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);
  ASSERT_TRUE(fs::exists(entry)) << "the rebuilt value is stored again";

  // Truncated (as by a crash of something that did not write atomically).
  fs::resize_file(entry, fs::file_size(entry) - 100);
  fs::remove(f.out / "terrain.glb");
  r = build(f, &warnings);
  EXPECT_EQ(byId(r)["TerrainMesh"].status, "rebuilt");
  EXPECT_NE(warnings.format().find("size mismatch"), std::string::npos) << warnings.format();
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);

  // A damaged output file is not kept either.
  {
    std::fstream io(f.out / "terrain.glb", std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(100);
    io.write("XXXX", 4);
  }
  r = build(f);
  EXPECT_FALSE(outputsReused(r)["terrain.glb"]);
  EXPECT_EQ(readFile(f.out / "terrain.glb"), terrain);
}

TEST(Incremental, CommandLineReportsReuseAndHonoursNoCacheAndCacheDir) {
  const Fixture f = makeFixture("incr_cli");
  const std::string exe = tg::test::theatergenExe().string();
  std::string log;
  ASSERT_EQ(tg::test::run({exe, "build", f.desc.string(), "-o", f.out.string()}, &log), 0) << log;
  EXPECT_NE(log.find("4 of 4 node(s) rebuilt"), std::string::npos) << log;
  ASSERT_EQ(tg::test::run({exe, "build", f.desc.string(), "-o", f.out.string()}, &log), 0) << log;
  EXPECT_NE(log.find("0 of 4 node(s) rebuilt"), std::string::npos) << log;
  EXPECT_NE(log.find("kept " + (f.out / "terrain.glb").string()), std::string::npos) << log;

  const fs::path other = f.dir / "cache2";
  ASSERT_EQ(tg::test::run({exe, "build", f.desc.string(), "-o", (f.dir / "o2").string(), "--cache-dir", other.string()}, &log), 0) << log;
  EXPECT_TRUE(fs::is_directory(other / "nodes"));
  EXPECT_FALSE(fs::exists(f.dir / "o2" / ".theatergen-cache"));

  ASSERT_EQ(tg::test::run({exe, "build", f.desc.string(), "-o", (f.dir / "o3").string(), "--no-cache"}, &log), 0) << log;
  EXPECT_FALSE(fs::exists(f.dir / "o3" / ".theatergen-cache"));
  EXPECT_EQ(log.find("node(s) rebuilt"), std::string::npos) << log;
  EXPECT_EQ(readFile(f.dir / "o3" / "terrain.glb"), readFile(f.out / "terrain.glb"));
}

TEST(Incremental, AnOutputOfSeveralFilesIsKeptOnlyWhileEveryFileIsAsWritten) {
  // For outputs that write more than one file (e.g. a tileset and its tiles): the main file is
  // re-hashed, the others are checked by size and mtime.
  const fs::path dir = tg::test::scratchDir("incr_multi");
  const DataGraph graph;
  NodeCache cache(dir / "cache", graph, "code");
  std::ofstream(dir / "tileset.json") << "{}";
  std::ofstream(dir / "tile_0.glb") << "tile zero";
  std::ofstream(dir / "tile_1.glb") << "tile one";
  cache.recordOutput(dir / "tileset.json", "k1", {{"triangles", 7}}, {dir / "tile_0.glb", dir / "tile_1.glb"});
  auto kept = cache.upToDateOutput(dir / "tileset.json", "k1");
  ASSERT_TRUE(kept);
  EXPECT_EQ((*kept)["triangles"], 7);
  EXPECT_FALSE(cache.upToDateOutput(dir / "tileset.json", "k2")) << "another key";
  fs::remove(dir / "tile_1.glb");
  EXPECT_FALSE(cache.upToDateOutput(dir / "tileset.json", "k1")) << "a tile is missing";
  std::ofstream(dir / "tile_1.glb") << "tile one";
  cache.recordOutput(dir / "tileset.json", "k1", {{"triangles", 7}}, {dir / "tile_0.glb", dir / "tile_1.glb"});
  EXPECT_TRUE(cache.upToDateOutput(dir / "tileset.json", "k1"));
  std::ofstream(dir / "tileset.json") << "{ }";  // same mtime tick possible: the main file is hashed
  EXPECT_FALSE(cache.upToDateOutput(dir / "tileset.json", "k1")) << "the main file changed";
}

// theatergen query (issue 13): a built theater's terrain answers height, line of sight and
// viewshed queries through the CLI, from the output folder's build cache; bad requests are
// clear errors (exit 1) or usage errors (exit 2).
TEST(Query, CliAnswersHeightLineOfSightAndViewshedOfABuiltTheater) {
  const Fixture f = makeFixture("query_cli");
  const std::string exe = tg::test::theatergenExe().string();
  std::string out;
  ASSERT_EQ(tg::test::run({exe, "build", f.desc.string(), "-o", f.out.string(), "-q"}, &out), 0) << out;
  const auto query = [&](std::vector<std::string> args) {
    std::vector<std::string> argv{exe, "query", f.desc.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), {"-o", f.out.string(), "-q"});
    return tg::test::run(argv, &out);
  };
  // height at a cell centre: the DEM's value there (2 m cells from (1840000, 5170400))
  const RegionOptions o = smallRegion();
  const double x = 1840000 + 2 * 60 + 1, y = 5170400 - 2 * 70 - 1;
  ASSERT_EQ(query({"height", "--at", std::to_string(x) + "," + std::to_string(y)}), 0) << out;
  const Json h = Json::parse(out);
  EXPECT_EQ(h.at("terrain"), "LoadedHeightMap");
  EXPECT_NEAR(h.at("height").get<double>(), regionHeight(o, x, y), 1e-3);
  // a line from under the ground is blocked at once; 500 m above it sees everything
  ASSERT_EQ(query({"los", "--from", "1840050,5170050,-5", "--to", "1840350,5170350,0", "--above-ground"}), 0) << out;
  const Json under = Json::parse(out);
  EXPECT_FALSE(under.at("visible").get<bool>());
  EXPECT_NEAR(under.at("obstruction").at("distance").get<double>(), 0.0, 1e-6);
  ASSERT_EQ(query({"los", "--from", "1840050,5170050,500", "--to", "1840350,5170350,500", "--above-ground", "--curvature"}), 0) << out;
  EXPECT_TRUE(Json::parse(out).at("visible").get<bool>());
  EXPECT_NEAR(Json::parse(out).at("length").get<double>(), std::hypot(300.0, 300.0), 50.0);
  // a viewshed file with every tested cell in sight from 1 km up
  const fs::path vs = f.dir / "viewshed.tif";
  ASSERT_EQ(query({"viewshed", "--at", "1840200,5170200", "--radius", "150", "--observer-height", "1000", "--out", vs.string()}), 0) << out;
  const Json v = Json::parse(out);
  EXPECT_TRUE(fs::exists(vs));
  EXPECT_GT(v.at("tested_cells").get<int>(), 17000);
  EXPECT_EQ(v.at("visible_cells"), v.at("tested_cells"));
  // with its draped overlay (all green from up there), valid glTF
  const fs::path overlay = f.dir / "overlay.glb";
  ASSERT_EQ(query({"viewshed", "--at", "1840200,5170200", "--radius", "150", "--observer-height", "1000", "--out", vs.string(), "--overlay",
                   overlay.string(), "--overlay-lift", "0.1"}),
            0)
      << out;
  const Json ov = Json::parse(out).at("overlay");
  EXPECT_EQ(ov.at("file"), overlay.string());
  EXPECT_EQ(ov.at("visible_cells"), v.at("visible_cells"));
  EXPECT_EQ(ov.at("hidden_cells"), 0);
  EXPECT_DOUBLE_EQ(ov.at("lift").get<double>(), 0.1);
  EXPECT_EQ(tg::test::validateGltf(overlay).errors, 0);
  EXPECT_EQ(query({"viewshed", "--at", "1840200,5170200", "--radius", "150", "--out", vs.string(), "--overlay-origin", "1840200,5170200,0"}), 1);
  EXPECT_NE(out.find("--overlay-origin needs --overlay FILE.glb"), std::string::npos) << out;
  // the height at the same centre asked in lon/lat (GIS order), and a ground distance with its GeoJSON file
  const auto ll = tg::Transformer(tg::Crs::fromUser("EPSG:3946"), tg::Crs::fromUser("EPSG:4326")).transform(x, y);
  char at[96];
  std::snprintf(at, sizeof at, "%.12f,%.12f", ll[0], ll[1]);
  ASSERT_EQ(query({"height", "--at", at, "--crs", "EPSG:4326"}), 0) << out;
  EXPECT_NEAR(Json::parse(out).at("height").get<double>(), h.at("height").get<double>(), 1e-6);
  const fs::path path = f.dir / "path.geojson";
  ASSERT_EQ(query({"distance", "--from", "1840050,5170050", "--to", "1840350,5170250", "--max-slope", "25", "--out", path.string()}), 0) << out;
  const Json d = Json::parse(out);
  EXPECT_GE(d.at("straight").at("length").get<double>(), std::hypot(300.0, 200.0));
  EXPECT_EQ(d.at("file"), path.string());
  const Json gj = Json::parse(readFile(path));
  EXPECT_EQ(gj.at("geometry").at("type"), "LineString");
  EXPECT_EQ(gj.at("geometry").at("coordinates").size(), d.at("shortest").at("vertices").get<std::size_t>());
  EXPECT_EQ(query({"distance", "--from", "1840050,5170050", "--to", "1840350,5170250", "--max-slope", "90"}), 1);
  EXPECT_NE(out.find("--max-slope 90 is not between 0 and 90"), std::string::npos) << out;
  // bad requests
  EXPECT_EQ(query({"height", "--at", "1840200"}), 1);
  EXPECT_NE(out.find("--at needs 2 numbers"), std::string::npos) << out;
  EXPECT_EQ(query({"height", "--at", "1840200,5170200", "--terrain", "TerrainMesh"}), 1);
  EXPECT_NE(out.find("is not elevation data"), std::string::npos) << out;
  EXPECT_EQ(query({"height", "--at", "1840200,5170200", "--terrain", "Nope"}), 1);
  EXPECT_NE(out.find("no data 'Nope'"), std::string::npos) << out;
  EXPECT_EQ(query({"viewshed", "--at", "1840200,5170200", "--radius", "1e7", "--out", vs.string()}), 1);
  EXPECT_NE(out.find("more than 1e8 cells"), std::string::npos) << out;
  EXPECT_EQ(query({"sideways", "--at", "1,2"}), 2) << "an unknown query is a usage error";
}
