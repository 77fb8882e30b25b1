// LAZ point reader, after the LASzip specification (Isenburg 2013; LASzip/design/
// specification.rst: "LAZ File Layout", "Chunk Table", the LASzip VLR): see laz_decoder.hpp.
#include "io/laz_decoder.hpp"

#include <algorithm>
#include <cstring>

#include "core/diagnostics.hpp"
#include "io/laz_items_v1.hpp"

namespace tg::io {

namespace {

constexpr std::uint32_t kVariableChunks = 0xffffffffu;
// A valid stream's decoder reads exactly the bytes the encoder wrote (it pads its end for
// that); a few bytes of slack, then the stream is damaged.
constexpr std::uint64_t kSlack = 4;
// The unchunked compressor (1): its one stream is read through a window of this many bytes,
// slid on before a point could read past it (a point reads far fewer than windowMargin bytes).
std::uint64_t windowMargin(std::uint16_t recordLength) { return 1024 + 64 * std::uint64_t{recordLength}; }
std::uint64_t windowSize(std::uint16_t recordLength) { return std::max<std::uint64_t>(1u << 20, 4 * windowMargin(recordLength)); }

template <typename T>
T get(const std::vector<unsigned char>& b, std::size_t off) {
  T v{};
  if (off + sizeof(T) <= b.size()) std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}

std::string itemName(std::uint16_t type) {
  static const char* const names[] = {"BYTE",      "SHORT",     "INT",   "LONG",   "FLOAT",       "DOUBLE", "POINT10", "GPSTIME11",
                                      "RGB12",     "WAVEPACKET13", "POINT14", "RGB14", "RGBNIR14", "WAVEPACKET14", "BYTE14"};
  return type < std::size(names) ? names[type] : "item type " + std::to_string(type);
}

}  // namespace

LazVlr parseLazVlr(const std::vector<unsigned char>& body, const std::string& name) {
  // u16 compressor, u16 coder, u8 major, u8 minor, u16 revision, u32 options, u32 chunk size,
  // i64 special EVLR count, i64 special EVLR offset, u16 item count, then 6 bytes per item.
  if (body.size() < 34)
    throw Error("'" + name + "': the LASzip VLR has " + std::to_string(body.size()) + " bytes, fewer than its 34-byte header",
                "the file is damaged; decompress it again from the original");
  LazVlr v;
  v.compressor = get<std::uint16_t>(body, 0);
  v.coder = get<std::uint16_t>(body, 2);
  v.versionMajor = body[4];
  v.versionMinor = body[5];
  v.versionRevision = get<std::uint16_t>(body, 6);
  v.chunkSize = get<std::uint32_t>(body, 12);
  const auto n = get<std::uint16_t>(body, 32);
  if (34 + 6 * static_cast<std::size_t>(n) > body.size())
    throw Error("'" + name + "': the LASzip VLR lists " + std::to_string(n) + " items but holds only " +
                    std::to_string((body.size() - 34) / 6),
                "the file is damaged; decompress it again from the original");
  for (std::size_t i = 0; i < n; ++i)
    v.items.push_back({get<std::uint16_t>(body, 34 + 6 * i), get<std::uint16_t>(body, 36 + 6 * i),
                       get<std::uint16_t>(body, 38 + 6 * i)});
  return v;
}

LazPointReader::LazPointReader(LasBytes& bytes, const LasHeader& h, std::string name, const LazFields& fields)
    : bytes_(bytes), h_(h), name_(std::move(name)),
      fields_(fields) {
  if (h.laszip.empty())
    throw Error("'" + name_ + "' is marked compressed but has no LASzip VLR (\"laszip encoded\", record 22204)",
                "the file is damaged; decompress it again from the original");
  vlr_ = parseLazVlr(h.laszip, name_);
  checkItems();
  first_.resize(h.recordLength);
  if (h.pointCount > 0 && vlr_.compressor == 1) unchunked();
  else if (h.pointCount > 0) readChunkTable(static_cast<std::uint64_t>(h.pointOffset) + 8);
}

// The unchunked compressor: one chunk of every point from the point offset (no chunk table
// offset before it) to the end of the point data (the EVLRs or the file's end).
void LazPointReader::unchunked() {
  const std::uint64_t size = bytes_.size(), start = h_.pointOffset;
  const std::uint64_t end = h_.evlrOffset > start && h_.evlrOffset <= size ? h_.evlrOffset : size;
  if (start + h_.recordLength > end)
    damaged("the point data (" + std::to_string(end - std::min(end, start)) + " bytes at " + std::to_string(start) +
            ") does not hold the first point");
  chunks_.push_back({start, end - start, h_.pointCount});
}

// The compressor and items are read, and make up the header's records.
void LazPointReader::checkItems() const {
  const std::string where = "'" + name_ + "'";
  const std::string hint = "convert it to LAS first: `laszip -i in.laz -o out.las` or `pdal translate in.laz out.las`";
  if (vlr_.coder != 0) throw Error(where + ": LASzip coder " + std::to_string(vlr_.coder) + " is unknown (0 = arithmetic)", hint);
  const bool layered = vlr_.compressor == 3;
  if (vlr_.compressor != 1 && vlr_.compressor != 2 && !layered)
    throw Error(where + ": LASzip compressor " + std::to_string(vlr_.compressor) +
                    " is not read (theatergen reads 1 point-wise, 2 point-wise chunked, 3 layered chunked)",
                hint);
  std::uint32_t total = 0;
  for (const LazItem& it : vlr_.items) {
    const bool known = layered ? laz::layeredItemKnown(it.type, it.size, it.version)
                               : laz::pointwiseItemKnown(it.type, it.size, it.version);
    if (!known)
      throw Error(where + ": LASzip item " + itemName(it.type) + " version " + std::to_string(it.version) + " (" +
                      std::to_string(it.size) + " bytes) of the " + (layered ? "layered" : "point-wise") +
                      " compressor is not read (theatergen reads POINT10, GPSTIME11, RGB12 and BYTE versions 1 and 2 "
                      "and WAVEPACKET13 version 1 (or 2, as laz-rs labels it), point formats 0-5 of LASzip 1 and 2, and POINT14, RGB14, RGBNIR14, "
                      "BYTE14 (versions 2, 3, 4) and WAVEPACKET14 (versions 3, 4), point formats 6-10 of LASzip 3 and 4)",
                  hint);
    total += it.size;
  }
  if (vlr_.items.empty() || vlr_.items.front().type != (layered ? 10 : 6) || total != h_.recordLength)
    throw Error(where + ": the LASzip items (" + std::to_string(vlr_.items.size()) + ", " + std::to_string(total) +
                    " bytes) do not make up point format " + std::to_string(h_.pointFormat) + "'s " +
                    std::to_string(h_.recordLength) + "-byte records",
                "the file is damaged; decompress it again from the original");
  if (vlr_.chunkSize == 0 && vlr_.compressor != 1) throw Error(where + ": the LASzip chunk size is 0", "the file is damaged");
}

LazPointReader::~LazPointReader() = default;

void LazPointReader::damaged(const std::string& what) const {
  throw Error("'" + name_ + "': " + what, "the LAZ file is damaged or truncated; download or copy it again");
}

void LazPointReader::readChunkTable(std::uint64_t dataStart) {
  const std::uint64_t size = bytes_.size();
  std::int64_t tableOffset = -1;
  if (dataStart > size || !bytes_.read(dataStart - 8, &tableOffset, 8))
    damaged("the point data ends before the chunk table offset (file of " + std::to_string(size) + " bytes)");
  if (tableOffset == -1 && (size < 8 || !bytes_.read(size - 8, &tableOffset, 8)))  // written at the end
    damaged("no chunk table offset");
  if (tableOffset < 0 || static_cast<std::uint64_t>(tableOffset) < dataStart ||
      static_cast<std::uint64_t>(tableOffset) > size - std::min<std::uint64_t>(size, 8))
    damaged("the chunk table offset " + std::to_string(tableOffset) + " is outside the point data (" +
            std::to_string(dataStart) + " to " + std::to_string(size) + ")");
  const auto table = static_cast<std::uint64_t>(tableOffset);
  std::uint32_t head[2] = {0, 0};
  if (!bytes_.read(table, head, 8)) damaged("the chunk table is truncated");
  const std::uint64_t maxChunks = (table - dataStart) / h_.recordLength;  // each holds a raw first point
  if (head[0] != 0 || head[1] > maxChunks)
    damaged("the chunk table (version " + std::to_string(head[0]) + ", " + std::to_string(head[1]) +
            " chunks) is impossible: at most " + std::to_string(maxChunks) + " chunks fit in the point data");
  const bool variable = vlr_.chunkSize == kVariableChunks;
  // At most two 32-bit integer corrections per chunk, each a bit-count symbol, a corrector symbol
  // and up to 24 raw bits (under 8 bytes even for improbable symbols): 32 bytes a chunk bound a
  // valid table (and what a damaged offset makes us read).
  const std::uint64_t tableBytes = std::min<std::uint64_t>(size - table - 8, 32 * std::uint64_t{head[1]} + 64);
  setInputSize(tableBytes);
  if (!bytes_.read(table + 8, input_.data(), tableBytes)) damaged("the chunk table is truncated");
  dec_.setInput(input_.data(), tableBytes);
  dec_.init();
  laz::IntegerDecompressor ic(dec_, 32, 2);
  std::uint32_t prevPoints = 0, prevBytes = 0;
  std::uint64_t start = dataStart, points = 0;
  for (std::uint32_t i = 0; i < head[1] && points < h_.pointCount; ++i) {
    Chunk c;
    if (variable) {
      prevPoints = static_cast<std::uint32_t>(ic.decompress(static_cast<std::int32_t>(prevPoints), 0));
      c.points = prevPoints;
    } else {
      c.points = std::min<std::uint64_t>(vlr_.chunkSize, h_.pointCount - points);
    }
    prevBytes = static_cast<std::uint32_t>(ic.decompress(static_cast<std::int32_t>(prevBytes), 1));
    c.start = start;
    c.bytes = prevBytes;
    if (dec_.overrun() > kSlack) damaged("the chunk table is truncated (chunk " + std::to_string(i) + ")");
    if (c.bytes > table - start || (c.points > 0 && c.bytes < h_.recordLength))
      damaged("chunk " + std::to_string(i) + " of the chunk table (" + std::to_string(c.bytes) + " bytes at " +
              std::to_string(start) + ") does not fit in the point data, which ends at " + std::to_string(table));
    c.points = std::min<std::uint64_t>(c.points, h_.pointCount - points);
    points += c.points;
    start += c.bytes;
    chunks_.push_back(c);
  }
  if (points < h_.pointCount)
    damaged("the chunk table's " + std::to_string(head[1]) + " chunks hold " + std::to_string(points) +
            " points, the header declares " + std::to_string(h_.pointCount));
}

// input_ holds `n` bytes and the decoder's zero padding after them.
void LazPointReader::setInputSize(std::uint64_t n) {
  input_.resize(static_cast<std::size_t>(n) + laz::ArithDecoder::kPadding);
  std::fill(input_.end() - laz::ArithDecoder::kPadding, input_.end(), 0);
}

std::string LazPointReader::chunkName() const {
  if (vlr_.compressor == 1) return "the point stream (unchunked, compressor 1)";
  return "chunk " + std::to_string(chunk_) + " of " + std::to_string(chunks_.size());
}

void LazPointReader::startChunk() {
  const Chunk& c = chunks_[chunk_];
  if (!bytes_.read(c.start, first_.data(), first_.size()))
    damaged(chunkName() + " is truncated (its first point at byte " + std::to_string(c.start) + " is missing)");
  leftInChunk_ = c.points;
  firstPending_ = true;
  if (vlr_.compressor == 3) return startLayeredChunk();
  std::vector<laz::PointwiseItem> items;
  for (const LazItem& it : vlr_.items) items.push_back({it.type, it.size, it.version});
  point_ = laz::makePointwiseDecoder(dec_, items);
  point_->init(first_.data());
  // The chunk's stream, whole (the chunk table bounds it by the file size), or of the unchunked
  // compressor its first window.
  windowAt_ = c.start + first_.size();
  streamEnd_ = c.start + c.bytes;
  const std::uint64_t n = vlr_.compressor == 1 ? std::min(windowSize(h_.recordLength), streamEnd_ - windowAt_) : c.bytes - first_.size();
  setInputSize(n);
  if (!bytes_.read(windowAt_, input_.data(), n))
    damaged(chunkName() + " is truncated (" + std::to_string(c.bytes) + " bytes at " + std::to_string(c.start) + ")");
  dec_.setInput(input_.data(), n);
  if (c.points > 1) dec_.init();
}

// The unchunked stream's window slid on to the bytes from the decoder's position, when a point
// could read past its end before the stream's.
void LazPointReader::slideWindow() {
  const std::uint64_t pos = dec_.position(), n = input_.size() - laz::ArithDecoder::kPadding;
  if (windowAt_ + n >= streamEnd_ || pos + windowMargin(h_.recordLength) <= n) return;
  windowAt_ += pos;
  const std::uint64_t m = std::min(windowSize(h_.recordLength), streamEnd_ - windowAt_);
  setInputSize(m);
  if (!bytes_.read(windowAt_, input_.data(), m))
    damaged(chunkName() + " is truncated (" + std::to_string(m) + " bytes at " + std::to_string(windowAt_) + ")");
  dec_.setInput(input_.data(), m);  // the coder's state carries on
}

// After the raw first point: the point count, the byte size of every layer, then the layers. The
// wanted ones are read into layerBytes_, the others skipped.
void LazPointReader::startLayeredChunk() {
  const Chunk& c = chunks_[chunk_];
  layered_.clear();
  std::size_t layers = 0;
  for (const LazItem& it : vlr_.items) {
    layered_.push_back(laz::makeLayeredItemDecoder(it.type, it.size, it.version, fields_));
    layers += layered_.back()->layers();
  }
  std::vector<std::uint32_t> sizes(1 + layers);
  const std::uint64_t headAt = c.start + first_.size(), head = 4 * sizes.size();
  if (head > c.bytes - first_.size() || !bytes_.read(headAt, sizes.data(), head))
    damaged(chunkName() + " is truncated (its layer sizes at byte " + std::to_string(headAt) + " are missing)");
  if (sizes[0] < c.points)
    damaged(chunkName() + " holds " + std::to_string(sizes[0]) + " points, the chunk table says " + std::to_string(c.points));
  std::uint64_t total = first_.size() + head, wanted = 0;
  std::size_t k = 1;
  for (const auto& item : layered_)
    for (std::size_t j = 0; j < item->layers(); ++j, ++k) {
      total += sizes[k];
      if (item->wants(j)) wanted += sizes[k] + laz::ArithDecoder::kPadding;
    }
  if (total > c.bytes)
    damaged(chunkName() + ": its layers need " + std::to_string(total) + " bytes, the chunk table gives it " +
            std::to_string(c.bytes));
  layerBytes_.assign(static_cast<std::size_t>(wanted), 0);  // each layer followed by the decoder's zero padding
  std::vector<laz::Layer> layer(layers);
  std::uint64_t at = headAt + head;
  std::size_t off = 0;
  k = 0;
  for (const auto& item : layered_)
    for (std::size_t j = 0; j < item->layers(); ++j, ++k) {
      const std::uint32_t n = sizes[k + 1];
      if (item->wants(j) && n > 0) {
        if (!bytes_.read(at, layerBytes_.data() + off, n))
          damaged(chunkName() + " is truncated (layer " + std::to_string(k) + " at byte " + std::to_string(at) + ")");
        layer[k] = {layerBytes_.data() + off, n};
        off += n + laz::ArithDecoder::kPadding;
      }
      at += n;
    }
  std::size_t itemAt = 0;
  k = 0;
  for (std::size_t i = 0; i < layered_.size(); ++i) {
    layered_[i]->init(first_.data() + itemAt, layer.data() + k, context_);
    itemAt += vlr_.items[i].size;
    k += layered_[i]->layers();
  }
}

void LazPointReader::decode(unsigned char* rec) {
  std::size_t off = 0;
  if (vlr_.compressor == 3) {
    for (std::size_t i = 0; i < layered_.size(); ++i) {
      layered_[i]->read(rec + off, context_);
      off += vlr_.items[i].size;
    }
    return;
  }
  if (vlr_.compressor == 1) [[unlikely]]
    slideWindow();
  point_->read(rec);
  if (dec_.overrun() > kSlack) checkStreams();
}

// A stream read past its bytes: the chunk is damaged.
void LazPointReader::checkStreams() const {
  std::uint64_t over = vlr_.compressor == 3 ? 0 : dec_.overrun();
  for (const auto& item : layered_) over = std::max(over, item->overrun());
  if (over > kSlack)
    damaged(chunkName() + " is damaged: its point " + std::to_string(chunks_[chunk_].points - leftInChunk_) +
            " needs more than the chunk's " + std::to_string(chunks_[chunk_].bytes) + " bytes" +
            (vlr_.compressor == 3 ? " (a layer ran past its size)" : ""));
}

void LazPointReader::selectChunks(std::vector<std::size_t> chunks) {
  for (const std::size_t c : chunks)
    if (c >= chunks_.size())
      throw Error("'" + name_ + "': chunk " + std::to_string(c) + " is asked for, the file has " + std::to_string(chunks_.size()),
                  "an index (COPC hierarchy, tile list) does not match the file");
  order_ = std::move(chunks);
  next_ = 0;
  leftInChunk_ = 0;
  firstPending_ = false;
  selected_ = true;
}

std::uint64_t LazPointReader::chunkPoints(std::size_t chunk) const { return chunk < chunks_.size() ? chunks_[chunk].points : 0; }
std::uint64_t LazPointReader::chunkStart(std::size_t chunk) const { return chunk < chunks_.size() ? chunks_[chunk].start : 0; }

// The next chunk to decode: the selection's next, or the file's next; false at the end.
bool LazPointReader::nextChunk() {
  if (selected_) {
    if (next_ >= order_.size()) return false;
    chunk_ = order_[next_++];
  } else {
    if (next_ >= chunks_.size()) return false;
    chunk_ = next_++;
  }
  return true;
}

std::size_t LazPointReader::read(unsigned char* dst, std::size_t n) {
  std::size_t done = 0;
  const std::size_t rl = h_.recordLength;
  while (done < n) {
    while (leftInChunk_ == 0 && nextChunk())
      if (chunks_[chunk_].points > 0) startChunk();
    if (leftInChunk_ == 0) break;
    unsigned char* rec = dst + done * rl;
    if (firstPending_) {
      std::memcpy(rec, first_.data(), rl);
      firstPending_ = false;
    } else {
      decode(rec);
    }
    ++done;
    if (--leftInChunk_ == 0) checkStreams();
  }
  if (leftInChunk_ > 0) checkStreams();
  return done;
}

}  // namespace tg::io
