// The theatergen command line: exit codes and what it prints.
#include <gtest/gtest.h>

#include <fstream>

#include <sys/stat.h>
#include <iterator>

#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::test::run;

namespace {
std::string exe() { return tg::test::theatergenExe().string(); }

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}
}  // namespace

TEST(Cli, HelpListsOperationsFromTheirDeclarations) {
  std::string out;
  EXPECT_EQ(run({exe(), "--help"}, &out), 0) << out;
  EXPECT_NE(out.find("HeightMapToMesh"), std::string::npos) << out;
  EXPECT_NE(out.find("GLTF"), std::string::npos);
  EXPECT_EQ(run({exe(), "ops", "HeightMapToMesh"}, &out), 0) << out;
  EXPECT_NE(out.find("max_error"), std::string::npos) << out;
  EXPECT_NE(run({exe(), "ops", "HeightMapToMseh"}, &out), 0);
  EXPECT_NE(out.find("did you mean 'HeightMapToMesh'"), std::string::npos) << out;
}

TEST(Cli, CheckReportsEveryErrorWithPointerAndExitsNonZero) {
  const fs::path dir = tg::test::scratchDir("cli_check");
  const auto desc = write(dir, "bad.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "missing.tif", "format": "GTiff" } ],
    "Populate": [ { "source": "S", "id": "H" } ],
    "Build": [ { "operation": "HeightMapToMseh", "input": "H", "id": "T" } ],
    "Outputs": [ { "format": "GLTF", "data": ["T"], "file": "t.glb", "constraints": { "max_triangls": 5 } } ]
  })");
  std::string out;
  EXPECT_EQ(run({exe(), "check", desc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("/Build/0"), std::string::npos) << out;
  EXPECT_NE(out.find("did you mean 'HeightMapToMesh'"), std::string::npos) << out;
  EXPECT_NE(out.find("max_triangles"), std::string::npos) << out;
  EXPECT_NE(out.find("missing.tif"), std::string::npos) << out;
}

TEST(Cli, SynthThenBuildTheExampleAndGraphIt) {
  const fs::path dir = tg::test::scratchDir("cli_example");
  std::string out;
  ASSERT_EQ(run({exe(), "synth", (dir / "region").string(), "--size", "400", "--resolution", "2", "--las-density", "0.5"}, &out), 0) << out;
  ASSERT_TRUE(fs::exists(dir / "region" / "dem.tif")) << out;
  // The shipped example, pointed at this region with --var; its bbox is the whole 2 km region,
  // so use a description with the same blocks and a bbox inside 400 m.
  const auto desc = write(dir, "a.json", R"({
    "Variables": { "data": "region" },
    "Sources": [ { "id": "SourceHeightmap", "type": "localAccess", "path": "${data}/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "SourceHeightmap", "id": "LoadedHeightMap", "bbox": [1840000, 5170000, 1840400, 5170400] } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "LoadedHeightMap", "id": "TerrainMesh" } ],
    "Outputs": [ { "format": "GLTF", "data": ["TerrainMesh"], "file": "out/a.glb" } ]
  })");
  ASSERT_EQ(run({exe(), "build", desc.string(), "--report", (dir / "report.json").string()}, &out), 0) << out;
  ASSERT_TRUE(fs::exists(dir / "out" / "a.glb")) << out;
  EXPECT_EQ(tg::test::validateGltf(dir / "out" / "a.glb").errors, 0);
  const auto report = nlohmann::json::parse(std::ifstream(dir / "report.json"));
  EXPECT_EQ(report["outputs"][0]["triangles"].get<int>(), 2 * 199 * 199) << report.dump();

  ASSERT_EQ(run({exe(), "graph", desc.string()}, &out), 0) << out;
  EXPECT_NE(out.find("TerrainMesh"), std::string::npos) << out;
  EXPECT_NE(out.find("LoadedHeightMap"), std::string::npos) << out;
  ASSERT_EQ(run({exe(), "graph", "--format", "dot", desc.string()}, &out), 0) << out;
  EXPECT_NE(out.find("digraph"), std::string::npos);
  EXPECT_NE(out.find("\"LoadedHeightMap\" -> \"TerrainMesh\""), std::string::npos) << out;

  // The shipped examples check cleanly against a region (their bbox is the 2 km region, so
  // only the structure is checked here: --no-probe).
  for (const char* ex : {"examples/step_a_terrain.json", "examples/step_a_adaptive.json", "examples/step_e_tiles.json"}) {
    EXPECT_EQ(run({exe(), "check", "--no-probe", (tg::test::sourceDir() / ex).string()}, &out), 0) << ex << "\n" << out;
  }
}

TEST(Cli, PublishedSchemaAndDocsAreCurrent) {
  std::string out;
  ASSERT_EQ(run({exe(), "schema"}, &out), 0) << out;
  std::ifstream in(tg::test::sourceDir() / "schema" / "theatergen.schema.json");
  const std::string published((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(out, published) << "schema/theatergen.schema.json is stale: run `theatergen schema -o schema/theatergen.schema.json`";
  const fs::path dir = tg::test::scratchDir("cli_docs");
  ASSERT_EQ(run({exe(), "docs", "-o", dir.string()}, &out), 0) << out;
  std::ifstream a(dir / "operations.md"), b(tg::test::sourceDir() / "docs" / "operations.md");
  const std::string gen((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string pub((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  EXPECT_EQ(gen, pub) << "docs/operations.md is stale: run `theatergen docs -o docs`";
}

// Issue 11, item 19: --version, and exit status 2 for every usage error (not CLI11's 106 / 109).
TEST(Cli, VersionAndUsageErrorsExitTwo) {
  std::string out;
  EXPECT_EQ(run({exe(), "--version"}, &out), 0) << out;
  EXPECT_EQ(out.rfind("theatergen 0.", 0), 0u) << out;
  EXPECT_EQ(run({exe()}, &out), 2) << "no subcommand: " << out;
  EXPECT_EQ(run({exe(), "build", "--no-such-flag", "x.json"}, &out), 2) << out;
  EXPECT_NE(out.find("--no-such-flag"), std::string::npos) << out;
  EXPECT_EQ(run({exe(), "build", "x.json", "--threads", "abc"}, &out), 2) << out;
  EXPECT_EQ(run({exe(), "frobnicate"}, &out), 2) << out;
}

// Issue 11, item 8: a FIFO as a source is refused by `check` with the source's pointer, not
// read (GDAL would block on it). `timeout` ends the check if it hangs.
TEST(Cli, FifoSourceIsRefusedWithoutBlocking) {
  const fs::path dir = tg::test::scratchDir("cli_fifo");
  const fs::path fifo = dir / "dem.tif";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto desc = write(dir, "fifo.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "S", "id": "H" } ],
    "Outputs": [ { "format": "GLTF", "data": ["H"], "file": "t.glb" } ]
  })");
  std::string out;
  EXPECT_EQ(run({"timeout", "60", exe(), "check", desc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("is a FIFO, socket or device"), std::string::npos) << out;
  EXPECT_NE(out.find("/Sources/0"), std::string::npos) << out;
}

// Issue 11, item 11: the outputs of one build are published together. The third output fails
// (its target is a folder) after the first two were written: the old GLB and the old
// tileset.json are still there, no temporary file is left, and the message says what was kept
// (the tiles written in place, for resume) instead of "no output was left incomplete".
TEST(Cli, OutputsArePublishedAllOrNothing) {
  const fs::path dir = tg::test::scratchDir("cli_publish");
  std::string out;
  ASSERT_EQ(run({exe(), "synth", (dir / "region").string(), "--size", "200", "--resolution", "2", "--las-density", "0"}, &out), 0) << out;
  const auto desc = write(dir, "two.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "region/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "S", "id": "H", "bbox": [1840000, 5170000, 1840200, 5170200] } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
    "Outputs": [ { "format": "GLTF", "data": ["T"], "file": "out/a.glb" },
                 { "format": "3DTILES", "data": ["T"], "file": "out/t/tileset.json", "constraints": { "tile_size": 64 } },
                 { "format": "GLTF", "data": ["T"], "file": "out/b.glb" } ] })");
  fs::create_directories(dir / "out" / "t");
  std::ofstream(dir / "out" / "a.glb") << "old a";
  std::ofstream(dir / "out" / "t" / "tileset.json") << "old tileset";
  fs::create_directories(dir / "out" / "b.glb");  // the third output cannot be written
  EXPECT_EQ(run({exe(), "build", "--no-cache", desc.string()}, &out), 1) << out;
  EXPECT_NE(out.find("b.glb"), std::string::npos) << out;
  EXPECT_NE(out.find("it is a folder"), std::string::npos) << out;
  EXPECT_NE(out.find("no output was replaced"), std::string::npos) << out;
  EXPECT_NE(out.find("except the tiles written in place"), std::string::npos) << out;
  EXPECT_NE(out.find("tile file(s) of out/t/tileset.json"), std::string::npos) << out;
  EXPECT_EQ(out.find("no output was left incomplete"), std::string::npos) << out;
  EXPECT_EQ(tg::test::readFile(dir / "out" / "a.glb"), "old a");
  EXPECT_EQ(tg::test::readFile(dir / "out" / "t" / "tileset.json"), "old tileset");
  for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << "left behind: " << e.path();

  // A failure of the only output says nothing of tiles.
  const auto one = write(dir, "one.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "region/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "S", "id": "H", "bbox": [1840000, 5170000, 1840200, 5170200] } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
    "Outputs": [ { "format": "GLTF", "data": ["T"], "file": "out/a.glb" }, { "format": "GLTF", "data": ["T"], "file": "out/b.glb" } ] })");
  EXPECT_EQ(run({exe(), "build", "--no-cache", one.string()}, &out), 1) << out;
  EXPECT_NE(out.find("no output was replaced"), std::string::npos) << out;
  EXPECT_EQ(out.find("tile file"), std::string::npos) << out;
  EXPECT_EQ(tg::test::readFile(dir / "out" / "a.glb"), "old a");

  // Once the third can be written, all three are replaced.
  fs::remove(dir / "out" / "b.glb");
  ASSERT_EQ(run({exe(), "build", desc.string()}, &out), 0) << out;
  EXPECT_EQ(tg::test::readFile(dir / "out" / "a.glb").substr(0, 4), "glTF");
  EXPECT_EQ(tg::test::readFile(dir / "out" / "b.glb").substr(0, 4), "glTF");
  EXPECT_EQ(tg::test::readFile(dir / "out" / "t" / "tileset.json").substr(0, 1), "{");
  for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << "left behind: " << e.path();
}

// Issue 11, item 9: nesting is limited (THEATERGEN_MAX_NESTING, default 256) while the JSON is
// parsed, before anything recursive walks it: 30,000 levels of arrays, or of `then` blocks, are
// an error at the JSON pointer where the limit is passed (they used to overflow the stack).
TEST(Cli, DeepNestingIsAnErrorAtItsPointerNotACrash) {
  const fs::path dir = tg::test::scratchDir("cli_nesting");
  std::string arrays = R"({ "Sources": )", thens = R"({ "Sources": [], "Build": [ )";
  for (int i = 0; i < 30000; ++i) arrays += "[";
  for (int i = 0; i < 30000; ++i) arrays += "]";
  arrays += " }";
  for (int i = 0; i < 15000; ++i) thens += R"({ "operation": "HeightMapToMesh", "input": "H", "id": "T)" + std::to_string(i) + R"(", "then": [ )";
  for (int i = 0; i < 15000; ++i) thens += "] }";
  thens += " ] }";
  std::string out;
  EXPECT_EQ(run({exe(), "check", write(dir, "arrays.json", arrays).string()}, &out), 1) << out.substr(0, 2000);
  EXPECT_NE(out.find("nest deeper than 256 levels"), std::string::npos) << out.substr(0, 2000);
  std::string pointer = "/Sources";
  for (int i = 0; i < 255; ++i) pointer += "/0";
  EXPECT_NE(out.find("arrays.json:" + pointer + ": error"), std::string::npos) << out.substr(0, 2000);

  EXPECT_EQ(run({exe(), "build", write(dir, "thens.json", thens).string()}, &out), 1) << out.substr(0, 2000);
  EXPECT_NE(out.find("nest deeper than 256 levels"), std::string::npos) << out.substr(0, 2000);
  EXPECT_NE(out.find("thens.json:/Build/0/then/0/then/0/then/"), std::string::npos) << out.substr(0, 2000);
  EXPECT_NE(out.find("THEATERGEN_MAX_NESTING"), std::string::npos) << out.substr(0, 2000);
  EXPECT_TRUE(fs::exists(dir / "thens.json"));

  // The limit can be lowered (or raised): 10 levels pass at the default, not under 8.
  std::string shallow = R"({ "Variables": { "a": "1" }, "Sources": [], "x": [[[[[[[[[1]]]]]]]]] })";
  write(dir, "shallow.json", shallow);
  run({exe(), "check", (dir / "shallow.json").string()}, &out);  // other errors, not this one
  EXPECT_EQ(out.find("nest deeper"), std::string::npos) << out;
  EXPECT_EQ(run({"/usr/bin/env", "THEATERGEN_MAX_NESTING=8", exe(), "check", (dir / "shallow.json").string()}, &out), 1) << out;
  EXPECT_NE(out.find("shallow.json:/x/0/0/0/0/0/0/0: error: objects and arrays nest deeper than 8 levels here"), std::string::npos) << out;
}

// Issue 11, item 19: -q prints errors only (no warnings, notes, report, "ok").
TEST(Cli, QuietPrintsOnlyErrors) {
  const fs::path dir = tg::test::scratchDir("cli_quiet");
  std::string out;
  ASSERT_EQ(run({exe(), "-q", "synth", (dir / "region").string(), "--size", "100", "--resolution", "2", "--las-density", "0"}, &out), 0) << out;
  EXPECT_EQ(out, "");
  const auto desc = write(dir, "q.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "region/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "S", "id": "H", "bbox": [1840000, 5170000, 1840100, 5170100] } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
    "Outputs": [ { "format": "GLTF", "data": ["T"], "file": "out/q.glb" } ] })");
  EXPECT_EQ(run({exe(), "check", desc.string(), "--var", "unused=1"}, &out), 0) << out;
  EXPECT_NE(out.find("warning"), std::string::npos) << "the unused --var is warned without -q: " << out;
  EXPECT_EQ(run({exe(), "check", "-q", desc.string(), "--var", "unused=1"}, &out), 0) << out;
  EXPECT_EQ(out, "");
  EXPECT_EQ(run({exe(), "--quiet", "build", desc.string(), "--var", "unused=1"}, &out), 0) << out;
  EXPECT_EQ(out, "");
  EXPECT_TRUE(fs::exists(dir / "out" / "q.glb"));
  std::ofstream(dir / "bad.json") << R"({ "Sources": [ { "id": "S", "type": "nope" } ] })";
  EXPECT_EQ(run({exe(), "check", "-q", (dir / "bad.json").string()}, &out), 1) << out;
  EXPECT_NE(out.find("error"), std::string::npos) << out;
  EXPECT_EQ(out.find("warning"), std::string::npos) << out;
}

// Issue 11, item 19: no absolute path of the machine goes into a GLB: the description and the
// source files are named relative to the output's folder when inside it, else by file name.
TEST(Cli, GlbExtrasHoldNoAbsolutePaths) {
  const fs::path dir = tg::test::scratchDir("cli_extras");
  std::string out;
  ASSERT_EQ(run({exe(), "synth", (dir / "region").string(), "--size", "100", "--resolution", "2", "--las-density", "0"}, &out), 0) << out;
  const auto desc = write(dir, "e.json", R"({
    "Sources": [ { "id": "S", "type": "localAccess", "path": "region/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
    "Populate": [ { "source": "S", "id": "H", "bbox": [1840000, 5170000, 1840100, 5170100] } ],
    "Build": [ { "operation": "HeightMapToMesh", "input": "H", "id": "T" } ],
    "Outputs": [ { "format": "GLTF", "data": ["T"], "file": "out/e.glb" }, { "format": "GLTF", "data": ["T"], "file": "beside.glb" } ] })");
  ASSERT_EQ(run({exe(), "build", desc.string()}, &out), 0) << out;
  const auto outside = tg::test::readGltf(dir / "out" / "e.glb"), inside = tg::test::readGltf(dir / "beside.glb");
  const auto& a = outside.json["asset"]["extras"]["theatergen"];
  EXPECT_EQ(a["description"], "e.json") << a.dump();
  EXPECT_EQ(a["data"]["T"]["source_files"], nlohmann::json::array({"dem.tif"})) << a.dump();
  const auto& b = inside.json["asset"]["extras"]["theatergen"];
  EXPECT_EQ(b["description"], "e.json") << b.dump();
  EXPECT_EQ(b["data"]["T"]["source_files"], nlohmann::json::array({"region/dem.tif"})) << b.dump();
  for (const auto* g : {&outside, &inside})
    EXPECT_EQ(g->json.dump().find(dir.string()), std::string::npos) << "an absolute path in " << g->json["asset"].dump();
}
