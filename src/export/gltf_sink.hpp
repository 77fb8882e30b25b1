#pragma once
// The byte sink of the glTF writer (export/gltf.cpp): raw bytes (the GLB BIN chunk) or base64
// (the data: URI of a .gltf). Internal to src/export.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <ostream>
#include <vector>

namespace tg::gltfsink {

// Where the bytes go: raw (GLB BIN chunk) or base64 (data: URI of a .gltf).
class Sink {
 public:
  Sink(std::ostream& out, bool base64) : out_(out), base64_(base64) {}
  void write(const void* data, std::size_t n) {
    if (!base64_) {
      out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
      return;
    }
    const auto* p = static_cast<const std::uint8_t*>(data);
    std::size_t i = 0;
    while (pending_ > 0 && pending_ < 3 && i < n) tail_[pending_++] = p[i++];
    if (pending_ == 3) { encode(tail_.data(), 3); pending_ = 0; }
    const std::size_t whole = (n - i) / 3 * 3;
    encode(p + i, whole);
    i += whole;
    while (i < n) tail_[pending_++] = p[i++];
  }
  void finish() {
    if (!base64_ || pending_ == 0) return;
    static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const std::uint32_t v = (std::uint32_t{tail_[0]} << 16) | (pending_ > 1 ? std::uint32_t{tail_[1]} << 8 : 0u);
    char o[4] = {tbl[(v >> 18) & 63], tbl[(v >> 12) & 63], pending_ > 1 ? tbl[(v >> 6) & 63] : '=', '='};
    out_.write(o, 4);
    pending_ = 0;
  }

 private:
  void encode(const std::uint8_t* p, std::size_t n) {  // n multiple of 3
    static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::size_t i = 0;
    while (i < n) {
      const std::size_t m = std::min<std::size_t>(n - i, 3 * 16384);
      buf_.resize(m / 3 * 4);
      char* o = buf_.data();
      for (std::size_t k = 0; k < m; k += 3, o += 4) {
        const std::uint32_t v = (std::uint32_t{p[i + k]} << 16) | (std::uint32_t{p[i + k + 1]} << 8) | p[i + k + 2];
        o[0] = tbl[(v >> 18) & 63]; o[1] = tbl[(v >> 12) & 63]; o[2] = tbl[(v >> 6) & 63]; o[3] = tbl[v & 63];
      }
      out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
      i += m;
    }
  }
  std::ostream& out_;
  bool base64_;
  std::array<std::uint8_t, 3> tail_{};
  std::size_t pending_ = 0;
  std::vector<char> buf_;
};

}  // namespace tg::gltfsink
