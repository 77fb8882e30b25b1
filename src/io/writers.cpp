// Writers for GIS files: GeoTIFF (GDAL GTiff driver), PNG/JPEG + world file, OGR vector files,
// and LAS 1.2 (ASPRS LAS Specification 1.2, 2008: public header block, VLRs, point data record
// format 3; GeoTIFF keys per the GeoTIFF 1.0 specification, section 2.7).
//
// LAS is written by hand: the format is a fixed little-endian header plus fixed-size records, and
// no Debian-packaged LAS writer is a dependency of this project (GDAL has no LAS driver).
#include "io/writers.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>
#include <cpl_conv.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>

#include "core/atomic_file.hpp"
#include "core/diagnostics.hpp"
#include "core/strings.hpp"
#include "io/gdal_util.hpp"

namespace tg {
namespace fs = std::filesystem;
namespace {

// Sets a thread-local GDAL config option for the lifetime of this object.
class ScopedConfig {
 public:
  ScopedConfig(const char* key, const char* value) : key_(key) {
    if (const char* old = CPLGetThreadLocalConfigOption(key, nullptr)) old_ = old;
    CPLSetThreadLocalConfigOption(key, value);
  }
  ~ScopedConfig() { CPLSetThreadLocalConfigOption(key_.c_str(), old_ ? old_->c_str() : nullptr); }
  ScopedConfig(const ScopedConfig&) = delete;
  ScopedConfig& operator=(const ScopedConfig&) = delete;

 private:
  std::string key_;
  std::optional<std::string> old_;
};

// A temporary path next to `target` that keeps its extension (drivers look at it).
fs::path gdalTempFor(const fs::path& target) { return fs::path(tempPathFor(target).string() + target.extension().string()); }

// Moves `temp` and the sidecars GDAL wrote next to it (same stem, other extensions, and
// "<temp>.aux.xml") to the target's name. Removes them all on failure.
void commitWithSidecars(const fs::path& temp, const fs::path& target) {
  const std::string tempStem = (temp.parent_path() / temp.stem()).string();
  const std::string targetStem = (target.parent_path() / target.stem()).string();
  std::vector<std::pair<fs::path, fs::path>> moves;
  std::error_code ec;
  const fs::path dir = temp.has_parent_path() ? temp.parent_path() : fs::path(".");
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string p = e.path().string();
    if (e.path() == temp) continue;
    if (p == temp.string() + ".aux.xml") {
      moves.emplace_back(e.path(), fs::path(target.string() + ".aux.xml"));
    } else if (p.rfind(tempStem + ".", 0) == 0 && p.find('/', tempStem.size()) == std::string::npos) {
      moves.emplace_back(e.path(), fs::path(targetStem + p.substr(tempStem.size())));
    }
  }
  for (const auto& [from, to] : moves) commitTempFile(from, to);
  commitTempFile(temp, target);
}

void removeWithSidecars(const fs::path& temp) {
  std::error_code ec;
  const std::string tempStem = (temp.parent_path() / temp.stem()).string();
  const fs::path dir = temp.has_parent_path() ? temp.parent_path() : fs::path(".");
  std::vector<fs::path> doomed;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().string().rfind(tempStem + ".", 0) == 0) doomed.push_back(e.path());
  for (const auto& p : doomed) fs::remove(p, ec);
}

void makeParent(const fs::path& path) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  if (ec) throw Error("cannot create folder '" + path.parent_path().string() + "': " + ec.message());
}

std::array<double, 6> geoTransform(const GridGeometry& g) { return {g.x0, g.dx, 0.0, g.y0, 0.0, g.dy}; }

void checkGrid(const GridGeometry& g, const fs::path& path) {
  if (g.width <= 0 || g.height <= 0)
    throw Error("cannot write '" + path.string() + "': empty grid (" + std::to_string(g.width) + "x" +
                std::to_string(g.height) + ")");
}

}  // namespace

// ------------------------------------------------------------------------------------------
// GeoTIFF (streamed)

struct GeoTiffStreamWriter::Impl {
  fs::path target, temp;
  GDALDataset* ds = nullptr;
  GridGeometry grid;
  int channels = 1;
  bool isFloat = true;
  int rows = 0;
  bool done = false;
  std::vector<float> scratch;

  ~Impl() {
    if (ds) GDALClose(GDALDataset::ToHandle(ds));
    if (!done && !temp.empty()) removeWithSidecars(temp);
  }
  [[noreturn]] void fail(const std::string& what, const io::GdalErrorCapture& cap) {
    throw Error("cannot write '" + target.string() + "': " + what + ": " + cap.message());
  }
};

namespace {
std::unique_ptr<GeoTiffStreamWriter::Impl> openTiff(const GridGeometry& grid, const Crs& crs, int channels,
                                                    bool isFloat, const fs::path& path) {
  io::ensureGdal();
  checkGrid(grid, path);
  if (channels < 1 || channels > 4) throw Error("cannot write '" + path.string() + "': " + std::to_string(channels) +
                                                " channels", "images have 1 to 4 channels");
  makeParent(path);
  auto impl = std::make_unique<GeoTiffStreamWriter::Impl>();
  impl->target = path;
  impl->temp = gdalTempFor(path);
  impl->grid = grid;
  impl->channels = channels;
  impl->isFloat = isFloat;
  io::GdalErrorCapture cap;
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!drv) throw Error("GDAL has no GTiff driver");
  CPLStringList opts;
  opts.SetNameValue("TILED", "YES");
  opts.SetNameValue("BLOCKXSIZE", "256");
  opts.SetNameValue("BLOCKYSIZE", "256");
  opts.SetNameValue("BIGTIFF", "IF_SAFER");
  if (isFloat) {
    opts.SetNameValue("COMPRESS", "DEFLATE");
    opts.SetNameValue("PREDICTOR", "3");
  } else if (channels == 3) {
    opts.SetNameValue("COMPRESS", "JPEG");
    opts.SetNameValue("PHOTOMETRIC", "YCBCR");
    opts.SetNameValue("JPEG_QUALITY", "90");
  } else {
    opts.SetNameValue("COMPRESS", "DEFLATE");
    opts.SetNameValue("PREDICTOR", "2");
    if (channels == 4) { opts.SetNameValue("PHOTOMETRIC", "RGB"); opts.SetNameValue("ALPHA", "YES"); }
    if (channels == 2) opts.SetNameValue("ALPHA", "YES");
  }
  impl->ds = drv->Create(impl->temp.c_str(), grid.width, grid.height, channels, isFloat ? GDT_Float32 : GDT_Byte,
                         opts.List());
  if (!impl->ds) impl->fail("GDAL could not create the GeoTIFF", cap);
  auto gt = geoTransform(grid);
  impl->ds->SetGeoTransform(gt.data());
  if (!crs.empty()) {
    const OGRSpatialReference srs = io::srsFromCrs(crs);
    impl->ds->SetSpatialRef(&srs);
  }
  if (isFloat) impl->ds->GetRasterBand(1)->SetNoDataValue(-9999.0);
  return impl;
}
}  // namespace

GeoTiffStreamWriter::GeoTiffStreamWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GeoTiffStreamWriter::~GeoTiffStreamWriter() = default;
GeoTiffStreamWriter::GeoTiffStreamWriter(GeoTiffStreamWriter&&) noexcept = default;
GeoTiffStreamWriter& GeoTiffStreamWriter::operator=(GeoTiffStreamWriter&&) noexcept = default;

GeoTiffStreamWriter GeoTiffStreamWriter::elevation(const GridGeometry& grid, const Crs& crs, const fs::path& path) {
  return GeoTiffStreamWriter(openTiff(grid, crs, 1, true, path));
}
GeoTiffStreamWriter GeoTiffStreamWriter::image(const GridGeometry& grid, const Crs& crs, int channels,
                                               const fs::path& path) {
  return GeoTiffStreamWriter(openTiff(grid, crs, channels, false, path));
}

int GeoTiffStreamWriter::rowsWritten() const { return impl_ ? impl_->rows : 0; }

void GeoTiffStreamWriter::setMetadata(const std::string& name, const std::string& value) {
  if (!impl_ || impl_->done) throw Error("GeoTIFF writer used after commit");
  io::GdalErrorCapture cap;
  if (impl_->ds->SetMetadataItem(name.c_str(), value.c_str()) != CE_None) impl_->fail("setting metadata '" + name + "' failed", cap);
}

void GeoTiffStreamWriter::writeRows(int firstRow, int rows, const float* data) {
  if (!impl_ || impl_->done) throw Error("GeoTIFF writer used after commit");
  Impl& m = *impl_;
  if (!m.isFloat) throw Error("cannot write '" + m.target.string() + "': float rows given to an image writer");
  if (firstRow != m.rows || rows < 0 || firstRow + rows > m.grid.height)
    throw Error("cannot write '" + m.target.string() + "': rows " + std::to_string(firstRow) + ".." +
                std::to_string(firstRow + rows) + " out of order (next is " + std::to_string(m.rows) + " of " +
                std::to_string(m.grid.height) + ")");
  if (rows == 0) return;
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(m.grid.width);
  m.scratch.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.scratch[i] = std::isnan(data[i]) ? -9999.0f : data[i];
  io::GdalErrorCapture cap;
  if (m.ds->GetRasterBand(1)->RasterIO(GF_Write, 0, firstRow, m.grid.width, rows, m.scratch.data(), m.grid.width, rows,
                                       GDT_Float32, 0, 0, nullptr) != CE_None)
    m.fail("writing rows failed", cap);
  m.rows += rows;
}

void GeoTiffStreamWriter::writeRows(int firstRow, int rows, const std::uint8_t* data) {
  if (!impl_ || impl_->done) throw Error("GeoTIFF writer used after commit");
  Impl& m = *impl_;
  if (m.isFloat) throw Error("cannot write '" + m.target.string() + "': byte rows given to an elevation writer");
  if (firstRow != m.rows || rows < 0 || firstRow + rows > m.grid.height)
    throw Error("cannot write '" + m.target.string() + "': rows " + std::to_string(firstRow) + ".." +
                std::to_string(firstRow + rows) + " out of order (next is " + std::to_string(m.rows) + ")");
  if (rows == 0) return;
  io::GdalErrorCapture cap;
  const int c = m.channels;
  if (m.ds->RasterIO(GF_Write, 0, firstRow, m.grid.width, rows, const_cast<std::uint8_t*>(data), m.grid.width, rows,
                     GDT_Byte, c, nullptr, c, static_cast<GSpacing>(m.grid.width) * c, 1, nullptr) != CE_None)
    m.fail("writing rows failed", cap);
  m.rows += rows;
}

void GeoTiffStreamWriter::commit() {
  if (!impl_ || impl_->done) throw Error("GeoTIFF writer committed twice");
  Impl& m = *impl_;
  if (m.rows != m.grid.height)
    throw Error("cannot finish '" + m.target.string() + "': only " + std::to_string(m.rows) + " of " +
                std::to_string(m.grid.height) + " rows were written");
  io::GdalErrorCapture cap;
  CPLErrorReset();
  GDALClose(GDALDataset::ToHandle(m.ds));
  m.ds = nullptr;
  if (CPLGetLastErrorType() >= CE_Failure) m.fail("closing the GeoTIFF failed (disk full?)", cap);
  commitWithSidecars(m.temp, m.target);
  m.done = true;
}

void writeElevationGeoTiff(const ElevationRaster& raster, const fs::path& path,
                           const std::vector<std::pair<std::string, std::string>>& metadata) {
  checkGrid(raster.grid, path);
  if (raster.z.size() != raster.grid.cells())
    throw Error("cannot write '" + path.string() + "': " + std::to_string(raster.z.size()) + " heights for a " +
                std::to_string(raster.grid.width) + "x" + std::to_string(raster.grid.height) + " grid");
  auto w = GeoTiffStreamWriter::elevation(raster.grid, raster.crs, path);
  for (const auto& [name, value] : metadata) w.setMetadata(name, value);
  w.writeRows(0, raster.grid.height, raster.z.data());
  w.commit();
}

void writeImage(const Image& image, const fs::path& path) {
  checkGrid(image.grid, path);
  if (image.channels < 1 || image.channels > 4 ||
      image.pixels.size() != image.grid.cells() * static_cast<std::size_t>(image.channels))
    throw Error("cannot write '" + path.string() + "': malformed image (" + std::to_string(image.pixels.size()) +
                " bytes for " + std::to_string(image.grid.width) + "x" + std::to_string(image.grid.height) + "x" +
                std::to_string(image.channels) + ")");
  const std::string ext = toLower(path.extension().string());
  const Crs noCrs;
  if (ext == ".tif" || ext == ".tiff") {
    auto w = GeoTiffStreamWriter::image(image.grid, image.georeferenced ? image.crs : noCrs, image.channels, path);
    w.writeRows(0, image.grid.height, image.pixels.data());
    w.commit();
    return;
  }
  const bool png = ext == ".png";
  if (!png && ext != ".jpg" && ext != ".jpeg")
    throw Error("cannot write image '" + path.string() + "': unknown extension '" + ext + "'",
                "use .tif, .png or .jpg");
  io::ensureGdal();
  makeParent(path);
  io::GdalErrorCapture cap;
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName(png ? "PNG" : "JPEG");
  if (!mem || !drv) throw Error("GDAL lacks the MEM or PNG/JPEG driver");
  const int c = image.channels;
  GDALDataset* src = mem->Create("", image.grid.width, image.grid.height, c, GDT_Byte, nullptr);
  if (!src) throw Error("cannot write '" + path.string() + "': " + cap.message());
  const auto closeSrc = [&] { GDALClose(GDALDataset::ToHandle(src)); };
  if (src->RasterIO(GF_Write, 0, 0, image.grid.width, image.grid.height, const_cast<std::uint8_t*>(image.pixels.data()),
                    image.grid.width, image.grid.height, GDT_Byte, c, nullptr, c,
                    static_cast<GSpacing>(image.grid.width) * c, 1, nullptr) != CE_None) {
    closeSrc();
    throw Error("cannot write '" + path.string() + "': " + cap.message());
  }
  if (image.georeferenced && !image.crs.empty()) {
    const OGRSpatialReference srs = io::srsFromCrs(image.crs);
    src->SetSpatialRef(&srs);
  }
  const fs::path temp = gdalTempFor(path);
  CPLStringList opts;
  if (!png) opts.SetNameValue("QUALITY", "90");
  GDALDataset* out = drv->CreateCopy(temp.c_str(), src, FALSE, opts.List(), nullptr, nullptr);
  closeSrc();
  if (!out) {
    removeWithSidecars(temp);
    throw Error("cannot write '" + path.string() + "': " + cap.message());
  }
  CPLErrorReset();
  GDALClose(GDALDataset::ToHandle(out));
  if (CPLGetLastErrorType() >= CE_Failure) {
    removeWithSidecars(temp);
    throw Error("cannot write '" + path.string() + "': " + cap.message());
  }
  if (image.georeferenced) {
    // World file: pixel sizes, rotations, then the centre of the top-left pixel.
    const GridGeometry& g = image.grid;
    fs::path wld = path;
    wld.replace_extension(png ? ".pgw" : ".jgw");
    AtomicFile wf(wld);
    wf.stream().precision(17);
    wf.stream() << g.dx << "\n0\n0\n" << g.dy << "\n" << g.cellX(0) << "\n" << g.cellY(0) << "\n";
    wf.commit();
  }
  commitWithSidecars(temp, path);
}

// ------------------------------------------------------------------------------------------
// Vector files

namespace {

const char* vectorDriverFor(const std::string& ext) {
  if (ext == ".gpkg") return "GPKG";
  if (ext == ".geojson" || ext == ".json") return "GeoJSON";
  if (ext == ".shp") return "ESRI Shapefile";
  if (ext == ".gml") return "GML";
  if (ext == ".fgb") return "FlatGeobuf";
  return nullptr;
}

void setPoint(OGRSimpleCurve& c, const Point3& p, bool z) {
  if (z) c.addPoint(p.x, p.y, std::isnan(p.z) ? 0.0 : p.z);
  else c.addPoint(p.x, p.y);
}

std::unique_ptr<OGRGeometry> toOgr(const Geometry& g, bool z) {
  switch (g.type) {
    case Geometry::Type::None: return nullptr;
    case Geometry::Type::Point: {
      auto mk = [z](const Point3& p) {
        return z ? std::make_unique<OGRPoint>(p.x, p.y, std::isnan(p.z) ? 0.0 : p.z) : std::make_unique<OGRPoint>(p.x, p.y);
      };
      if (g.points.size() == 1) return mk(g.points[0]);
      auto mp = std::make_unique<OGRMultiPoint>();
      for (const auto& p : g.points) mp->addGeometryDirectly(mk(p).release());
      return mp;
    }
    case Geometry::Type::Line: {
      auto mk = [z](const std::vector<Point3>& line) {
        auto ls = std::make_unique<OGRLineString>();
        for (const auto& p : line) setPoint(*ls, p, z);
        return ls;
      };
      if (g.lines.size() == 1) return mk(g.lines[0]);
      auto ml = std::make_unique<OGRMultiLineString>();
      for (const auto& l : g.lines) ml->addGeometryDirectly(mk(l).release());
      return ml;
    }
    case Geometry::Type::Polygon: {
      auto mk = [z](const Polygon& poly) {
        auto pg = std::make_unique<OGRPolygon>();
        for (const auto& ring : poly.rings) {
          if (ring.empty()) continue;
          auto lr = std::make_unique<OGRLinearRing>();
          for (const auto& p : ring) setPoint(*lr, p, z);
          setPoint(*lr, ring.front(), z);  // close it
          pg->addRingDirectly(lr.release());
        }
        return pg;
      };
      if (g.polygons.size() == 1) return mk(g.polygons[0]);
      auto mp = std::make_unique<OGRMultiPolygon>();
      for (const auto& p : g.polygons) mp->addGeometryDirectly(mk(p).release());
      return mp;
    }
  }
  return nullptr;
}

}  // namespace

void writeFeatures(const FeatureSet& fs_, const fs::path& path) {
  const std::string ext = toLower(path.extension().string());
  const char* drvName = vectorDriverFor(ext);
  if (!drvName)
    throw Error("cannot write features '" + path.string() + "': unknown extension '" + ext + "'",
                "use .gpkg, .geojson, .shp, .gml or .fgb");
  io::ensureGdal();
  makeParent(path);
  io::GdalErrorCapture cap;
  std::optional<ScopedConfig> fixedDate;
  if (!CPLGetConfigOption("OGR_CURRENT_DATE", nullptr)) fixedDate.emplace("OGR_CURRENT_DATE", "2000-01-01T00:00:00.000Z");
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName(drvName);
  if (!drv) throw Error(std::string("GDAL has no ") + drvName + " driver");

  // Geometry type of the layer.
  bool any3d = false, multi = false;
  std::optional<Geometry::Type> type;
  bool mixed = false;
  for (const auto& f : fs_.features) {
    const Geometry& g = f.geometry;
    if (g.type == Geometry::Type::None) continue;
    if (type && *type != g.type) mixed = true;
    type = g.type;
    multi |= g.points.size() > 1 || g.lines.size() > 1 || g.polygons.size() > 1;
    auto check = [&](const Point3& p) { any3d |= !std::isnan(p.z); };
    for (const auto& p : g.points) check(p);
    for (const auto& l : g.lines) for (const auto& p : l) check(p);
    for (const auto& pg : g.polygons) for (const auto& r : pg.rings) for (const auto& p : r) check(p);
  }
  OGRwkbGeometryType gtype = wkbUnknown;
  if (type && !mixed) {
    switch (*type) {
      case Geometry::Type::Point: gtype = multi ? wkbMultiPoint : wkbPoint; break;
      case Geometry::Type::Line: gtype = multi ? wkbMultiLineString : wkbLineString; break;
      case Geometry::Type::Polygon: gtype = multi ? wkbMultiPolygon : wkbPolygon; break;
      case Geometry::Type::None: break;
    }
    if (any3d) gtype = wkbSetZ(gtype);
  }
  if (!type) gtype = wkbNone;

  const fs::path temp = gdalTempFor(path);
  CPLStringList dsOpts;
  if (ext == ".gml") {
    fs::path xsd = path.filename();
    xsd.replace_extension(".xsd");
    dsOpts.SetNameValue("XSISCHEMAURI", xsd.c_str());
  }
  GDALDataset* ds = drv->Create(temp.c_str(), 0, 0, 0, GDT_Unknown, dsOpts.List());
  if (!ds) {
    removeWithSidecars(temp);
    throw Error("cannot create '" + path.string() + "': " + cap.message());
  }
  bool ok = false;
  std::string why;
  try {
    std::optional<OGRSpatialReference> srs;
    if (!fs_.crs.empty()) srs = io::srsFromCrs(fs_.crs);
    const std::string layerName = fs_.layer.empty() ? path.stem().string() : fs_.layer;
    OGRLayer* layer = ds->CreateLayer(layerName.c_str(), srs ? &*srs : nullptr, gtype, nullptr);
    if (!layer) throw Error("cannot create layer '" + layerName + "' in '" + path.string() + "': " + cap.message());
    for (const auto& fld : fs_.fields) {
      OGRFieldDefn def(fld.name.c_str(), fld.type == Field::Type::Integer ? OFTInteger64
                                         : fld.type == Field::Type::Real  ? OFTReal
                                                                          : OFTString);
      if (layer->CreateField(&def) != OGRERR_NONE)
        throw Error("cannot create field '" + fld.name + "' in '" + path.string() + "': " + cap.message());
    }
    const bool tx = ds->StartTransaction(FALSE) == OGRERR_NONE;
    OGRFeatureDefn* defn = layer->GetLayerDefn();
    for (const auto& f : fs_.features) {
      OGRFeature of(defn);
      for (std::size_t i = 0; i < fs_.fields.size() && i < f.attributes.size(); ++i) {
        const int fi = static_cast<int>(i);
        const auto& a = f.attributes[i];
        if (std::holds_alternative<std::int64_t>(a)) of.SetField(fi, static_cast<GIntBig>(std::get<std::int64_t>(a)));
        else if (std::holds_alternative<double>(a)) of.SetField(fi, std::get<double>(a));
        else if (std::holds_alternative<std::string>(a)) of.SetField(fi, std::get<std::string>(a).c_str());
        else of.SetFieldNull(fi);
      }
      if (auto geom = toOgr(f.geometry, any3d)) of.SetGeometryDirectly(geom.release());
      if (layer->CreateFeature(&of) != OGRERR_NONE)
        throw Error("cannot write feature " + std::to_string(f.fid) + " to '" + path.string() + "': " + cap.message());
    }
    if (tx && ds->CommitTransaction() != OGRERR_NONE)
      throw Error("cannot write '" + path.string() + "': " + cap.message());
    ok = true;
  } catch (const Error& e) {
    why = e.what();
  }
  CPLErrorReset();
  GDALClose(GDALDataset::ToHandle(ds));
  if (ok && CPLGetLastErrorType() >= CE_Failure) {
    ok = false;
    why = "cannot finish '" + path.string() + "': " + cap.message();
  }
  if (!ok) {
    removeWithSidecars(temp);
    throw Error(why);
  }
  commitWithSidecars(temp, path);
}

// ------------------------------------------------------------------------------------------
// LAS 1.2

namespace {

template <class T>
void put(std::vector<char>& b, T v) {
  const auto at = b.size();
  b.resize(at + sizeof(T));
  std::memcpy(b.data() + at, &v, sizeof(T));  // LAS is little-endian, as is every target
}
void putText(std::vector<char>& b, const std::string& s, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) b.push_back(i < s.size() ? s[i] : '\0');
}

constexpr std::size_t kHeaderSize = 227, kRecordSize = 34;

}  // namespace

struct LasStreamWriter::Impl {
  AtomicFile file;
  fs::path target;
  double scale[3] = {0.001, 0.001, 0.001};
  double offset[3] = {0, 0, 0};
  std::uint64_t count = 0;
  double mn[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double mx[3] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                  -std::numeric_limits<double>::infinity()};
  std::vector<char> vlrs;
  std::uint32_t vlrCount = 0;
  std::vector<char> buf;
  bool done = false;

  explicit Impl(const fs::path& p) : file(p), target(p) {}

  std::vector<char> header() const {
    std::vector<char> h;
    h.reserve(kHeaderSize);
    putText(h, "LASF", 4);
    put<std::uint16_t>(h, 0);  // file source id
    put<std::uint16_t>(h, 0);  // global encoding (GPS week time)
    putText(h, "", 16);        // project GUID
    put<std::uint8_t>(h, 1);
    put<std::uint8_t>(h, 2);
    putText(h, "theatergen", 32);
    putText(h, "theatergen synthetic/export", 32);
    put<std::uint16_t>(h, 0);  // creation day: 0 for reproducible output
    put<std::uint16_t>(h, 0);  // creation year
    put<std::uint16_t>(h, static_cast<std::uint16_t>(kHeaderSize));
    put<std::uint32_t>(h, static_cast<std::uint32_t>(kHeaderSize + vlrs.size()));
    put<std::uint32_t>(h, vlrCount);
    put<std::uint8_t>(h, 3);
    put<std::uint16_t>(h, static_cast<std::uint16_t>(kRecordSize));
    put<std::uint32_t>(h, static_cast<std::uint32_t>(count));
    put<std::uint32_t>(h, static_cast<std::uint32_t>(count));  // every point is return 1 of 1
    for (int i = 0; i < 4; ++i) put<std::uint32_t>(h, 0);
    for (double s : scale) put<double>(h, s);
    for (double o : offset) put<double>(h, o);
    const bool any = count > 0;
    for (int k = 0; k < 3; ++k) {
      put<double>(h, any ? mx[k] : 0.0);
      put<double>(h, any ? mn[k] : 0.0);
    }
    return h;
  }
};

LasStreamWriter::LasStreamWriter(const fs::path& path, const Crs& crs, const Extent& expected)
    : impl_(std::make_unique<Impl>(path)) {
  Impl& m = *impl_;
  const bool geographic = !crs.empty() && crs.isGeographic();
  const double round = geographic ? 1.0 : 1000.0;
  if (expected.valid()) {
    m.offset[0] = std::floor(expected.xmin / round) * round;
    m.offset[1] = std::floor(expected.ymin / round) * round;
    const double span = std::max(expected.xmax - m.offset[0], expected.ymax - m.offset[1]);
    const double s = geographic ? 1e-7 : (span < 1.0e6 ? 0.001 : 0.01);
    m.scale[0] = m.scale[1] = s;
  } else if (geographic) {
    m.scale[0] = m.scale[1] = 1e-7;
  }
  // CRS VLR.
  if (!crs.empty()) {
    const auto code = crs.epsgCode();
    int epsg = 0;
    if (code && code->rfind("EPSG:", 0) == 0) epsg = std::atoi(code->c_str() + 5);
    std::vector<char> payload;
    std::uint16_t recordId;
    std::string description;
    if (epsg > 0 && epsg < 65536) {
      recordId = 34735;
      description = "GeoTIFF GeoKeyDirectoryTag";
      std::vector<std::array<std::uint16_t, 4>> keys;
      keys.push_back({1024, 0, 1, static_cast<std::uint16_t>(geographic ? 2 : 1)});  // GTModelTypeGeoKey
      keys.push_back({1025, 0, 1, 1});                                               // GTRasterTypeGeoKey: area
      if (geographic) keys.push_back({2048, 0, 1, static_cast<std::uint16_t>(epsg)});  // GeographicTypeGeoKey
      else {
        keys.push_back({3072, 0, 1, static_cast<std::uint16_t>(epsg)});  // ProjectedCSTypeGeoKey
        keys.push_back({3076, 0, 1, 9001});                              // ProjLinearUnitsGeoKey: metre
      }
      for (std::uint16_t v : {std::uint16_t{1}, std::uint16_t{1}, std::uint16_t{0}, static_cast<std::uint16_t>(keys.size())})
        put<std::uint16_t>(payload, v);
      for (const auto& k : keys) for (std::uint16_t v : k) put<std::uint16_t>(payload, v);
    } else {
      recordId = 2112;
      description = "OGC WKT coordinate system";
      io::ensureGdal();
      std::string wkt;
      try {
        OGRSpatialReference srs = io::srsFromCrs(crs);
        char* w = nullptr;
        if (srs.exportToWkt(&w) == OGRERR_NONE && w) wkt = w;
        CPLFree(w);
      } catch (const Error&) {
      }
      if (wkt.empty()) wkt = crs.wkt();
      payload.assign(wkt.begin(), wkt.end());
      payload.push_back('\0');
    }
    put<std::uint16_t>(m.vlrs, 0);
    putText(m.vlrs, "LASF_Projection", 16);
    put<std::uint16_t>(m.vlrs, recordId);
    put<std::uint16_t>(m.vlrs, static_cast<std::uint16_t>(payload.size()));
    putText(m.vlrs, description, 32);
    m.vlrs.insert(m.vlrs.end(), payload.begin(), payload.end());
    m.vlrCount = 1;
  }
  const auto h = m.header();
  m.file.stream().write(h.data(), static_cast<std::streamsize>(h.size()));
  m.file.stream().write(m.vlrs.data(), static_cast<std::streamsize>(m.vlrs.size()));
}

LasStreamWriter::~LasStreamWriter() = default;

std::uint64_t LasStreamWriter::pointCount() const { return impl_->count; }

void LasStreamWriter::append(const PointCloud& pc, std::size_t first, std::size_t count) {
  Impl& m = *impl_;
  if (m.done) throw Error("LAS writer used after commit");
  const std::size_t n = pc.size();
  if (pc.y.size() != n || pc.z.size() != n)
    throw Error("cannot write '" + m.target.string() + "': x, y and z have different lengths");
  const std::size_t last = count == 0 ? n : std::min(n, first + count);
  if (m.count + (last - first) > std::numeric_limits<std::uint32_t>::max())
    throw Error("cannot write '" + m.target.string() + "': more than 2^32 points", "LAS 1.2 counts are 32-bit");
  const bool hasClass = pc.classification.size() == n, hasInt = pc.intensity.size() == n;
  const bool hasRgb = pc.r.size() == n && pc.g.size() == n && pc.b.size() == n;
  m.buf.resize((last - first) * kRecordSize);
  char* o = m.buf.data();
  auto w = [&o](auto v) { std::memcpy(o, &v, sizeof(v)); o += sizeof(v); };
  for (std::size_t i = first; i < last; ++i) {
    const double c[3] = {pc.x[i], pc.y[i], pc.z[i]};
    for (int k = 0; k < 3; ++k) {
      const double q = std::nearbyint((c[k] - m.offset[k]) / m.scale[k]);
      if (!std::isfinite(c[k]) || q < std::numeric_limits<std::int32_t>::min() || q > std::numeric_limits<std::int32_t>::max())
        throw Error("cannot write '" + m.target.string() + "': point " + std::to_string(i) +
                    " is outside the range of the LAS scale/offset chosen at open (or not finite)");
      w(static_cast<std::int32_t>(q));
      const double stored = q * m.scale[k] + m.offset[k];
      m.mn[k] = std::min(m.mn[k], stored);
      m.mx[k] = std::max(m.mx[k], stored);
    }
    w(hasInt ? pc.intensity[i] : std::uint16_t{0});
    w(std::uint8_t{0x09});  // return 1 of 1
    w(static_cast<std::uint8_t>(hasClass ? (pc.classification[i] & 31) : 1));
    w(std::int8_t{0});      // scan angle rank
    w(std::uint8_t{0});     // user data
    w(std::uint16_t{0});    // point source id
    w(0.0);                 // GPS time
    w(hasRgb ? pc.r[i] : std::uint16_t{0});
    w(hasRgb ? pc.g[i] : std::uint16_t{0});
    w(hasRgb ? pc.b[i] : std::uint16_t{0});
  }
  m.file.stream().write(m.buf.data(), static_cast<std::streamsize>(m.buf.size()));
  m.count += last - first;
}

void LasStreamWriter::commit() {
  Impl& m = *impl_;
  if (m.done) throw Error("LAS writer committed twice");
  const auto h = m.header();
  m.file.stream().seekp(0);
  m.file.stream().write(h.data(), static_cast<std::streamsize>(h.size()));
  m.file.commit();
  m.done = true;
}

void writeLas(const PointCloud& cloud, const fs::path& path) {
  Extent e = cloud.extent;
  if (!e.valid())
    for (std::size_t i = 0; i < cloud.size(); ++i) e.expand(cloud.x[i], cloud.y[i]);
  LasStreamWriter w(path, cloud.crs, e);
  w.append(cloud);
  w.commit();
}

}  // namespace tg
