// LAS point reader, after ASPRS "LAS Specification 1.4 R15" (2019), section 2.6 (point data
// record formats 0-10: field offsets and bit layouts) and 1.2 (2008) for formats 0-3.
#include "io/las_reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <vector>

#include "core/diagnostics.hpp"
#include "io/gdal_util.hpp"
#include "io/copc.hpp"
#include "io/laz_decoder.hpp"

namespace tg::io {

namespace {

template <typename T>
T at(const unsigned char* p, std::size_t off) {
  T v;
  std::memcpy(&v, p + off, sizeof(T));  // LAS is little-endian, as is every target
  return v;
}

bool hasGps(int f) { return f == 1 || f >= 3; }

// Reserves the cloud for `n` points (unfiltered reads; a hint only, never beyond what the file's
// bytes could back).
void reserveCloud(PointCloud& pc, std::size_t n, bool rgb) {
  pc.x.reserve(n);
  pc.y.reserve(n);
  pc.z.reserve(n);
  pc.classification.reserve(n);
  pc.intensity.reserve(n);
  if (rgb) {
    pc.r.reserve(n);
    pc.g.reserve(n);
    pc.b.reserve(n);
  }
}

// What readLasPoints keeps of a record (decodeLasRecord's x, y, z, classification, intensity and
// colour, without the other fields).
struct CloudPoint {
  double x, y, z;
  std::uint16_t intensity, red, green, blue;
  std::uint8_t classification;
};

CloudPoint decodeCloudPoint(const unsigned char* r, const LasHeader& h, bool rgb) {
  CloudPoint p;
  p.x = at<std::int32_t>(r, 0) * h.scale[0] + h.offset[0];
  p.y = at<std::int32_t>(r, 4) * h.scale[1] + h.offset[1];
  p.z = at<std::int32_t>(r, 8) * h.scale[2] + h.offset[2];
  p.intensity = at<std::uint16_t>(r, 12);
  const bool legacy = h.pointFormat <= 5;
  p.classification = legacy ? r[15] & 0x1f : r[16];
  p.red = p.green = p.blue = 0;
  if (rgb) {
    const std::size_t c = legacy ? (h.pointFormat == 2 ? 20 : 28) : 30;
    p.red = at<std::uint16_t>(r, c);
    p.green = at<std::uint16_t>(r, c + 2);
    p.blue = at<std::uint16_t>(r, c + 4);
  }
  return p;
}

// The fields of a record that readLasPoints keeps: x, y, z, classification, intensity, RGB.
LazFields cloudFields() {
  LazFields f;
  f.flags = f.scanAngle = f.userData = f.pointSourceId = f.gpsTime = f.nir = f.extraBytes = f.wavePacket = false;
  return f;
}

// The points to decode from LAZ: all (every chunk), or of COPC with a rectangle in the file CRS
// (the prefilter, or the bbox without a transform) those of the hierarchy nodes whose cubes
// intersect it (the others are not decoded).
std::uint64_t selectCopcChunks(LasBytes& bytes, const LasHeader& h, const LasReadOptions& o, const std::string& name,
                               LazPointReader& laz, LasReadStats& st) {
  std::optional<Extent> rect = o.prefilter;
  if (!rect && o.bbox && (!o.transform || o.transform->isIdentity())) rect = o.bbox;
  if (h.copcInfo.empty() || !rect) {
    st.chunksDecoded += laz.chunkCount();
    return h.pointCount;
  }
  const std::vector<CopcNode> nodes = readCopcHierarchy(bytes, parseCopcInfo(h.copcInfo, name), name);
  std::map<std::uint64_t, std::size_t> byStart;
  for (std::size_t c = 0; c < laz.chunkCount(); ++c) byStart[laz.chunkStart(c)] = c;
  std::vector<std::size_t> chunks;
  for (const CopcNode& n : nodes) {
    const auto it = byStart.find(n.offset);
    if (it == byStart.end())
      throw Error("'" + name + "': COPC node " + n.key() + " at byte " + std::to_string(n.offset) +
                      " is not the start of a chunk of the chunk table",
                  "the COPC file is damaged; write it again");
    if (!n.bounds.intersects(*rect)) continue;
    chunks.push_back(it->second);
  }
  std::sort(chunks.begin(), chunks.end());
  chunks.erase(std::unique(chunks.begin(), chunks.end()), chunks.end());
  std::uint64_t points = 0;
  for (const std::size_t c : chunks) points += laz.chunkPoints(c);
  st.chunksDecoded += chunks.size();
  st.chunksSkipped += laz.chunkCount() - chunks.size();
  laz.selectChunks(std::move(chunks));
  return points;
}

}  // namespace

bool lasFormatHasRgb(int f) { return f == 2 || f == 3 || f == 5 || f == 7 || f == 8 || f == 10; }

LasPoint decodeLasRecord(const unsigned char* r, const LasHeader& h) {
  LasPoint p;
  const int f = h.pointFormat;
  p.X = at<std::int32_t>(r, 0);
  p.Y = at<std::int32_t>(r, 4);
  p.Z = at<std::int32_t>(r, 8);
  p.x = p.X * h.scale[0] + h.offset[0];
  p.y = p.Y * h.scale[1] + h.offset[1];
  p.z = p.Z * h.scale[2] + h.offset[2];
  p.intensity = at<std::uint16_t>(r, 12);
  const std::uint8_t b14 = r[14], b15 = r[15];
  if (f <= 5) {
    p.returnNumber = b14 & 0x07;
    p.numberOfReturns = (b14 >> 3) & 0x07;
    p.scanDirection = (b14 & 0x40) != 0;
    p.edgeOfFlightLine = (b14 & 0x80) != 0;
    p.classification = b15 & 0x1f;
    p.synthetic = (b15 & 0x20) != 0;
    p.keyPoint = (b15 & 0x40) != 0;
    p.withheld = (b15 & 0x80) != 0;
    p.scanAngle = at<std::int8_t>(r, 16);
    p.userData = r[17];
    p.pointSourceId = at<std::uint16_t>(r, 18);
    if (hasGps(f)) p.gpsTime = at<double>(r, 20);
    const std::size_t rgb = f == 2 ? 20 : 28;
    if (lasFormatHasRgb(f)) {
      p.hasRgb = true;
      p.red = at<std::uint16_t>(r, rgb);
      p.green = at<std::uint16_t>(r, rgb + 2);
      p.blue = at<std::uint16_t>(r, rgb + 4);
    }
  } else {
    p.returnNumber = b14 & 0x0f;
    p.numberOfReturns = (b14 >> 4) & 0x0f;
    p.synthetic = (b15 & 0x01) != 0;
    p.keyPoint = (b15 & 0x02) != 0;
    p.withheld = (b15 & 0x04) != 0;
    p.overlap = (b15 & 0x08) != 0;
    p.scannerChannel = (b15 >> 4) & 0x03;
    p.scanDirection = (b15 & 0x40) != 0;
    p.edgeOfFlightLine = (b15 & 0x80) != 0;
    p.classification = r[16];
    p.userData = r[17];
    p.scanAngle = at<std::int16_t>(r, 18) * 0.006;
    p.pointSourceId = at<std::uint16_t>(r, 20);
    p.gpsTime = at<double>(r, 22);
    if (lasFormatHasRgb(f)) {
      p.hasRgb = true;
      p.red = at<std::uint16_t>(r, 30);
      p.green = at<std::uint16_t>(r, 32);
      p.blue = at<std::uint16_t>(r, 34);
    }
    if (f == 8 || f == 10) {
      p.hasNir = true;
      p.nir = at<std::uint16_t>(r, 36);
    }
  }
  return p;
}

PointCloud readLasPoints(LasBytes& bytes, const LasHeader& h, const LasReadOptions& o, const std::string& name,
                         LasReadStats* stats) {
  const std::uint16_t minLength = lasMinRecordLength(h.pointFormat);
  if (minLength == 0 || h.recordLength < minLength)
    throw Error("'" + name + "': point format " + std::to_string(h.pointFormat) + " with " +
                    std::to_string(h.recordLength) + "-byte records cannot be read",
                "LAS 1.0-1.4 defines formats 0 to 10");
  for (int k = 0; k < 3; ++k)
    if (!(std::isfinite(h.scale[k]) && h.scale[k] != 0 && std::isfinite(h.offset[k])))
      throw Error("'" + name + "': scale factor " + std::to_string(h.scale[k]) + " / offset " + std::to_string(h.offset[k]) +
                      " of axis " + "xyz"[k] + " is impossible",
                  "the file is damaged; rewrite it with `pdal translate` or `las2las`");
  // LAZ: decoded chunk by chunk into the same records (the chunk table bounds the count); of
  // layered LAZ only the fields a cloud keeps (the others stay 0 in the records).
  std::unique_ptr<LazPointReader> laz;
  if (h.compressed) laz = std::make_unique<LazPointReader>(bytes, h, name, cloudFields());
  // Never trust the count beyond what the bytes can hold (readLasHeader checked it too).
  const std::uint64_t fileSize = bytes.size();
  const std::uint64_t available = h.pointOffset <= fileSize ? (fileSize - h.pointOffset) / h.recordLength : 0;
  LasReadStats local;
  LasReadStats& st = stats ? *stats : local;
  std::uint64_t count = laz ? h.pointCount : std::min(h.pointCount, available);
  if (laz) count = selectCopcChunks(bytes, h, o, name, *laz, st);
  const std::uint64_t thin = std::max<std::uint64_t>(1, o.thin);
  const bool rgb = lasFormatHasRgb(h.pointFormat);

  PointCloud pc;
  const bool unfiltered = !o.bbox && !o.prefilter &&
                          std::all_of(o.keepClass.begin(), o.keepClass.end(), [](bool b) { return b; });
  if (unfiltered) reserveCloud(pc, static_cast<std::size_t>(std::min(count / thin + 1, fileSize)), rgb);
  const std::size_t chunk = static_cast<std::size_t>(std::clamp<std::uint64_t>(
      std::min<std::uint64_t>({o.chunkPoints, (4u << 20) / h.recordLength, laz ? fileSize / h.recordLength : count}), 1,
      std::max<std::uint64_t>(count, 1)));  // LAZ: a batch never exceeds the file's bytes
  std::vector<unsigned char> buf;
  std::vector<CloudPoint> pts;
  std::vector<double> tx, ty;
  std::uint64_t passed = 0;  // points that passed every filter before thinning
  for (std::uint64_t first = 0; first < count; first += chunk) {
    const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, count - first));
    buf.resize(n * h.recordLength);
    if (laz ? laz->read(buf.data(), n) != n : !bytes.read(h.pointOffset + first * h.recordLength, buf.data(), buf.size()))
      throw Error("'" + name + "': cannot read points " + std::to_string(first) + " to " + std::to_string(first + n),
                  "the file is truncated or unreadable");
    pts.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const CloudPoint p = decodeCloudPoint(buf.data() + i * h.recordLength, h, rgb);
      ++st.records;
      ++st.classes[p.classification];
      if (!o.keepClass[p.classification]) {
        ++st.otherClass;
        continue;
      }
      if (o.prefilter && !(p.x >= o.prefilter->xmin && p.x <= o.prefilter->xmax && p.y >= o.prefilter->ymin &&
                           p.y <= o.prefilter->ymax)) {
        ++st.outside;
        continue;
      }
      pts.push_back(p);
    }
    if (o.transform && !o.transform->isIdentity() && !pts.empty()) {
      tx.resize(pts.size());
      ty.resize(pts.size());
      for (std::size_t i = 0; i < pts.size(); ++i) {
        tx[i] = pts[i].x;
        ty[i] = pts[i].y;
      }
      o.transform->transform(tx.data(), ty.data(), nullptr, pts.size());
      for (std::size_t i = 0; i < pts.size(); ++i) {
        pts[i].x = tx[i];
        pts[i].y = ty[i];
      }
    }
    for (const CloudPoint& p : pts) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
        ++st.failedTransform;
        continue;
      }
      if (o.bbox && !(p.x >= o.bbox->xmin && p.x <= o.bbox->xmax && p.y >= o.bbox->ymin && p.y <= o.bbox->ymax)) {
        ++st.outside;
        continue;
      }
      if (passed++ % thin != 0) {
        ++st.thinned;
        continue;
      }
      pc.x.push_back(p.x);
      pc.y.push_back(p.y);
      pc.z.push_back(p.z);
      pc.classification.push_back(p.classification);
      pc.intensity.push_back(p.intensity);
      if (rgb) {
        pc.r.push_back(p.red);
        pc.g.push_back(p.green);
        pc.b.push_back(p.blue);
      }
      pc.extent.expand(p.x, p.y);
    }
  }
  return pc;
}

std::optional<Crs> lasCrs(const LasHeader& h, const Crs& declared, std::string* why) {
  if (!declared.empty()) return declared;
  std::string found;
  if (h.wkt.size() > 16) {
    std::string err;
    if (auto c = Crs::tryFromUser(h.wkt, &err)) return c;
    found = "an OGC WKT record PROJ cannot read (" + err.substr(0, 160) + ")";
  } else if (!h.wkt.empty() || h.geotiffEpsg.empty()) {
    found = h.wkt.empty() ? "no CRS record" : "an OGC WKT record of only " + std::to_string(h.wkt.size()) + " bytes";
  }
  if (!h.geotiffEpsg.empty()) {
    std::string err;
    if (auto c = Crs::tryFromUser(h.geotiffEpsg, &err)) return c;
    found += (found.empty() ? "" : " and ") + std::string("GeoTIFF key ") + h.geotiffEpsg + " PROJ does not know";
  }
  if (why) *why = found.empty() ? "no usable CRS record" : found;
  return std::nullopt;
}

double lasVerticalUnit(const LasHeader& h, const Crs& crs, bool crsDeclared) {
  if (!crsDeclared && h.geotiffVerticalUnit > 0) return h.geotiffVerticalUnit;
  if (crs.empty()) return 1.0;
  try {
    ensureGdal();
    GdalErrorCapture quiet;
    const OGRSpatialReference srs = srsFromCrs(crs);
    if (srs.IsCompound() || srs.IsVertical()) {
      const double u = srs.GetTargetLinearUnits("VERT_CS");
      if (std::isfinite(u) && u > 0) return u;
    }
  } catch (const Error&) {
  }
  if (crs.isProjected()) {
    const double u = crs.linearUnitToMetre();
    if (std::isfinite(u) && u > 0) return u;
  }
  if (!crsDeclared && !crs.isGeographic() && h.geotiffLinearUnit > 0) return h.geotiffLinearUnit;
  return 1.0;
}

}  // namespace tg::io
