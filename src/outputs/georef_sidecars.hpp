#pragma once
// The georeference of the model formats that have no place for it (OBJ, COLLADA) or only a
// partial one (OpenFlight's header): two files beside the model, `<stem>.prj` and
// `<file name>.geo.json` (docs/formats.md), e.g. theater.prj and theater.obj.geo.json. The JSON
// takes the whole file name because it states the file's axes, which differ between formats
// (OBJ y-up, OpenFlight and COLLADA z-up) written side by side; the .prj keeps the stem GIS tools
// look for (outputs of one stem in one folder share it: the same CRS).
//   <stem>.prj:      the frame's horizontal CRS as ESRI WKT1 (geo/crs.hpp Crs::wktEsri), what GIS
//                    tools and Terra Vista read; not written when the frame has no CRS.
//   <file>.geo.json: { "file": "<name>.obj", "crs": "EPSG:3946", "crs_wkt": WKT2 (with heights),
//                      "origin": [x, y, z] (CRS units), "unit_metres": 1, "bbox": [xmin, ymin,
//                      xmax, ymax] (CRS units), "axes": "...", "georeference": { PROJ operation,
//                      "origin_lon_lat": [lon, lat] }, "generator": "theatergen",
//                      "theatergen": { description, data lineage } }
//                    the keys of the GLB's asset.extras (export/gltf.hpp).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "geo/globe_placement.hpp"
#include "geo/local_frame.hpp"
#include "outputs/output.hpp"
#include "outputs/scene_input.hpp"

namespace tg {

// Writes both (published with the build) and returns the paths written. `axes` describes the
// model's axes, e.g. "x=east, y=up, z=-north (metres)".
std::vector<std::filesystem::path> writeGeoSidecars(const OutputContext& c, const LocalFrame& frame,
                                                    const std::optional<GlobePlacement>& placement, const std::string& axes);

// The end of a model output (OBJ, OPENFLIGHT, COLLADA): the sidecars, then the report's bytes
// (every file in `files` and the sidecars), error bound (the listed terrains') and note.
void finishModelOutput(const OutputContext& c, OutputReport& rep, const SceneInput& in, std::vector<std::filesystem::path> files,
                       const std::optional<GlobePlacement>& placement, const std::string& axes);

}  // namespace tg
