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

#include "io/arith_decoder.hpp"

namespace tg::io::laz {

class ItemDecoder {
 public:
  virtual ~ItemDecoder() = default;
  virtual void init(const unsigned char* item) = 0;  // the chunk's first (raw) item
  virtual void read(unsigned char* item) = 0;        // the next item
};

// `type` is the LASzip item type (0 BYTE, 6 POINT10, 7 GPSTIME11, 8 RGB12) with version 2;
// `size` its byte size (BYTE: the number of extra bytes). Null for any other item.
bool itemKnown(std::uint16_t type, std::uint16_t size);
std::unique_ptr<ItemDecoder> makeItemDecoder(ArithDecoder& dec, std::uint16_t type, std::uint16_t size);

}  // namespace tg::io::laz
