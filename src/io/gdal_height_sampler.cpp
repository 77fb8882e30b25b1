// The GDAL HeightSampler (io/gdal_height_sampler.hpp).
#include "io/gdal_height_sampler.hpp"

#include <gdal_priv.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <list>
#include <mutex>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "core/diagnostics.hpp"
#include "core/parallel.hpp"
#include "io/gdal_util.hpp"

namespace tg::io {

namespace {

// Cells are read block by block (the band's own blocks: one GDAL decode each) into a cache of
// decoded blocks shared by every thread (at most kCacheBytes): each block is decoded once while
// it stays cached, whichever thread asks first (GDAL's own block cache is keyed per dataset
// handle, so two threads' handles would decode the blocks on their tiles' shared border twice).
// Dataset handles are pooled: a thread takes a free one (opened when none is free) for the time
// of one block read, so threads decode in parallel (GDAL datasets are not thread-safe).
// The sentinels are counted as the blocks are decoded, each block once (a block evicted and
// decoded again is not counted again), for the acquisition's warning (warnAboutReads): no pass
// over the whole raster before the first window is read, which on a 50 km DEM cost a fifth of a
// tileset build (docs/tiles.md).
class GdalHeightSampler final : public HeightSampler {
 public:
  explicit GdalHeightSampler(GdalSamplerSpec spec)
      : path_(std::move(spec.path)), driver_(std::move(spec.driver)), band_(spec.band), w_(spec.window), rule_(spec.rule),
        scale_(spec.scale), offset_(spec.offset), label_(std::move(spec.label)), bandW_(spec.bandWidth), bandH_(spec.bandHeight) {
    grid_ = spec.grid;
    crs_ = std::move(spec.crs);
    verticalUnit_ = spec.verticalUnit;
    // the band's blocks, unless they are strips or huge: then 256 x 256 pieces
    bw_ = spec.blockWidth;
    bh_ = spec.blockHeight;
    if (bw_ < 16 || bh_ < 16 || std::int64_t(bw_) * bh_ > (1 << 20)) bw_ = bh_ = 256;
    capacity_ = std::max<std::size_t>(16, kCacheBytes / (std::size_t(bw_) * std::size_t(bh_) * sizeof(float)));
    counted_.assign(std::size_t((bandW_ + bw_ - 1) / bw_) * std::size_t((bandH_ + bh_ - 1) / bh_), 0);
    warn_ = std::move(spec.warnSentinels);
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
    // in band coordinates: sample i is band column bc0 + i * s, sample j band row br0 + j * s
    const long long bc0 = static_cast<long long>(w_.col) + col0, br0 = static_cast<long long>(w_.row) + row0;
    const auto ceilDiv = [](long long a, long long d) { return a >= 0 ? (a + d - 1) / d : -((-a) / d); };
    const auto floorDiv = [](long long a, long long d) { return a >= 0 ? a / d : -((-a + d - 1) / d); };
    for (long long by = (br0 + ja * s) / bh_; by <= (br0 + jb * s) / bh_; ++by) {
      const long long jlo = std::max(ja, ceilDiv(by * bh_ - br0, s)), jhi = std::min(jb, floorDiv((by + 1) * bh_ - 1 - br0, s));
      if (jlo > jhi) continue;
      for (long long bx = (bc0 + ia * s) / bw_; bx <= (bc0 + ib * s) / bw_; ++bx) {
        const long long ilo = std::max(ia, ceilDiv(bx * bw_ - bc0, s)), ihi = std::min(ib, floorDiv((bx + 1) * bw_ - 1 - bc0, s));
        if (ilo > ihi) continue;
        const std::shared_ptr<const Block> blk = block(static_cast<int>(bx), static_cast<int>(by));
        for (long long j = jlo; j <= jhi; ++j) {
          const float* src = blk->z.data() + static_cast<std::size_t>(br0 + j * s - by * bh_) * static_cast<std::size_t>(blk->width);
          float* dst = out.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(nx);
          for (long long i = ilo; i <= ihi; ++i) dst[i] = src[bc0 + i * s - bx * bw_];
        }
      }
    }
    return out;
  }

  void warnAboutReads(Diagnostics& diags) const override {
    SentinelCounts counts;
    {
      std::lock_guard<std::mutex> lock(countMutex_);
      counts = counts_;
    }
    if (warn_ && !counts.empty()) warn_(counts, diags);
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
  // A decoded block: heights (NaN for NoData and sentinels), row-major, `width` cells a row.
  struct Block {
    std::mutex m;
    bool ready = false;
    int width = 0;
    std::vector<float> z;
  };
  static constexpr std::size_t kCacheBytes = std::size_t(96) << 20;

  // Block (bx, by) of the band, decoded (by this thread, or waited for when another is at it).
  std::shared_ptr<const Block> block(int bx, int by) const {
    const std::int64_t key = std::int64_t(by) * ((bandW_ + bw_ - 1) / bw_) + bx;
    std::shared_ptr<Block> b;
    {
      std::lock_guard<std::mutex> lock(cacheMutex_);
      auto it = index_.find(key);
      if (it != index_.end()) {
        lru_.splice(lru_.begin(), lru_, it->second);
        b = it->second->second;
      } else {
        b = std::make_shared<Block>();
        lru_.emplace_front(key, b);
        index_[key] = lru_.begin();
        while (lru_.size() > capacity_) {  // users still hold theirs (shared_ptr)
          index_.erase(lru_.back().first);
          lru_.pop_back();
        }
      }
    }
    std::lock_guard<std::mutex> lock(b->m);
    if (!b->ready) {
      const int x0 = bx * bw_, y0 = by * bh_, n = std::min(bw_, bandW_ - x0), rows = std::min(bh_, bandH_ - y0);
      Lease lease(*this);
      GDALRasterBand& band = *lease.ds->GetRasterBand(band_);
      b->z.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(rows), std::numeric_limits<float>::quiet_NaN());
      // the sentinels of the window's cells, counted the first time the block is decoded
      const int c0 = std::max(0, w_.col - x0), c1 = std::min(n, w_.col + w_.w - x0);
      const int r0 = std::max(0, w_.row - y0), r1 = std::min(rows, w_.row + w_.h - y0);
      SentinelCounts seen, outside;
      const auto decode = [&](auto& buf, GDALDataType type) {
        buf.resize(b->z.size());
        GdalErrorCapture cap;
        if (band.RasterIO(GF_Read, x0, y0, n, rows, buf.data(), n, rows, type, 0, 0, nullptr) != CE_None)
          throw Error(label_ + ": reading the raster failed: " + cap.message(), "check the file is complete");
        for (int j = 0; j < rows; ++j) {
          const bool rowIn = j >= r0 && j < r1;
          for (int i = 0; i < n; ++i) {
            const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i);
            const double x = buf[k];
            if (rule_.height(x, rowIn && i >= c0 && i < c1 ? seen : outside)) b->z[k] = static_cast<float>(x * scale_ + offset_);
          }
        }
      };
      if (band.GetRasterDataType() == GDT_Float32) {  // read as stored: every value the same, half the bytes
        std::vector<float> buf;
        decode(buf, GDT_Float32);
      } else {
        std::vector<double> buf;
        decode(buf, GDT_Float64);
      }
      b->width = n;
      b->ready = true;
      std::lock_guard<std::mutex> count(countMutex_);
      if (!counted_[static_cast<std::size_t>(key)]) {
        counted_[static_cast<std::size_t>(key)] = 1;
        counts_.merge(seen);
      }
    }
    return b;
  }

  std::string path_, driver_;
  int band_;
  GdalSamplerSpec::Window w_;
  CellRule rule_;
  double scale_, offset_;
  std::string label_;
  mutable std::mutex pool_;
  mutable std::vector<DatasetPtr> free_;
  std::function<void(const SentinelCounts&, Diagnostics&)> warn_;
  mutable std::mutex countMutex_;
  mutable std::vector<std::uint8_t> counted_;  // per cache block: its sentinels are in counts_
  mutable SentinelCounts counts_;
  int bandW_, bandH_, bw_ = 256, bh_ = 256;  // the band's size and its (cache) blocks' size
  std::size_t capacity_ = 16;                // blocks the cache holds
  mutable std::mutex cacheMutex_;
  mutable std::list<std::pair<std::int64_t, std::shared_ptr<Block>>> lru_;  // most recent first
  mutable std::unordered_map<std::int64_t, std::list<std::pair<std::int64_t, std::shared_ptr<Block>>>::iterator> index_;
};

}  // namespace

std::shared_ptr<HeightSampler> makeGdalHeightSampler(GdalSamplerSpec spec) { return std::make_shared<GdalHeightSampler>(std::move(spec)); }

}  // namespace tg::io
