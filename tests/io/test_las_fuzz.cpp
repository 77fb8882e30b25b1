// Fuzz regression (runs in ctest with the normal compiler): the libFuzzer entry point of
// fuzz_las.cpp fed thousands of deterministic mutations of real LAS headers (every shared LAS
// file cut to a few hundred points, small LAZ files (layered ones cut from the IGN file, LASzip
// 1.x and format 5 ones made by the tests' encoder), plus
// hand-built LAS 1.4 files of formats 6-10 with EVLRs):
// bit flips, truncations, huge counts and offsets, zero/short/huge record lengths, broken VLR
// lengths. It must never crash (the test would die), and no single allocation may exceed what
// the input size can back (tracked by a replaced operator new while the loop runs).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <random>

#include "core/diagnostics.hpp"
#include "io/las_header.hpp"
#include "io/las_reader.hpp"
#include "las_test_helpers.hpp"
#include "laz_pointwise_encoder.hpp"
#include "laz_test_helpers.hpp"
#include "support/support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

// The replaced operator new is left out under AddressSanitizer: ASan owns new/delete there (and
// libraries' allocations would be freed through ours); ASan itself then reports any allocation
// too large for the machine, and the libFuzzer target runs with -malloc_limit_mb.
#if defined(__SANITIZE_ADDRESS__)
#define TG_TRACK_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TG_TRACK_ALLOCATIONS 0
#endif
#endif
#ifndef TG_TRACK_ALLOCATIONS
#define TG_TRACK_ALLOCATIONS 1
#endif

namespace {
std::atomic<bool> gTrack{false};
std::atomic<std::size_t> gLargest{0};
#if TG_TRACK_ALLOCATIONS
void* allocate(std::size_t n) {
  if (gTrack.load(std::memory_order_relaxed)) {
    std::size_t cur = gLargest.load(std::memory_order_relaxed);
    while (n > cur && !gLargest.compare_exchange_weak(cur, n)) {
    }
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
#endif
}  // namespace

#if TG_TRACK_ALLOCATIONS
void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif

namespace tg::test {
namespace {

// A valid file: the header and VLRs of `path`, its first `keep` records, counts patched to match.
std::string cutLas(const std::filesystem::path& path, std::uint64_t keep) {
  const std::string full = readFile(path);
  std::uint32_t pointOffset = 0;
  std::uint16_t recordLength = 0;
  std::memcpy(&pointOffset, full.data() + 96, 4);
  std::memcpy(&recordLength, full.data() + 105, 2);
  std::string s = full.substr(0, pointOffset + keep * recordLength);
  if (static_cast<unsigned char>(s[104]) < 6) LasBuilder::put<std::uint32_t>(s, 107, static_cast<std::uint32_t>(keep));
  if (s[25] >= 4) {
    LasBuilder::put<std::uint64_t>(s, 235, 0);  // the cut drops any EVLR
    LasBuilder::put<std::uint32_t>(s, 243, 0);
    LasBuilder::put<std::uint64_t>(s, 247, keep);
  }
  return s;
}

std::string built14(int format) {
  LasBuilder b;
  b.format = format;
  static constexpr std::uint16_t sizes[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  b.recordLength = static_cast<std::uint16_t>(sizes[format] + 3);
  std::mt19937 rng(static_cast<unsigned>(format));
  for (int i = 0; i < 40; ++i) {
    std::string r(b.recordLength, '\0');
    for (auto& c : r) c = static_cast<char>(rng());
    b.records.push_back(r);
  }
  b.vlrs.push_back({"LASF_Projection", 34735, std::string("\1\0\1\0\0\0\1\0\x00\x0c\0\0\1\0\x6a\x08", 16), false});
  b.vlrs.push_back({"LASF_Spec", 4, std::string(192, '\0'), false});
  b.vlrs.push_back({"LASF_Projection", 2112, "PROJCS[\"x\"]", true});
  return b.build();
}

// Layered LAZ (format 8, extra bytes): small cuts of the IGN file (laz_test_helpers.hpp).
std::vector<std::string> layeredSeeds() {
  auto p = sharedData("ign_lidarhd/lidarhd_870000_6618000_subset.laz");
  if (!p) return {};
  const std::string ign = readFile(*p);
  return {cutLayered(ign, 300).laz, cutLayered(ign, 30, 1).laz};
}

// Each seed reads every point; with TG_FUZZ_SEED_DIR set, the seeds are written there for the
// libFuzzer corpus (scripts/fuzz.sh) as <prefix><i>.laz.
void expectSeedsReadAndWrite(const std::vector<std::string>& seeds, const std::string& prefix) {
  for (const std::string& s : seeds) {
    io::LasMemoryBytes m(s.data(), s.size());
    const io::LasHeader h = io::readLasHeader(m, "seed.laz");
    EXPECT_EQ(io::readLasPoints(m, h, {}, "seed.laz").size(), h.pointCount);
  }
  if (const char* dir = std::getenv("TG_FUZZ_SEED_DIR")) {
    std::filesystem::create_directories(dir);
    for (std::size_t i = 0; i < seeds.size(); ++i)
      std::ofstream(std::filesystem::path(dir) / (prefix + std::to_string(i) + ".laz"), std::ios::binary) << seeds[i];
  }
}

// The layered seeds (cuts of the IGN file).
TEST(LasFuzz, LayeredSeedsForTheCorpus) {
  const std::vector<std::string> layered = layeredSeeds();
  if (layered.empty()) GTEST_SKIP() << "ign_lidarhd/lidarhd_870000_6618000_subset.laz not in the shared data";
  expectSeedsReadAndWrite(layered, "layered");
}

// The point-wise seeds of LASzip 1.x and format 5 (laz_pointwise_encoder.hpp).
TEST(LasFuzz, PointwiseSeedsForTheCorpus) {
  const std::vector<std::string> seeds = pointwiseSeeds();
  if (seeds.empty()) GTEST_SKIP() << "laz_samples not in the shared data";
  expectSeedsReadAndWrite(seeds, "pointwise");
}

struct Field {
  std::size_t offset, size;
};

TEST(LasFuzz, MutatedHeadersNeverCrashOrOverAllocate) {
  std::vector<std::string> seeds;
  for (const char* f : {"autzen/autzen_trim.las", "delft/ahn3_cropped_1.las", "ign_lidarhd/lidarhd_870000_6618000_subset.las",
                        "ign_stbarth/St_Barth_RGAF09_UTM20N_IGN_1988_SB_subset_100m.las", "las_warsaw/warsaw_small.las",
                        "las_quebec/topography_mtm7.las", "las_liberty/statue_of_liberty_utm18n.las",
                        "las_geographic/epsg_4326.las"})
    if (auto p = sharedData(f)) seeds.push_back(cutLas(*p, 150));
  // LAZ (point formats 0-3, extra bytes, LAS 1.4 header), whole: the chunk table is at the end.
  for (const char* f : {"laz_samples/point10.las.laz", "laz_samples/point-color-time.las.laz", "laz_samples/extrabytes.laz",
                        "laz_samples/point-time-1.4.las.laz"})
    if (auto p = sharedData(f)) seeds.push_back(readFile(*p));
  const std::vector<std::string> layered = layeredSeeds();
  seeds.insert(seeds.end(), layered.begin(), layered.end());
  // LASzip 1.x (version-1 items, unchunked or chunked) and format 5 with wave packets, small
  const std::vector<std::string> pointwise = pointwiseSeeds();
  seeds.insert(seeds.end(), pointwise.begin(), pointwise.end());
  for (int format = 0; format <= 10; ++format) {
    if (format < 6) {
      LasBuilder b;
      b.minor = format < 4 ? 2 : 3;
      b.format = format;
      static constexpr std::uint16_t sizes[] = {20, 28, 26, 34, 57, 63};
      b.recordLength = sizes[format];
      b.records.assign(30, std::string(sizes[format], '\x11'));
      seeds.push_back(b.build());
    } else {
      seeds.push_back(built14(format));
    }
  }
  // Header fields worth setting to extreme values (offset, size in bytes).
  const std::vector<Field> fields = {{6, 2},   {24, 1},  {25, 1},  {94, 2},  {96, 4},  {100, 4}, {104, 1}, {105, 2},
                                     {107, 4}, {131, 8}, {139, 8}, {155, 8}, {179, 8}, {187, 8}, {235, 8}, {243, 4},
                                     {247, 8}, {227, 54}, {229, 16}, {245, 2}, {247, 2}};
  std::mt19937_64 rng(20240607);
  std::size_t runs = 0, accepted = 0, largestRatioInput = 0;
  double worstRatio = 0;
  const auto feed = [&](const std::string& in) {
    ++runs;
    try {
      io::LasMemoryBytes m(in.data(), in.size());
      (void)io::readLasHeader(m, "x");
      ++accepted;
    } catch (const Error&) {
    }
    gLargest = 0;
    gTrack = true;
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(in.data()), in.size());
    gTrack = false;
    // Allowed: a few times the input (output arrays, one decoded chunk) plus fixed buffers
    // (a VLR body is at most 64 KiB).
    const double ratio = static_cast<double>(gLargest.load()) / static_cast<double>(8 * in.size() + (1u << 17));
    if (ratio > worstRatio) {
      worstRatio = ratio;
      largestRatioInput = in.size();
    }
  };
  const std::vector<std::uint64_t> extremes = {0, 1, 2, 19, 20, 226, 227, 375, 0x7f, 0x80, 0xff, 0xffff, 0x7fffffff,
                                               0xffffffff, std::numeric_limits<std::uint64_t>::max(),
                                               std::numeric_limits<std::uint64_t>::max() / 2};
  for (const std::string& seed : seeds) {
    feed(seed);
    // Every truncation of the header region, and some of the points.
    for (std::size_t n = 0; n < std::min<std::size_t>(seed.size(), 420); n += 3) feed(seed.substr(0, n));
    for (int i = 0; i < 20; ++i) feed(seed.substr(0, rng() % seed.size()));
    // Extreme values in each header field, alone and with the file size patched in.
    for (const Field& f : fields)
      for (std::uint64_t v : extremes) {
        std::string s = seed;
        for (std::size_t k = 0; k < f.size && f.offset + k < s.size(); ++k) s[f.offset + k] = static_cast<char>((v >> (8 * (k % 8))) & 0xff);
        feed(s);
      }
    for (std::uint64_t delta : {0ull, 1ull, 54ull, 60ull}) {  // offsets pointing at or past the end
      for (std::size_t off : {std::size_t{96}, std::size_t{235}}) {
        std::string s = seed;
        const std::uint64_t v = s.size() - std::min<std::uint64_t>(s.size(), delta);
        LasBuilder::put<std::uint32_t>(s, off, static_cast<std::uint32_t>(v));
        feed(s);
      }
    }
    // Random bit flips (mostly in the header and VLRs) and byte runs.
    for (int i = 0; i < 250; ++i) {
      std::string s = seed;
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int k = 0; k < flips; ++k) {
        const std::size_t limit = (rng() % 4 != 0) ? std::min<std::size_t>(s.size(), 600) : s.size();
        const std::size_t at = rng() % limit;
        s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8)));
      }
      if (rng() % 5 == 0) {
        const std::size_t at = rng() % s.size();
        const std::size_t len = std::min<std::size_t>(s.size() - at, 1 + rng() % 16);
        for (std::size_t k = 0; k < len; ++k) s[at + k] = (rng() & 1) ? '\xff' : '\0';
      }
      if (rng() % 7 == 0) s.resize(rng() % (s.size() + 1));
      feed(s);
    }
  }
  std::cout << "[ fuzz ] " << runs << " inputs, " << accepted << " with a readable header; largest allocation "
            << worstRatio << " of the allowed bound (input " << largestRatioInput << " bytes)\n";
  EXPECT_GT(runs, 4000u);
  EXPECT_GT(accepted, runs / 10);  // the mutations reach the point reader, not only the signature check
  EXPECT_LE(worstRatio, 1.0);
  if (!TG_TRACK_ALLOCATIONS) std::cout << "[ fuzz ] allocation sizes not tracked under AddressSanitizer\n";
}

}  // namespace
}  // namespace tg::test
