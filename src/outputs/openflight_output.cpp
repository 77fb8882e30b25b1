// Output format OPENFLIGHT: an OpenFlight 16.1 database (.flt) of the listed models for
// simulators and their toolchains (Terra Vista, TerraTools, Trian3DBuilder, Creator, image
// generators), written through OpenSceneGraph (osg/osg_scene.hpp): groups terrain, buildings,
// roads; textures beside it; the georeference in the header and in <name>.prj / <name>.<ext>.geo.json
// (outputs/georef_sidecars.hpp).
#include <chrono>
#include <cmath>

#include "osg/osg_scene.hpp"
#include "outputs/georef_sidecars.hpp"
#include "outputs/scene_input.hpp"
#include "terrain/drape.hpp"

namespace tg {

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
      "ellipsoid in the header; the CRS in <name>.prj and <name>.<ext>.geo.json. One file (no paged database)";
  s.extensions = {".flt"};
  return s;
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
  std::size_t vertices = 0;
  for (const auto& m : model.meshes) vertices += m.vertexCount();
  if (vertices > kFltMaxVertices)
    c.fail("/data", {},
           c.what() + ": the model has " + std::to_string(vertices) + " vertices; an OpenFlight vertex palette holds at most " +
               std::to_string(kFltMaxVertices) + " (32-bit byte offsets, 64 bytes a vertex with normal and texture coordinates)",
           "set \"max_triangles\" (the terrain is re-meshed adaptively to fit) or \"max_error\"");
  const auto placement = placeFrame(c, model.frame, rep);
  if (placement) o.georef = fltGeoreference(model.frame, *placement);
  const auto tw = std::chrono::steady_clock::now();
  const OpenFlightReport r = writeOpenFlight(model, c.file, o);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  rep.triangles = r.triangles;
  rep.vertices = r.vertices;
  finishModelOutput(c, rep, in, r.files, placement, kFltAxes);
  return rep;
}

}  // namespace

OutputFormatDef openflightOutput() { return {openflightSignature(), writeOpenflightOutput}; }

}  // namespace tg
