#pragma once
// The layered LASzip item decompressors, versions 3 (LASzip 3.x, laz-perf and laz-rs write it;
// PDAL through them) and 4 (laszip.net writes it), LAS 1.4 point formats 6-10, after the LASzip
// specification (M. Isenburg, "LASzip: lossless
// compression of LiDAR data", PE&RS 79(2), 2013; LASzip/design/specification.rst and LASzip 3's
// description of the "native LAS 1.4 extension"). A layered chunk holds its first point raw, then
// its point count (u32), then for every item the byte size (u32) of each of its layers, then the
// layers in the same order, each a separate arithmetic-coded stream:
//  - POINT14 (30 bytes), 9 layers: (0) scanner channel, return numbers, x, y; (1) z;
//    (2) classification; (3) flags (classification flags, scan direction, edge of flight line);
//    (4) intensity; (5) scan angle; (6) user data; (7) point source id; (8) GPS time;
//  - RGB14 (6 bytes): 1 layer; RGBNIR14 (8 bytes): 2 layers (RGB, NIR);
//  - BYTE14 (the extra bytes, n of them): n layers, one per byte;
//  - WAVEPACKET14 (29 bytes): 1 layer.
// Every model and prediction exists once per scanner channel (4 contexts): layer 0 says when the
// channel changes, and a channel first met in a chunk starts from the last point of the one
// before. A layer of 0 bytes means the field keeps the chunk's first value. Because the layers
// are separate, those an operation does not need are skipped unread (LazFields).
// Versions 3 and 4 code the same bits with the same models; they differ only in the scanner
// channel POINT14 hands on to the items after it (RGB14, RGBNIR14, WAVEPACKET14, BYTE14), as
// LASzip's readers and writers do it (lasreadpoint.cpp, lasreaditemcompressed_v3.cpp, _v4.cpp):
//  - version 3: the new channel on a point where it changed, else 0 (a point starts from context
//    0); an item whose context switches to one already used in the chunk predicts that point from
//    the previous context's last item (and stores the point there), with the new context's models;
//  - version 4: the point's channel on every point; an item always predicts from its context's
//    own last item.
// On one scanner channel they decode alike; on several, a file read with the other version's
// rules gives other colours, extra bytes and wave packets. Version 2 is read as 3 (LASzip: "from
// lasproto"), but for WAVEPACKET14.
#include <cstdint>
#include <memory>

namespace tg::io {

// Which fields to decode from layered LAZ (point formats 6-10); x, y, the return numbers and the
// scanner channel are always decoded (they share the first layer). A field set to false is not
// decoded (its layer's bytes are not even read) and is 0 in every record, the chunk's raw first
// point included. Point-wise LAZ (formats 0-5) and LAS always give every field.
struct LazFields {
  bool z = true;
  bool classification = true;
  bool flags = true;           // classification flags (synthetic, key-point, withheld, overlap),
                               // scan direction, edge of flight line
  bool intensity = true;
  bool scanAngle = true;
  bool userData = true;
  bool pointSourceId = true;
  bool gpsTime = true;
  bool rgb = true;             // formats 7, 8, 10
  bool nir = true;             // formats 8, 10
  bool extraBytes = true;      // every extra byte (BYTE14)
  bool wavePacket = true;      // formats 9, 10
};

}  // namespace tg::io

namespace tg::io::laz {

struct Layer {
  const unsigned char* data = nullptr;  // null: empty or skipped; else followed by ArithDecoder::kPadding zero bytes
  std::uint32_t size = 0;
};

class LayeredItemDecoder {
 public:
  virtual ~LayeredItemDecoder() = default;
  [[nodiscard]] virtual std::size_t layers() const = 0;            // layer sizes per chunk
  [[nodiscard]] virtual bool wants(std::size_t layer) const = 0;   // false: skipped, never read
  // Starts a chunk: `item` its raw first item (the fields of skipped layers are set to 0 in
  // place), `layer` its layers() layers. `context` is the scanner channel: POINT14 sets it, the
  // other items follow it.
  virtual void init(unsigned char* item, const Layer* layer, std::uint32_t& context) = 0;
  virtual void read(unsigned char* item, std::uint32_t& context) = 0;  // the next item
  // Bytes asked for beyond the end of the layers (each yielded 0): > 0 on a damaged chunk.
  [[nodiscard]] virtual std::uint64_t overrun() const = 0;
};

// `type` the LASzip item type (10 POINT14, 11 RGB14, 12 RGBNIR14, 13 WAVEPACKET14, 14 BYTE14)
// of `version` 3 or 4 (2 read as 3, as LASzip does, but for WAVEPACKET14), `size` its byte size
// (BYTE14: the number of extra bytes). Null for any other.
bool layeredItemKnown(std::uint16_t type, std::uint16_t size, std::uint16_t version);
std::unique_ptr<LayeredItemDecoder> makeLayeredItemDecoder(std::uint16_t type, std::uint16_t size, std::uint16_t version,
                                                           const LazFields& fields);
std::unique_ptr<LayeredItemDecoder> makePoint14Decoder(bool v4, const LazFields& fields);  // laz_point14.cpp

}  // namespace tg::io::laz
