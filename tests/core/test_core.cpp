#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <sys/stat.h>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "core/options.hpp"
#include "core/strings.hpp"
#include "support/support.hpp"

using namespace tg;
namespace fs = std::filesystem;

TEST(Strings, DidYouMeanFindsTyposAndListsOtherwise) {
  const std::vector<std::string> ops = {"HeightMapToMesh", "addBuildingsToMesh"};
  EXPECT_EQ(closestMatch("HeightMapToMseh", ops), "HeightMapToMesh");
  EXPECT_EQ(closestMatch("heightmaptomesh", ops), "HeightMapToMesh");
  EXPECT_EQ(closestMatch("Zzz", ops), "");
  EXPECT_EQ(didYouMean("Zzz", ops), "expected one of: HeightMapToMesh, addBuildingsToMesh");
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(pointerSegment("a/b~c"), "a~1b~0c");
}

TEST(Strings, SplitListTrimsAndDropsEmptyItems) {
  EXPECT_EQ(tg::splitList("landuse, natural,"), (std::vector<std::string>{"landuse", "natural"}));
  EXPECT_EQ(tg::splitList(" \ta b ;;c", ';'), (std::vector<std::string>{"a b", "c"}));
  EXPECT_TRUE(tg::splitList("").empty());
  EXPECT_TRUE(tg::splitList(" , ,").empty());
  EXPECT_EQ(tg::splitList("height"), (std::vector<std::string>{"height"}));
}

TEST(Diagnostics, FormatNamesFilePointerIdAndHint) {
  Diagnostics d;
  d.error("/Build/0/args/mode", "TerrainMesh", "bad mode", "use grid");
  d.warning("", "", "just so you know");
  d.setFile("scene.json");
  EXPECT_EQ(d.errorCount(), 1u);
  EXPECT_EQ(d.items()[0].format(), "scene.json:/Build/0/args/mode: error [TerrainMesh]: bad mode (use grid)");
  EXPECT_EQ(d.items()[1].format(), "scene.json: warning: just so you know");
}

TEST(Options, ValidationReportsEveryProblemAndFillsDefaults) {
  const std::vector<OptionSpec> specs = {
      enumOption("mode", {"grid", "adaptive"}, "mode").def("grid"),
      option("max_error", OptionType::Number, "error").def(0.0).range(0.0, std::nullopt).unit("m"),
      option("count", OptionType::Integer, "n").range(1, 10).alias("n"),
      option("features", OptionType::DataRef, "features").req(),
  };
  Diagnostics d;
  const Json out = validateOptions(Json{{"mode", "adaptve"}, {"max_error", -1}, {"n", 2.5}, {"colour", 1}}, specs,
                                   "/Build/0/args", "operation X", "T", d);
  ASSERT_EQ(d.errorCount(), 5u) << d.format();
  EXPECT_NE(d.format().find("/Build/0/args/mode"), std::string::npos);
  EXPECT_NE(d.format().find("did you mean 'adaptive'"), std::string::npos);
  EXPECT_NE(d.format().find("/Build/0/args/max_error"), std::string::npos);
  EXPECT_NE(d.format().find(">= 0"), std::string::npos);
  EXPECT_NE(d.format().find("must be an integer"), std::string::npos);
  EXPECT_NE(d.format().find("has no argument 'colour'"), std::string::npos);
  EXPECT_NE(d.format().find("required argument 'features'"), std::string::npos);
  EXPECT_EQ(out["mode"], "grid");  // an invalid value falls back to the default so later checks go on

  Diagnostics ok;
  const Json good = validateOptions(Json{{"n", 3}, {"features", "B"}}, specs, "/x", "operation X", "T", ok);
  EXPECT_FALSE(ok.hasErrors()) << ok.format();
  EXPECT_EQ(good["mode"], "grid");
  EXPECT_EQ(good["count"], 3);  // alias mapped to the canonical name
  const Args a(good);
  EXPECT_EQ(a.integer("count"), 3);
  EXPECT_EQ(a.strings("features"), std::vector<std::string>{"B"});
  EXPECT_EQ(optionsSchema(specs)["properties"]["mode"]["enum"][1], "adaptive");
}

TEST(AtomicFile, CommittedFileAppearsAndAbandonedOneLeavesNothing) {
  const fs::path dir = tg::test::scratchDir("atomic");
  {
    AtomicFile f(dir / "sub" / "a.txt");
    f.stream() << "hello";
    EXPECT_FALSE(fs::exists(dir / "sub" / "a.txt"));
    f.commit();
  }
  EXPECT_TRUE(fs::exists(dir / "sub" / "a.txt"));
  {
    AtomicFile f(dir / "b.txt");
    f.stream() << "partial";
  }  // destroyed without commit: an exception happened mid-write
  EXPECT_FALSE(fs::exists(dir / "b.txt"));
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
  EXPECT_EQ(n, 1u);
  EXPECT_THROW(AtomicFile(fs::path("/proc/forbidden/x.glb")), Error);
}

// Issue 11, item 2: a writer never replaces a device, FIFO, socket, folder or symbolic link (run
// as root, `--report /dev/full` used to turn /dev/full into a regular file).
TEST(AtomicFile, OnlyRegularFilesAreReplaced) {
  const fs::path dir = tg::test::scratchDir("atomic_special");
  const fs::path fifo = dir / "pipe", link = dir / "link", folder = dir / "folder", target = dir / "target.txt";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::ofstream(target) << "untouched";
  fs::create_symlink(target, link);
  fs::create_directories(folder);
  for (const fs::path& p : {fifo, link, folder, fs::path("/dev/null")}) {
    try {
      AtomicFile f(p);
      f.stream() << "x";
      f.commit();
      ADD_FAILURE() << p << " was replaced";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("writes only regular files"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  EXPECT_TRUE(fs::is_character_file(fs::status("/dev/null")));
  // a temporary written by a library is not renamed over a special file either, and is removed
  const fs::path temp = tempPathFor(fifo);
  std::ofstream(temp) << "x";
  EXPECT_THROW(commitTempFile(temp, fifo), Error);
  EXPECT_FALSE(fs::exists(temp));
  std::size_t partials = 0;
  for (const auto& e : fs::directory_iterator(dir)) partials += e.path().string().find(".partial-") != std::string::npos;
  EXPECT_EQ(partials, 0u);
  std::ifstream in(target);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "untouched");
}
