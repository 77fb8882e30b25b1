// libFuzzer entry point for the description language: parseScene (JSON, variables, Listing 1
// aliases) then validateScene against the test catalog (tests/scene/test_catalog.hpp: no GDAL, no
// file is opened).
//
// Called by the ctest regression SceneFuzz.* (test_scene_fuzz.cpp: deterministic mutations of
// every description under tests/scene and examples/), and by the libFuzzer target `fuzz_scene`
// (clang only, -DTG_FUZZ=ON; scripts/fuzz.sh runs it for a bounded time on the kept corpus
// tests/fuzz/scene plus those descriptions).
//
// The contract: any bytes give a Scene and diagnostics, never an exception, a crash or a hang;
// every error says what is wrong; the same text gives the same diagnostics.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/diagnostics.hpp"
#include "scene/parse.hpp"
#include "test_catalog.hpp"

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}

std::size_t parseAndValidate(const std::string& text) {
  static const tg::Catalog catalog = tg::test::testCatalog();
  tg::Diagnostics diags;
  const tg::Scene scene = tg::parseScene(text, "fuzz.json", diags);
  if (!diags.hasErrors()) tg::validateScene(scene, catalog, diags);
  for (const auto& d : diags.items()) check(!d.message.empty());
  return diags.items().size();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const std::size_t n = parseAndValidate(text);
    check(parseAndValidate(text) == n);
  } catch (...) {
    std::abort();  // the language reports problems as diagnostics, never by throwing
  }
  return 0;
}
