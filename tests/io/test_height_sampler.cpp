// The windowed GDAL elevation sampler (io/gdal_height_sampler.hpp, through openElevationSampler):
// its samples are the file's cells at any stride, inside or across the grid's borders, from
// several threads at once (pooled dataset handles); it reads nothing when it opens, and counts the
// sentinel cells as they are read, each once.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <thread>

#include "io_test_helpers.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

constexpr int kCols = 300, kRows = 200;
constexpr int kNoDataCol = 150, kNoDataRow = 10;   // the declared NoData (-9999)
constexpr int kSentinelCol = 5, kSentinelRow = 190;  // an undeclared sentinel (-32768)

double height(int c, int r) { return 100.0 + 0.5 * c + 0.25 * r; }  // exact in float

fs::path grid() {
  static const fs::path p = [] {
    const fs::path f = test::scratchDir("height_sampler") / "dem.asc";
    std::ofstream o(f);
    o << "ncols " << kCols << "\nnrows " << kRows << "\nxllcorner 1000\nyllcorner 5000\ncellsize 2\nNODATA_value -9999\n";
    for (int r = 0; r < kRows; ++r) {
      for (int c = 0; c < kCols; ++c) {
        if (c == kNoDataCol && r == kNoDataRow) o << "-9999 ";
        else if (c == kSentinelCol && r == kSentinelRow) o << "-32768 ";
        else o << height(c, r) << ' ';
      }
      o << '\n';
    }
    return f;
  }();
  return p;
}

// The same cells as a GeoTIFF of 16 x 16 blocks (19 x 13 of them): windows and strides that cut
// across many blocks of the sampler's cache of decoded blocks. (Eviction is not reached here: the
// cache holds 96 MiB of blocks.)
fs::path tiled() {
  static const fs::path p = [] {
    const fs::path f = grid().parent_path() / "dem16.tif";
    test::runOk({"gdal_translate", "-q", "-ot", "Float32", "-co", "TILED=YES", "-co", "BLOCKXSIZE=16", "-co", "BLOCKYSIZE=16",
                 grid().string(), f.string()});
    return f;
  }();
  return p;
}

std::shared_ptr<HeightSampler> open(Diagnostics* warnings, const fs::path& file = grid()) {
  std::string whyNot;
  auto s = openElevationSampler(test::acquisition("Dem", "H"), test::localSource("Dem", file, "EPSG:2154"), &whyNot, warnings);
  EXPECT_TRUE(s) << whyNot;
  return s;
}

// The expected sample: NaN outside the grid and at both NoData cells.
double expected(int c, int r) {
  if (c < 0 || r < 0 || c >= kCols || r >= kRows) return NAN;
  if ((c == kNoDataCol && r == kNoDataRow) || (c == kSentinelCol && r == kSentinelRow)) return NAN;
  return height(c, r);
}

void expectWindow(const HeightSampler& s, int col0, int row0, int stride, int nx, int ny) {
  const std::vector<float> z = s.sample(col0, row0, stride, nx, ny);
  ASSERT_EQ(z.size(), std::size_t(nx) * std::size_t(ny));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double e = expected(col0 + i * stride, row0 + j * stride);
      const float v = z[std::size_t(j) * std::size_t(nx) + std::size_t(i)];
      if (std::isnan(e)) ASSERT_TRUE(std::isnan(v)) << "cell " << col0 + i * stride << ", " << row0 + j * stride;
      else ASSERT_EQ(double(v), e) << "cell " << col0 + i * stride << ", " << row0 + j * stride << " stride " << stride;
    }
}

}  // namespace

TEST(HeightSampler, SamplesAreTheCellsAtEveryStrideAcrossTheBorders) {
  for (const fs::path& f : {grid(), tiled()}) {
  SCOPED_TRACE(f.filename().string());
  const auto s = open(nullptr, f);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->grid().width, kCols);
  expectWindow(*s, 0, 0, 1, kCols, kRows);
  expectWindow(*s, 140, 5, 1, 20, 10);    // around the NoData cell
  expectWindow(*s, -7, -3, 1, 30, 12);    // across the north-west corner
  expectWindow(*s, 290, 195, 1, 20, 20);  // across the south-east corner
  expectWindow(*s, -5, -5, 3, 110, 70);   // a coarse level: every 3rd cell
  expectWindow(*s, 1, 2, 4, 75, 50);
  expectWindow(*s, 400, 0, 1, 5, 5);      // wholly outside: NaN
  }
}

TEST(HeightSampler, ThreadsReadAtOnceAndGetTheSameCells) {
  const auto s = open(nullptr, tiled());
  ASSERT_TRUE(s);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int k = 0; k < 20; ++k) expectWindow(*s, (t * 37 + k * 11) % 250, (t * 23 + k * 7) % 150, 1 + (k % 3), 40, 40);
    });
  for (auto& t : threads) t.join();
}

TEST(HeightSampler, SentinelsAreCountedOnceAsTheirCellsAreRead) {
  for (const fs::path& f : {grid(), tiled()}) {
    SCOPED_TRACE(f.filename().string());
    Diagnostics opened;
    const auto s = open(&opened, f);
    ASSERT_TRUE(s);
    EXPECT_TRUE(opened.items().empty()) << "nothing is read when the sampler opens: " << opened.format();
    Diagnostics none;
    expectWindow(*s, 260, 0, 1, 40, 100);  // blocks away from the sentinel (the .asc is read in 256-cell pieces)
    s->warnAboutReads(none);
    EXPECT_TRUE(none.items().empty()) << none.format();
    // the sentinel's cell read many times over (windows, strides, threads): one cell
    std::vector<std::thread> threads;
    for (int t = 0; t < 3; ++t)
      threads.emplace_back([&] {
        expectWindow(*s, 0, 150, 1, 40, 50);
        expectWindow(*s, 1, 2, 4, 75, 50);
      });
    for (auto& t : threads) t.join();
    expectWindow(*s, 0, 0, 1, kCols, kRows);
    Diagnostics read;
    s->warnAboutReads(read);
    ASSERT_EQ(read.items().size(), 1u) << read.format();
    EXPECT_NE(read.items().front().message.find("1 cell holds -32768"), std::string::npos) << read.items().front().format();
    // without a place for warnings, none is made
    const auto quiet = open(nullptr, f);
    expectWindow(*quiet, 0, 0, 1, kCols, kRows);
    Diagnostics dropped;
    quiet->warnAboutReads(dropped);
    EXPECT_TRUE(dropped.items().empty());
  }
}
