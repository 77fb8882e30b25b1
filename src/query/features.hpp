#pragma once
// Buildings and roads as obstacles and surfaces of the simulation queries (issue 13; the paper's
// §1.3: inter-visibility checks and the features' metadata, e.g. street names). The triangles of a
// model's building and road meshes are ray cast with Embree (Debian's libembree-dev 3.13; Intel's
// watertight ray-triangle kernel over a BVH): the first triangle a sight line meets, the roof or
// road surface under a point (a ray cast downward), and the features whose surface meets a point
// or a box (a bucket grid of the triangles' footprints, exact triangle tests).
//
// Coordinates are the model's map CRS (its frame's; the terrain's, checked by the callers):
// x east, y north, z up, metres. Embree works in single precision in the model's local frame;
// a hit is then recomputed in double on its triangle's plane.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/mesh.hpp"
#include "query/terrain_query.hpp"

namespace tg::query {

enum class FeatureKind { Building, Road };
const char* kindName(FeatureKind k);  // "building", "road"

// One feature: a mesh of the model (its index among the scene's meshes) and a feature id in it
// (the row of the mesh's property table, the glTF's _FEATURE_ID_0; 0 for a mesh without ids).
struct FeatureRef {
  std::size_t mesh = 0;
  std::uint32_t id = 0;
  bool operator<(const FeatureRef& o) const { return mesh != o.mesh ? mesh < o.mesh : id < o.id; }
  bool operator==(const FeatureRef& o) const { return mesh == o.mesh && id == o.id; }
};

struct FeatureHit {
  FeatureRef feature;
  std::uint32_t triangle = 0;  // in its mesh
  double fraction = 0;         // along the line, 0..1 (from `from` to `to`)
  Point3 point;                // map coordinates; z the triangle's own height (without the Earth's drop)
};

class FeatureScene {
 public:
  // The Buildings and Roads meshes of `model` (other meshes are left out of the ray casts; its Water
  // meshes are kept for the obstacle mask). Throws tg::Error when Embree fails. An empty scene (no
  // such mesh) answers nothing.
  FeatureScene(std::shared_ptr<const Model> model, std::string id);
  ~FeatureScene();
  FeatureScene(const FeatureScene&) = delete;
  FeatureScene& operator=(const FeatureScene&) = delete;

  // The first triangle the line from `from` to `to` meets, excluding its first and last
  // micrometre (an end point on a surface does not block). With curvature, the line is bent as the
  // terrain's (query/terrain_query.hpp) and cast as chords of at most 100 m (each within 0.2 mm of
  // the curve). Thread-safe.
  [[nodiscard]] std::optional<FeatureHit> firstHit(const Point3& from, const Point3& to, const SightOptions& options = {}) const;
  // The same answer by testing every triangle whose box meets the line's (double precision
  // Moller-Trumbore, edges included): the reference of the tests. Slow.
  [[nodiscard]] std::optional<FeatureHit> firstHitBruteForce(const Point3& from, const Point3& to, const SightOptions& options = {}) const;

  // The highest triangle over (x, y): a roof or a road surface (fraction 0).
  [[nodiscard]] std::optional<FeatureHit> top(double x, double y) const;

  // The features with a (non-vertical) triangle whose footprint meets the box [x0, x1] x [y0, y1]
  // (a point when x0 == x1 and y0 == y1), ordered by mesh then id; at most `cap` of them, `total`
  // set to how many there are.
  [[nodiscard]] std::vector<FeatureRef> featuresIn(double x0, double y0, double x1, double y1, std::size_t cap, std::size_t& total) const;

  // One flag per cell of `grid` (map CRS, row-major): 1 where the cell's square meets the footprint
  // of a building (one of its non-vertical triangles), the obstacles of the shortest path
  // (query/distance.hpp PathOptions::blocked). Roads block nothing.
  [[nodiscard]] std::vector<std::uint8_t> buildingMask(const GridGeometry& grid) const;
  // One flag per cell of `grid`: 1 where the cell's square overlaps the surface of water (a
  // triangle of a MeshRole::Water mesh: addWaterToMesh's lakes and rivers) by more than a touch
  // (its square shrunk by 1 mm meets the triangle). A road's cells carry no water (addWaterToMesh
  // stops the water a cell before roads and buildings), so a path crosses a river on its roads.
  [[nodiscard]] std::vector<std::uint8_t> waterMask(const GridGeometry& grid) const;
  // The shortest path's obstacles: kBuildingCell | kWaterCell flags per cell of `grid`.
  static constexpr std::uint8_t kBuildingCell = 1, kWaterCell = 2;
  [[nodiscard]] std::vector<std::uint8_t> obstacleMask(const GridGeometry& grid) const;

  // {"kind", "id", "mesh" (its name), "attributes": {field: value}} of a feature.
  [[nodiscard]] Json featureJson(const FeatureRef& f) const;
  [[nodiscard]] FeatureKind kind(const FeatureRef& f) const;

  // A triangle's corners, map coordinates.
  [[nodiscard]] std::array<Point3, 3> triangle(std::size_t mesh, std::uint32_t t) const;

  [[nodiscard]] const std::string& id() const { return id_; }
  [[nodiscard]] const LocalFrame& frame() const { return model_->frame; }
  [[nodiscard]] std::size_t meshCount() const { return meshes_.size(); }
  [[nodiscard]] std::size_t triangleCount() const { return triangles_; }
  [[nodiscard]] std::size_t featureCount() const { return features_; }
  [[nodiscard]] std::size_t waterMeshCount() const { return water_.size(); }

 private:
  struct Impl;
  struct Part {
    const Mesh* mesh;
    FeatureKind kind;
  };
  [[nodiscard]] std::uint32_t featureOf(std::size_t mesh, std::uint32_t t) const;
  [[nodiscard]] std::optional<FeatureHit> cast(std::array<double, 3> o, std::array<double, 3> d, double t0, double t1) const;
  [[nodiscard]] std::optional<FeatureHit> castBrute(std::array<double, 3> o, std::array<double, 3> d, double t0, double t1) const;

  std::shared_ptr<const Model> model_;
  std::string id_;
  std::vector<Part> meshes_;
  std::vector<const Mesh*> water_;
  std::size_t triangles_ = 0, features_ = 0;
  std::unique_ptr<Impl> impl_;
};

// What blocks a sight line first: the terrain or a feature (the nearer of both along the line).
struct Obstructed {
  Sight sight;                       // visible, length, obstruction, distance, fraction
  std::optional<FeatureHit> feature;  // set when a building or road blocks first
};

// The line of sight against the terrain (its max pyramid) and the features (Embree); features
// may be null (terrain only).
Obstructed lineOfSight(const TerrainSurface& terrain, const FeatureScene* features, const Point3& from, const Point3& to,
                       const SightOptions& options = {});
// Many lines at once on `threads` workers (0 = every core): out[i] for (from[i], to[i]).
void lineOfSight(const TerrainSurface& terrain, const FeatureScene* features, std::span<const Point3> from, std::span<const Point3> to,
                 std::span<Obstructed> out, const SightOptions& options, int threads);
// The viewshed (query/terrain_query.hpp `viewshed`) with the features as obstacles: every cell's
// answer is lineOfSight(terrain, features, eye, target)'s. With onTop, the observer height and
// the target height are above the top surface (topHeight: a roof or a road where the features
// cover the point, else the terrain); otherwise above the terrain. Cells over NoData stay 0.
// Null features: the terrain's viewshed.
Viewshed viewshed(const TerrainSurface& terrain, const FeatureScene* features, double x, double y, const ViewshedOptions& options, bool onTop);
// The top surface's height at (x, y): the highest of the terrain and the features' triangles
// (features may be null); nullopt over NoData with no feature above.
std::optional<double> topHeight(const TerrainSurface& terrain, const FeatureScene* features, double x, double y);

// The same from the two brute-force references (every block, every triangle).
Obstructed lineOfSightBruteForce(const TerrainSurface& terrain, const FeatureScene* features, const Point3& from, const Point3& to,
                                 const SightOptions& options = {});

}  // namespace tg::query
