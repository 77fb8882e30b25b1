#pragma once
// Small pieces shared by the LASzip item decompressors of versions 2 (point-wise, laz_items.cpp)
// and 3 (layered, laz_point14.cpp, laz_items14.cpp), after the LASzip specification (Isenburg
// 2013; LASzip/design/specification.rst): little-endian loads and stores, the running median of
// the last 5 coordinate differences, symbol models created on first use per context, and the
// return-number context tables.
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
// insertion side alternating so that the window stays centred. Starts as five zeros.
class Median5 {
 public:
  [[nodiscard]] std::int32_t get() const { return v_[2]; }
  void add(std::int32_t x) {
    if (high_) addHigh(x);
    else addLow(x);
  }

 private:
  void addHigh(std::int32_t x) {
    auto& v = v_;
    if (x < v[2]) {
      v[4] = v[3];
      v[3] = v[2];
      if (x < v[0]) {
        v[2] = v[1];
        v[1] = v[0];
        v[0] = x;
      } else if (x < v[1]) {
        v[2] = v[1];
        v[1] = x;
      } else {
        v[2] = x;
      }
    } else {
      if (x < v[3]) {
        v[4] = v[3];
        v[3] = x;
      } else {
        v[4] = x;
      }
      high_ = false;
    }
  }
  void addLow(std::int32_t x) {
    auto& v = v_;
    if (v[2] < x) {
      v[0] = v[1];
      v[1] = v[2];
      if (v[4] < x) {
        v[2] = v[3];
        v[3] = v[4];
        v[4] = x;
      } else if (v[3] < x) {
        v[2] = v[3];
        v[3] = x;
      } else {
        v[2] = x;
      }
    } else {
      if (v[1] < x) {
        v[0] = v[1];
        v[1] = x;
      } else {
        v[0] = x;
      }
      high_ = true;
    }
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

}  // namespace tg::io::laz
