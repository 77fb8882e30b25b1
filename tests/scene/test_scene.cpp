// Tests of the description language: parsing (aliases, nesting, variables, paths), validation
// (tests/scene/invalid/*.json against their *.expected diagnostics) and the JSON Schema.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "core/strings.hpp"
#include "geo/crs.hpp"
#include "scene/parse.hpp"
#include "scene/schema.hpp"
#include "support/support.hpp"
#include "test_catalog.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

const fs::path kDir = TG_SCENE_TESTS;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Diagnostics check(const fs::path& file, const Catalog& catalog = test::testCatalog(), const VariableMap& vars = {}) {
  Diagnostics d;
  const Scene s = loadScene(file, d, vars);
  if (!d.hasErrors() || !s.json.is_null()) validateScene(s, catalog, d);
  return d;
}

Diagnostics checkText(const std::string& text, const Catalog& catalog = test::testCatalog()) {
  Diagnostics d;
  const Scene s = parseScene(text, kDir / "inline.json", d);
  validateScene(s, catalog, d);
  return d;
}

std::string line(const Diagnostic& d) {
  return std::string(d.severity == Severity::Warning ? "warning " : "") + (d.pointer.empty() ? "-" : d.pointer) + " | " +
         (d.id.empty() ? "-" : d.id) + " | " + d.message + (d.hint.empty() ? "" : " (" + d.hint + ")");
}

struct Expected {
  bool warning = false;
  std::string pointer, id, text;
  int lineNo = 0;
};

std::vector<Expected> readExpected(const fs::path& p) {
  std::vector<Expected> out;
  std::istringstream in(readText(p));
  std::string l;
  int n = 0;
  while (std::getline(in, l)) {
    ++n;
    if (l.empty() || l[0] == '#') continue;
    Expected e;
    e.lineNo = n;
    const auto a = l.find(" | ");
    const auto b = a == std::string::npos ? a : l.find(" | ", a + 3);
    if (b == std::string::npos) {
      ADD_FAILURE() << p << ":" << n << ": expected 'pointer | id | message substring', got: " << l;
      continue;
    }
    e.pointer = l.substr(0, a);
    if (e.pointer.rfind("warning ", 0) == 0) {
      e.warning = true;
      e.pointer = e.pointer.substr(8);
    }
    if (e.pointer == "-") e.pointer.clear();
    e.id = l.substr(a + 3, b - a - 3);
    if (e.id == "-") e.id.clear();
    e.text = l.substr(b + 3);
    out.push_back(e);
  }
  return out;
}

bool matches(const Expected& e, const Diagnostic& d) {
  const bool warn = d.severity == Severity::Warning;
  return warn == e.warning && d.pointer == e.pointer && d.id == e.id &&
         (d.message + " (" + d.hint + ")").find(e.text) != std::string::npos;
}

std::vector<fs::path> filesIn(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

// Every invalid description produces exactly the diagnostics listed in its .expected file: one
// per line, "pointer | id | message-or-hint substring" ("-" for empty, "warning " prefix).
TEST(InvalidDescriptions, ProduceExactlyTheExpectedDiagnostics) {
  const auto files = filesIn(kDir / "invalid", ".json");
  ASSERT_GE(files.size(), 12u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    fs::path exp = f;
    exp.replace_extension(".expected");
    ASSERT_TRUE(fs::exists(exp)) << exp;
    const auto expected = readExpected(exp);
    ASSERT_FALSE(expected.empty());
    const Diagnostics d = check(f);
    if (std::getenv("TG_SCENE_PRINT")) std::cout << d.format();
    std::vector<bool> used(d.items().size(), false);
    for (const auto& e : expected) {
      bool found = false;
      for (std::size_t i = 0; i < d.items().size() && !found; ++i)
        if (!used[i] && matches(e, d.items()[i])) used[i] = found = true;
      EXPECT_TRUE(found) << exp.filename().string() << ":" << e.lineNo << " not reported: " << e.pointer << " | " << e.id
                         << " | " << e.text;
    }
    for (std::size_t i = 0; i < d.items().size(); ++i) {
      EXPECT_TRUE(used[i]) << "unexpected diagnostic: " << line(d.items()[i]);
      EXPECT_FALSE(d.items()[i].file.empty()) << "diagnostic without file: " << line(d.items()[i]);
    }
    EXPECT_EQ(d.items().size(), expected.size()) << d.format();
  }
}

TEST(InvalidDescriptions, OneFileReportsManyErrorsInOnePass) {
  const Diagnostics d = check(kDir / "invalid" / "many_errors.json");
  EXPECT_GE(d.errorCount(), 8u) << d.format();
  // Errors from every stage at once: parse (unknown key), sources, Populate, Build, Outputs.
  std::set<std::string> blocks;
  for (const auto& i : d.items()) blocks.insert(i.pointer.substr(0, i.pointer.find('/', 1)));
  EXPECT_TRUE(blocks.count("/Sources") && blocks.count("/Populate") && blocks.count("/Build") && blocks.count("/Outputs"))
      << d.format();
}

TEST(ValidDescriptions, HaveNoDiagnostics) {
  const auto files = filesIn(kDir / "valid", ".json");
  ASSERT_GE(files.size(), 3u);
  for (const auto& f : files) {
    const Diagnostics d = check(f);
    EXPECT_TRUE(d.empty()) << f.filename() << ":\n" << d.format();
  }
}

TEST(Parse, PaperStepsAToD) {
  Diagnostics d;
  const Scene s = loadScene(kDir / "valid" / "paper_steps_a_to_d.json", d);
  ASSERT_TRUE(d.empty()) << d.format();
  ASSERT_EQ(s.sources.size(), 3u);
  EXPECT_EQ(s.sources[0].type, SourceDecl::Type::Local);
  EXPECT_EQ(s.sources[0].path, (kDir / "GrandLyonData.XYZ").lexically_normal());  // "../" from valid/
  EXPECT_EQ(s.sources[2].type, SourceDecl::Type::Geoserver);
  EXPECT_EQ(s.sources[2].protocol, "WMS");
  ASSERT_EQ(s.acquisitions.size(), 3u);
  ASSERT_TRUE(s.acquisitions[0].bbox.has_value());
  EXPECT_DOUBLE_EQ((*s.acquisitions[0].bbox)[2], 1843000);
  ASSERT_EQ(s.operations.size(), 4u);
  EXPECT_EQ(s.operations[1].args["features"], "LoadedBuildings");
  ASSERT_EQ(s.outputs.size(), 1u);
  EXPECT_EQ(s.outputs[0].file, fs::path("lyon/theater.glb"));  // output files stay relative
  EXPECT_EQ(s.outputs[0].data, (std::vector<std::string>{"TerrainTextured"}));
  const auto kinds = inferDataKinds(s, test::testCatalog());
  EXPECT_EQ(kinds.at("LoadedHeightMap"), DataKind::Elevation);
  EXPECT_EQ(kinds.at("LoadedBuildings"), DataKind::Features);
  EXPECT_EQ(kinds.at("RequestedOrtho"), DataKind::Image);  // WMS
  EXPECT_EQ(kinds.at("TerrainMesh"), DataKind::Model);
}

// Paper Listing 1, as printed: the missing comma after "format" is a syntax error with its position.
const char* kListing1 = R"({
  "Sources": [ { "id": "SourceHeightmap", "type": "localAccess", "path": "dem.tif", "format": "GTiff" } ],
  "Populate": [ { "source": "SourceHeightmap", "id": "HeightMap", "bbox": [1841000, 5171000, 1841500, 5171500] } ],
  "Build" : [
    {
      "pAdress" :
        "./gdal_contour -p -i 10.0",
      "origData_id" : "HeightMap",
      "pResult" : "./contour.png",
      "format" : "png"
      "newData_id" : "Contouring"
    }
  ],
  "Outputs": [ { "format": "GLTF", "data": ["HeightMap"], "file": "contour.glb" } ]
})";

TEST(Parse, Listing1AsPrintedIsASyntaxErrorWithLineAndColumn) {
  Diagnostics d;
  const Scene s = parseScene(kListing1, "listing1.json", d);
  ASSERT_EQ(d.items().size(), 1u) << d.format();
  EXPECT_NE(d.items()[0].message.find("line 11, column 18"), std::string::npos) << d.format();
  EXPECT_EQ(d.items()[0].file, "listing1.json");
  EXPECT_TRUE(s.operations.empty());
}

TEST(Parse, Listing1WithTheCommaFixedParsesUnchanged) {
  std::string text = kListing1;
  const auto at = text.find("\"png\"") + 5;
  text.insert(at, ",");
  Diagnostics d;
  const Scene s = parseScene(text, kDir / "listing1.json", d);
  validateScene(s, test::testCatalog(), d);
  ASSERT_TRUE(d.empty()) << d.format();
  ASSERT_EQ(s.operations.size(), 1u);
  const auto& o = s.operations[0];
  EXPECT_TRUE(o.external());
  EXPECT_EQ(o.process, "./gdal_contour -p -i 10.0");
  EXPECT_EQ(o.inputs, (std::vector<std::string>{"HeightMap"}));
  EXPECT_EQ(fs::path(o.result), kDir / "contour.png");  // resolved against the description's folder
  EXPECT_EQ(o.format, "png");
  EXPECT_EQ(o.id, "Contouring");
  EXPECT_EQ(o.pointer, "/Build/0");
}

TEST(Parse, NestedThenBlocksAreFlattenedParentFirst) {
  Diagnostics d;
  const Scene s = parseScene(R"({
    "Sources": [ { "id": "S", "type": "local", "path": "dem.tif" }, { "id": "B", "type": "file", "address": "buildings.shp" } ],
    "Populate": [ { "source": "S", "id": "H" }, { "source": "B", "id": "F" } ],
    "Build": [
      { "operation": "HeightMapToMesh", "input": "H", "id": "M", "then": [
          { "operation": "addBuildingsToMesh", "id": "MB", "args": { "buildings": "F" }, "then": [
              { "operation": "flattenUnderFeatures", "id": "MBF", "args": { "features": "F" } } ] },
          { "operation": "flattenUnderFeatures", "id": "MF", "args": { "features": "F" } } ] },
      { "operation": "textureMesh", "input": ["MF"], "id": "T", "args": { "image": [] } }
    ],
    "Outputs": [ { "format": "GLB", "data": "MBF", "file": "a.GLB" } ]
  })", kDir / "x.json", d);
  validateScene(s, test::testCatalog(), d);
  ASSERT_EQ(s.operations.size(), 5u);
  const std::vector<std::string> ids = {"M", "MB", "MBF", "MF", "T"};
  const std::vector<std::string> ptrs = {"/Build/0", "/Build/0/then/0", "/Build/0/then/0/then/0", "/Build/0/then/1", "/Build/1"};
  const std::vector<std::string> parents = {"", "M", "MB", "M", ""};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(s.operations[i].id, ids[i]);
    EXPECT_EQ(s.operations[i].pointer, ptrs[i]);
    EXPECT_EQ(s.operations[i].parent, parents[i]);
  }
  EXPECT_EQ(s.operations[1].inputs, (std::vector<std::string>{"M"}));
  EXPECT_EQ(s.operations[2].inputs, (std::vector<std::string>{"MB"}));
  EXPECT_EQ(s.operations[4].inputs, (std::vector<std::string>{"MF"}));
  EXPECT_EQ(s.sources[1].path, kDir / "buildings.shp");  // "address" alias
  // textureMesh with an empty image list is valid here (no image data needed to reference).
  EXPECT_TRUE(d.empty()) << d.format();
}

TEST(Parse, VariablesFromBlockEnvironmentAndOverrides) {
  const std::string text = R"({
    "Variables": { "data": "../region", "name": "dem", "file": "${data}/${name}.tif" },
    "Sources": [ { "id": "S", "type": "localAccess", "path": "${file}", "crs": "EPSG:${epsg}" } ],
    "Populate": [ { "source": "S", "id": "H", "args": {} } ],
    "Outputs": [ { "format": "GLTF", "data": ["H"], "file": "${out}/t.glb" } ],
    "$schema": "literal $${data} stays"
  })";
  ::setenv("THEATERGEN_VAR_epsg", "3946", 1);
  ::setenv("THEATERGEN_VAR_name", "from-env", 1);
  Diagnostics d;
  const Scene s = parseScene(text, "/work/desc/scene.json", d, {{"out", "/tmp/o"}, {"data", "/x"}});
  ::unsetenv("THEATERGEN_VAR_epsg");
  ::unsetenv("THEATERGEN_VAR_name");
  ASSERT_TRUE(d.empty()) << d.format();
  ASSERT_EQ(s.sources.size(), 1u);
  // overrides win over the environment, which wins over the Variables block
  EXPECT_EQ(s.sources[0].path, fs::path("/x/from-env.tif"));
  EXPECT_EQ(s.sources[0].crs, "EPSG:3946");
  EXPECT_EQ(s.outputs[0].file, fs::path("/tmp/o/t.glb"));
  EXPECT_EQ(s.json["$schema"], "literal ${data} stays");
  EXPECT_EQ(s.variables.at("file"), "/x/from-env.tif");
  EXPECT_EQ(s.variables.at("out"), "/tmp/o");

  Diagnostics d2;
  const Scene s2 = parseScene(text, "/work/desc/scene.json", d2);
  ASSERT_EQ(d2.errorCount(), 2u) << d2.format();  // epsg and out are unknown without env/overrides
  const auto at = [&](const std::string& ptr) {
    for (const auto& i : d2.items())
      if (i.pointer == ptr) return i.message + " (" + i.hint + ")";
    return std::string("<none>");
  };
  EXPECT_NE(at("/Sources/0/crs").find("unknown variable 'epsg'"), std::string::npos) << d2.format();
  EXPECT_NE(at("/Sources/0/crs").find("THEATERGEN_VAR_epsg"), std::string::npos) << d2.format();
  EXPECT_NE(at("/Outputs/0/file").find("unknown variable 'out'"), std::string::npos) << d2.format();
  EXPECT_EQ(s2.sources[0].path, fs::path("/work/region/dem.tif"));  // relative to /work/desc
}

TEST(Validate, BboxInAnotherCrsIsTransformedToTheSourceCrs) {
  const Crs lyon = Crs::fromUser("EPSG:3946"), wgs = Crs::fromUser("EPSG:4326");
  const Extent inside = Transformer(lyon, wgs).transformExtent({1841000, 5171000, 1843000, 5173000});
  const Extent crossing = Transformer(lyon, wgs).transformExtent({1844000, 5171000, 1846000, 5173000});
  auto text = [](const Extent& e) {
    std::ostringstream o;
    o.precision(12);
    o << R"({"Sources":[{"id":"S","type":"localAccess","path":"dem.tif"}],
             "Populate":[{"source":"S","id":"H","crs":"EPSG:4326","bbox":[)"
      << e.xmin << "," << e.ymin << "," << e.xmax << "," << e.ymax << R"(]}],
             "Outputs":[{"format":"GLTF","data":"H","file":"t.glb"}]})";
    return o.str();
  };
  EXPECT_TRUE(checkText(text(inside)).empty()) << checkText(text(inside)).format();
  const Diagnostics d = checkText(text(crossing));
  ASSERT_EQ(d.items().size(), 1u) << d.format();
  EXPECT_EQ(d.items()[0].pointer, "/Populate/0/bbox");
  EXPECT_NE(d.items()[0].message.find("in EPSG:3946"), std::string::npos) << d.format();
  EXPECT_NE(d.items()[0].hint.find("the part inside the source is [1843"), std::string::npos) << d.format();
  EXPECT_NE(d.items()[0].hint.find(", 1845000, 5173"), std::string::npos) << d.format();
}

TEST(Validate, ToleranceIsOnePartInAMillionOfTheExtent) {
  auto text = [](double xmax) {
    std::ostringstream o;
    o.precision(12);
    o << R"({"Sources":[{"id":"S","type":"localAccess","path":"dem.tif"}],
             "Populate":[{"source":"S","id":"H","bbox":[1840000, 5170000, )" << xmax << R"(, 5175000]}],
             "Outputs":[{"format":"GLTF","data":"H","file":"t.glb"}]})";
    return o.str();
  };
  EXPECT_TRUE(checkText(text(test::kXmax + 0.004)).empty());  // 5000 m extent: 5 mm tolerance
  EXPECT_EQ(checkText(text(test::kXmax + 0.006)).errorCount(), 1u);
}

TEST(Validate, WithoutProbeNothingIsRead) {
  Catalog c = test::testCatalog();
  c.probe = nullptr;
  const Diagnostics d = checkText(R"({"Sources":[{"id":"S","type":"localAccess","path":"missing.tif"}],
      "Populate":[{"source":"S","id":"H","bbox":[0,0,1,1]}],
      "Build":[{"operation":"addBuildingsToMesh","input":"H","id":"M","args":{"features":"H"}}],
      "Outputs":[{"format":"GLTF","data":"M","file":"t.glb"}]})", c);
  // Kinds of acquisitions are unknown without probing, so only nothing can be checked about them.
  EXPECT_TRUE(d.empty()) << d.format();
  c = test::testCatalog();
  const Diagnostics d2 = checkText(R"({"Sources":[{"id":"S","type":"localAccess","path":"missing.tif"}],
      "Populate":[{"source":"S","id":"H","bbox":[0,0,1,1]}],
      "Outputs":[{"format":"GLTF","data":"H","file":"t.glb"}]})", c);
  ASSERT_EQ(d2.items().size(), 1u) << d2.format();
  EXPECT_EQ(d2.items()[0].pointer, "/Sources/0/path");
  EXPECT_EQ(d2.items()[0].id, "S");
}

TEST(Load, MissingFileIsADiagnostic) {
  Diagnostics d;
  const Scene s = loadScene(kDir / "no-such-file.json", d);
  ASSERT_EQ(d.items().size(), 1u);
  EXPECT_NE(d.items()[0].message.find("not found"), std::string::npos);
  EXPECT_TRUE(s.sources.empty());
}

TEST(Catalog, FindsByNameAliasAndCase) {
  const Catalog c = test::testCatalog();
  ASSERT_NE(c.findOperation("HeightMapToMesh"), nullptr);
  EXPECT_EQ(c.findOperation("heightmap_to_mesh")->name, "HeightMapToMesh");
  EXPECT_EQ(c.findOperation("HEIGHTMAPTOMESH")->name, "HeightMapToMesh");
  EXPECT_EQ(c.findOperation("nope"), nullptr);
  EXPECT_EQ(c.findOutput("glb")->format, "GLTF");
  EXPECT_EQ(dataKindFromName("Features"), DataKind::Features);
  EXPECT_EQ(dataKindFromName("mesh"), DataKind::Model);
  EXPECT_FALSE(dataKindFromName("banana").has_value());
}

TEST(Schema, IsValidJsonWithOperationsAndFormats) {
  const Json schema = sceneSchema(test::testCatalog());
  const Json round = Json::parse(schema.dump());
  EXPECT_EQ(round["$schema"], "https://json-schema.org/draft/2020-12/schema");
  const Json& ops = round["$defs"]["operation"]["properties"]["operation"]["enum"];
  for (const char* n : {"HeightMapToMesh", "heightmap_to_mesh", "addBuildingsToMesh", "textureMesh"})
    EXPECT_NE(std::find(ops.begin(), ops.end(), n), ops.end()) << n;
  EXPECT_TRUE(round["$defs"]["operation"]["properties"].contains("pAdress"));
  EXPECT_TRUE(round["$defs"]["operation"]["properties"].contains("origData_id"));
  // per-operation args via if/then
  bool meshArgs = false;
  for (const auto& c : round["$defs"]["operation"]["allOf"])
    if (c.contains("if") && c["if"]["properties"]["operation"]["enum"][0] == "HeightMapToMesh")
      meshArgs = c["then"]["properties"]["args"]["properties"]["mode"]["enum"] == Json::array({"grid", "adaptive"});
  EXPECT_TRUE(meshArgs);
  bool gltf = false;
  for (const auto& c : round["$defs"]["output"]["allOf"])
    if (c.contains("if") && c["if"]["properties"]["format"]["enum"][0] == "GLTF")
      gltf = c["then"]["properties"]["constraints"]["properties"].contains("max_triangles");
  EXPECT_TRUE(gltf);
}

// With python3-jsonschema (Debian) the schema is checked against the metaschema, the valid
// descriptions pass and typical mistakes fail.
TEST(Schema, ValidatesDescriptionsWithPythonJsonschema) {
  if (test::run({"python3", "-c", "import jsonschema"}) != 0) GTEST_SKIP() << "python3-jsonschema not installed";
  const fs::path dir = test::scratchDir("scene-schema");
  const fs::path schemaFile = dir / "schema.json";
  std::ofstream(schemaFile) << sceneSchema(test::testCatalog()).dump(2);
  const std::string script = R"(
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
jsonschema.Draft202012Validator.check_schema(schema)
v = jsonschema.Draft202012Validator(schema)
bad = 0
for f in sys.argv[2:]:
    errs = list(v.iter_errors(json.load(open(f))))
    print(f, len(errs), [e.message for e in errs][:3])
    bad += 1 if errs else 0
sys.exit(bad)
)";
  std::vector<std::string> argv = {"python3", "-c", script, schemaFile.string()};
  for (const auto& f : filesIn(kDir / "valid", ".json")) argv.push_back(f.string());
  std::string out;
  EXPECT_EQ(test::run(argv, &out), 0) << out;
  // Schema-detectable mistakes: unknown key, bad enum arg, wrong extension, missing source id.
  const std::vector<std::string> bad = {"unknown_keys.json", "args.json", "outputs.json"};
  for (const auto& b : bad) {
    std::string o;
    EXPECT_EQ(test::run({"python3", "-c", script, schemaFile.string(), (kDir / "invalid" / b).string()}, &o), 1) << b << o;
  }
}

namespace {

// A description with one GLTF output per file name (JSON-escaped).
std::string outputsText(const std::vector<std::string>& files) {
  std::string outs;
  for (const auto& f : files) outs += std::string(outs.empty() ? "" : ",") + R"({"format":"GLTF","data":"H","file":")" + f + R"("})";
  return R"({"Sources":[{"id":"S","type":"localAccess","path":"dem.tif"}],"Populate":[{"source":"S","id":"H"}],"Outputs":[)" + outs +
         "]}";
}

}  // namespace

// Issue 11, item 1: nothing a description names is written outside the output folder, and
// `check` refuses it with the output's JSON pointer.
TEST(Validate, OutputFilesStayInsideTheOutputFolder) {
  EXPECT_TRUE(checkText(outputsText({"theater.glb", "sub/dir/t.glb", "./a/../b.glb"})).empty())
      << checkText(outputsText({"theater.glb"})).format();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"../../x.glb", "climbs out of the output folder"},
      {"a/../../x.glb", "climbs out of the output folder"},
      {"/tmp/x.glb", "is an absolute path"},
      {"thea\\u0000ter.glb", "control character"},
      {"line\\nbreak.glb", "control character"},
      {".theatergen-cache/files.glb", "inside the build cache"},
  };
  for (const auto& [file, words] : bad) {
    const Diagnostics d = checkText(outputsText({file}));
    ASSERT_EQ(d.errorCount(), 1u) << file << ": " << d.format();
    EXPECT_EQ(d.items()[0].pointer, "/Outputs/0/file") << file;
    EXPECT_NE(d.items()[0].message.find(words), std::string::npos) << file << ": " << d.format();
    EXPECT_EQ(d.items()[0].message.find('\0'), std::string::npos) << "the message shows the NUL escaped";
  }
}

// Issue 11, item 14: two outputs naming one file (after normalisation) are an error at the second.
TEST(Validate, TwoOutputsCannotNameOneFile) {
  const Diagnostics d = checkText(outputsText({"t.glb", "x/../t.glb"}));
  ASSERT_EQ(d.errorCount(), 1u) << d.format();
  EXPECT_EQ(d.items()[0].pointer, "/Outputs/1/file");
  EXPECT_NE(d.items()[0].message.find("also written by the output at /Outputs/0"), std::string::npos) << d.format();
}

// Issue 11, item 6: variables that repeat others (each ten copies of the previous: 10^12
// characters asked for by a 1.6 KB description) stop at the documented limit with an error.
TEST(Variables, ExpansionIsBoundedWithAClearError) {
  std::string vars = R"("v0": "xxxxxxxxxx")";
  for (int k = 1; k <= 12; ++k) {
    vars += ", \"v" + std::to_string(k) + "\": \"";
    for (int c = 0; c < 10; ++c) vars += "${v" + std::to_string(k - 1) + "}";
    vars += "\"";
  }
  const std::string text = R"({"Variables": {)" + vars + R"(}, "Sources":[{"id":"S","type":"localAccess","path":"${v12}.tif"}],
    "Populate":[{"source":"S","id":"H"}], "Outputs":[{"format":"GLTF","data":"H","file":"t.glb"}]})";
  Diagnostics d;
  const Scene s = parseScene(text, kDir / "inline.json", d);
  ASSERT_TRUE(d.hasErrors());
  EXPECT_NE(d.format().find("more than 65536 characters"), std::string::npos) << d.format().substr(0, 2000);
  for (const auto& [name, value] : s.variables) EXPECT_LE(value.size(), 2u * 65536u) << name;
}

// Issue 11, item 19: a --var the description never refers to is a warning naming it.
TEST(Variables, UnusedCommandLineVariableIsWarned) {
  Diagnostics d;
  parseScene(R"({"Variables": {"data": "x"}, "Sources":[{"id":"S","type":"localAccess","path":"${data}/dem.tif"}]})", kDir / "inline.json", d,
             {{"data", "region"}, {"zoen", "31"}});
  ASSERT_EQ(d.items().size(), 1u) << d.format();
  EXPECT_EQ(d.items()[0].severity, Severity::Warning);
  EXPECT_NE(d.items()[0].message.find("'zoen'"), std::string::npos) << d.format();
}

namespace {

// Opens `fifo` for writing after a while and closes it, so a reader that blocked on it returns
// (the test then fails on the message instead of hanging).
struct FifoUnblocker {
  explicit FifoUnblocker(fs::path fifo)
      : t([f = std::move(fifo)] {
          std::this_thread::sleep_for(std::chrono::seconds(3));
          const int fd = ::open(f.c_str(), O_WRONLY | O_NONBLOCK);
          if (fd >= 0) ::close(fd);
        }) {}
  ~FifoUnblocker() { t.join(); }
  std::thread t;
};

}  // namespace

// Issue 11, item 8: a FIFO as the description is an error, not a hang (a FIFO source:
// Cli.FifoSourceIsRefusedWithoutBlocking).
TEST(Validate, FifoDescriptionIsRefusedWithoutBlocking) {
  const fs::path dir = test::scratchDir("fifo");
  const fs::path desc = dir / "desc.json";
  ASSERT_EQ(::mkfifo(desc.c_str(), 0600), 0);
  {
    FifoUnblocker unblock(desc);
    Diagnostics d;
    loadScene(desc, d);
    ASSERT_TRUE(d.hasErrors());
    EXPECT_NE(d.format().find("FIFO"), std::string::npos) << d.format();
  }
}
