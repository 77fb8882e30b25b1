#pragma once
// addVegetation (paper 1.2: discrete elements such as individual trees, and surface elements such
// as forests; 1.3: vegetation density as metadata): single trees from point features, stands
// (forest, wood, scrub) from polygons at a density in stems per hectare, placed by seeded
// Poisson-disk sampling (vegetation_place.hpp), never in a building, on a road surface or in an
// exclusion polygon (water), set on the terrain mesh, drawn as instances of generated tree models
// (vegetation_models.hpp) with their class, species and height as metadata (data/instances.hpp).
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/options.hpp"
#include "data/features.hpp"
#include "data/mesh.hpp"

namespace tg {

// One row of the class table: how the features of a class key (a value of the class attribute,
// e.g. "forest", "wood", "scrub", "tree") are drawn.
struct VegetationClass {
  std::string model = "broadleaf";  // conifer, broadleaf, shrub, or mixed (conifer or broadleaf per stem)
  double density = 0;               // stems per hectare, polygons only; 0: no stems
  double height = 12;               // metres, the mean height of the class
  double coniferShare = 0.5;        // mixed: the probability of a conifer (0..1)
};

// The built-in table (keys lower-case): forest and wood mixed at 350 stems/ha, 18 m; scrub shrub
// at 2000/ha, 2.5 m; heath shrub at 800/ha, 1 m; tree (points) broadleaf 12 m; tree_row
// broadleaf 10 m at 300/ha. Keys of the `classes` argument replace these rows (their omitted
// fields keep the built-in row's values, or the defaults above for a new key).
std::map<std::string, VegetationClass> defaultVegetationClasses();

struct VegetationOptions {
  std::map<std::string, VegetationClass> classes = defaultVegetationClasses();
  std::string classAttribute;    // empty: natural, landuse, then "tree" for points
  std::string densityAttribute;  // stems per hectare per feature (overrides the table); empty: none
  std::string heightAttribute;   // metres; empty: height, est_height (also in OSM other_tags)
  std::string speciesAttribute;  // empty: species, Tree_speci, genus, taxon (also in OSM other_tags)
  std::uint64_t seed = 1;
  double minSpacing = 1.0;       // metres between stems of a stand (a density above 5000 / minSpacing^2 is refused)
  double clearance = 1.0;        // metres a stand's stem keeps from buildings, roads and exclusion polygons
  double heightJitter = 0.2;     // stems of a stand: height = class height x (1 +- jitter), uniform
};

// The class table of `args` ("classes", "min_spacing" validated, defaults filled) merged with the
// built-in one, each problem appended to `diags` as an error naming its key ("<pointer>/classes/
// <key>/<field>"): a negative density, a density above what fits at min_spacing, a non-positive
// or absurd (> 150 m) height, an unknown model or field, a share outside 0..1.
std::map<std::string, VegetationClass> vegetationClasses(const Args& args, const std::string& pointer, const std::string& id, Diagnostics& diags);

// The options of validated arguments; throws tg::Error for a bad class table (as `check` reports it).
VegetationOptions vegetationOptionsFromArgs(const Args& args, const std::string& pointer, const std::string& id);

// The counts of one run, for messages and tests.
struct VegetationStats {
  std::size_t trees = 0;          // from point features
  std::size_t stems = 0;          // from polygons
  std::size_t excluded = 0;       // candidates dropped: in a building, on a road, in an exclusion polygon
  std::size_t offTerrain = 0;     // candidates dropped: no terrain under them
  std::size_t repaired = 0;       // stand polygons repaired (GEOS MakeValid)
};

// `model` with one InstanceSet (named `id`) added. `exclude`: polygon feature sets where nothing
// grows (water...), in any CRS. Warnings (counted per kind) for features skipped or repaired, a
// class missing from the table, an unusable density attribute, stands that could not hold their stems.
std::shared_ptr<Model> addVegetation(const Model& model, const FeatureSet& features, const std::vector<const FeatureSet*>& exclude,
                                     const VegetationOptions& options, Diagnostics& diags, const std::string& pointer,
                                     const std::string& id, VegetationStats* stats = nullptr);

}  // namespace tg
