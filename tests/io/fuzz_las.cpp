// libFuzzer entry point for the LAS header and point reader (io/las_header.hpp, io/las_reader.hpp),
// LAZ included (io/laz_decoder.hpp).
//
// The same function is called by the ctest regression test_las (LasFuzz.*, built with the normal
// compiler on thousands of deterministic mutations of real headers), and by the optional libFuzzer
// target `fuzz_las` (clang only):
//
//   CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
//       -DTG_FUZZ=ON -DTG_SANITIZE=ON -DTG_WERROR=OFF        (one command line)
//   cmake --build build/fuzz --target fuzz_las
//   build/fuzz/tests/io/fuzz_las -max_len=65536 -rss_limit_mb=512 -max_total_time=300 CORPUS_DIR
//
// A seed corpus: the first 16 KiB of each shared LAS file (`head -c 16384 f.las > CORPUS_DIR/f`).
// The contract checked: any input either throws tg::Error or gives a cloud of at most the
// header's (file-size-capped) point count with consistent arrays; never a crash, hang, or an
// allocation the input size cannot back (libFuzzer's -rss_limit_mb / -malloc_limit_mb enforce it).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/diagnostics.hpp"
#include "io/las_reader.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

void readAll(tg::io::LasBytes& bytes, const tg::io::LasHeader& h, const tg::io::LasReadOptions& o) {
  tg::io::LasReadStats st;
  const tg::PointCloud pc = tg::io::readLasPoints(bytes, h, o, "fuzz.las", &st);
  const std::size_t n = pc.size();
  check(n <= h.pointCount && st.records <= h.pointCount);
  check(h.compressed || h.pointCount <= bytes.size() / h.recordLength);  // LAZ: bounded by its chunk table
  check(pc.y.size() == n && pc.z.size() == n && pc.classification.size() == n && pc.intensity.size() == n);
  check(pc.r.empty() || (pc.r.size() == n && pc.g.size() == n && pc.b.size() == n));
  check(st.otherClass + st.outside + st.thinned + st.failedTransform + n == st.records);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tg::io::LasMemoryBytes bytes(data, size);
  try {
    const tg::io::LasHeader h = tg::io::readLasHeader(bytes, "fuzz.las");
    tg::io::LasReadOptions all;
    all.chunkPoints = 61;  // several chunks even for small inputs
    readAll(bytes, h, all);
    tg::io::LasReadOptions some;
    some.keepClass.fill(false);
    some.keepClass[2] = some.keepClass[9] = true;
    some.thin = 3;
    some.bbox = h.extent;
    readAll(bytes, h, some);
  } catch (const tg::Error&) {
    // rejected input: fine
  }
  return 0;
}
