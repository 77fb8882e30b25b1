#pragma once
// The LASzip point-wise item decompressors of version 1 (LASzip 1.x, point formats 0-5) and the
// wave packets of point formats 4 and 5 (WAVEPACKET13, version 1 in every LASzip point-wise file),
// after the LASzip specification (M. Isenburg, "LASzip: lossless compression of LiDAR data",
// PE&RS 79(2), 2013; LASzip/design/specification.rst):
//  - POINT10 v1: x and y as corrections to the median of the last 3 differences, z to the last z
//    (contexts: the bit counts of the x and y corrections), then a 6-bit mask of the changed
//    attributes, each coded against the last point's (intensity, point source id and scan angle
//    by the integer compressor, the bit byte, classification and user data by a symbol model
//    per last value);
//  - GPSTIME11 v1: the difference to the last time as a multiple (0-509) of the last difference,
//    or the whole 64 bits;
//  - RGB12 v1: a 6-bit mask of the changed bytes, each changed byte an integer correction;
//  - BYTE v1: each extra byte an integer correction to the last point's, a context per byte;
//  - WAVEPACKET13 v1 (29 bytes: descriptor index, byte offset, packet size, return point
//    location, dx, dy, dz): the index by a symbol model; the offset the same, the last one plus
//    the last packet size, a 32-bit difference, or raw (a symbol with the last symbol as
//    context); the rest integer corrections to the last point's.
// A record's decoder (makePointwiseDecoder) mixes these with the version-2 items (laz_items.hpp):
// LASzip sets the version per item (WAVEPACKET13 stays 1 in version-2 files).
#include <cstdint>
#include <memory>
#include <vector>

#include "io/arith_decoder.hpp"
#include "io/laz_items.hpp"

namespace tg::io::laz {

struct PointwiseItem {
  std::uint16_t type = 0, size = 0, version = 0;  // LASzip item type (0 BYTE, 6 POINT10, ..., 9 WAVEPACKET13)
};

// Whether the point-wise compressors (1, 2) read `type` of `size` bytes in `version`: POINT10,
// GPSTIME11, RGB12 and BYTE in versions 1 and 2, WAVEPACKET13 in version 1 (LASzip) and 2 (what
// laz-rs labels the same coding; LASzip refuses that label).
bool pointwiseItemKnown(std::uint16_t type, std::uint16_t size, std::uint16_t version);
// The decoder of records made of `items` (in record order) from `dec`: the version-2 decoder of
// laz_items.hpp when every item is version 2, else one that runs each item's decoder in turn
// (consecutive version-2 items through it); null if an item is not known.
std::unique_ptr<PointDecoder> makePointwiseDecoder(ArithDecoder& dec, const std::vector<PointwiseItem>& items);

}  // namespace tg::io::laz
