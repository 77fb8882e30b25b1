#pragma once
// COPC (Cloud Optimized Point Cloud, copc.io, specification 1.0, 2021): a LAZ 1.4 file (point
// formats 6-8, layered compression) whose chunks are the nodes of an octree. Read here:
//  - the COPC info VLR (user id "copc", record 1, 160 bytes): the octree cube's centre x/y/z and
//    half size, the spacing, and the offset and size of the root hierarchy page;
//  - the hierarchy (EVLR "copc", record 1000): pages of 32-byte entries, each a node key
//    (depth d, x, y, z), an offset (u64), a byte size (i32) and a point count (i32): the node's
//    chunk when the count is >= 0, a child page when it is -1.
// A node's cube: side 2 * halfsize / 2^d, from (centre - halfsize) + key * side. With a bbox
// only the chunks of the nodes whose cubes intersect it are decoded (readLasPoints).
#include <cstdint>
#include <string>
#include <vector>

#include "geo/extent.hpp"
#include "io/las_header.hpp"

namespace tg::io {

struct CopcInfo {
  double centerX = 0, centerY = 0, centerZ = 0, halfSize = 0, spacing = 0;
  std::uint64_t rootOffset = 0, rootSize = 0;
};

struct CopcNode {
  std::int32_t d = 0, x = 0, y = 0, z = 0;  // key
  std::uint64_t offset = 0;                  // its chunk's first byte in the file
  std::int32_t byteSize = 0, pointCount = 0;
  Extent bounds;                             // its cube's x/y extent
  [[nodiscard]] std::string key() const;     // "d-x-y-z"
};

// Parses the info VLR body (h.copcInfo); throws tg::Error naming `name` when it is too short or
// its cube or root page is impossible.
CopcInfo parseCopcInfo(const std::vector<unsigned char>& body, const std::string& name);

// Every node holding points (count > 0), reading the pages from the root; throws tg::Error
// naming `name` and the page for a page outside the file, of a size not a multiple of 32, or
// visited twice (a loop), or more than 1e6 pages.
std::vector<CopcNode> readCopcHierarchy(LasBytes& bytes, const CopcInfo& info, const std::string& name);

}  // namespace tg::io
