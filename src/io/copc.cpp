// COPC info VLR and hierarchy reader, after the COPC specification 1.0 (copc.io, 2021: "Info
// VLR", "Hierarchy", "Key"): see copc.hpp.
#include "io/copc.hpp"

#include <cmath>
#include <cstring>
#include <set>

#include "core/diagnostics.hpp"

namespace tg::io {

namespace {

template <typename T>
T get(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // little-endian, as is every target
  return v;
}

constexpr std::size_t kEntry = 32;
constexpr std::size_t kMaxPages = 1000000;

}  // namespace

std::string CopcNode::key() const {
  return std::to_string(d) + "-" + std::to_string(x) + "-" + std::to_string(y) + "-" + std::to_string(z);
}

CopcInfo parseCopcInfo(const std::vector<unsigned char>& body, const std::string& name) {
  // f64 center x, y, z, f64 halfsize, f64 spacing, u64 root hierarchy offset, u64 its size,
  // f64 gps time min, max, u64 reserved[11].
  if (body.size() < 56)
    throw Error("'" + name + "': the COPC info VLR has " + std::to_string(body.size()) + " bytes, fewer than 56",
                "the COPC file is damaged; write it again (pdal translate ... --writers.copc)");
  CopcInfo c;
  const unsigned char* p = body.data();
  c.centerX = get<double>(p);
  c.centerY = get<double>(p + 8);
  c.centerZ = get<double>(p + 16);
  c.halfSize = get<double>(p + 24);
  c.spacing = get<double>(p + 32);
  c.rootOffset = get<std::uint64_t>(p + 40);
  c.rootSize = get<std::uint64_t>(p + 48);
  if (!(std::isfinite(c.centerX) && std::isfinite(c.centerY) && std::isfinite(c.centerZ) && std::isfinite(c.halfSize) &&
        c.halfSize > 0))
    throw Error("'" + name + "': the COPC octree cube (half size " + std::to_string(c.halfSize) + ") is impossible",
                "the COPC file is damaged; write it again");
  return c;
}

std::vector<CopcNode> readCopcHierarchy(LasBytes& bytes, const CopcInfo& info, const std::string& name) {
  const std::uint64_t size = bytes.size();
  std::vector<CopcNode> nodes;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> todo{{info.rootOffset, info.rootSize}};
  std::set<std::uint64_t> seen;
  std::vector<unsigned char> page;
  const double side0 = 2 * info.halfSize;
  while (!todo.empty()) {
    const auto [at, n] = todo.back();
    todo.pop_back();
    const std::string where = "'" + name + "': the COPC hierarchy page at byte " + std::to_string(at) + " (" +
                              std::to_string(n) + " bytes)";
    if (n % kEntry != 0 || at > size || n > size - at)
      throw Error(where + " is outside the file or not whole 32-byte entries", "the COPC file is damaged or truncated");
    if (!seen.insert(at).second || seen.size() > kMaxPages) throw Error(where + " is met twice (a loop)", "the COPC file is damaged");
    page.resize(static_cast<std::size_t>(n));
    if (n > 0 && !bytes.read(at, page.data(), page.size())) throw Error(where + " cannot be read", "the COPC file is truncated");
    for (std::size_t e = 0; e < page.size(); e += kEntry) {
      const unsigned char* p = page.data() + e;
      CopcNode c;
      c.d = get<std::int32_t>(p);
      c.x = get<std::int32_t>(p + 4);
      c.y = get<std::int32_t>(p + 8);
      c.z = get<std::int32_t>(p + 12);
      c.offset = get<std::uint64_t>(p + 16);
      c.byteSize = get<std::int32_t>(p + 24);
      c.pointCount = get<std::int32_t>(p + 28);
      if (c.d < 0 || c.d > 30 || c.x < 0 || c.y < 0 || c.z < 0 || (c.x >> c.d) != 0 || (c.y >> c.d) != 0 || (c.z >> c.d) != 0)
        throw Error(where + ": node key " + c.key() + " is impossible", "the COPC file is damaged");
      if (c.pointCount == -1) {
        if (c.byteSize < 0) throw Error(where + ": node " + c.key() + " has a negative page size", "the COPC file is damaged");
        todo.emplace_back(c.offset, static_cast<std::uint64_t>(c.byteSize));
        continue;
      }
      if (c.pointCount < -1 || c.byteSize < 0)
        throw Error(where + ": node " + c.key() + " has " + std::to_string(c.pointCount) + " points in " +
                        std::to_string(c.byteSize) + " bytes",
                    "the COPC file is damaged");
      if (c.pointCount == 0) continue;
      const double side = side0 / static_cast<double>(std::uint64_t{1} << c.d);
      const double x0 = info.centerX - info.halfSize, y0 = info.centerY - info.halfSize;
      c.bounds = {x0 + c.x * side, y0 + c.y * side, x0 + (c.x + 1) * side, y0 + (c.y + 1) * side};
      nodes.push_back(c);
    }
  }
  return nodes;
}

}  // namespace tg::io
