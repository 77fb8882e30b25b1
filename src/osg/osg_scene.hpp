#pragma once
// OpenFlight (.flt) output through OpenSceneGraph's writer plugin (osgdb_openflight; Debian's
// libopenscenegraph-dev 3.6.5), and the read-back the tests check it, OBJ and COLLADA with. The
// only target that sees OSG headers: nothing here names an OSG type. (COLLADA is written
// directly, export/collada.hpp: Debian's osgdb_dae writes no file.)
//
// Scene: a root group named after the file, one group per role ("terrain", "buildings",
// "roads", "other"), one geode per mesh (named after Mesh.name) holding one geometry: vertices,
// per-vertex normals, texture coordinates (t = 1 - v) and indexed triangles (lines as GL_LINES).
// Axes: x = east, y = north, z = up, metres around the model's frame origin (OpenFlight is z-up).
// Materials as the OBJ writer's (export/scene_files.hpp roleColour); textured meshes reference
// their texture file, written beside the model (export/scene_files.hpp writeTextureFiles), by
// file name in the texture palette (plus the `.attr` file OSG writes beside each texture).
// Nothing is written outside the target's folder (OSG's own option for relative texture names
// would write the .attr files in the working folder; osg_scene.cpp patchTexturePalette).
//
// All files are made in a scratch folder next to the target, then each committed to its name
// (core/atomic_file.hpp, OpenFlightOptions::publish): a failed write leaves nothing.
#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"
#include "data/mesh.hpp"
#include "export/scene_files.hpp"

namespace tg {

// What goes into the OpenFlight header record (OpenFlight 16.1 specification, Header record,
// opcode 1), patched after OSG wrote it (OSG writes zeros there). Angles in degrees (WGS 84),
// coordinates in metres.
struct FltGeoreference {
  double originLatitude = 0, originLongitude = 0;  // the model's frame origin
  double swLatitude = 0, swLongitude = 0, neLatitude = 0, neLongitude = 0;  // the extent's corners
  double swX = 0, swY = 0;  // south-west database coordinate (local metres)
  // Added to database coordinates to get map coordinates (the frame origin, metres).
  double deltaX = 0, deltaY = 0, deltaZ = 0;
  int projection = 0;  // 0 flat earth, 4 UTM
  int utmZone = 0;     // with projection 4: the zone, negative in the southern hemisphere
  int ellipsoid = 0;   // 0 WGS 84, -1 user defined (axes below)
  double majorAxis = 0, minorAxis = 0;  // metres, for a user-defined ellipsoid
};

struct OpenFlightOptions {
  TextureFileOptions textures;              // encoding and size of the texture files
  std::optional<FltGeoreference> georef;    // none: the header's georeference fields stay zero
  Publish publish = Publish::Now;           // of every file written
};

struct OpenFlightReport {
  std::filesystem::path file;
  std::vector<std::filesystem::path> files;  // every file written, the model first
  std::size_t triangles = 0, vertices = 0;
};

// Throws tg::Error for an empty model, a mesh the writers refuse (checkWritableMesh), a missing
// OSG plugin (naming the Debian package) or a failed write.
OpenFlightReport writeOpenFlight(const Model& model, const std::filesystem::path& path, const OpenFlightOptions& options);

// A node of a paged OpenFlight database (the OPENFLIGHT output with "tiles"): in the master file,
// an LOD record (centre `centre`) holding an External Reference record to the page's own file,
// so a simulator pages the file in when the eye comes within `range` metres of the centre. A
// node with children (a coarser level's page) has two LOD records with that centre: its own file
// from `split` to `range` (switch-out `split`, switch-in `range`), and from 0 to `split` a group
// of its children's LOD records, which draw the area instead of it closer in.
struct FltPage {
  std::string file;                // the page's file name, in the master's folder (empty: children only)
  std::string name;                // the LOD records' name (the children's group: name + "_children")
  std::array<double, 3> centre{};  // database coordinates, metres
  double range = 0;                // switch-in distance, metres (> 0)
  double split = 0;                // with children: the distance within which they replace it (0 < split)
  std::vector<FltPage> children;   // the finer level's pages over the same ground
};

// Writes the master file of a paged database: a group named after the file holding the LOD
// records of `pages` (the roots), recursively; no geometry. The pages are written with
// writeOpenFlight. Throws tg::Error as it, or for a page without range or a split without children.
OpenFlightReport writeOpenFlightMaster(const std::vector<FltPage>& pages, const std::filesystem::path& path,
                                       const std::optional<FltGeoreference>& georef, Publish publish);

// An LOD node as OpenSceneGraph reads it (OSG's OpenFlight reader makes one osg::LOD per LOD
// record, holding one group that holds the record's children).
struct OsgLod {
  std::string name;
  std::array<double, 3> centre{};
  double minRange = 0, maxRange = 0;  // the first child's: switch-out, switch-in (metres)
  int depth = 0;                      // LOD nodes above it
  std::vector<std::string> children;  // names of the nodes below its group (external references: the file's stem)
};

// A model file as OpenSceneGraph reads it back (any format it has a plugin for: .flt, .dae,
// .obj, ...).
struct OsgSceneSummary {
  std::size_t triangles = 0;       // triangles of every drawable, strips, fans and quads decomposed
  std::array<double, 6> box{};     // xmin, ymin, zmin, xmax, ymax, zmax in the file's own axes
                                   // (after the transforms the reader put above the geometry;
                                   // of every LOD child, whatever OsgView::eye)
  std::vector<std::string> names;  // names of every group and geode, depth first
  std::vector<std::string> textures;         // file names of the texture images referenced
  std::size_t texturesLoaded = 0;  // of those, how many the reader found and loaded
  std::size_t texturePixels = 0;   // width x height of the loaded ones, summed
  std::vector<OsgLod> lods;        // depth first
  // Triangles under groups named "terrain": their area seen from above (x, y), square metres,
  // and with OsgView::terrainTriangles their corners (x, y, z three times).
  double terrainArea = 0;
  std::vector<std::array<double, 9>> terrainTriangles;
};

// What of a scene readOsgScene looks at.
struct OsgView {
  // Unset: every child of every LOD node. Set: the children an LOD node draws from this eye
  // point (database coordinates; OSG's own selection: distance from the eye to the node's centre
  // in [min, max) of the child's range), as a simulator's view from there.
  std::optional<std::array<double, 3>> eye;
  bool terrainTriangles = false;  // collect OsgSceneSummary::terrainTriangles
};

// Throws tg::Error when OSG cannot read `path`. External references (paged OpenFlight) are read
// with it.
OsgSceneSummary readOsgScene(const std::filesystem::path& path, const OsgView& view = {});

// Reads the georeference fields of an OpenFlight header (as writeOpenFlight patched them).
// Throws tg::Error when `path` does not start with a 16.1 header record.
FltGeoreference readFltGeoreference(const std::filesystem::path& path);

}  // namespace tg
