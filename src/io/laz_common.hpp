#pragma once
// Small pieces shared by the LASzip item decompressors of versions 2 (point-wise, laz_items.cpp)
// and 3 (layered, laz_point14.cpp, laz_items14.cpp), after the LASzip specification (Isenburg
// 2013; LASzip/design/specification.rst): little-endian loads and stores, the running median of
// the last 5 coordinate differences, symbol models created on first use per context, and the
// return-number context tables.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <memory>

#include "io/arith_decoder.hpp"

namespace tg::io::laz {

template <typename T>
T ld(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // LAS is little-endian, as is every target
  return v;
}
template <typename T>
void st(unsigned char* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

// Running median of the last 5 values (LASzip's "StreamingMedian5"): values kept sorted, the
// insertion side alternating so that the window stays centred. Starts as five zeros. Each add
// drops one end (the largest while high_, else the smallest) and inserts x among the other four;
// high_ then says whether x went below the median. Written with min/max (no data-dependent
// branches: the comparisons are unpredictable), the same values as the branchy insertion.
class Median5 {
 public:
  [[nodiscard]] std::int32_t get() const { return v_[2]; }
  void add(std::int32_t x) {
    auto& v = v_;
    // the four kept, sorted: v[0..3] (largest dropped, o = 0) or v[1..4] (smallest dropped, o = 1),
    // picked by index (a select on high_ compiles to a branch)
    const std::size_t o = high_ ? 0 : 1;
    const std::int32_t a0 = v[o], a1 = v[o + 1], a2 = v[o + 2], a3 = v[o + 3];
    high_ = static_cast<std::int64_t>(x) < static_cast<std::int64_t>(v[2]) + static_cast<std::int64_t>(o);  // x < v[2], or x <= v[2]
    v[0] = lo(a0, x);
    v[1] = hi(a0, lo(a1, x));
    v[2] = hi(a1, lo(a2, x));
    v[3] = hi(a2, lo(a3, x));
    v[4] = hi(a3, x);
  }

 private:
  // min and max by masks: GCC compiles std::min/std::max chains here into branches
  static std::int32_t lo(std::int32_t a, std::int32_t b) {
    const std::int64_t d = std::int64_t{a} - b;
    return static_cast<std::int32_t>(b + (d & (d >> 63)));
  }
  static std::int32_t hi(std::int32_t a, std::int32_t b) {
    const std::int64_t d = std::int64_t{a} - b;
    return static_cast<std::int32_t>(a - (d & (d >> 63)));
  }
  std::array<std::int32_t, 5> v_{};
  bool high_ = true;
};

// `N` symbol models of `symbols` symbols each, indexed by a context (e.g. the previous value),
// each created fresh on its first use.
template <std::size_t N>
class LazyModels {
 public:
  explicit LazyModels(std::uint32_t symbols) : symbols_(symbols) {}
  SymbolModel& at(std::size_t context) {
    auto& m = models_[context];
    if (!m) m = std::make_unique<SymbolModel>(symbols_);
    return *m;
  }

 private:
  std::uint32_t symbols_;
  std::array<std::unique_ptr<SymbolModel>, N> models_;
};

// Even part of a bit count, capped: the x/y/z context step of POINT10 and POINT14.
inline std::uint32_t evenFloor(std::uint32_t k, std::uint32_t cap) { return k < cap ? (k & ~1u) : cap; }

// POINT14 (layered): the x/y context m of a (number of returns n, return number r) pair (LASzip's
// 6-context map, which also separates the combinations of files numbering from 0 or swapping r
// and n).
inline constexpr std::uint8_t kReturnMap6[16][16] = {
    {0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5}, {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
    {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3}, {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5}};

// z context: the penetration level |n - r|, capped at 7.
inline constexpr std::uint32_t returnLevel(std::uint32_t n, std::uint32_t r) { return n > r ? std::min(n - r, 7u) : std::min(r - n, 7u); }

}  // namespace tg::io::laz
