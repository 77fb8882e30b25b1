// Output format OPENFLIGHT: an OpenFlight 16.1 database (.flt) of the listed models for
// simulators and their toolchains (Terra Vista, TerraTools, Trian3DBuilder, Creator, image
// generators), written through OpenSceneGraph (osg/osg_scene.hpp): groups terrain, buildings,
// roads; textures beside it; the georeference in the header and in <name>.prj / <name>.<ext>.geo.json
// (outputs/georef_sidecars.hpp). With "tiles", a paged database: the model cut into pages
// (outputs/model_pages.hpp), one file each, under a master file of LOD nodes holding external
// references to them: a quadtree of levels, the coarsest one page of the whole theater, each
// page of a level replaced closer in by the (up to) four of the next finer level over its ground,
// down to the "tiles" pages (see writePaged for the ranges).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>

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

// Buildings whose footprint diagonal is below kBuildingErrors x a coarser level's terrain error are
// left out of it: with level_error about a pixel's angle, they would cover under two pixels where
// the level is drawn (the 3D Tiles output omits features the same way: tiles/tile_parts.hpp
// kOmittedFeatureError, two pixels at its screen-space error).
constexpr double kBuildingErrors = 2.0;

// Levels down to one page: 1 + ceil(log2(max(cols, rows))).
int levelCount(int cols, int rows) {
  int n = 1;
  while ((1 << (n - 1)) < std::max(cols, rows)) ++n;
  return n;
}

OutputSignature openflightSignature() {
  OutputSignature s = modelFormatSignature("OPENFLIGHT");
  s.aliases = {"OpenFlight", "openflight", "FLT", "flt"};
  s.description =
      "OpenFlight 16.1 database (.flt, through OpenSceneGraph) for simulators: x=east y=north z=up metres around an origin, groups terrain, "
      "buildings, roads, texture files beside it; origin latitude/longitude, extent corners, delta to map coordinates, UTM zone and "
      "ellipsoid in the header; the CRS in <name>.prj and <name>.<ext>.geo.json. With \"tiles\": a paged database (a master file of "
      "LOD nodes with external references to one file per page, a quadtree of levels of detail from one coarse page down to the "
      "tiles)";
  s.extensions = {".flt"};
  s.constraints.push_back(option("tiles", OptionType::IntegerList,
                                 "write a paged database: the model cut into [columns, rows] pages <name>_<col>_<row>.flt (whole triangles, "
                                 "each building whole in one page), under <name>.flt holding one LOD node per page with an external "
                                 "reference to it (one number: square; empty = one file)")
                              .range(1.0, 256.0));
  s.constraints.push_back(option("page_range", OptionType::Number,
                                 "paged database: the distance from the centre of a page of the second finest level within which its "
                                 "finest pages (the \"tiles\") replace it, doubled at each coarser level; with one level, the distance "
                                 "from a page's centre within which it is shown; 0 = 4 x the largest diagonal of a finest page")
                              .def(0.0).range(0.0, std::nullopt).unit("m"));
  s.constraints.push_back(option("levels", OptionType::Integer,
                                 "paged database: levels of detail, the finest the \"tiles\" pages, each coarser one of pages of 2 x 2 of "
                                 "the next finer level's, with simplified terrain, textures at half the size and the buildings large enough; "
                                 "0 = down to one page of the whole theater (1 + log2 of the larger \"tiles\" number, rounded up); 1 = "
                                 "the pages alone")
                              .def(0).range(0.0, 9.0));
  s.constraints.push_back(option("level_error", OptionType::Number,
                                 "paged database: a coarser page's terrain stays within level_error x the distance it is replaced at "
                                 "(metres per metre) of the full-resolution terrain; buildings whose footprint diagonal is below twice "
                                 "that error are left out of it")
                              .def(0.001).range(0.0, 0.1));
  const auto base = s.checkConstraints;
  s.checkConstraints = [base](const Args& a, const std::string& pointer, const std::string& id, Diagnostics& d) {
    if (base) base(a, pointer, id, d);
    const auto t = a.integers("tiles");
    if (t.size() > 2)
      d.error(pointer + "/tiles", id, "\"tiles\" takes [columns, rows], got " + std::to_string(t.size()) + " numbers", "give two numbers");
    const long long levels = a.has("levels") ? a.integer("levels") : 0;
    if (levels > 0 && t.empty())
      d.error(pointer + "/levels", id, "\"levels\" is for a paged database", "give \"tiles\" too, or leave \"levels\" out");
    if (levels > 0 && !t.empty() && t.size() <= 2 && t.front() >= 1 && t.back() >= 1) {
      const int most = levelCount(static_cast<int>(t.front()), static_cast<int>(t.back()));
      if (levels > most)
        d.error(pointer + "/levels", id,
                std::to_string(levels) + " levels over " + std::to_string(t.front()) + " x " + std::to_string(t.back()) + " pages: " +
                    std::to_string(most) + " already reach one page of the whole theater",
                "give at most " + std::to_string(most) + " (or 0)");
    }
    if (a.has("level_error") && !(a.number("level_error") > 0))
      d.error(pointer + "/level_error", id, "\"level_error\" must be above 0", "give e.g. 0.001 (1 m at 1 km)");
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

std::string fixed(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// The lowest and highest height of a page's vertices.
std::array<double, 2> heights(const Model& m) {
  double z0 = std::numeric_limits<double>::infinity(), z1 = -z0;
  for (const Mesh& mesh : m.meshes)
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
      z0 = std::min(z0, double(mesh.positions[3 * v + 2]));
      z1 = std::max(z1, double(mesh.positions[3 * v + 2]));
    }
  return {z0, z1};
}

// The paged database: each page of each level its own file (its header's corners its own), then
// the master. Levels k = 0 (coarsest) .. n-1 (the "tiles" pages <name>_<c>_<r>.flt; coarser
// ones <name>_L<k>_<c>_<r>.flt). With P = page_range (0: 4 x the largest 3D diagonal of a finest
// page), a level-k page (k < n-1) is replaced by its finer pages within split(k) = P x 2^(n-2-k)
// of its centre; the level-0 pages are shown within P x 2^(n-1) of theirs (with one level: P,
// or 4 x each page's own diagonal when page_range is 0, as before levels existed); a finer page's
// switch-in is its parent's split plus the distance between their centres plus 1 m, so it is in
// range wherever the parent hands over to it, and the parent's two LOD records ([split, range)
// itself, [0, split) its children) make exactly one level draw each piece of ground at any
// distance. A level-k page's terrain is within level_error x split(k) of the full resolution.
OpenFlightReport writePaged(const OutputContext& c, const Model& model, int cols, int rows, const OpenFlightOptions& o,
                            const std::optional<GlobePlacement>& placement, std::string& note) {
  const long long asked = c.constraints.integer("levels");
  const int n = asked > 0 ? static_cast<int>(asked) : levelCount(cols, rows);
  const double levelError = c.constraints.number("level_error");
  std::vector<std::vector<ModelPage>> levels(static_cast<std::size_t>(n));
  levels.back() = pageModel(model, cols, rows);
  double diagonal = 0;
  for (const ModelPage& p : levels.back()) {
    const auto z = heights(p.model);
    diagonal = std::max(diagonal, std::hypot(p.xmax - p.xmin, p.ymax - p.ymin, z[1] - z[0]));
  }
  const double given = c.constraints.number("page_range");
  const double base = given > 0 ? given : 4.0 * diagonal;
  const auto split = [&](int k) { return base * std::ldexp(1.0, n - 2 - k); };  // k = -1: the roots' range
  std::vector<double> seconds(static_cast<std::size_t>(n), 0.0);  // making each coarser level's pages
  for (int k = n - 2; k >= 0; --k) {
    const auto t0 = std::chrono::steady_clock::now();
    levels[std::size_t(k)] = coarsePages(model, cols, rows, n - 1 - k, levelError * split(k), kBuildingErrors * levelError * split(k));
    seconds[std::size_t(k)] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const fs::path dir = c.file.parent_path();
  const std::string stem = c.file.stem().string();
  OpenFlightReport rep;
  std::vector<fs::path> pageFiles;
  // per level: (column, row) -> the page's node without children
  std::vector<std::map<std::pair<int, int>, FltPage>> nodes(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    std::size_t triangles = 0, leftOut = 0;
    double error = 0;
    for (const ModelPage& p : levels[std::size_t(k)]) {
      const std::string cr = std::to_string(p.column) + "_" + std::to_string(p.row);
      const std::string lk = k == n - 1 ? "" : "L" + std::to_string(k) + "_";
      const std::string name = stem + "_" + lk + cr;
      checkVertices(c, p.model, "page " + lk + std::to_string(p.column) + ", " + std::to_string(p.row));
      OpenFlightOptions po = o;
      if (placement) po.georef = fltGeoreference(p.model.frame, *placement);
      const OpenFlightReport r = writeOpenFlight(p.model, dir / (name + ".flt"), po);
      if (k == n - 1) {
        rep.triangles += r.triangles;
        rep.vertices += r.vertices;
      }
      triangles += r.triangles;
      leftOut += p.buildingsLeftOut;
      error = std::max(error, p.error);
      pageFiles.insert(pageFiles.end(), r.files.begin(), r.files.end());
      const auto z = heights(p.model);
      FltPage e;
      e.file = name + ".flt";
      e.name = "page_" + lk + cr;
      e.centre = {0.5 * (p.xmin + p.xmax), 0.5 * (p.ymin + p.ymax), 0.5 * (z[0] + z[1])};
      e.range = n == 1 && given <= 0 ? 4.0 * std::hypot(p.xmax - p.xmin, p.ymax - p.ymin, z[1] - z[0]) : split(-1);
      nodes[std::size_t(k)][{p.column, p.row}] = e;
    }
    if (n > 1)
      note += std::string(note.empty() ? "Levels of detail: " : "; ") + std::to_string(k) + ": " +
              std::to_string(levels[std::size_t(k)].size()) + (levels[std::size_t(k)].size() == 1 ? " page, " : " pages, ") +
              std::to_string(triangles) + " triangles" +
              (k < n - 1 ? ", terrain within " + fixed(error) + " m (bound " + fixed(levelError * split(k)) + " m, replaced within " +
                               fixed(split(k)) + " m), " + std::to_string(leftOut) + " small buildings left out, made in " +
                               fixed(seconds[std::size_t(k)]) + " s"
                         : std::string(". "));
    levels[std::size_t(k)].clear();  // the pages' meshes are in their files now
  }
  // the tree: a node's children are the next level's 2 x 2 pages over its ground
  const std::function<std::optional<FltPage>(int, int, int)> tree = [&](int k, int col, int row) -> std::optional<FltPage> {
    std::optional<FltPage> self;
    if (auto it = nodes[std::size_t(k)].find({col, row}); it != nodes[std::size_t(k)].end()) self = it->second;
    std::vector<FltPage> children;
    if (k + 1 < n) {
      for (int dr = 0; dr < 2; ++dr)
        for (int dc = 0; dc < 2; ++dc)
          if (auto ch = tree(k + 1, 2 * col + dc, 2 * row + dr)) children.push_back(std::move(*ch));
      if (!children.empty() && !self) {
        // no coarse page of its own (its ground held only what coarser levels leave out): its children alone
        FltPage probe;
        probe.name = "page_L" + std::to_string(k) + "_" + std::to_string(col) + "_" + std::to_string(row);
        for (const FltPage& ch : children)
          for (int d = 0; d < 3; ++d) probe.centre[std::size_t(d)] += ch.centre[std::size_t(d)] / double(children.size());
        probe.range = split(-1);
        self = probe;
      }
    }
    if (!self) return std::nullopt;
    if (!children.empty()) {
      self->split = split(k);
      for (FltPage& ch : children) {
        // reaches every point where this node hands over to it, whatever the descendants' ranges
        const double gap = std::hypot(ch.centre[0] - self->centre[0], ch.centre[1] - self->centre[1], ch.centre[2] - self->centre[2]);
        ch.range = self->split + gap + 1.0;
      }
      self->children = std::move(children);
    }
    return self;
  };
  std::vector<FltPage> roots;
  if (n == 1) {
    for (auto& [key, e] : nodes.front()) roots.push_back(e);
  } else {
    for (int row = 0; row < ((rows - 1) >> (n - 1)) + 1; ++row)
      for (int col = 0; col < ((cols - 1) >> (n - 1)) + 1; ++col)
        if (auto r = tree(0, col, row)) roots.push_back(std::move(*r));
  }
  std::optional<FltGeoreference> georef;
  if (placement) georef = fltGeoreference(model.frame, *placement);
  const OpenFlightReport master = writeOpenFlightMaster(roots, c.file, georef, o.publish);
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
  std::string levelNote;
  const OpenFlightReport r = tiles.empty() ? writeOpenFlight(model, c.file, o)
                                           : writePaged(c, model, static_cast<int>(tiles[0]),
                                                        static_cast<int>(tiles.size() > 1 ? tiles[1] : tiles[0]), o, placement, levelNote);
  rep.note += levelNote;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  finishModelOutput(c, rep, in, r.files, placement, kFltAxes);
  return rep;
}

}  // namespace

OutputFormatDef openflightOutput() { return {openflightSignature(), writeOpenflightOutput}; }

}  // namespace tg
