#pragma once
// The LASzip point-wise item decompressors, version 2 (LASzip 2.0 onwards, LAZ point formats
// 0-5), after the LASzip specification (Isenburg 2013; LASzip/design/specification.rst):
//  - POINT10 (20 bytes: x, y, z, intensity, return bits, classification, scan angle, user data,
//    point source id): a 6-bit mask of the changed attributes, x/y as corrections to the median
//    of the last 5 differences per return context, z to the last z per return level;
//  - GPSTIME11 (8-byte double as 64-bit integer): differences as multiples of the last one, up
//    to 4 interleaved sequences;
//  - RGB12 (three 16-bit channels): per-byte corrections, green/blue predicted from red;
//  - BYTE (extra bytes): per-byte corrections to the previous point's bytes.
// Each decoder starts a chunk from its raw first item (init) and then decodes one item per point
// (read), both on item bytes in the LAS record layout (little-endian).
#include <cstdint>
#include <memory>
#include <vector>

#include "io/arith_decoder.hpp"

namespace tg::io::laz {

struct ItemSpec {
  std::uint16_t type = 0, size = 0;  // LASzip item type (0 BYTE, 6 POINT10, 7 GPSTIME11, 8 RGB12), bytes
};

// The decoder of a point record made of items.
class PointDecoder {
 public:
  virtual ~PointDecoder() = default;
  virtual void init(const unsigned char* record) = 0;  // the chunk's first (raw) record
  virtual void read(unsigned char* record) = 0;        // the next record
};

// `type` is the LASzip item type (0 BYTE, 6 POINT10, 7 GPSTIME11, 8 RGB12) with version 2;
// `size` its byte size (BYTE: the number of extra bytes).
bool itemKnown(std::uint16_t type, std::uint16_t size);
// The decoder of records made of `items` (in record order) from `dec`; null if an item is not
// known.
std::unique_ptr<PointDecoder> makePointDecoder(ArithDecoder& dec, const std::vector<ItemSpec>& items);

}  // namespace tg::io::laz
