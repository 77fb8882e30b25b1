// All-or-nothing publication of a build's outputs (core/atomic_file.hpp PublishBatch, issue 11
// item 11): staged files replace their targets only at publish(); a batch destroyed unpublished,
// or a publish that fails half-way, leaves every old file as it was and no temporary behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;

namespace {
void put(const fs::path& p, const std::string& text, tg::Publish publish) {
  tg::AtomicFile f(p, publish);
  f.stream() << text;
  f.commit();
}
std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}
}  // namespace

TEST(PublishBatch, OutputsAreReplacedAllOrNothing) {
  const fs::path dir = tg::test::scratchDir("publish");
  std::ofstream(dir / "a.glb") << "old a";
  std::ofstream(dir / "b.glb") << "old b";
  {  // an unpublished batch (a failed build): nothing replaced, nothing left behind
    tg::PublishBatch batch;
    EXPECT_EQ(tg::PublishBatch::active(), &batch);
    put(dir / "a.glb", "new a", tg::Publish::WithBuild);
    put(dir / "c.glb", "new c", tg::Publish::WithBuild);
    put(dir / "cache.bin", "now", tg::Publish::Now);
    EXPECT_EQ(tg::test::readFile(dir / "a.glb"), "old a");
    EXPECT_FALSE(fs::exists(dir / "c.glb"));
    EXPECT_EQ(tg::test::readFile(tg::stagedPath(dir / "c.glb")), "new c") << "what was written can be read before publish";
    EXPECT_EQ(tg::test::readFile(dir / "cache.bin"), "now") << "Publish::Now is not staged";
    EXPECT_EQ(batch.staged().size(), 2u);
  }
  EXPECT_EQ(tg::PublishBatch::active(), nullptr);
  EXPECT_EQ(tg::test::readFile(dir / "a.glb"), "old a");
  EXPECT_FALSE(fs::exists(dir / "c.glb"));
  EXPECT_EQ(entries(dir), 3u) << "a.glb, b.glb, cache.bin: no temporary left";

  {  // a publish whose second rename fails puts the first file back
    tg::PublishBatch batch;
    put(dir / "a.glb", "new a", tg::Publish::WithBuild);
    put(dir / "b.glb", "new b", tg::Publish::WithBuild);
    put(dir / "d.glb", "new d", tg::Publish::WithBuild);
    fs::remove(dir / "b.glb");
    fs::create_directory(dir / "b.glb");  // b's target became a folder after it was staged
    try {
      batch.publish();
      ADD_FAILURE() << "publish over a folder succeeded";
    } catch (const tg::Error& e) {
      EXPECT_NE(std::string(e.what()).find("b.glb"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("a folder"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(tg::test::readFile(dir / "a.glb"), "old a");
  EXPECT_FALSE(fs::exists(dir / "d.glb"));
  EXPECT_EQ(entries(dir), 2u) << "a.glb, cache.bin: no temporary or kept copy left";

  fs::remove(dir / "b.glb");
  {  // published: every file replaced; InPlace files are replaced at once and counted
    tg::PublishBatch batch;
    put(dir / "a.glb", "new a", tg::Publish::WithBuild);
    put(dir / "b.glb", "new b", tg::Publish::WithBuild);
    put(dir / "t" / "0.glb", "tile", tg::Publish::InPlace);
    EXPECT_EQ(tg::test::readFile(dir / "t" / "0.glb"), "tile");
    const auto placed = batch.placed();
    ASSERT_EQ(placed.size(), 1u);
    EXPECT_EQ(placed.begin()->first, dir / "t");
    EXPECT_EQ(placed.begin()->second, 1u);
    batch.publish();
    EXPECT_EQ(tg::test::readFile(dir / "a.glb"), "new a");
    EXPECT_EQ(tg::test::readFile(dir / "b.glb"), "new b");
  }
  EXPECT_EQ(entries(dir), 4u) << "a.glb, b.glb, cache.bin, t/0.glb";
  // without a batch, WithBuild is immediate
  put(dir / "a.glb", "newer a", tg::Publish::WithBuild);
  EXPECT_EQ(tg::test::readFile(dir / "a.glb"), "newer a");
}
