// Output format OPENFLIGHT: an OpenFlight 16.1 database (.flt) of the listed models for
// simulators and their toolchains (Terra Vista, TerraTools, Trian3DBuilder, Creator, image
// generators), written through OpenSceneGraph (osg/osg_scene.hpp): groups terrain, buildings,
// roads; textures beside it; the georeference in the header and in <name>.prj / <name>.<ext>.geo.json
// (outputs/georef_sidecars.hpp). With "tiles", a paged database: the model cut into pages
// (outputs/model_pages.hpp), one file each, under a master file with one LOD node per page
// holding an external reference to it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "osg/osg_scene.hpp"
#include "outputs/georef_sidecars.hpp"
#include "outputs/model_pages.hpp"
#include "outputs/scene_input.hpp"
#include "terrain/drape.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

constexpr const char* kFltAxes = "x=east, y=north, z=up (metres)";
// Vertices of one vertex palette: Face records point into it by signed 32-bit byte offsets, and
// OSG writes each vertex as a 64-byte "vertex with normal and uv" record.
constexpr std::size_t kFltMaxVertices = (std::size_t{1} << 31) / 64 - 1;

OutputSignature openflightSignature() {
  OutputSignature s = modelFormatSignature("OPENFLIGHT");
  s.aliases = {"OpenFlight", "openflight", "FLT", "flt"};
  s.description =
      "OpenFlight 16.1 database (.flt, through OpenSceneGraph) for simulators: x=east y=north z=up metres around an origin, groups terrain, "
      "buildings, roads, texture files beside it; origin latitude/longitude, extent corners, delta to map coordinates, UTM zone and "
      "ellipsoid in the header; the CRS in <name>.prj and <name>.<ext>.geo.json. With \"tiles\": a paged database (a master file of "
      "LOD nodes with external references to one file per page)";
  s.extensions = {".flt"};
  s.constraints.push_back(option("tiles", OptionType::IntegerList,
                                 "write a paged database: the model cut into [columns, rows] pages <name>_<col>_<row>.flt (whole triangles, "
                                 "each building whole in one page), under <name>.flt holding one LOD node per page with an external "
                                 "reference to it (one number: square; empty = one file)")
                              .range(1.0, 256.0));
  s.constraints.push_back(option("page_range", OptionType::Number,
                                 "paged database: the distance from a page's centre within which the simulator shows it (the LOD node's "
                                 "switch-in distance; switch-out 0); 0 = 4 x the page's diagonal")
                              .def(0.0).range(0.0, std::nullopt).unit("m"));
  const auto base = s.checkConstraints;
  s.checkConstraints = [base](const Args& a, const std::string& pointer, const std::string& id, Diagnostics& d) {
    if (base) base(a, pointer, id, d);
    const auto t = a.integers("tiles");
    if (t.size() > 2)
      d.error(pointer + "/tiles", id, "\"tiles\" takes [columns, rows], got " + std::to_string(t.size()) + " numbers", "give two numbers");
  };
  return s;
}

void checkVertices(const OutputContext& c, const Model& model, const std::string& what) {
  std::size_t vertices = 0;
  for (const auto& m : model.meshes) vertices += m.vertexCount();
  if (vertices > kFltMaxVertices)
    c.fail("/data", {},
           c.what() + ": " + what + " has " + std::to_string(vertices) + " vertices; an OpenFlight vertex palette holds at most " +
               std::to_string(kFltMaxVertices) + " (32-bit byte offsets, 64 bytes a vertex with normal and texture coordinates)",
           "set \"max_triangles\" (the terrain is re-meshed adaptively to fit), \"max_error\" or more \"tiles\"");
}

// The header's georeference (osg/osg_scene.hpp FltGeoreference): origin and extent corners in
// WGS 84 degrees, the south-west database coordinate, the origin as the delta placing the
// database (metres), UTM (projection 4 and the zone) for WGS 84 / UTM CRSs (EPSG:326zz north,
// 327zz south), flat earth (0) otherwise (the exact CRS is in the .prj), the ellipsoid (0 = WGS 84,
// else -1 with its axes).
FltGeoreference fltGeoreference(const LocalFrame& f, const GlobePlacement& p) {
  FltGeoreference g;
  g.originLatitude = p.latitude;
  g.originLongitude = p.longitude;
  g.deltaX = f.origin[0] * f.unit;
  g.deltaY = f.origin[1] * f.unit;
  g.deltaZ = f.origin[2] * f.vunit;
  if (f.extent.valid()) {
    g.swX = (f.extent.xmin - f.origin[0]) * f.unit;
    g.swY = (f.extent.ymin - f.origin[1]) * f.unit;
    try {
      const Transformer t(f.crs, Crs::fromUser("EPSG:4326"));
      const auto sw = t.transform(f.extent.xmin, f.extent.ymin);
      const auto ne = t.transform(f.extent.xmax, f.extent.ymax);
      if (std::isfinite(sw[0]) && std::isfinite(ne[0])) {
        g.swLongitude = sw[0];
        g.swLatitude = sw[1];
        g.neLongitude = ne[0];
        g.neLatitude = ne[1];
      }
    } catch (const Error&) {
      // the corners stay 0: the origin alone places the database
    }
  }
  if (const auto code = f.crs.epsgCode(); code && code->rfind("EPSG:32", 0) == 0 && code->size() == 10) {
    const int n = std::stoi(code->substr(5));
    if (n > 32600 && n <= 32660) g.utmZone = n - 32600;
    if (n > 32700 && n <= 32760) g.utmZone = -(n - 32700);
    if (g.utmZone != 0) g.projection = 4;
  }
  if (const auto axes = f.crs.ellipsoidAxes()) {
    const bool wgs84 = std::abs((*axes)[0] - 6378137.0) < 1e-6 && std::abs((*axes)[1] - 6356752.314245) < 1e-6;
    g.ellipsoid = wgs84 ? 0 : -1;
    if (!wgs84) {
      g.majorAxis = (*axes)[0];
      g.minorAxis = (*axes)[1];
    }
  }
  return g;
}

// The paged database: each page its own file (its header's corners its own), then the master.
OpenFlightReport writePaged(const OutputContext& c, const Model& model, int cols, int rows, const OpenFlightOptions& o,
                            const std::optional<GlobePlacement>& placement) {
  const std::vector<ModelPage> pages = pageModel(model, cols, rows);
  const fs::path dir = c.file.parent_path();
  const std::string stem = c.file.stem().string();
  const double range = c.constraints.number("page_range");
  OpenFlightReport rep;
  std::vector<FltPage> entries;
  std::vector<fs::path> pageFiles;
  for (const ModelPage& p : pages) {
    const std::string name = stem + "_" + std::to_string(p.column) + "_" + std::to_string(p.row);
    checkVertices(c, p.model, "page " + std::to_string(p.column) + ", " + std::to_string(p.row));
    OpenFlightOptions po = o;
    if (placement) po.georef = fltGeoreference(p.model.frame, *placement);
    const OpenFlightReport r = writeOpenFlight(p.model, dir / (name + ".flt"), po);
    rep.triangles += r.triangles;
    rep.vertices += r.vertices;
    pageFiles.insert(pageFiles.end(), r.files.begin(), r.files.end());
    double z0 = std::numeric_limits<double>::infinity(), z1 = -z0;
    for (const Mesh& m : p.model.meshes)
      for (std::size_t v = 0; v < m.vertexCount(); ++v) {
        z0 = std::min(z0, double(m.positions[3 * v + 2]));
        z1 = std::max(z1, double(m.positions[3 * v + 2]));
      }
    FltPage e;
    e.file = name + ".flt";
    e.name = "page_" + std::to_string(p.column) + "_" + std::to_string(p.row);
    e.centre = {0.5 * (p.xmin + p.xmax), 0.5 * (p.ymin + p.ymax), 0.5 * (z0 + z1)};
    e.range = range > 0 ? range : 4.0 * std::hypot(p.xmax - p.xmin, p.ymax - p.ymin, z1 - z0);
    entries.push_back(e);
  }
  std::optional<FltGeoreference> georef;
  if (placement) georef = fltGeoreference(model.frame, *placement);
  const OpenFlightReport master = writeOpenFlightMaster(entries, c.file, georef, o.publish);
  rep.file = c.file;
  rep.files = master.files;
  rep.files.insert(rep.files.end(), pageFiles.begin(), pageFiles.end());
  return rep;
}

OutputReport writeOpenflightOutput(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  const SceneInput in = prepareScene(c, rep, false);
  const Model& model = *in.model;
  const TextureEncoding te = textureEncoding(model, c.constraints, c.decl.constraints, false);
  OpenFlightOptions o;
  o.textures = textureFiles(te);
  o.publish = Publish::WithBuild;
  const auto tiles = c.constraints.integers("tiles");
  if (tiles.empty()) checkVertices(c, model, "the model");
  const auto placement = placeFrame(c, model.frame, rep);
  if (placement) o.georef = fltGeoreference(model.frame, *placement);
  const auto tw = std::chrono::steady_clock::now();
  const OpenFlightReport r = tiles.empty() ? writeOpenFlight(model, c.file, o)
                                           : writePaged(c, model, static_cast<int>(tiles[0]),
                                                        static_cast<int>(tiles.size() > 1 ? tiles[1] : tiles[0]), o, placement);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  finishModelOutput(c, rep, in, r.files, placement, kFltAxes);
  return rep;
}

}  // namespace

OutputFormatDef openflightOutput() { return {openflightSignature(), writeOpenflightOutput}; }

}  // namespace tg
