#pragma once
// LAS point reader (ASPRS LAS 1.0-1.4, point data record formats 0-10), written by hand because
// no LAS library is packaged for Debian 12 (PDAL, libLAS and LASzip are not) and GDAL 3.6 has no
// LAS driver. Small on purpose, and fuzzed (tests/io/fuzz_las.cpp).
//
// Reading rules:
//  - Records are read in chunks (at most `chunkPoints` records and 4 MiB per chunk), so memory is
//    the output plus one chunk; nothing is allocated from a count the file size cannot back.
//  - Coordinates are integer * scale + offset (header). Records longer than their format (extra
//    bytes, e.g. IGN LiDAR HD's 56) are skipped over; waveform packets (formats 4, 5, 9, 10) are
//    not read.
//  - Classification: 5 bits in formats 0-5 (flags synthetic/key-point/withheld in bits 5-7),
//    8 bits in formats 6-10 (codes above 31, e.g. 208, are kept as they are). Withheld points
//    are kept (as PDAL does); filter them with the class list if needed.
//  - RGB is copied as stored (16-bit fields; some writers put 8-bit values in them).
//  - LAZ (compression bit 7/6 of the format byte, or a LASzip VLR) is decoded chunk by chunk
//    (io/laz_decoder.hpp) into the same records: point-wise LASzip (point formats 0-3 with extra
//    bytes) and layered LASzip (LAS 1.4 point formats 6-10 with extra bytes); of layered LAZ,
//    readLasPoints decodes only the layers a cloud keeps (z, classification, intensity, RGB).
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>

#include "data/point_cloud.hpp"
#include "geo/crs.hpp"
#include "io/las_header.hpp"

namespace tg::io {

// Every field of one point data record.
struct LasPoint {
  std::int32_t X = 0, Y = 0, Z = 0;  // stored integers
  double x = 0, y = 0, z = 0;        // scaled and offset (file CRS units)
  std::uint16_t intensity = 0;
  std::uint8_t returnNumber = 0;     // 0-7 (formats 0-5), 0-15 (6-10)
  std::uint8_t numberOfReturns = 0;
  std::uint8_t classification = 0;   // 0-31 (formats 0-5), 0-255 (6-10)
  bool synthetic = false, keyPoint = false, withheld = false, overlap = false;  // overlap: 6-10 only
  std::uint8_t scannerChannel = 0;   // 6-10 only
  bool scanDirection = false, edgeOfFlightLine = false;
  double scanAngle = 0;              // degrees (formats 0-5: whole degrees; 6-10: 0.006 degree steps)
  std::uint8_t userData = 0;
  std::uint16_t pointSourceId = 0;
  double gpsTime = std::numeric_limits<double>::quiet_NaN();  // NaN when the format has none
  std::uint16_t red = 0, green = 0, blue = 0, nir = 0;
  bool hasRgb = false, hasNir = false;
};

// Decodes one record of `h.pointFormat` (at least lasMinRecordLength bytes at `record`).
LasPoint decodeLasRecord(const unsigned char* record, const LasHeader& h);
bool lasFormatHasRgb(int pointFormat);

struct LasReadOptions {
  std::array<bool, 256> keepClass = allClasses();  // by classification code
  std::uint64_t thin = 1;                 // keep every Nth point passing the class and bbox filters (1 = all)
  std::optional<Extent> bbox;             // points inside it (borders included), in the output CRS
  std::optional<Extent> prefilter;        // optional, file CRS: points outside are dropped before
                                          // transforming (must contain the bbox's preimage)
  const Transformer* transform = nullptr; // file CRS -> output CRS for x/y (z kept); null = none
  std::size_t chunkPoints = 1u << 16;
  static std::array<bool, 256> allClasses() {
    std::array<bool, 256> a{};
    a.fill(true);
    return a;
  }
};

struct LasReadStats {
  std::uint64_t records = 0;           // records read
  std::uint64_t otherClass = 0;        // dropped by the class list
  std::uint64_t outside = 0;           // dropped by the bbox
  std::uint64_t thinned = 0;           // dropped by `thin`
  std::uint64_t failedTransform = 0;   // not transformable into the output CRS
  std::uint64_t chunksSkipped = 0;     // COPC with a bbox: chunks (hierarchy nodes) outside it, not decoded
  std::uint64_t chunksDecoded = 0;     // LAZ: chunks decoded
  std::array<std::uint64_t, 256> classes{};  // histogram of every record read, by class
};

// Reads the points of `h` (from readLasHeader on the same bytes) into a cloud whose crs is left
// empty (the caller sets it) and whose verticalUnit is 1. `name` is used in errors. Throws
// tg::Error for an unsupported or damaged LAZ (naming the chunk), an impossible scale (0 or not
// finite) or a read failure. COPC (io/copc.hpp) with a rectangle in the file CRS (the prefilter,
// or the bbox without a transform): only the chunks of the hierarchy nodes whose cubes intersect
// it are decoded; a damaged hierarchy is a tg::Error naming the file and the page or node.
PointCloud readLasPoints(LasBytes& bytes, const LasHeader& h, const LasReadOptions& options, const std::string& name,
                         LasReadStats* stats = nullptr);

// The CRS of a LAS file: `declared` when not empty, else the WKT record when PROJ reads it, else
// the GeoTIFF EPSG code; nullopt when none is usable. `why` says what was found (for errors).
std::optional<Crs> lasCrs(const LasHeader& h, const Crs& declared, std::string* why = nullptr);

// Metres per z unit: the GeoTIFF VerticalUnitsGeoKey (unless `crsDeclared`), else the vertical
// axis unit of a compound CRS, else the horizontal unit of a projected CRS (the LAS convention:
// z in the same unit as x/y, e.g. feet for Autzen), else 1 (geographic or unknown CRS: metres).
double lasVerticalUnit(const LasHeader& h, const Crs& crs, bool crsDeclared);

}  // namespace tg::io
