#pragma once
// Deterministic synthetic region generator: realistic test and example data made by our own code.
//
// The same options always give byte-identical files. A region has a DEM (ridges, valleys,
// plains, a flat lake, a flat town pad), an aligned RGB orthophoto, building footprints with a
// height attribute on the town pad, road centrelines with a class attribute, and a LAS point
// cloud (ground, building and road points; roads with ditches either side).
#include <cstdint>
#include <filesystem>
#include <string>

#include "data/raster.hpp"

namespace tg {

struct RegionOptions {
  double width = 2000.0;       // metres (east-west)
  double height = 2000.0;      // metres (north-south)
  double resolution = 1.0;     // DEM cell size, metres
  double orthoResolution = 0.5;  // orthophoto pixel size, metres
  double x0 = 1840000.0;       // west edge, CRS units
  double y0 = 5170000.0;       // south edge, CRS units
  std::string crs = "EPSG:3946";  // RGF93 / CC46 (Lyon), as in the paper's example
  std::uint64_t seed = 1;
  bool ortho = true;
  bool vectors = true;
  double lasDensity = 2.0;     // points per square metre; 0 = no LAS
};

struct RegionFiles {
  std::filesystem::path dem, ortho, buildings, roads, las;  // empty when not generated
};

// Writes dem.tif, ortho.tif, buildings.gpkg, roads.gpkg and points.las into `folder`.
// The DEM grid starts at (x0, y0 + rows * resolution) (north-west corner) with
// ceil(width / resolution) x ceil(height / resolution) cells of exactly `resolution`; the
// orthophoto covers the same extent with the pixel count nearest to extent / orthoResolution.
// The DEM is computed and written in strips of 256 rows (orthophoto rows and LAS points of a
// strip are made from it), so memory stays bounded for any region size.
// LAS classes: 2 ground, 6 building roofs (flat, at pad level + height), 9 water (the lake,
// at its level), 11 road surface. Throws tg::Error for invalid options or failed writes.
RegionFiles generateRegion(const RegionOptions& options, const std::filesystem::path& folder);

// The DEM height (metres) at a map point, as generated (for tests that need the analytic truth).
double regionHeight(const RegionOptions& options, double x, double y);

// The region's DEM computed in memory (regionHeight at the cell centres), on the grid dem.tif
// has: ceil(width / resolution) x ceil(height / resolution) cells from (x0, y0 + rows * resolution);
// with cols and rows > 0, only that window of it from its south-west corner (x0, y0). For tests
// and benches that need the terrain without writing and reading a file.
ElevationRaster regionDem(const RegionOptions& options, int cols = 0, int rows = 0);

// Where the generator put its flat features (map coordinates), for tests and examples.
struct RegionLayout {
  double lakeX = 0, lakeY = 0;     // lake centre
  double lakeMinRadius = 0;        // every point closer than this to the centre is water
  double lakeMaxRadius = 0;        // no water beyond this
  double waterLevel = 0;           // metres; the DEM is exactly this over the lake
  double townX = 0, townY = 0;     // town pad centre
  double padHalfSize = 0;          // the pad is the square |x - townX|, |y - townY| <= this
  double padLevel = 0;             // metres; the DEM is exactly this on the pad (off road ditches)
  int buildings = 0, roads = 0;    // feature counts
};
RegionLayout regionLayout(const RegionOptions& options);

}  // namespace tg
