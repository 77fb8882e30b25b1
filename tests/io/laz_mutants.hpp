#pragma once
// Damaged LAZ for the tests: what reading a file gives (its error), and deterministic mutants of
// seed files, each of which must decode or give an error naming the file, in bounded time.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"
#include "support/mutate.hpp"

namespace tg::test {

// The error of reading every point of `bytes` (a LAS or LAZ file) as `name`; empty when it reads.
inline std::string errorOfRead(const std::string& bytes, const std::string& name) {
  try {
    io::LasMemoryBytes m(bytes.data(), bytes.size());
    const io::LasHeader h = io::readLasHeader(m, name);
    (void)io::readLasPoints(m, h, io::LasReadOptions{}, name);
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

// 1,500 mutants of `seeds`: each decodes or gives an error naming the file, in bounded time.
inline void expectMutantsRejectedClearly(const std::vector<std::string>& seeds, std::uint64_t seed, const std::string& what) {
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t runs = 0, rejected = 0;
  for (const std::string& in : mutants(seeds, 1500, seed)) {
    ++runs;
    const std::string err = errorOfRead(in, "m.laz");
    if (!err.empty()) {
      ++rejected;
      EXPECT_NE(err.find("'m.laz'"), std::string::npos) << err;
    }
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[ mutants ] " << runs << " " << what << " inputs, " << rejected << " rejected, " << s << " s\n";
  EXPECT_GT(rejected, runs / 10);
  EXPECT_LT(s, 120.0);
}

}  // namespace tg::test
