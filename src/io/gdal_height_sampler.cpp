// The GDAL HeightSampler (io/gdal_height_sampler.hpp).
#include "io/gdal_height_sampler.hpp"

#include <gdal_priv.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <mutex>
#include <type_traits>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "io/gdal_util.hpp"

namespace tg::io {

namespace {

// Cells a side of the blocks of the NoData map the opening scan makes (GdalHeightSampler::scan).
constexpr int kNoDataBlock = 64;

// Reads every `stride`-th cell of a window (every cell in one RasterIO at stride 1, one per
// sampled row above), so the memory used is the window's samples whatever the raster's size.
// Dataset handles are pooled: a thread takes a free one (opened when none is free) for the time
// of one call, so threads decode in parallel (GDAL datasets are not thread-safe; the block cache
// is shared, keyed per handle: blocks on a border between two threads' tiles are decoded twice).
// The opening scan (scan()) counts the sentinels for the acquisition's warning and keeps, per
// block of kNoDataBlock cells, whether it holds a NoData cell (noDataIn).
class GdalHeightSampler final : public HeightSampler {
 public:
  explicit GdalHeightSampler(GdalSamplerSpec spec)
      : path_(std::move(spec.path)), driver_(std::move(spec.driver)), band_(spec.band), w_(spec.window), rule_(spec.rule),
        scale_(spec.scale), offset_(spec.offset), label_(std::move(spec.label)) {
    grid_ = spec.grid;
    crs_ = std::move(spec.crs);
    verticalUnit_ = spec.verticalUnit;
  }
  std::vector<float> sample(int col0, int row0, int stride, int nx, int ny) const override {
    std::vector<float> out(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), std::numeric_limits<float>::quiet_NaN());
    if (stride < 1 || nx <= 0 || ny <= 0) return out;
    // columns inside the grid: i in [ia, ib]; rows: j in [ja, jb]
    const long long s = stride;
    const auto inside = [&](int first, int n, int size, long long& lo, long long& hi) {
      lo = first >= 0 ? 0 : (-static_cast<long long>(first) + s - 1) / s;
      hi = std::min<long long>(n - 1, (static_cast<long long>(size) - 1 - first) >= 0 ? (size - 1 - first) / s : -1);
      return lo <= hi;
    };
    long long ia = 0, ib = 0, ja = 0, jb = 0;
    if (!inside(col0, nx, w_.w, ia, ib) || !inside(row0, ny, w_.h, ja, jb)) return out;
    const int c0 = static_cast<int>(col0 + ia * s), span = static_cast<int>((ib - ia) * s + 1);
    const int rows = stride == 1 ? static_cast<int>(jb - ja + 1) : 1;
    Lease lease(*this);
    GDALRasterBand* band = lease.ds->GetRasterBand(band_);
    if (band->GetRasterDataType() == GDT_Float32)  // read as it is stored: every value the same, half the bytes
      fill<float>(*band, out, c0, span, rows, row0, ja, jb, ia, ib, nx, s);
    else
      fill<double>(*band, out, c0, span, rows, row0, ja, jb, ia, ib, nx, s);
    return out;
  }

  // sample()'s rows ja..jb, columns ia..ib of the window's samples, read as T.
  template <class T>
  void fill(GDALRasterBand& band, std::vector<float>& out, int c0, int span, int rows, int row0, long long ja, long long jb, long long ia,
            long long ib, int nx, long long s) const {
    constexpr GDALDataType kType = std::is_same_v<T, float> ? GDT_Float32 : GDT_Float64;
    std::vector<T> buf(static_cast<std::size_t>(span) * static_cast<std::size_t>(rows));
    SentinelCounts seen;  // counted once, when the sampler was opened
    GdalErrorCapture cap;
    const auto read = [&](long long r, int n) {
      if (band.RasterIO(GF_Read, w_.col + c0, w_.row + static_cast<int>(r), span, n, buf.data(), span, n, kType, 0, 0, nullptr) != CE_None)
        throw Error(label_ + ": reading the raster failed: " + cap.message(), "check the file is complete");
    };
    if (s == 1) read(row0 + ja, rows);
    for (long long j = ja; j <= jb; ++j) {
      const T* row = buf.data();
      if (s == 1)
        row += static_cast<std::size_t>(j - ja) * static_cast<std::size_t>(span);
      else
        read(row0 + j * s, 1);
      float* dst = out.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(nx);
      for (long long i = ia; i <= ib; ++i) {
        const double x = row[static_cast<std::size_t>((i - ia) * s)];
        if (rule_.height(x, seen)) dst[i] = static_cast<float>(x * scale_ + offset_);
      }
    }
  }

  int noDataIn(int col0, int row0, int nx, int ny) const override {
    if (noData_.empty() || nx <= 0 || ny <= 0) return -1;
    if (col0 < 0 || row0 < 0 || col0 + nx > w_.w || row0 + ny > w_.h) return 1;  // cells outside the grid are NaN
    for (int by = row0 / kNoDataBlock; by <= (row0 + ny - 1) / kNoDataBlock; ++by)
      for (int bx = col0 / kNoDataBlock; bx <= (col0 + nx - 1) / kNoDataBlock; ++bx)
        if (noData_[static_cast<std::size_t>(by) * static_cast<std::size_t>(blocksX_) + static_cast<std::size_t>(bx)])
          return -1;  // a block with NoData: maybe outside the window, only a read tells
    return 0;
  }

  // One pass over the grid on `threads` threads, in pieces of 256 rows x 1024 columns (whole
  // 256-cell blocks, the common GeoTIFF tiling, so no block is decoded twice): the sentinels'
  // counts, and the NoData map.
  SentinelCounts scan(int threads) {
    blocksX_ = (w_.w + kNoDataBlock - 1) / kNoDataBlock;
    const int blocksY = (w_.h + kNoDataBlock - 1) / kNoDataBlock;
    constexpr int kRows = 4 * kNoDataBlock, kSpan = 16 * kNoDataBlock;
    const int strips = (w_.h + kRows - 1) / kRows, spans = (w_.w + kSpan - 1) / kSpan;
    std::vector<std::uint8_t> map(static_cast<std::size_t>(blocksX_) * static_cast<std::size_t>(blocksY), 0);
    std::mutex merged;
    SentinelCounts counts;
    parallelFor<NoState>(static_cast<std::size_t>(strips) * static_cast<std::size_t>(spans), threads, [&](std::size_t k, NoState&) {
      const int sy = static_cast<int>(k / static_cast<std::size_t>(spans)), sx = static_cast<int>(k % static_cast<std::size_t>(spans));
      const int r0 = sy * kRows, n = std::min(kRows, w_.h - r0);
      const int c0 = sx * kSpan, m = std::min(kSpan, w_.w - c0);
      SentinelCounts local;
      const auto mark = [&](const auto& buf) {
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < m; ++i)
            if (!rule_.height(double(buf[static_cast<std::size_t>(j) * static_cast<std::size_t>(m) + static_cast<std::size_t>(i)]), local))
              map[static_cast<std::size_t>((r0 + j) / kNoDataBlock) * static_cast<std::size_t>(blocksX_) +
                  static_cast<std::size_t>((c0 + i) / kNoDataBlock)] = 1;
      };
      Lease lease(*this);
      GDALRasterBand& band = *lease.ds->GetRasterBand(band_);
      GdalErrorCapture cap;
      const auto read = [&](auto& buf, GDALDataType type) {
        buf.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(m));
        if (band.RasterIO(GF_Read, w_.col + c0, w_.row + r0, m, n, buf.data(), m, n, type, 0, 0, nullptr) != CE_None)
          throw Error(label_ + ": reading the raster failed: " + cap.message(), "check the file is complete");
        mark(buf);
      };
      if (band.GetRasterDataType() == GDT_Float32) {
        std::vector<float> buf;
        read(buf, GDT_Float32);
      } else {
        std::vector<double> buf;
        read(buf, GDT_Float64);
      }
      std::lock_guard<std::mutex> lock(merged);
      counts.merge(local);
    });
    noData_ = std::move(map);
    return counts;
  }

 private:
  // A dataset handle taken from the pool for one call, given back after.
  struct Lease {
    explicit Lease(const GdalHeightSampler& s) : owner(s) {
      {
        std::lock_guard<std::mutex> lock(s.pool_);
        if (!s.free_.empty()) {
          ds = std::move(s.free_.back());
          s.free_.pop_back();
        }
      }
      if (!ds) ds = s.open();
    }
    ~Lease() {
      std::lock_guard<std::mutex> lock(owner.pool_);
      owner.free_.push_back(std::move(ds));
    }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    const GdalHeightSampler& owner;
    DatasetPtr ds;
  };
  DatasetPtr open() const {
    GdalErrorCapture cap;
    const char* allowed[] = {driver_.c_str(), nullptr};
    DatasetPtr ds(GDALDataset::Open(path_.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, driver_.empty() ? nullptr : allowed, nullptr, nullptr));
    if (!ds) throw Error(label_ + ": GDAL cannot reopen it: " + cap.message("unknown error"), "check the file was not moved or changed");
    return ds;
  }
  std::string path_, driver_;
  int band_;
  GdalSamplerSpec::Window w_;
  CellRule rule_;
  double scale_, offset_;
  std::string label_;
  mutable std::mutex pool_;
  mutable std::vector<DatasetPtr> free_;
  std::vector<std::uint8_t> noData_;  // per block: 1 = holds a NoData cell; empty = no scan
  int blocksX_ = 0;
};

}  // namespace

std::shared_ptr<HeightSampler> makeGdalHeightSampler(GdalSamplerSpec spec, SentinelCounts* scan) {
  auto s = std::make_shared<GdalHeightSampler>(std::move(spec));
  if (scan) *scan = s->scan(0);
  return s;
}

}  // namespace tg::io
