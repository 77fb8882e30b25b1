#pragma once
// LAZ (LASzip-compressed LAS) point reader, after the LASzip specification (M. Isenburg,
// "LASzip: lossless compression of LiDAR data", PE&RS 79(2), 2013; LASzip/design/
// specification.rst, "LAZ File Layout"), written by hand because no LAZ library is packaged for
// Debian 12:
//  - the LASzip VLR (user id "laszip encoded", record 22204): compressor, coder, version,
//    chunk size and the list of items (type, size, version) that make up a point record;
//  - the point data: an 8-byte offset to the chunk table (-1: the offset is in the file's last 8
//    bytes), then the chunks, each its first point raw and the rest arithmetic-coded: in one
//    stream (point-wise) or, for the layered compressor, in separate layers per field
//    (laz_layered.hpp);
//  - the chunk table: version (0), chunk count, then the byte size (and for variable chunk sizes
//    the point count) of every chunk, integer-compressed against the previous chunk's.
// Supported: the point-wise compressors, unchunked (1, LASzip 1.x: no chunk table offset, the
// first point raw, then one stream for all the others, read through a sliding window) and chunked
// (2), with items POINT10, GPSTIME11, RGB12 and BYTE of versions 1 (laz_items_v1.hpp) and 2
// (laz_items.hpp) and WAVEPACKET13 of version 1 (point formats 0-5 with extra bytes); the layered
// chunked compressor (3) with items POINT14, RGB14, RGBNIR14, BYTE14 of versions 2, 3 and 4 and
// WAVEPACKET14 of versions 3 and 4 (LAS 1.4 point formats 6-10 with extra bytes; the versions'
// scanner channel rules in laz_layered.hpp); fixed or variable chunk sizes. Layered LAZ can skip
// the fields an operation does not need (LazFields).
// Refused with a tg::Error naming the item and its version: other item versions, WAVEPACKET13 of
// another version, an item of the other compressor family, other compressors and coders.
// Every offset and count is checked against the file size; a damaged chunk gives a tg::Error
// naming the file and the chunk.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/arith_decoder.hpp"
#include "io/las_header.hpp"
#include "io/laz_items.hpp"
#include "io/laz_layered.hpp"

namespace tg::io {

struct LazItem {
  std::uint16_t type = 0, size = 0, version = 0;  // LASzip item type (0 BYTE, 6 POINT10, ...), bytes
};

struct LazVlr {
  std::uint16_t compressor = 0;  // 1 point-wise, 2 point-wise chunked, 3 layered chunked
  std::uint16_t coder = 0;       // 0 arithmetic
  int versionMajor = 0, versionMinor = 0, versionRevision = 0;
  std::uint32_t chunkSize = 0;   // points per chunk; 0xffffffff: variable (sizes in the chunk table)
  std::vector<LazItem> items;
};

// Parses the LASzip VLR body; throws tg::Error naming `name` when it is too short for its items.
LazVlr parseLazVlr(const std::vector<unsigned char>& body, const std::string& name);

// Streams the point records of a LAZ file in the LAS record layout (h.recordLength bytes each),
// chunk by chunk: memory is one decoder state and one chunk's compressed bytes (point-wise), or
// the wanted layers of one chunk (layered); the chunk table bounds a chunk by the file size. The
// unchunked compressor is one chunk of every point, bounded by the end of the point data (the
// EVLRs or the file's end), of which a window of 1 MiB (4 KiB + 256 bytes per record byte when
// more) is held.
class LazPointReader {
 public:
  // Reads the LASzip VLR (h.laszip) and the chunk table; throws tg::Error naming `name` for an
  // unsupported compression (see above), a missing or damaged chunk table. `fields`: what layered
  // LAZ decodes (the rest is 0, see LazFields); point-wise LAZ decodes every field.
  LazPointReader(LasBytes& bytes, const LasHeader& h, std::string name, const LazFields& fields = {});
  ~LazPointReader();
  LazPointReader(const LazPointReader&) = delete;
  LazPointReader& operator=(const LazPointReader&) = delete;

  // Decodes up to `n` records into `dst` (n * h.recordLength bytes); returns how many were
  // decoded (fewer only at the end of the points). Throws tg::Error naming the file and the
  // chunk when a chunk is truncated, its layer sizes do not fit in it, or its stream (a layer)
  // runs past the chunk's (the layer's) bytes.
  std::size_t read(unsigned char* dst, std::size_t n);
  [[nodiscard]] std::size_t chunkCount() const { return chunks_.size(); }
  // Points of chunk `chunk` and the file offset of its first byte (0 past the last chunk).
  [[nodiscard]] std::uint64_t chunkPoints(std::size_t chunk) const;
  [[nodiscard]] std::uint64_t chunkStart(std::size_t chunk) const;
  // From now on, read() decodes only these chunks (indices < chunkCount(), in this order; the
  // chunk being decoded is dropped): a COPC node list, or one thread's share of the chunks.
  // Throws tg::Error naming the file for an index out of range.
  void selectChunks(std::vector<std::size_t> chunks);

 private:
  struct Chunk {
    std::uint64_t start = 0, bytes = 0, points = 0;
  };
  void checkItems() const;
  void readChunkTable(std::uint64_t dataStart);
  void unchunked();
  void slideWindow();
  bool nextChunk();
  void startChunk();
  void startLayeredChunk();
  void decode(unsigned char* rec);
  void checkStreams() const;
  void setInputSize(std::uint64_t n);
  [[nodiscard]] std::string chunkName() const;
  [[noreturn]] void damaged(const std::string& what) const;

  LasBytes& bytes_;
  const LasHeader& h_;
  std::string name_;
  LazVlr vlr_;
  std::vector<Chunk> chunks_;
  std::size_t chunk_ = 0;         // the chunk being decoded
  std::size_t next_ = 0;          // the next chunk (of the file, or of order_ when selected_)
  std::vector<std::size_t> order_;
  bool selected_ = false;
  std::uint64_t leftInChunk_ = 0; // points still to decode in it
  std::vector<unsigned char> input_;  // the current chunk's stream (point-wise; compressor 1: a window of it), or the chunk table
  std::uint64_t windowAt_ = 0, streamEnd_ = 0;  // file offsets of input_'s first byte and of the stream's end
  laz::ArithDecoder dec_;
  std::unique_ptr<laz::PointDecoder> point_;                        // point-wise
  std::vector<std::unique_ptr<laz::LayeredItemDecoder>> layered_;   // layered
  LazFields fields_;
  std::vector<unsigned char> layerBytes_;  // the wanted layers of the current chunk, each followed by zero padding
  std::uint32_t context_ = 0;              // the scanner channel (layered)
  std::vector<unsigned char> first_;  // the raw first record of the chunk (pending output)
  bool firstPending_ = false;
};

}  // namespace tg::io
