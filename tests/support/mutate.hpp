#pragma once
// Deterministic mutations for the fuzz regressions (tests/*/test_*_fuzz.cpp): the inputs a short
// libFuzzer run would try first, reproducible in ctest with the normal compiler.
#include <cstdint>
#include <string>
#include <vector>

namespace tg::test {

// `count` mutants of `seeds` (each seed itself first): bit flips, byte overwrites, truncations,
// removed, duplicated and swapped spans, and `tokens` inserted or overwritten at random places
// (for text formats: brackets, quotes, huge numbers, NUL, variable syntax...). Same arguments,
// same mutants. Each mutant is at most `maxSize` bytes.
std::vector<std::string> mutants(const std::vector<std::string>& seeds, std::size_t count, std::uint64_t seed,
                                 const std::vector<std::string>& tokens = {}, std::size_t maxSize = 1 << 20);

}  // namespace tg::test
