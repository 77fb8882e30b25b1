// Fuzz regression (ctest, normal compiler): the libFuzzer entry point of fuzz_scene.cpp fed
// deterministic mutations of every description of tests/scene (valid and invalid), examples/ and
// the kept corpus tests/fuzz/scene: JSON punctuation, huge and odd numbers, NUL and control
// characters, ${...} variables, deep nesting, duplicated and cut spans. It must never abort.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "support/mutate.hpp"
#include "support/support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace fs = std::filesystem;

namespace {

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  const fs::path src = tg::test::sourceDir();
  for (const fs::path& dir : {src / "tests/scene/valid", src / "tests/scene/invalid", src / "examples", src / "tests/fuzz/scene"}) {
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());  // the same order on every machine
    for (const auto& f : files) out.push_back(tg::test::readFile(f));
  }
  return out;
}

}  // namespace

TEST(SceneFuzz, MutatedDescriptionsNeverCrashOrThrow) {
  const std::vector<std::string> s = seeds();
  ASSERT_GE(s.size(), 30u) << "the seed descriptions were not found under " << tg::test::sourceDir();
  const std::vector<std::string> tokens = {
      "{", "}", "[", "]", ",", ":", "\"", "\\", "\\u0000", "\\ud800", "null", "true", "-0", "1e999", "-1e308",
      "18446744073709551616", "0.0000001", "\"${x}\"", "${", "$${", "\"${data}\"", "\"id\"", "\"input\"", "\"then\": [",
      "\"Variables\": {\"a\": \"${a}\"}", "\"bbox\": [1, 2, 3]", "\"bbox\": [3, 2, 1, 0]", "\"file\": \"../x.glb\"",
      "\"file\": \"/tmp/x.glb\"", std::string(1, '\0'), "\x01", "\xff\xfe", "\xc3\x28", std::string(200, '['),
      std::string(200, '{') + "\"a\":"};
  std::size_t runs = 0;
  for (const std::string& m : tg::test::mutants(s, 6000, 20261220, tokens, 1 << 16)) {
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(m.data()), m.size());
    ++runs;
  }
  EXPECT_EQ(runs, 6000u);
}
