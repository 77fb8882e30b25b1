#pragma once
// Triangle meshes in a local metric frame, and models made of several meshes.
//
// Coordinates are (east, north, up) in metres relative to `frame.origin` (see LocalFrame).
// Output writers convert to their own axis convention; nothing here knows any file format.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/features.hpp"
#include "data/raster.hpp"
#include "data/road_network.hpp"
#include "geo/local_frame.hpp"

namespace tg {

// Per-feature attributes of a mesh (one row per feature id), e.g. the source attributes of
// buildings. Writers turn it into their metadata format (glTF: EXT_structural_metadata).
struct PropertyTable {
  std::string name;                  // class name, e.g. "building"
  std::vector<Field> fields;         // column names and types
  std::vector<std::vector<AttributeValue>> rows;  // rows[featureId][field]
};

// Land cover draped on a terrain mesh as a class raster (ops/add_landcover.cpp; terrain/landcover.hpp;
// docs/landscape.md "Land cover"): one or more layers (each addLandCover with its own `layer`
// name and class table) on one common grid, each one class index per texel, 0 = no class,
// k >= 1 = row k of the layer's `table` (row 0 is the "none" row, so the texel value is the row).
// The grid is in the local metres of the model's frame (x0 = east of the left edge, y0 = north of
// the top edge, dy < 0), so a vertex (east, north) is at pixel ((east - x0) / dx, (north - y0) / dy).
// Writers carry it as one EXT_structural_metadata property texture (glTF), layer i in channel i.
struct LandCoverLayer {
  std::vector<std::uint8_t> classes;          // row-major, row 0 = north; grid.cells() values
  std::shared_ptr<const PropertyTable> table; // its name is the layer's; field 0 "class" (its name), then the class table's properties
};
inline constexpr std::size_t kMaxLandCoverLayers = 3;  // the channels of an RGB PNG
struct LandCoverRaster {
  GridGeometry grid;                  // local metres of the frame, north-up
  std::vector<LandCoverLayer> layers; // 1..kMaxLandCoverLayers, in the order they were added
};

// What a mesh represents, so later steps (flattening, tiling, draping) can find their part.
// Water: addWaterToMesh's surfaces. Vegetation: instanced trees drawn as plain geometry by the
// writers that have no instancing (data/instances.hpp expandInstances).
enum class MeshRole { Terrain, Buildings, Roads, Other, Water, Vegetation };

struct Mesh {
  std::string name;
  MeshRole role = MeshRole::Other;
  std::vector<float> positions;    // x,y,z triplets: east, north, up in metres
  std::vector<float> normals;      // unit normals, same count as positions (may be empty)
  std::vector<float> uvs;          // u,v pairs (may be empty); v = 0 at the image top
  std::vector<std::uint32_t> indices;  // triangles, counter-clockwise seen from above/outside
  std::vector<std::uint32_t> lines;    // line segments, index pairs (may be empty; glTF LINES). A mesh
                                       // may have only lines (e.g. contours draped on a terrain)
  std::shared_ptr<const Image> texture;  // optional
  std::vector<std::uint32_t> featureIds; // per vertex (may be empty): row in `table`
  std::shared_ptr<const PropertyTable> table;  // attributes per feature id (may be null)
  // Road meshes made by addRoadsToMesh: the centrelines they were built from, in this mesh's
  // frame (data/road_network.hpp; null for every other mesh). Writers that move a mesh into
  // another frame do not move it: read it from the model that holds the mesh.
  std::shared_ptr<const RoadNetworkData> roadNetwork;
  // Terrain meshes with land cover (addLandCover): the class raster cropped to this mesh and one
  // u,v pair per vertex into it (0..1 across the crop, v = 0 at its north edge; made by
  // terrain/landcover.hpp drapeLandCover). Both empty otherwise.
  std::shared_ptr<const LandCoverRaster> landCover;
  std::vector<float> landCoverUvs;

  [[nodiscard]] std::size_t vertexCount() const { return positions.size() / 3; }
  [[nodiscard]] std::size_t triangleCount() const { return indices.size() / 3; }
};

// How a terrain is meshed from an elevation raster (HeightMapToMesh's arguments). The settings a
// model carries (TerrainInfo::settings) are the ones its terrain was meshed with, defaults applied
// (terrain/terrain_mesh.hpp resolveMeshSettings).
struct TerrainMeshSettings {
  std::string mode = "grid";     // "grid" (thesis 5.1: every cell a vertex) or "adaptive" (error-bounded TIN)
  double maxError = 0.0;         // metres, adaptive only: the largest vertical error allowed; 0 = no bound
  std::size_t maxTriangles = 0;  // adaptive only: triangle budget; 0 = no budget
  std::string name = "terrain";  // name of the terrain mesh
};

// The bound of an adaptive terrain given neither a bound nor a budget, metres.
inline constexpr double kDefaultTerrainMaxError = 0.5;

// The terrain recipe: what a model's terrain mesh was made from and how, so that later steps
// (output constraints that re-mesh it, tiled outputs, operations that change the ground) re-derive
// it from this record instead of searching the lineage.
struct TerrainInfo {
  std::string mode;        // "grid" or "adaptive" (as settings.mode); empty: the model has no terrain recipe
  double maxError = 0.0;   // metres; measured max vertical error of the mesh vs its raster (0 for grid)
  // Data id of the elevation raster the terrain was meshed from (HeightMapToMesh's input); empty
  // when the mesher was not given a described data (a test, a plugin).
  std::string source;
  TerrainMeshSettings settings;  // as meshed, defaults applied
  // The raster the terrain mesh was made from when it is not `source` as acquired: set by the
  // operations that change the ground and re-mesh it (flattenTerrain, conformTerrainToRoads),
  // so that outputs which re-mesh the terrain (tiles) keep those changes. Null otherwise.
  std::shared_ptr<const ElevationRaster> raster;
  // Empty, or one flag per cell of `raster`: 1 where another mesh of the model lies on the ground
  // (a road surface) and the terrain must not rise above the raster there. A mesher with an error
  // bound e re-meshing `raster` lowers these cells by e first.
  std::vector<std::uint8_t> keepBelow;
};

// One operation that made or changed a model, oldest first: the model's own history, so that an
// operation re-deriving a model (flattenTerrain, conformTerrainToRoads) finds what to re-apply by
// what each step did (its kind) and the data id it made, not by searching operation names.
// Operations that change a model append their step; a model operation that appends none (a
// plugin's) is invisible to re-derivation (its change is lost when the terrain is re-derived).
struct ModelStep {
  enum class Kind : std::uint8_t {
    Meshed,     // the terrain was meshed from an elevation raster (HeightMapToMesh)
    Buildings,  // buildings were added on the terrain (addBuildingsToMesh)
    Roads,      // roads were added on the terrain (addRoadsToMesh)
    Texture,    // an image was draped on the terrain (textureMesh)
    Flattened,  // the ground was flattened under buildings and re-meshed (flattenTerrain)
    Conformed,  // the ground was cut and filled to roads and re-meshed (conformTerrainToRoads)
    Water,      // water was carved into the ground, re-meshed, and its surface added (addWaterToMesh)
    LandCover,  // a land cover class raster was draped on the terrain (addLandCover)
  };
  Kind kind = Kind::Meshed;
  std::string id;         // the data id the step made
  std::string operation;  // the operation's name as declared (for messages)
};

struct InstanceSet;  // data/instances.hpp

struct Model {
  LocalFrame frame;
  std::vector<Mesh> meshes;
  // Sets of instanced prototypes (trees...) placed in this frame, e.g. by addVegetation
  // (data/instances.hpp). Shared and immutable: copying a model shares them.
  std::vector<std::shared_ptr<const InstanceSet>> instances;
  TerrainInfo terrain;
  std::vector<ModelStep> steps;
  // The whole land cover class raster (addLandCover; null without), in the local metres of `frame`;
  // its terrain meshes carry their crops. Tiled outputs crop it for each tile.
  std::shared_ptr<const LandCoverRaster> landCover;
  [[nodiscard]] std::size_t triangleCount() const {
    std::size_t n = 0;
    for (const auto& m : meshes) n += m.triangleCount();
    return n;
  }
};

// Recomputes smooth per-vertex normals (area-weighted face normals).
void computeNormals(Mesh& mesh);

// Makes every triangle counter-clockwise seen from above (positive area in east, north), e.g.
// after a projection that mirrors some cells. Degenerate triangles are left as they are.
void orientUp(Mesh& mesh);

}  // namespace tg
