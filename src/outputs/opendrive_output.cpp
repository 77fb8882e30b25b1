// Output format OPENDRIVE: the road network of the listed models (the centrelines addRoadsToMesh
// built them from, Mesh::roadNetwork, data/road_network.hpp) as ASAM OpenDRIVE 1.6 (.xodr,
// export/opendrive.hpp) for driving simulators (CARLA, esmini, VTD) and RoadRunner: reference
// lines, elevation and superelevation of the road surface as meshed (conformTerrainToRoads keeps
// it), lanes as wide as the roads, junctions with connecting roads where roads meet, the
// georeference in <header><geoReference> and <offset>.
// Data without roads is a `check` error at /Outputs/<i>/data (OutputSignature::needs).
#include <chrono>
#include <cmath>
#include <optional>
#include <set>

#include "core/atomic_file.hpp"
#include "export/opendrive.hpp"
#include "outputs/output.hpp"

namespace tg {
namespace fs = std::filesystem;

namespace {

OutputSignature opendriveSignature() {
  OutputSignature s;
  s.format = "OPENDRIVE";
  s.aliases = {"OpenDRIVE", "opendrive", "XODR", "xodr"};
  s.description =
      "ASAM OpenDRIVE 1.6 road network (.xodr) of the roads addRoadsToMesh built, for driving simulators (CARLA, esmini, VTD) "
      "and RoadRunner: paramPoly3 reference lines along the smoothed centrelines, elevation and superelevation of the road "
      "surface, one driving lane each side as wide as half the road, links where two road ends meet, junctions with connecting roads where "
      "three or more meet, a road ends on another's side or two cross, road classes and names; "
      "local metres with the origin in <header><offset> and the CRS as a PROJ string in <geoReference>";
  s.extensions = {".xodr"};
  s.constraints = {
      option("tolerance", OptionType::Number,
             "largest distance allowed between the reference line and the road centreline points, and between the elevation, "
             "superelevation (at the road edge) and lane width records and the road surface")
          .def(0.01)
          .range(0.001, 0.05)
          .unit("m"),
      option("max_geometry", OptionType::Number, "longest paramPoly3 piece of a reference line").def(200.0).range(10.0, 2000.0).unit("m"),
  };
  s.needsContent = "roads";
  s.needsContentHint = "list a model made by addRoadsToMesh (or conformTerrainToRoads after it), e.g. \"data\": [\"TerrainWithRoads\"]";
  return s;
}

OutputReport writeOpenDriveOutput(const OutputContext& c) {
  OutputReport rep;
  rep.file = c.file;
  rep.format = c.signature.format;
  // The road networks of the listed models, moved into the first one's frame.
  RoadNetworkData net;
  std::optional<LocalFrame> frame;
  std::set<const RoadNetworkData*> seen;
  const auto& data = c.decl.data;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const DataValue v = c.eval.get(data[i]);
    const auto* model = std::get_if<std::shared_ptr<const Model>>(&v);
    if (!model || !*model)
      c.fail("/data/" + std::to_string(i), data[i], c.what() + " takes models with roads; '" + data[i] + "' is a " + toString(kindOf(v)),
             "list a model made by addRoadsToMesh");
    const Model& m = **model;
    bool any = false;
    for (const Mesh& mesh : m.meshes) {
      if (!mesh.roadNetwork || !seen.insert(mesh.roadNetwork.get()).second) {
        any = any || mesh.roadNetwork != nullptr;
        continue;
      }
      any = true;
      if (!frame) frame = m.frame;
      if (!m.frame.crs.equivalentTo(frame->crs))
        c.fail("/data/" + std::to_string(i), data[i], "'" + data[i] + "' is in another CRS than the first model with roads",
               "write each CRS to its own OPENDRIVE output");
      const std::array<double, 3> d = {(m.frame.origin[0] - frame->origin[0]) * frame->unit, (m.frame.origin[1] - frame->origin[1]) * frame->unit,
                                       (m.frame.origin[2] - frame->origin[2]) * frame->vunit};
      net.spacing = mesh.roadNetwork->spacing;
      for (RoadCentreline r : mesh.roadNetwork->roads) {
        for (auto& q : r.pts) q = {q[0] + d[0], q[1] + d[1]};
        for (double& z : r.z) z += d[2];
        net.roads.push_back(std::move(r));
      }
    }
    if (!any)
      c.diags.warning(c.decl.pointer + "/data/" + std::to_string(i), data[i], "'" + data[i] + "' has no roads: nothing of it is written",
                      "list only models made by addRoadsToMesh");
  }
  if (!frame || net.roads.empty())
    c.fail("/data", {}, c.what() + " needs roads, and none of its data has a road network",
           "list a model made by addRoadsToMesh (or conformTerrainToRoads after it)");

  OpenDriveOptions o;
  o.name = c.file.stem().string();
  o.planTolerance = c.constraints.number("tolerance");
  o.heightTolerance = c.constraints.number("tolerance");
  o.maxGeometry = c.constraints.number("max_geometry");
  o.publish = Publish::WithBuild;
  if (frame->crs.empty())
    c.diags.warning(c.decl.pointer, {}, "the roads' frame has no CRS: no <geoReference> is written", "declare the sources' \"crs\"");
  const auto tw = std::chrono::steady_clock::now();
  const OpenDriveReport r = writeOpenDrive(net, *frame, c.file, o);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();
  std::error_code ec;
  rep.bytes = fs::file_size(stagedPath(c.file), ec);
  rep.maxError = std::max(r.maxPlanError, r.maxHeightError);
  rep.note = std::to_string(r.roads - r.connectingRoads) + " roads and " + std::to_string(r.connectingRoads) + " connecting roads (" +
             std::to_string(static_cast<long>(std::lround(r.length))) + " m), " + std::to_string(r.junctions) + " junctions (" +
             std::to_string(r.meetings) + " meeting places, " + std::to_string(r.connections) + " connections), " + std::to_string(r.links) +
             " road links, " + std::to_string(r.geometries) + " paramPoly3, " + std::to_string(r.elevations) +
             " elevation records; reference line within " + std::to_string(r.maxPlanError) + " m of the centrelines, elevation within " +
             std::to_string(r.maxHeightError) + " m";
  if (r.unlinkedMeetings > 0) {
    rep.note += "; " + std::to_string(r.unlinkedMeetings) + " places where roads meet without a <junction>";
    c.diags.warning(c.decl.pointer, {},
                    std::to_string(r.unlinkedMeetings) +
                        " places where roads meet are written without an OpenDRIVE <junction>: the cut left fewer than two roads there "
                        "(roads shorter than the junction)",
                    "docs/opendrive.md, \"Junctions\"");
  }
  return rep;
}

}  // namespace

OutputFormatDef opendriveOutput() { return {opendriveSignature(), writeOpenDriveOutput}; }

}  // namespace tg
