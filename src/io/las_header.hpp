#pragma once
// LAS public header block and (E)VLRs (ASPRS LAS 1.0-1.4, "Public Header Block", "Variable
// Length Records", "Extended Variable Length Records"): everything needed to probe a .las source
// (bounds, point count, CRS from the OGC WKT or GeoTIFF-key VLRs) and to read its points
// (io/las_reader.hpp) without trusting any field: offsets, counts and lengths are checked
// against the byte size of the input, so a corrupt header can neither over-read nor make the
// reader allocate more than the file could hold.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "geo/extent.hpp"

namespace tg::io {

// Random access to the bytes of a LAS file (a file on disk, or memory for tests and fuzzing).
class LasBytes {
 public:
  virtual ~LasBytes() = default;
  [[nodiscard]] virtual std::uint64_t size() const = 0;
  // Reads exactly n bytes at `offset`; false (dst unspecified) when fewer are available.
  virtual bool read(std::uint64_t offset, void* dst, std::size_t n) = 0;
};

class LasMemoryBytes final : public LasBytes {
 public:
  LasMemoryBytes(const void* data, std::size_t n) : data_(static_cast<const unsigned char*>(data)), n_(n) {}
  [[nodiscard]] std::uint64_t size() const override { return n_; }
  bool read(std::uint64_t offset, void* dst, std::size_t n) override;

 private:
  const unsigned char* data_;
  std::size_t n_;
};

class LasFileBytes final : public LasBytes {
 public:
  explicit LasFileBytes(const std::filesystem::path& path);  // throws tg::Error naming the file
  [[nodiscard]] std::uint64_t size() const override { return size_; }
  bool read(std::uint64_t offset, void* dst, std::size_t n) override;

 private:
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

// Byte sizes of the point data record formats 0-10 without extra bytes (LAS 1.4 R15 table 8 ff.).
// 0 for an unknown format.
std::uint16_t lasMinRecordLength(int pointFormat);

struct LasHeader {
  int versionMajor = 0, versionMinor = 0;
  int pointFormat = 0;              // 0-10 (compression bits 6-7 of the format byte removed)
  bool compressed = false;          // LAZ: format byte bit 7 or 6 set, or a LASzip VLR present
  std::uint16_t globalEncoding = 0; // bit 4: the CRS is WKT (LAS 1.4)
  std::uint16_t headerSize = 0;
  std::uint32_t pointOffset = 0;    // offset to point data, bytes from the file start
  std::uint16_t recordLength = 0;   // bytes per point record (>= lasMinRecordLength: extra bytes follow)
  std::uint64_t pointCount = 0;     // 1.4 64-bit count when set, else the legacy 32-bit one
  std::uint64_t legacyPointCount = 0;
  // Whole records between the declared points and the end of the point data (the EVLRs or the
  // file's end) that the header does not count: never read, reported (Las.UnreadRecords).
  std::uint64_t unreadRecords = 0;
  std::uint32_t vlrCount = 0;
  std::uint64_t evlrOffset = 0;     // LAS 1.4 (0 = none)
  std::uint32_t evlrCount = 0;
  double scale[3] = {1, 1, 1};      // x, y, z: coordinate = integer * scale + offset
  double offset[3] = {0, 0, 0};
  Extent extent;                    // from the header's min/max X/Y
  double zmin = 0, zmax = 0;
  std::string systemId, software;

  // CRS records (LASF_Projection): OGC WKT (2112, VLR or EVLR) and GeoTIFF keys (34735).
  std::string wkt;                  // the raw WKT text (may be empty or garbage, e.g. "''")
  std::string geotiffEpsg;          // "EPSG:n" from ProjectedCSTypeGeoKey 3072 or GeographicTypeGeoKey 2048
  int geotiffVerticalCs = 0;        // VerticalCSTypeGeoKey 4096 (0 = none)
  double geotiffVerticalUnit = 0;   // metres per z unit from VerticalUnitsGeoKey 4099 (0 = none/unknown)
  double geotiffLinearUnit = 0;     // metres per x/y unit from ProjLinearUnitsGeoKey 3076 (0 = none/unknown)
  std::uint64_t extraBytesDescribed = 0;  // extra bytes named by the Extra Bytes VLR (LASF_Spec 4)
  std::vector<unsigned char> laszip;      // body of the LASzip VLR ("laszip encoded", 22204), LAZ only
  std::vector<unsigned char> copcInfo;    // body of the COPC info VLR ("copc", 1), COPC only (io/copc.hpp)
  // The CRS text to try first: the WKT when it looks like one (more than 16 bytes), else the
  // GeoTIFF EPSG code; empty when the file has none.
  std::string crs;
};

// Reads the header and (E)VLRs from `bytes`. Throws tg::Error naming `name` when it is not a
// LAS 1.0-1.4 file or a field is impossible (header size, point offset, record length shorter
// than its format, point data beyond the end of the file, unknown point format). Compressed
// (LAZ) input is checked the same way except for the point count against the file size (the
// point reader checks it against the chunk table); `compressed` is set.
LasHeader readLasHeader(LasBytes& bytes, const std::string& name);
LasHeader readLasHeader(const std::filesystem::path& path);

}  // namespace tg::io
