// The .prj and .geo.json sidecars of the model formats (outputs/georef_sidecars.hpp).
#include "outputs/georef_sidecars.hpp"

#include <algorithm>
#include <system_error>

#include "core/atomic_file.hpp"
#include "tiles/tiles.hpp"

namespace tg {
namespace fs = std::filesystem;

std::vector<fs::path> writeGeoSidecars(const OutputContext& c, const LocalFrame& f, const std::optional<GlobePlacement>& p,
                                       const std::string& axes) {
  std::vector<fs::path> written;
  Json j = {{"file", c.file.filename().string()},
            {"origin", {f.origin[0], f.origin[1], f.origin[2]}},
            {"unit_metres", f.unit},
            {"axes", axes},
            {"generator", "theatergen"}};
  if (f.extent.valid()) j["bbox"] = {f.extent.xmin, f.extent.ymin, f.extent.xmax, f.extent.ymax};
  if (!f.crs.empty()) {
    j["crs"] = f.crs.epsgCode().value_or(f.crs.definition());
    j["crs_wkt"] = f.crs.wktWithHeights();
    if (const std::string prj = f.crs.wktEsri(); !prj.empty()) {
      const fs::path prjPath = fs::path(c.file).replace_extension(".prj");
      AtomicFile out(prjPath, Publish::WithBuild);
      out.stream() << prj << "\n";
      out.commit();
      written.push_back(prjPath);
    }
  }
  if (p) {
    Json g = georeferenceJson(p->operation);
    g["origin_lon_lat"] = {p->longitude, p->latitude};
    j["georeference"] = g;
  }
  j["theatergen"] = {{"description", c.portablePath(c.description)}, {"data", c.lineage()}};
  const fs::path jsonPath = fs::path(c.file.string() + ".geo.json");
  AtomicFile out(jsonPath, Publish::WithBuild);
  out.stream() << j.dump(2) << "\n";
  out.commit();
  written.push_back(jsonPath);
  return written;
}

void finishModelOutput(const OutputContext& c, OutputReport& rep, const SceneInput& in, std::vector<fs::path> files,
                       const std::optional<GlobePlacement>& placement, const std::string& axes) {
  for (const auto& p : writeGeoSidecars(c, in.model->frame, placement, axes)) files.push_back(p);
  for (const auto& m : in.models) rep.maxError = std::max(rep.maxError, m->terrain.maxError);
  std::error_code ec;
  for (const auto& p : files) {
    const auto n = fs::file_size(stagedPath(p), ec);
    if (!ec) rep.bytes += n;
  }
  for (const auto& p : files)
    if (p != rep.file) rep.otherFiles.push_back(p);
  rep.note += std::to_string(files.size()) + " files: ";
  for (std::size_t i = 0; i < files.size(); ++i) rep.note += (i ? ", " : "") + files[i].filename().string();
  rep.note += ". ";
  for (const auto& m : in.model->meshes)
    if (m.table || !m.featureIds.empty()) {
      c.diags.warning(c.decl.pointer, {}, c.what() + " has no place for per-feature attributes: those of mesh '" + m.name + "' are left out",
                      "write a GLTF (EXT_structural_metadata) or 3DTILES output for them");
      break;
    }
}

}  // namespace tg
