// LAS header and (E)VLR reader, after ASPRS "LAS Specification 1.4 R15" (2019), sections 2.4
// (Public Header Block), 2.5 (VLRs), 2.6 (Point Data Records: sizes) and 2.7 (EVLRs); the 1.0-1.3
// headers are prefixes of the 1.4 one. GeoTIFF keys per the GeoTIFF 1.0 spec, section 2.4 and
// 6.3 (key ids), units per the EPSG unit codes (9001 metre, 9002 foot, 9003 US survey foot).
#include "io/las_header.hpp"

#include <array>
#include <cstring>
#include <limits>

#include "core/diagnostics.hpp"

namespace tg::io {

bool LasMemoryBytes::read(std::uint64_t offset, void* dst, std::size_t n) {
  if (offset > n_ || n > n_ - offset) return false;
  if (n > 0) std::memcpy(dst, data_ + offset, n);
  return true;
}

LasFileBytes::LasFileBytes(const std::filesystem::path& path) : in_(path, std::ios::binary) {
  std::error_code ec;
  const auto sz = std::filesystem::file_size(path, ec);
  if (!in_ || ec) throw Error("cannot open LAS file '" + path.string() + "'", "check the path and the file's permissions");
  size_ = sz;
}

bool LasFileBytes::read(std::uint64_t offset, void* dst, std::size_t n) {
  if (offset > size_ || n > size_ - offset) return false;
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(offset));
  in_.read(static_cast<char*>(dst), static_cast<std::streamsize>(n));
  return static_cast<std::size_t>(in_.gcount()) == n;
}

std::uint16_t lasMinRecordLength(int pointFormat) {
  static constexpr std::array<std::uint16_t, 11> sizes = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  return pointFormat >= 0 && pointFormat <= 10 ? sizes[static_cast<std::size_t>(pointFormat)] : 0;
}

namespace {

template <typename T>
T get(const unsigned char* buf, std::size_t size, std::size_t off) {
  T v{};
  if (off <= size && sizeof(T) <= size - off) std::memcpy(&v, buf + off, sizeof(T));
  return v;
}

std::string text(const unsigned char* p, std::size_t n) {
  if (n == 0) return {};  // an empty body's data() may be null
  const char* c = reinterpret_cast<const char*>(p);
  std::string s(c, strnlen(c, n));
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

double unitToMetre(int code) {
  switch (code) {
    case 9001: return 1.0;
    case 9002: return 0.3048;
    case 9003: return 1200.0 / 3937.0;  // US survey foot
    default: return 0.0;
  }
}

// GeoKeyDirectoryTag (record 34735): header of 4 shorts, then 4 shorts per key.
void readGeoKeys(const std::vector<unsigned char>& body, LasHeader& h) {
  if (body.size() < 8) return;
  const auto keys = get<std::uint16_t>(body.data(), body.size(), 6);
  std::string projected, geographic;
  for (std::size_t k = 0; k < keys; ++k) {
    const std::size_t off = 8 + k * 8;
    if (off + 8 > body.size()) break;
    const auto id = get<std::uint16_t>(body.data(), body.size(), off);
    const auto location = get<std::uint16_t>(body.data(), body.size(), off + 2);
    const auto value = get<std::uint16_t>(body.data(), body.size(), off + 6);
    if (location != 0 || value == 0 || value == 32767) continue;  // not inline, undefined or user-defined
    switch (id) {
      case 3072: projected = "EPSG:" + std::to_string(value); break;   // ProjectedCSTypeGeoKey
      case 2048: geographic = "EPSG:" + std::to_string(value); break;  // GeographicTypeGeoKey
      case 3076: h.geotiffLinearUnit = unitToMetre(value); break;      // ProjLinearUnitsGeoKey
      case 4096: h.geotiffVerticalCs = value; break;                   // VerticalCSTypeGeoKey
      case 4099: h.geotiffVerticalUnit = unitToMetre(value); break;    // VerticalUnitsGeoKey
      default: break;
    }
  }
  h.geotiffEpsg = !projected.empty() ? projected : geographic;
}

void readRecord(LasHeader& h, const std::string& user, std::uint16_t record, const std::vector<unsigned char>& body) {
  if (user == "LASF_Projection") {
    if (record == 2112 && h.wkt.empty()) h.wkt = text(body.data(), body.size());
    else if (record == 34735) readGeoKeys(body, h);
  } else if (user == "laszip encoded" && record == 22204) {
    h.compressed = true;
    h.laszip = body;
  } else if (user == "copc" && record == 1) {
    h.copcInfo = body;
  } else if (user == "LASF_Spec" && record == 4) {
    h.extraBytesDescribed = 0;
    for (std::size_t off = 0; off + 192 <= body.size(); off += 192) {  // one 192-byte descriptor per field
      static constexpr std::array<std::uint8_t, 11> typeSize = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
      const auto type = body[off + 2];
      const auto options = body[off + 3];
      h.extraBytesDescribed += type == 0 ? options : (type < typeSize.size() ? typeSize[type] : 0);
    }
  }
}

// Only these records' bodies are read (bounded by the file size).
bool wanted(const std::string& user, std::uint16_t record) {
  return (user == "LASF_Projection" && (record == 2112 || record == 34735)) ||
         (user == "laszip encoded" && record == 22204) || (user == "LASF_Spec" && record == 4) ||
         (user == "copc" && record == 1);
}

}  // namespace

LasHeader readLasHeader(LasBytes& bytes, const std::string& name) {
  const std::uint64_t fileSize = bytes.size();
  std::array<unsigned char, 375> head{};
  const std::size_t got = static_cast<std::size_t>(std::min<std::uint64_t>(fileSize, head.size()));
  if (got < 227 || !bytes.read(0, head.data(), got) || std::memcmp(head.data(), "LASF", 4) != 0)
    throw Error("'" + name + "' is not a LAS file (no 'LASF' signature and 227-byte header)", "give a LAS 1.0-1.4 file");
  const unsigned char* b = head.data();
  LasHeader h;
  h.globalEncoding = get<std::uint16_t>(b, got, 6);
  h.versionMajor = b[24];
  h.versionMinor = b[25];
  h.systemId = text(b + 26, 32);
  h.software = text(b + 58, 32);
  h.headerSize = get<std::uint16_t>(b, got, 94);
  h.pointOffset = get<std::uint32_t>(b, got, 96);
  h.vlrCount = get<std::uint32_t>(b, got, 100);
  const std::uint8_t formatByte = b[104];
  h.compressed = (formatByte & 0xc0) != 0;
  h.pointFormat = formatByte & 0x3f;
  h.recordLength = get<std::uint16_t>(b, got, 105);
  h.legacyPointCount = get<std::uint32_t>(b, got, 107);
  h.pointCount = h.legacyPointCount;
  for (int k = 0; k < 3; ++k) {
    h.scale[k] = get<double>(b, got, 131 + 8 * static_cast<std::size_t>(k));
    h.offset[k] = get<double>(b, got, 155 + 8 * static_cast<std::size_t>(k));
  }
  const double maxX = get<double>(b, got, 179), minX = get<double>(b, got, 187);
  const double maxY = get<double>(b, got, 195), minY = get<double>(b, got, 203);
  h.zmax = get<double>(b, got, 211);
  h.zmin = get<double>(b, got, 219);
  const std::string where = "'" + name + "'";
  if (h.versionMajor != 1 || h.versionMinor > 4)
    throw Error(where + " is LAS " + std::to_string(h.versionMajor) + "." + std::to_string(h.versionMinor) +
                    ", not a LAS 1.0-1.4 file",
                "convert it to LAS 1.4 (e.g. `pdal translate in.las out.las --writers.las.minor_version=4`)");
  if (h.headerSize < 227 || h.headerSize > fileSize)
    throw Error(where + ": header size " + std::to_string(h.headerSize) + " is impossible (227 to the file size)",
                "the file is damaged; rewrite it with `pdal translate` or `las2las`");
  if (h.versionMinor >= 4 && h.headerSize >= 375 && got >= 375) {
    h.evlrOffset = get<std::uint64_t>(b, got, 235);
    h.evlrCount = get<std::uint32_t>(b, got, 243);
    const auto n64 = get<std::uint64_t>(b, got, 247);
    if (n64 > 0) h.pointCount = n64;  // 0: only the legacy 32-bit count is set
  }
  if (!(h.pointOffset >= h.headerSize && h.pointOffset <= fileSize))
    throw Error(where + ": offset to point data " + std::to_string(h.pointOffset) + " is outside the file (header " +
                    std::to_string(h.headerSize) + " bytes, file " + std::to_string(fileSize) + " bytes)",
                "the file is damaged or truncated");
  h.extent.expand(minX, minY);
  h.extent.expand(maxX, maxY);

  // VLRs: 54-byte header (reserved u16, user id char[16], record id u16, length u16,
  // description char[32]), between the header and the point data.
  std::uint64_t at = h.headerSize;
  for (std::uint32_t i = 0; i < h.vlrCount && at + 54 <= h.pointOffset; ++i) {
    std::array<unsigned char, 54> vh{};
    if (!bytes.read(at, vh.data(), vh.size())) break;
    const std::string user = text(vh.data() + 2, 16);
    const auto record = get<std::uint16_t>(vh.data(), vh.size(), 18);
    const auto length = get<std::uint16_t>(vh.data(), vh.size(), 20);
    at += 54;
    if (at + length > h.pointOffset) break;  // runs into the points: ignore the rest
    if (wanted(user, record)) {
      std::vector<unsigned char> body(length);
      if (!bytes.read(at, body.data(), length)) break;
      readRecord(h, user, record, body);
    }
    at += length;
  }
  // EVLRs (1.4): 60-byte header (reserved u16, user id char[16], record id u16, length u64,
  // description char[32]), usually after the point data.
  if (h.evlrOffset > 0 && h.evlrOffset < fileSize) {
    at = h.evlrOffset;
    for (std::uint32_t i = 0; i < h.evlrCount && at <= fileSize && fileSize - at >= 60; ++i) {
      std::array<unsigned char, 60> vh{};
      if (!bytes.read(at, vh.data(), vh.size())) break;
      const std::string user = text(vh.data() + 2, 16);
      const auto record = get<std::uint16_t>(vh.data(), vh.size(), 18);
      const auto length = get<std::uint64_t>(vh.data(), vh.size(), 20);
      at += 60;
      if (length > fileSize - at) break;
      if (wanted(user, record)) {
        std::vector<unsigned char> body(static_cast<std::size_t>(length));
        if (!bytes.read(at, body.data(), body.size())) break;
        readRecord(h, user, record, body);
      }
      at += length;
    }
  }
  // A WKT of a few bytes (e.g. "''") is garbage: fall back to the GeoTIFF keys.
  h.crs = h.wkt.size() > 16 ? h.wkt : h.geotiffEpsg;

  if (lasMinRecordLength(h.pointFormat) == 0)
    throw Error(where + ": unknown point data record format " + std::to_string(h.pointFormat),
                "LAS 1.0-1.4 defines formats 0 to 10");
  if (h.recordLength < lasMinRecordLength(h.pointFormat))
    throw Error(where + ": point record length " + std::to_string(h.recordLength) + " is shorter than point format " +
                    std::to_string(h.pointFormat) + "'s " + std::to_string(lasMinRecordLength(h.pointFormat)) + " bytes",
                "the file is damaged; rewrite it with `pdal translate` or `las2las`");
  if (h.compressed) return h;  // the LAZ reader checks the count against its chunk table
  const std::uint64_t available = (fileSize - h.pointOffset) / h.recordLength;
  if (h.pointCount > available)
    throw Error(where + ": the header declares " + std::to_string(h.pointCount) + " points of " +
                    std::to_string(h.recordLength) + " bytes but the file holds only " + std::to_string(available),
                "the file is truncated; download or copy it again");
  const bool evlrsAfter = h.evlrOffset > h.pointOffset && h.evlrOffset <= fileSize;
  const std::uint64_t held = ((evlrsAfter ? h.evlrOffset : fileSize) - h.pointOffset) / h.recordLength;
  if (held > h.pointCount) h.unreadRecords = held - h.pointCount;
  return h;
}

LasHeader readLasHeader(const std::filesystem::path& path) {
  LasFileBytes bytes(path);
  return readLasHeader(bytes, path.string());
}

}  // namespace tg::io
