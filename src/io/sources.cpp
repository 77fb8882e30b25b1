// Local and remote sources behind one reader table: format names, probing (metadata only),
// acquisition and windowed elevation sampling, each dispatched to the reader that takes the
// source (geoserver, LAS, GDAL/OGR), as GDAL picks a driver for a file.
#include "io/sources.hpp"

#include <glob.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <optional>
#include <system_error>

#include "core/strings.hpp"
#include "io/acquisition.hpp"
#include "io/gdal_util.hpp"
#include "io/las_header.hpp"
#include "io/las_reader.hpp"
#include "io/laz_decoder.hpp"
#include "io/ows.hpp"
#include "io/readers.hpp"
#include "io/source_crs.hpp"

namespace tg {

namespace {

struct FormatName {
  const char* name;     // shown in suggestions
  const char* driver;   // GDAL short name ("LAS": handled by theatergen, not GDAL 3.6)
  std::vector<const char*> aliases;
};

const std::vector<FormatName>& formatTable() {
  static const std::vector<FormatName> table = {
      {"GTiff", "GTiff", {"GeoTIFF", "tif", "tiff", "COG"}},
      {"XYZ", "XYZ", {"ASCII XYZ"}},
      {"PNG", "PNG", {}},
      {"JPEG", "JPEG", {"jpg"}},
      {"AAIGrid", "AAIGrid", {"asc", "ESRI ASCII"}},
      {"VRT", "VRT", {}},
      {"Shapefile", "ESRI Shapefile", {"shp", "ESRI Shapefile"}},
      {"GML", "GML", {}},
      {"GeoJSON", "GeoJSON", {"json"}},
      {"GPKG", "GPKG", {"GeoPackage"}},
      {"OSM", "OSM", {"OpenStreetMap", "pbf"}},
      {"SQLite", "SQLite", {"SpatiaLite"}},
      {"FlatGeobuf", "FlatGeobuf", {"fgb"}},
      {"KML", "KML", {}},
      {"CSV", "CSV", {}},
      {"LAS", "LAS", {"LAZ"}},
  };
  return table;
}

std::string describe(const SourceDecl& s) { return "source '" + s.id + "' (" + s.path.string() + ")"; }

[[noreturn]] void sourceFail(const SourceDecl& s, const std::string& message, const std::string& hint = {}) {
  Diagnostic d;
  d.pointer = s.pointer;
  d.id = s.id;
  d.file = s.path.string();
  d.message = describe(s) + ": " + message;
  d.hint = hint;
  throw Error(d);
}

bool isLasPath(const std::filesystem::path& p) {
  const std::string ext = toLower(p.extension().string());
  return ext == ".las" || ext == ".laz";
}

// A LAS source's file name may be a glob pattern (`*`, `?`, `[...]`) naming the tiles of one
// survey, e.g. "ahn3_cropped_*.las": the matches, sorted, are read as one cloud.
bool isPattern(const std::filesystem::path& p) { return p.filename().string().find_first_of("*?[") != std::string::npos; }

// Checks the file exists; suggests a close file name in the same folder otherwise.
void requireFile(const SourceDecl& s) {
  std::error_code ec;
  if (s.path.empty()) sourceFail(s, "no path given", "set \"path\" to a local file");
  if (const auto st = std::filesystem::status(s.path, ec); std::filesystem::exists(st)) {
    // a FIFO or a device would block the reader (or never end): only files and folders are read
    if (std::filesystem::is_fifo(st) || std::filesystem::is_socket(st) || std::filesystem::is_character_file(st) ||
        std::filesystem::is_block_file(st))
      sourceFail(s, "'" + s.path.string() + "' is a FIFO, socket or device, not a file", "point the source at a regular file or folder");
    return;
  }
  const auto dir = s.path.parent_path().empty() ? std::filesystem::path(".") : s.path.parent_path();
  std::string hint = "check the path (relative paths are resolved against the description's folder)";
  if (std::filesystem::is_directory(dir, ec)) {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) names.push_back(e.path().filename().string());
    const std::string best = closestMatch(s.path.filename().string(), names);
    if (!best.empty()) hint = "did you mean '" + (dir / best).string() + "'?";
  } else {
    hint = "folder '" + dir.string() + "' does not exist";
  }
  sourceFail(s, "file not found", hint);
}

std::vector<std::filesystem::path> lasFiles(const SourceDecl& s) {
  if (!isPattern(s.path)) {
    requireFile(s);
    return {s.path};
  }
  glob_t g{};
  const int rc = ::glob(s.path.c_str(), 0, nullptr, &g);
  std::vector<std::filesystem::path> out;
  for (std::size_t i = 0; rc == 0 && i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  globfree(&g);
  std::sort(out.begin(), out.end());
  if (out.empty())
    sourceFail(s, "no file matches the pattern '" + s.path.string() + "'",
               "check the folder and the pattern (relative paths are resolved against the description's folder)");
  return out;
}

// The requested kind from a source's or acquisition's args ("kind"), Any when not given.
DataKind kindFromArg(const Json& args, const SourceDecl& s) {
  if (!args.is_object() || !args.contains("kind") || !args["kind"].is_string()) return DataKind::Any;
  const std::string k = toLower(args["kind"].get<std::string>());
  if (k == "elevation") return DataKind::Elevation;
  if (k == "image") return DataKind::Image;
  if (k == "features") return DataKind::Features;
  if (k == "pointcloud" || k == "point cloud") return DataKind::PointCloud;
  sourceFail(s, "unknown kind '" + args["kind"].get<std::string>() + "'",
             didYouMean(k, {"elevation", "image", "features"}));
}

// The GDAL driver for a declared format, or throws with a suggestion.
std::string resolveFormat(const SourceDecl& s) {
  if (s.format.empty()) return {};
  std::string d = gdalDriverFor(s.format);
  if (d.empty()) sourceFail(s, "unknown format '" + s.format + "'", didYouMean(s.format, knownFormats()));
  return d;
}

// The file's own CRS from a GDAL SRS: empty when it has none; one PROJ cannot read is an error
// only when the declaration gives no CRS to use instead.
Crs fileCrs(const SourceDecl& s, const OGRSpatialReference* srs, const char* what) {
  try {
    return io::crsFromSrs(srs);
  } catch (const Error& e) {
    if (s.crs.empty() && s.overrideCrs.empty())
      sourceFail(s, std::string(what) + " cannot be read: " + e.what(), "declare \"crs\" on the source");
    return {};
  }
}

DataKind guessRasterKind(GDALDataset& ds, const std::string& driver) {
  const int n = ds.GetRasterCount();
  if (driver == "PNG" || driver == "JPEG" || driver == "GIF" || driver == "WEBP") return DataKind::Image;
  if (n >= 3) {
    bool allByte = true;
    for (int b = 1; b <= n && b <= 4; ++b) allByte = allByte && ds.GetRasterBand(b)->GetRasterDataType() == GDT_Byte;
    if (allByte) return DataKind::Image;
    const GDALColorInterp ci = ds.GetRasterBand(1)->GetColorInterpretation();
    if (ci == GCI_RedBand) return DataKind::Image;  // 16-bit RGB imagery
    return DataKind::Elevation;  // multi-band non-image: band 1 (or "band") as heights
  }
  if (n == 1 && ds.GetRasterBand(1)->GetColorInterpretation() == GCI_PaletteIndex) return DataKind::Image;
  if (n == 2 && ds.GetRasterBand(2)->GetColorInterpretation() == GCI_AlphaBand &&
      ds.GetRasterBand(1)->GetRasterDataType() == GDT_Byte)
    return DataKind::Image;
  return DataKind::Elevation;
}

// The source's GDAL dataset, opened as the `wanted` kind (Any: guessed from the file), with its
// effective CRS. LAS and geoserver sources never come here (see the reader table).
io::OpenedSource openSource(const SourceDecl& s, DataKind wanted) {
  io::ensureGdal();
  requireFile(s);
  const std::string driver = resolveFormat(s);

  // Both kinds are asked for: a kind that does not fit the file is reported below, by name.
  const unsigned flags = GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR | GDAL_OF_RASTER | GDAL_OF_VECTOR;
  const char* allowed[] = {driver.c_str(), nullptr};

  io::GdalErrorCapture cap;
  io::OpenedSource out;
  out.id = s.id;
  out.path = s.path.string();
  out.ds.reset(GDALDataset::Open(s.path.string().c_str(), flags, driver.empty() ? nullptr : allowed, nullptr, nullptr));
  if (!out.ds) {
    std::string hint = driver.empty() ? "give a GDAL-readable file or set \"format\" (" + join(knownFormats(), ", ") + ")"
                                      : "check that the file really is " + s.format + ", or drop \"format\" to let GDAL guess";
    sourceFail(s, "GDAL cannot open it" + std::string(driver.empty() ? "" : " as " + driver) + ": " +
                      cap.message("not a recognised raster or vector file"),
               hint);
  }
  out.driver = out.ds->GetDriver() ? out.ds->GetDriver()->GetDescription() : "";
  const bool hasRaster = out.ds->GetRasterCount() > 0;
  const bool hasVector = out.ds->GetLayerCount() > 0;
  if (wanted == DataKind::Features) {
    if (!hasVector) sourceFail(s, "has no vector layer (driver " + out.driver + ")", "drop \"kind\": \"features\"");
    out.kind = DataKind::Features;
  } else if (wanted == DataKind::Elevation || wanted == DataKind::Image) {
    if (!hasRaster) sourceFail(s, "has no raster band (driver " + out.driver + ")", "use \"kind\": \"features\"");
    out.kind = wanted;
  } else if (hasRaster) {
    out.kind = guessRasterKind(*out.ds, out.driver);
  } else if (hasVector) {
    out.kind = DataKind::Features;
  } else {
    sourceFail(s, "contains neither raster bands nor vector layers", "check the file");
  }

  Crs own;
  if (out.kind == DataKind::Features) {
    for (int i = 0; i < out.ds->GetLayerCount() && own.empty(); ++i) own = fileCrs(s, out.ds->GetLayer(i)->GetSpatialRef(), "its layer CRS");
  } else {
    double gt[6];
    if (out.ds->GetGeoTransform(gt) != CE_None)
      sourceFail(s, "has no georeferencing (no geotransform or world file)",
                 out.ds->GetGCPCount() > 0 ? "it has only GCPs: warp it first (gdalwarp) to a georeferenced GeoTIFF"
                                           : "use a GeoTIFF, or put a world file (.tfw/.pgw/.jgw/.wld) next to the image");
    own = fileCrs(s, out.ds->GetSpatialRef(), "its CRS");
  }
  io::SourceCrs crs = io::resolveSourceCrs(s, own);
  out.crs = std::move(crs.crs);
  out.crsDeclared = crs.declared;
  out.crsOverridden = crs.overridden;
  out.crsConflict = crs.conflict;
  out.crsHint = crs.hint;
  return out;
}

Extent vectorExtent(GDALDataset& ds, const std::string& driver, const std::string& layerName) {
  Extent e;
  const bool force = driver != "OSM";  // OSM: only the <bounds> element, never a full scan
  for (int i = 0; i < ds.GetLayerCount(); ++i) {
    OGRLayer* l = ds.GetLayer(i);
    if (!layerName.empty() && layerName != l->GetName()) continue;
    OGREnvelope env;
    if (l->GetExtent(&env, force) != OGRERR_NONE) continue;
    const OGRSpatialReference* srs = l->GetSpatialRef();
    if (srs && io::dataIsNorthFirst(*srs)) {
      e.expand(env.MinY, env.MinX);
      e.expand(env.MaxY, env.MaxX);
    } else {
      e.expand(env.MinX, env.MinY);
      e.expand(env.MaxX, env.MaxY);
    }
  }
  return e;
}

// Re-throws a reader's error with the acquisition's pointer, id and label.
[[noreturn]] void rethrowFor(const io::ReadRequest& req, const SourceDecl& s, const Error& e) {
  Diagnostics out;
  for (Diagnostic d : e.diagnostics().items()) {
    if (d.pointer.empty()) d.pointer = req.pointer;
    if (d.id.empty()) d.id = req.id;
    if (d.file.empty()) d.file = s.path.string();
    d.message = req.label + ": " + d.message;
    out.add(std::move(d));
  }
  throw Error(out);
}

void append(PointCloud& to, PointCloud&& from) {
  if (from.size() == 0) return;
  if (to.size() == 0) {
    to = std::move(from);
    return;
  }
  const bool colour = !to.r.empty() && !from.r.empty();
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(to.x, from.x);
  cat(to.y, from.y);
  cat(to.z, from.z);
  cat(to.classification, from.classification);
  cat(to.intensity, from.intensity);
  if (colour) {
    cat(to.r, from.r);
    cat(to.g, from.g);
    cat(to.b, from.b);
  } else {  // a tile without colour: the merged cloud has none
    to.r.clear();
    to.g.clear();
    to.b.clear();
  }
  to.extent.expand(from.extent);
}

// The read request of a local acquisition: its label, bbox and args (acquisitionOptions(), the
// source's args as defaults). The target CRS is set by the reader.
io::ReadRequest localRequest(const io::Acquisition& a) {
  io::ReadRequest req;
  req.id = a.decl.id;
  req.pointer = a.decl.pointer;
  req.label = a.label;
  req.bbox = a.bbox;
  req.args = io::acquisitionArgs(a, acquisitionOptions());
  req.diags = a.diags;
  return req;
}

// The acquisition's own `crs`, or an error naming it.
Crs acquisitionCrs(const io::ReadRequest& req, const std::string& text) {
  std::string why;
  auto t = Crs::tryFromUser(text, &why);
  if (!t) io::fail(req, "unknown crs '" + text.substr(0, 200) + "': " + why,
                   "use an authority code such as \"EPSG:4326\", a WKT string or a PROJ string");
  return *t;
}

// ---------------------------------------------------------------------------------------------
// LAS: read by theatergen (io/las_reader.hpp), never through GDAL

// "format" names LAS (or LAZ), or there is none and the file name ends in .las or .laz.
bool isLasSource(const SourceDecl& s) {
  if (s.type != SourceDecl::Type::Local) return false;
  return s.format.empty() ? isLasPath(s.path) : gdalDriverFor(s.format) == "LAS";
}

SourceInfo probeLas(const SourceDecl& source) {
  SourceInfo info;
  info.kind = DataKind::PointCloud;
  info.driver = "LAS";
  for (const auto& file : lasFiles(source)) {
    io::LasHeader h;
    try {
      io::LasFileBytes bytes(file);
      h = io::readLasHeader(bytes, file.string());
      if (h.compressed) io::LazPointReader check(bytes, h, file.string());  // supported, chunk table sound
    } catch (const Error& e) {
      sourceFail(source, e.what(), "give a LAS 1.0-1.4 file");
    }
    // what build would refuse, from the header alone: no CRS to place the points with
    std::string why;
    const io::SourceCrs crs = io::resolveSourceCrs(source, io::lasCrs(h, {}, &why).value_or(Crs()));
    if (crs.crs.empty())
      sourceFail(source, "the LAS file '" + file.filename().string() + "' has " + why + ", so its coordinates cannot be placed",
                 "declare \"crs\" on the source, e.g. \"crs\": \"EPSG:2154\" (see the data's documentation)");
    if (!crs.overridden && !info.crs.empty() && !crs.declared && h.crs != info.crs)
      sourceFail(source, "the tiles matching '" + source.path.string() + "' declare different CRSs ('" + file.string() + "' differs)",
                 "declare \"override_crs\" on the source if they are in fact the same, else give each its own source");
    if (!crs.conflict.empty() && info.warnings.empty())
      info.warnings.push_back(Diagnostic{Severity::Warning, source.path.string(), source.pointer + "/crs", source.id, crs.conflict, crs.hint});
    if (info.crs.empty()) info.crs = crs.declared ? crs.text : h.crs;
    info.extent.expand(h.extent);
  }
  return info;
}

// The class list ("classes", default all) and thinning ("thin") of a LAS acquisition.
io::LasReadOptions lasFilters(const Args& args) {
  io::LasReadOptions o;
  const std::vector<long long> classes = args.integers("classes");
  if (args.has("classes")) {
    o.keepClass.fill(false);
    for (long long c : classes) o.keepClass[static_cast<std::size_t>(c)] = true;
  }
  o.thin = static_cast<std::uint64_t>(args.integer("thin"));
  return o;
}

void addStats(io::LasReadStats& to, const io::LasReadStats& from) {
  to.records += from.records;
  to.otherClass += from.otherClass;
  to.outside += from.outside;
  to.thinned += from.thinned;
  to.failedTransform += from.failedTransform;
  for (std::size_t c = 0; c < from.classes.size(); ++c) to.classes[c] += from.classes[c];
}

// One LAS file of an acquisition: header, CRS (declared > WKT > GeoTIFF keys), the bbox in the
// acquisition CRS, x/y reprojected (z kept), class list and thinning, read in chunks. Sets
// `fileExtent` (in the acquisition CRS) when there is a bbox; a tile outside it gives no point.
PointCloud acquireLasFile(const io::Acquisition& a, io::ReadRequest& req, const std::filesystem::path& file,
                          io::LasReadStats& stats, Extent& fileExtent) {
  const SourceDecl& source = a.source;
  const std::string name = file.string();
  std::optional<io::LasFileBytes> bytes;
  io::LasHeader h;
  try {
    bytes.emplace(file);
    h = io::readLasHeader(*bytes, name);
  } catch (const Error& e) {
    rethrowFor(req, source, e);
  }
  std::string why;
  io::SourceCrs resolved;
  try {
    resolved = io::resolveSourceCrs(source, io::lasCrs(h, {}, &why).value_or(Crs()));
  } catch (const Error& e) {
    rethrowFor(req, source, e);
  }
  const std::optional<Crs> crs = resolved.crs.empty() ? std::nullopt : std::optional<Crs>(resolved.crs);
  if (h.unreadRecords > 0)
    io::warn(req, "Las.UnreadRecords: the header of '" + file.filename().string() + "' declares " + std::to_string(h.pointCount) +
                      " points but its point data holds " + std::to_string(h.pointCount + h.unreadRecords) + " records: the " +
                      std::to_string(h.unreadRecords) + " after them are not read",
             "rewrite the file with a correct header (e.g. `pdal translate in.las out.las`) to read every point");
  if (!crs)
    io::fail(req, "the LAS file has " + why + ", so its coordinates cannot be placed",
             "declare \"crs\" on the source, e.g. \"crs\": \"EPSG:2154\" (see the data's documentation)");
  req.target = *crs;
  if (!a.decl.crs.empty()) {
    req.target = acquisitionCrs(req, a.decl.crs);
    req.reproject = !crs->equivalentTo(req.target);
  }

  io::LasReadOptions o = lasFilters(req.args);
  std::optional<Transformer> forward;
  if (req.reproject) {
    try {
      forward.emplace(*crs, req.target);
    } catch (const Error& e) {
      rethrowFor(req, source, e);
    }
    o.transform = &*forward;
  }
  if (req.bbox) {
    const Extent& e = *req.bbox;
    o.bbox = e;
    fileExtent = h.extent;
    if (req.reproject) {
      try {
        fileExtent = forward->transformExtent(h.extent);
        Extent pre = Transformer(req.target, *crs).transformExtent(e);
        const double mx = 0.01 * pre.width(), my = 0.01 * pre.height();
        if (pre.valid() && std::isfinite(mx) && std::isfinite(my)) o.prefilter = Extent{pre.xmin - mx, pre.ymin - my, pre.xmax + mx, pre.ymax + my};
      } catch (const Error& err) {
        rethrowFor(req, source, err);
      }
    }
    if (fileExtent.valid() && !fileExtent.intersects(e)) return {};  // this tile lies outside
  }

  PointCloud pc;
  io::LasReadStats st;
  try {
    pc = io::readLasPoints(*bytes, h, o, name, &st);
  } catch (const Error& e) {
    rethrowFor(req, source, e);
  }
  addStats(stats, st);
  pc.crs = req.target;
  pc.verticalUnit = io::lasVerticalUnit(h, *crs, resolved.declared);
  return pc;
}

// A LAS acquisition: the file, or the tiles of a pattern each read the same way and appended in
// file-name order.
DataValue acquireLas(const io::Acquisition& a, const RemoteOptions& /*remote*/) {
  io::ReadRequest req = localRequest(a);
  const std::vector<std::filesystem::path> files = lasFiles(a.source);
  io::LasReadStats stats;
  auto pc = std::make_shared<PointCloud>();
  Extent all;
  double verticalUnit = 0;
  for (const auto& f : files) {
    Extent fileExtent;
    PointCloud one = acquireLasFile(a, req, f, stats, fileExtent);
    all.expand(fileExtent);
    if (one.size() == 0) continue;
    if (verticalUnit != 0 && std::fabs(one.verticalUnit - verticalUnit) > 1e-12)
      io::fail(req, "the tiles matching '" + a.source.path.string() + "' have different height units (" + std::to_string(verticalUnit) +
                        " and " + std::to_string(one.verticalUnit) + " m per unit, in '" + f.string() + "')",
               "read tiles of one survey through one source, others through their own sources");
    verticalUnit = one.verticalUnit;
    append(*pc, std::move(one));
  }
  if (req.bbox && pc->size() == 0 && all.valid() && !all.intersects(*req.bbox))
    io::fail(req, "bbox " + req.bbox->str() + " does not intersect the point cloud, whose header extent is " + all.str() +
                      (req.reproject ? " in " + req.target.name() : ""),
             "give a bbox inside the cloud's extent (in the acquisition's CRS)");
  if (pc->size() == 0)
    io::fail(req, "no point is left: " + std::to_string(stats.records) + " read, " + std::to_string(stats.otherClass) +
                      " of other classes, " + std::to_string(stats.outside) + " outside the bbox, " +
                      std::to_string(stats.failedTransform) + " not transformable",
             "check \"bbox\" (in the acquisition's CRS) and \"classes\"");
  pc->crs = req.target;
  return std::shared_ptr<const PointCloud>(std::move(pc));
}

// ---------------------------------------------------------------------------------------------
// GDAL/OGR: every other local file (rasters as elevation or image, vector layers as features)

bool isLocal(const SourceDecl& s) { return s.type == SourceDecl::Type::Local; }

SourceInfo probeGdal(const SourceDecl& source) {
  if (!isPattern(source.path)) requireFile(source);
  resolveFormat(source);  // a mistyped format is named as such, even when the path is a pattern
  io::OpenedSource src = openSource(source, kindFromArg(source.args, source));
  // what build refuses from the header alone: a rotated raster is warped, which needs a CRS
  double gt[6];
  if (src.kind != DataKind::Features && src.crs.empty() && src.ds->GetGeoTransform(gt) == CE_None &&
      !(gt[2] == 0.0 && gt[4] == 0.0 && gt[1] > 0.0 && gt[5] < 0.0))
    sourceFail(source, "is not north-up (its geotransform rotates or flips it) and has no CRS to warp it in",
               "declare \"crs\" on the source");
  SourceInfo info;
  info.kind = src.kind;
  info.driver = src.driver;
  if (!src.crsConflict.empty())
    info.warnings.push_back(Diagnostic{Severity::Warning, source.path.string(), source.pointer + "/crs", source.id, src.crsConflict, src.crsHint});
  if (src.crsDeclared) info.crs = !source.overrideCrs.empty() ? source.overrideCrs : source.crs;
  else if (src.kind == DataKind::Features) {
    for (int i = 0; i < src.ds->GetLayerCount() && info.crs.empty(); ++i) info.crs = io::srsText(src.ds->GetLayer(i)->GetSpatialRef());
  } else {
    info.crs = io::srsText(src.ds->GetSpatialRef());
  }
  io::GdalErrorCapture quiet;
  info.extent = src.kind == DataKind::Features ? vectorExtent(*src.ds, src.driver, {}) : io::rasterExtent(*src.ds);
  return info;
}

// The dataset of a local acquisition, opened as its "kind"; sets the request's target CRS (the
// acquisition's `crs`, else the source's) and whether it reprojects.
io::OpenedSource openForRequest(const io::Acquisition& a, io::ReadRequest& req) {
  io::OpenedSource src = openSource(a.source, kindFromArg(req.args.json(), a.source));
  if (!a.decl.crs.empty()) {
    req.target = acquisitionCrs(req, a.decl.crs);
    if (src.crs.empty())
      io::fail(req, "the source has no CRS, so it cannot be read in " + req.target.name(),
               "declare \"crs\" on the source");
    req.reproject = !src.crs.equivalentTo(req.target);
  } else {
    req.target = src.crs;
  }
  return src;
}

DataValue acquireGdal(const io::Acquisition& a, const RemoteOptions& /*remote*/) {
  io::ReadRequest req = localRequest(a);
  io::OpenedSource src = openForRequest(a, req);
  switch (src.kind) {
    case DataKind::Elevation: return std::make_shared<const ElevationRaster>(io::readElevation(src, req));
    case DataKind::Image: return std::make_shared<const Image>(io::readImage(src, req));
    case DataKind::Features: return std::make_shared<const FeatureSet>(io::readFeatures(src, req));
    default: break;
  }
  io::fail(req, std::string("cannot read a ") + toString(src.kind) + " through GDAL");
}

constexpr const char* kNotElevation = "the source is not an elevation raster";

std::shared_ptr<HeightSampler> gdalSampler(const io::Acquisition& a, std::string* whyNot) {
  io::ReadRequest req = localRequest(a);
  io::OpenedSource src = openForRequest(a, req);
  if (src.kind != DataKind::Elevation) {
    if (whyNot) *whyNot = kNotElevation;
    return nullptr;
  }
  return io::elevationSampler(src, req, whyNot);
}

// ---------------------------------------------------------------------------------------------
// Geoserver: WMS, WFS, WCS, WPS (io/ows.hpp)

bool isGeoserver(const SourceDecl& s) { return s.type == SourceDecl::Type::Geoserver; }

SourceInfo probeGeoserver(const SourceDecl& source) {
  sourceFail(source, "is not a local source", "Geoserver sources are probed by the remote-service reader");
}

// ---------------------------------------------------------------------------------------------
// The reader table

// One kind of source, as a GDAL driver is one kind of file: whether it takes a source, and how it
// probes, acquires and samples it.
struct SourceReader {
  bool (*identify)(const SourceDecl&);
  std::string (*describe)(const SourceDecl&);  // how acquisition labels name the source
  SourceInfo (*probe)(const SourceDecl&);
  DataValue (*acquire)(const io::Acquisition&, const RemoteOptions&);
  // The windowed elevation sampler; nullptr when this kind has none, for the reason `noSampler`.
  std::shared_ptr<HeightSampler> (*sampler)(const io::Acquisition&, std::string* whyNot);
  const char* noSampler;
};

// The first reader whose identify() takes the source (the last one takes every local source).
const SourceReader& readerFor(const SourceDecl& s) {
  static const std::array<SourceReader, 3> table = {{
      {isGeoserver, io::describeRemote, probeGeoserver, io::acquireRemote, nullptr, "the source is a geoserver"},
      {isLasSource, describe, probeLas, acquireLas, nullptr, kNotElevation},
      {isLocal, describe, probeGdal, acquireGdal, gdalSampler, nullptr},
  }};
  const auto r = std::find_if(table.begin(), table.end(), [&s](const SourceReader& x) { return x.identify(s); });
  return r != table.end() ? *r : table.back();
}

// The acquisition as the readers get it: its label (naming the source as `reader` does) and its
// bbox, checked here once for every kind of source.
io::Acquisition acquisitionOf(const SourceReader& reader, const AcquisitionDecl& decl, const SourceDecl& source) {
  io::Acquisition a{decl, source, "acquisition '" + decl.id + "' of " + reader.describe(source), std::nullopt};
  if (decl.bbox) {
    const auto& b = *decl.bbox;
    const Extent e{b[0], b[1], b[2], b[3]};
    if (!(e.xmin < e.xmax && e.ymin < e.ymax) || !std::isfinite(e.width()) || !std::isfinite(e.height()))
      io::failAcquisition(decl.pointer, decl.id, a.label, "bbox " + e.str() + " is empty or inverted",
                          "give [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax");
    a.bbox = e;
  }
  return a;
}

}  // namespace

std::string gdalDriverFor(const std::string& format) {
  if (format.empty()) return {};
  for (const auto& f : formatTable()) {
    if (iequals(format, f.name) || iequals(format, f.driver)) return f.driver;
    for (const char* a : f.aliases)
      if (iequals(format, a)) return f.driver;
  }
  io::ensureGdal();
  if (GDALDriver* d = GetGDALDriverManager()->GetDriverByName(format.c_str())) return d->GetDescription();
  return {};
}

std::vector<std::string> knownFormats() {
  std::vector<std::string> out;
  for (const auto& f : formatTable()) {
    out.emplace_back(f.name);
    for (const char* a : f.aliases)
      if (std::string(a).size() > 3) out.emplace_back(a);  // "GeoTIFF", "GeoPackage"... not "tif"
  }
  return out;
}

std::vector<OptionSpec> acquisitionOptions() {
  return {
      enumOption("kind", {"elevation", "image", "features"},
                 "what to read the source as; default: guessed from the file (3/4 byte bands or PNG/JPEG: image, "
                 "other rasters: elevation, vector layers: features)"),
      option("layer", OptionType::String, "vector layer to read; default: all layers (then field '_layer' names each feature's layer)"),
      option("where", OptionType::String, "attribute filter on vector features, in OGR SQL (e.g. \"building IS NOT NULL\")"),
      option("clip", OptionType::Bool,
             "vector features: cut geometries to the bbox (lines and polygons crossing it end at its edge); default: "
             "features meeting the bbox are kept whole").def(false),
      option("band", OptionType::Integer, "raster band holding the heights (elevation)").def(1).range(1, std::nullopt),
      option("bands", OptionType::String,
             "comma-separated raster bands making the image channels, e.g. \"4,3,2\" (1 to 4 bands); "
             "default: 1 (grey), 1-2 (grey+alpha), 1-3 (RGB) or 1-4 (RGBA when band 4 is alpha)"),
      option("nodata", OptionType::Number, "NoData value overriding the file's (cells holding it become NaN / transparent)"),
      enumOption("sentinels", {"nodata", "heights"},
                 "elevation cells holding -9999, -32768, ±3.4e38 (|v| >= 1e38), NaN or ±Inf: \"nodata\" (default) reads them as NoData, "
                 "with a warning counting them; \"heights\" keeps the finite ones as heights (NaN and ±Inf are always NoData)")
          .def("nodata"),
      enumOption("resampling", {"nearest", "bilinear", "cubic", "cubicspline", "lanczos", "average", "mode"},
                 "resampling when reprojecting; default: bilinear for elevation, cubic for images "
                 "(no resampling at all when the CRS is the source's)"),
      option("resolution", OptionType::Number,
             "cell size of a reprojected raster, in units of the acquisition CRS; default: equivalent to the source cells")
          .range(0, std::nullopt),
      option("margin", OptionType::Integer,
             "whole source cells added around the bbox window so cell centres cover the bbox")
          .def(1).range(0, 1000).unit("cells"),
      option("verticalUnit", OptionType::Number,
             "metres per height unit, overriding the band's unit type (0.3048 for feet, 0.3048006096 for US survey feet)")
          .range(0, std::nullopt).unit("m"),
      option("classes", OptionType::IntegerList,
             "LAS: ASPRS classification codes of the points to keep, e.g. [2, 9] or \"2,9\" (2 ground, 6 building, "
             "9 water); default: all")
          .range(0, 255),
      option("thin", OptionType::Integer,
             "LAS: keep every Nth point of those passing the class and bbox filters, in file order (1 = all)")
          .def(1).range(1, std::nullopt),
  };
}

SourceInfo probeSource(const SourceDecl& source) { return readerFor(source).probe(source); }

void io::failAcquisition(const std::string& pointer, const std::string& id, const std::string& label,
                         const std::string& message, const std::string& hint) {
  Diagnostic d;
  d.pointer = pointer;
  d.id = id;
  d.message = label + ": " + message;
  d.hint = hint;
  throw Error(d);
}

void io::fail(const ReadRequest& req, const std::string& message, const std::string& hint) {
  failAcquisition(req.pointer, req.id, req.label, message, hint);
}

void io::warn(const ReadRequest& req, const std::string& message, const std::string& hint) {
  if (req.diags) req.diags->warning(req.pointer, req.id, req.label + ": " + message, hint);
}

Args io::acquisitionArgs(const Acquisition& acquisition, const std::vector<OptionSpec>& specs) {
  const AcquisitionDecl& a = acquisition.decl;
  auto known = [&specs](const std::string& key) {
    return std::any_of(specs.begin(), specs.end(), [&key](const OptionSpec& o) {
      return o.name == key || std::find(o.aliases.begin(), o.aliases.end(), key) != o.aliases.end();
    });
  };
  Json merged = Json::object();
  if (acquisition.source.args.is_object())
    for (const auto& [k, v] : acquisition.source.args.items())
      if (known(k)) merged[k] = v;
  if (a.args.is_object())
    for (const auto& [k, v] : a.args.items()) merged[k] = v;
  else if (!a.args.is_null())
    merged = a.args;  // let validateOptions report the wrong type
  Diagnostics diags;
  Args out(validateOptions(merged, specs, a.pointer + "/args", "acquisition", a.id, diags));
  if (diags.hasErrors()) throw Error(diags);
  return out;
}

namespace {

SizeEstimate estimateLas(const io::Acquisition& a) {
  io::ReadRequest req = localRequest(a);
  const std::int64_t thin = req.args.has("thin") ? std::max<std::int64_t>(1, req.args.integer("thin")) : 1;
  double points = 0;
  for (const auto& f : lasFiles(a.source)) {
    const io::LasHeader h = io::readLasHeader(f);
    double share = 1.0;
    // a bbox in the file's own CRS: the share of the header extent it covers
    if (req.bbox && a.decl.crs.empty() && h.extent.valid() && h.extent.width() > 0 && h.extent.height() > 0) {
      const Extent in = req.bbox->intersects(h.extent) ? req.bbox->intersection(h.extent) : Extent{0, 0, 0, 0};
      share = (in.width() * in.height()) / (h.extent.width() * h.extent.height());
    }
    points += static_cast<double>(h.pointCount) * share;
  }
  SizeEstimate e;
  e.kind = DataKind::PointCloud;
  e.known = true;
  const auto n = static_cast<std::uint64_t>(points / static_cast<double>(thin));
  e.bytes = n * 33;
  e.basis = "about " + std::to_string(n) + " points of 33 bytes";
  return e;
}

SizeEstimate estimateGdal(const io::Acquisition& a) {
  io::ReadRequest req = localRequest(a);
  io::OpenedSource src = openForRequest(a, req);
  SizeEstimate e;
  e.kind = src.kind;
  if (src.kind != DataKind::Elevation && src.kind != DataKind::Image) return e;
  const std::uint64_t cells = io::rasterCells(src, req);
  e.bytes = cells * 4;
  e.known = true;
  e.basis = std::to_string(cells) + " cells of 4 bytes";
  return e;
}

}  // namespace

SizeEstimate estimateAcquisition(const AcquisitionDecl& decl, const SourceDecl& source) {
  io::ensureGdal();
  const SourceReader& reader = readerFor(source);
  const io::Acquisition a = acquisitionOf(reader, decl, source);
  if (isGeoserver(source)) return io::estimateRemote(a);
  if (isLasSource(source)) return estimateLas(a);
  return estimateGdal(a);
}

DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source) {
  return acquire(acquisition, source, RemoteOptions{});
}

DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source, const RemoteOptions& remote) {
  Diagnostics dropped;
  return acquire(acquisition, source, remote, dropped);
}

DataValue acquire(const AcquisitionDecl& acquisition, const SourceDecl& source, const RemoteOptions& remote, Diagnostics& warnings) {
  const SourceReader& reader = readerFor(source);
  io::Acquisition a = acquisitionOf(reader, acquisition, source);
  a.diags = &warnings;
  return reader.acquire(a, remote);
}

std::shared_ptr<HeightSampler> openElevationSampler(const AcquisitionDecl& acquisition, const SourceDecl& source, std::string* whyNot,
                                                    Diagnostics* warnings) {
  const SourceReader& reader = readerFor(source);
  if (!reader.sampler) {
    if (whyNot) *whyNot = reader.noSampler;
    return nullptr;
  }
  io::Acquisition a = acquisitionOf(reader, acquisition, source);
  a.diags = warnings;
  return reader.sampler(a, whyNot);
}

}  // namespace tg
