#pragma once
// LASzip's layered compressor (3) for the tests: the item encoders POINT14 (its 9 layers), RGB14,
// RGBNIR14, BYTE14 and WAVEPACKET14 of versions 3 and 4, the mirror of io/laz_point14.cpp and
// io/laz_items14.cpp, after the LASzip specification (Isenburg 2013; LASzip/design/
// specification.rst) and the decisions LASzip's writers make (laswriteitemcompressed_v3.cpp,
// _v4.cpp: which layers a chunk keeps, which symbol codes a value). The two versions differ only
// in the scanner channel handed from POINT14 to the other items and what those predict from:
//  - version 3: POINT14 hands on the new channel on a point where it changed, else 0 (LASzip's
//    LASwritePoint starts every point with context 0); an item switching to a channel already
//    used in the chunk predicts that point from the previous channel's last item (and writes the
//    point into it), with the new channel's models;
//  - version 4: POINT14 hands on the channel of every point; an item always predicts from the
//    channel's own last item.
// On one scanner channel the two write the same bytes; this encoder writes the shared IGN file's
// chunks byte for byte as LASzip did (test_laz_channels.cpp).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/laz_decoder.hpp"
#include "laz_encoder.hpp"
#include "laz_test_helpers.hpp"

namespace tg::test {

// One layered item's encoder: every point goes through write(), the first of a chunk through
// init(); `context` is the scanner channel POINT14 hands on (it sets it, the others follow it).
class LayeredItemEncoder {
 public:
  virtual ~LayeredItemEncoder() = default;
  virtual void init(const unsigned char* item, std::uint32_t& context) = 0;
  virtual void write(const unsigned char* item, std::uint32_t& context) = 0;
  // The chunk's layers, each a finished stream or empty (a field that never changed in the
  // chunk); the encoder is then used up.
  virtual std::vector<std::string> layers() = 0;
};

// The encoder of LASzip item `item` (type 10-14, version 3 or 4).
std::unique_ptr<LayeredItemEncoder> makeLayeredItemEncoder(const io::LazItem& item);

struct EncodedChunks {
  std::vector<Layered::Chunk> chunks;  // each chunk's raw first record, point count and layers
  std::size_t channelSwitches = 0;     // points whose scanner channel is not that of the point before in their chunk
};

// `records` (of `rl` bytes, made of `items`) in chunks of `chunkPoints` points, as LASzip's
// layered compressor writes them (putTogether, laz_test_helpers.hpp, makes the file).
EncodedChunks encodeChunks(const std::string& records, std::size_t rl, const std::vector<io::LazItem>& items,
                           const std::vector<std::uint32_t>& chunkPoints);

}  // namespace tg::test
