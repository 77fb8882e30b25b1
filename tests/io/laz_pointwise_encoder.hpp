#pragma once
// LASzip's point-wise compressors for the tests: the item encoders of versions 1 and 2 (POINT10,
// GPSTIME11, RGB12, BYTE) and WAVEPACKET13 version 1, the mirror of io/laz_items.hpp and
// io/laz_items_v1.hpp, after the LASzip specification (Isenburg 2013; LASzip/design/
// specification.rst) and the encoder decisions LASzip's writers make (which symbol a value takes
// where several could code it). They write the LAZ files no tool on this machine can: LASzip 1.x
// (version-1 items, the unchunked compressor 1) and point formats 4 and 5 (wave packets). The
// version-2 encoder writes the chunks of the shared LAZ samples byte for byte as LASzip did
// (test_laz_pointwise.cpp), which checks the coder, the models and these decisions.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "laz_encoder.hpp"

namespace tg::test {

struct LazItemSpec {
  std::uint16_t type = 0, size = 0, version = 2;  // LASzip item type (0 BYTE, 6 POINT10, 7 GPSTIME11, 8 RGB12, 9 WAVEPACKET13)
};

struct LazLayout {
  std::uint16_t compressor = 2;  // 1 point-wise (one stream), 2 point-wise chunked
  std::uint32_t chunkSize = 50000;
  std::vector<LazItemSpec> items;
  io::laz::ArithEncoder::Tail tail = io::laz::ArithEncoder::Tail::Laszip2;
  int versionMajor = 2, versionMinor = 2;  // of the LASzip VLR
};

// The items of point format 0-5 with `extra` extra bytes, each item of `version` (WAVEPACKET13: 1).
std::vector<LazItemSpec> pointwiseItems(int pointFormat, std::uint16_t extra, std::uint16_t version);

// A record encoder: the items of `items` in turn on one arithmetic encoder.
class PointwiseEncoder {
 public:
  PointwiseEncoder(io::laz::ArithEncoder& enc, const std::vector<LazItemSpec>& items);
  ~PointwiseEncoder();
  void init(const unsigned char* record);   // the first (raw) record of a chunk
  void write(const unsigned char* record);  // the next record

  class Item;

 private:
  std::vector<std::unique_ptr<Item>> items_;
  std::vector<std::size_t> offsets_;
};

struct EncodedPoints {
  std::string data;                 // the point data: (compressor 2) chunk table offset, chunks, chunk table
  std::vector<std::string> chunks;  // each chunk's bytes (compressor 1: the one stream with its raw first record)
};

// `records` (of `rl` bytes) as LASzip writes them at file offset `dataStart`.
EncodedPoints encodePoints(const std::string& records, std::size_t rl, const LazLayout& layout, std::uint64_t dataStart);

// The body of the LASzip VLR ("laszip encoded", 22204) for `layout`.
std::string laszipVlrBody(const LazLayout& layout);

// A LAZ file from the LAS file `las` (LAS 1.0-1.3, no EVLR): its header and VLRs with the LASzip
// VLR added, the format byte's compression bit set and `records` (point format `format`, `rl`
// bytes each; the LAS's own when empty) encoded after `layout`.
std::string lazFromLas(const std::string& las, const LazLayout& layout, const std::string& records = {}, int format = -1,
                       std::uint16_t rl = 0);

// The point records of a LAS file.
std::string lasPointRecords(const std::string& las);

// Autzen's format-3 records turned into format 4 (format 1 and a wave packet: 57 bytes) or 5
// (format 3 and a wave packet, then `extra` extra bytes): the wave packets realistic and varied
// (descriptor index by return, byte offsets growing by the last packet size, shared by returns of
// a pulse, a gap now and then and one 64-bit jump, packet sizes, return point locations and
// dx/dy/dz from the scan angle).
std::string withWavePackets(const std::string& format3Records, int format, std::uint16_t extra = 0);

// Small LAZ files of LASzip 1.x and point formats 4 and 5 made from the shared samples, for the
// fuzz and mutant tests (empty without the shared data): point10 with version-1 items, one stream;
// extrabytes with version-1 items in chunks of 300; autzen's first 1,500 points as format 5
// with wave packets and 2 extra bytes in chunks of 700 (version-2 items, WAVEPACKET13 version 1).
std::vector<std::string> pointwiseSeeds();

}  // namespace tg::test
