// Plugins (src/plugin/theatergen_plugin.hpp, docs/plugins.md): the example plugin's scaleHeights
// is listed (help, ops, with its file), builds, and a plugin of another API version is refused.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include "plugin/theatergen_plugin.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using tg::test::run;

namespace {
std::string exe() { return tg::test::theatergenExe().string(); }
const fs::path kPlugins = fs::path(TG_BINARY_DIR) / "lib" / "theatergen" / "plugins";
const fs::path kWrong = fs::path(TG_BINARY_DIR) / "tests" / "plugins-wrong-version";
const fs::path kNoNote = fs::path(TG_BINARY_DIR) / "tests" / "plugins-no-note";
const fs::path kExample = kPlugins / "theatergen_example.so";
}  // namespace

TEST(Plugins, ListedByHelpAndOpsWithTheirFile) {
  ASSERT_TRUE(fs::exists(kExample));
  std::string out;
  EXPECT_EQ(run({exe(), "--plugins", kPlugins.string(), "--help"}, &out), 0) << out;
  EXPECT_NE(out.find("scaleHeights"), std::string::npos) << out;
  EXPECT_NE(out.find("(plugin: " + kExample.string() + ")"), std::string::npos) << out;
  EXPECT_EQ(run({exe(), "ops", "scaleHeights", "--plugins=" + kPlugins.string()}, &out), 0) << out;
  EXPECT_NE(out.find("plugin: " + kExample.string()), std::string::npos) << out;
  EXPECT_NE(out.find("factor"), std::string::npos) << out;
  // Through the environment too; without any, the operation is unknown.
  EXPECT_EQ(run({"/usr/bin/env", "THEATERGEN_PLUGIN_PATH=/nonexistent:" + kPlugins.string(), exe(), "ops"}, &out), 0) << out;
  EXPECT_NE(out.find("scaleHeights"), std::string::npos) << out;
  EXPECT_NE(run({"/usr/bin/env", "-u", "THEATERGEN_PLUGIN_PATH", exe(), "ops", "scaleHeights"}, &out), 0) << out;
  // Built-in docs do not list plugin operations.
  const fs::path docs = tg::test::scratchDir("plugins_docs");
  EXPECT_EQ(run({exe(), "--plugins", kPlugins.string(), "docs", "-o", docs.string()}, &out), 0) << out;
  EXPECT_EQ(tg::test::readFile(docs / "operations.md").find("scaleHeights"), std::string::npos);
}

TEST(Plugins, DescriptionUsingThePluginOperationBuilds) {
  const fs::path dir = tg::test::scratchDir("plugins_build");
  std::string out;
  ASSERT_EQ(run({exe(), "synth", (dir / "region").string(), "--size", "200", "--resolution", "2", "--las-density", "0"}, &out), 0) << out;
  auto desc = [&](const std::string& name, const std::string& build) {
    std::ofstream(dir / name) << R"({
      "Sources": [ { "id": "S", "type": "localAccess", "path": "region/dem.tif", "format": "GTiff", "crs": "EPSG:3946" } ],
      "Populate": [ { "source": "S", "id": "H", "bbox": [1840000, 5170000, 1840200, 5170200] } ],
      "Build": [ )" << build << R"( ],
      "Outputs": [ { "format": "GLTF", "data": ["T"], "file": ")" << name << R"(.glb" } ] })";
    return (dir / name).string();
  };
  const auto plain = desc("plain.json", R"({ "operation": "HeightMapToMesh", "input": "H", "id": "T" })");
  const auto scaled = desc("scaled.json", R"({ "operation": "scaleHeights", "input": "H", "id": "X", "args": { "factor": 2.5, "offset": -100 } },
      { "operation": "HeightMapToMesh", "input": "X", "id": "T" })");
  ASSERT_EQ(run({exe(), "build", plain}, &out), 0) << out;
  EXPECT_NE(run({exe(), "check", scaled}, &out), 0) << "unknown without the plugin: " << out;
  EXPECT_NE(out.find("unknown operation 'scaleHeights'"), std::string::npos) << out;
  ASSERT_EQ(run({exe(), "--plugins", kPlugins.string(), "build", scaled}, &out), 0) << out;
  // Bad arguments are checked from the plugin's declarations.
  const auto bad = desc("bad.json", R"({ "operation": "scaleHeights", "input": "H", "id": "X", "args": { "factr": 2 } },
      { "operation": "HeightMapToMesh", "input": "X", "id": "T" })");
  EXPECT_EQ(run({exe(), "--plugins", kPlugins.string(), "check", bad}, &out), 1) << out;
  EXPECT_NE(out.find("did you mean 'factor'"), std::string::npos) << out;

  for (const char* f : {"plain.json.glb", "scaled.json.glb"}) EXPECT_EQ(tg::test::validateGltf(dir / f).errors, 0) << f;
  const auto a = tg::test::readGltf(dir / "plain.json.glb"), b = tg::test::readGltf(dir / "scaled.json.glb");
  const auto pa = a.positions(), pb = b.positions();
  ASSERT_EQ(pa.size(), pb.size());
  const double oa = a.json["asset"]["extras"]["origin"][2].get<double>(), ob = b.json["asset"]["extras"]["origin"][2].get<double>();
  for (std::size_t v = 0; v + 2 < pa.size(); v += 3) {
    EXPECT_NEAR(pb[v], pa[v], 1e-3);
    EXPECT_NEAR(pb[v + 1] + ob, (pa[v + 1] + oa) * 2.5 - 100, 2e-3 * std::max(1.0, std::fabs(pa[v + 1] + oa)));
  }
}

// Issue 11, item 4: the API version is read from the file (its ELF section) before dlopen, so a
// refused plugin's static constructor never runs: the marker file it would write stays absent.
// The same module opened directly writes it (the marker is a real witness).
TEST(Plugins, WrongApiVersionIsRefusedNamingFileAndVersions) {
  const fs::path bad = kWrong / "theatergen_wrong_version.so";
  const fs::path noNote = kNoNote / "theatergen_no_note.so";
  ASSERT_TRUE(fs::exists(bad));
  ASSERT_TRUE(fs::exists(noNote));
  const fs::path dir = tg::test::scratchDir("plugins_wrong");
  const fs::path marker = dir / "loaded.txt";
  std::string out;
  EXPECT_EQ(run({"/usr/bin/env", "TG_PLUGIN_MARKER=" + marker.string(), exe(), "--plugins", kWrong.string(), "--plugins",
                 kNoNote.string(), "--plugins", kPlugins.string(), "ops"},
                &out),
            0)
      << out;
  EXPECT_FALSE(fs::exists(marker)) << "a refused plugin ran its constructor: " << tg::test::readFile(marker);
  EXPECT_NE(out.find(noNote.string() + ": warning: plugin refused: it has no .theatergen_api section"), std::string::npos) << out;
  EXPECT_NE(out.find("this theatergen has API version " + std::to_string(THEATERGEN_PLUGIN_API_VERSION) + ". It was not loaded"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find(bad.string() + ": warning: plugin refused: it was built for plugin API version " +
                     std::to_string(THEATERGEN_PLUGIN_API_VERSION + 998) + ", this theatergen has API version " +
                     std::to_string(THEATERGEN_PLUGIN_API_VERSION)),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("scaleHeights"), std::string::npos) << "the good plugin still loads: " << out;
  // A file that is not ELF at all is refused the same way.
  std::ofstream(dir / "text.so") << "not a library";
  EXPECT_EQ(run({exe(), "--plugins", dir.string(), "ops"}, &out), 0) << out;
  EXPECT_NE(out.find((dir / "text.so").string() + ": warning: plugin refused: it is not an ELF shared library"), std::string::npos) << out;
  // The witness: loading the module does run its constructor.
  ::setenv("TG_PLUGIN_MARKER", marker.string().c_str(), 1);
  void* h = ::dlopen(bad.c_str(), RTLD_NOW | RTLD_LOCAL);
  ::unsetenv("TG_PLUGIN_MARKER");
  ASSERT_NE(h, nullptr) << ::dlerror();
  EXPECT_TRUE(fs::exists(marker)) << "the constructor of the wrong-version module writes the marker when it is loaded";
  EXPECT_EQ(run({exe(), "--plugins", "/nonexistent/plugins", "ops"}, &out), 0) << out;
  EXPECT_NE(out.find("/nonexistent/plugins: warning: plugin folder not found"), std::string::npos) << out;
}
