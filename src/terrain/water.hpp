#pragma once
// Water on a terrain raster (paper 1.2: sea and lakes are "surface elements", rivers "continuous
// elements"): lakes and other water areas get a flat surface at their shore's lowest height, rivers
// a surface that never rises along their digitised (downstream) direction; the ground under both
// is lowered to a bed and the shore is set to the water's level, so the terrain re-meshed from the
// carved raster meets the water with no gap. No I/O; everything in local metres of one frame.
//
// The cells of the raster are sorted into three sets:
//   water W: cell centre inside an area (even-odd over all its rings, so holes are islands), or
//            within the half width of a river centreline (at least 0.75 cell so a narrow stream is
//            a connected channel), not blocked, not NoData, not on the raster's border, and with
//            no blocked or NoData 8-neighbour (those are demoted to shore);
//   shore S: not W, not blocked, an 8-neighbour of a W cell (and the demoted cells above);
//   the rest.
// Every W and S cell has a body (which water it belongs to) and a level (local metres):
//   areas: the level given, else the lowest original ground over the area's own S cells;
//   rivers: w(s) at the cell's projection s on its centreline, where w is the running minimum from
//           the line's start of g(s), the lowest original ground of the river's W cells projecting
//           near s (so w never rises along the line); an S cell next to several bodies takes the
//           lowest level.
// The raster becomes: W cells min(ground, level - depth) (the bed); S cells exactly the level
// (rounded down to the raster's float); cells within `bank` metres of an S cell and above its level
// blend down towards it (ground - (ground - level) x (1 - smoothstep(d / bank))); the rest unchanged.
// A cell in several bodies belongs to the first area containing it, else to the widest river.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "data/mesh.hpp"
#include "data/raster.hpp"
#include "geo/local_frame.hpp"

namespace tg {

struct WaterBody {
  enum class Kind : std::uint8_t { Area, River } kind = Kind::Area;
  std::uint32_t row = 0;  // feature id of its water-mesh vertices (row of the property table)
  std::vector<std::vector<std::array<double, 2>>> rings;  // Area: every ring (outer and holes), local metres
  std::vector<std::array<double, 2>> line;                // River: the centreline, digitised direction, local metres
  double halfWidth = 1.0;  // River, metres
  double depth = 1.0;      // metres of the bed below the water level (>= 0)
  std::optional<double> level;  // Area: the level given by the data (local metres); none = the shore's lowest ground
  bool culvert = false;  // River: passes under every road (OSM tunnel=culvert, or a layer below 0), not only bridges
};

// What lies on a cell besides the ground (the `blocked` flags of carveWater). Water never enters a
// Hard cell; it passes under a Bridge road (the bed carved, the surface drawn below the deck),
// over a Ford road (the cell set to level - fordDepth: the road is flooded), and under a Road cell
// only for a culvert river (else the river stops there, as at a Hard cell).
enum CellCover : std::uint8_t { kFree = 0, kHard = 1, kBridge = 2, kFord = 3, kRoad = 4 };

struct WaterOptions {
  double bank = 3.0;  // metres beyond the shore over which higher ground blends down to the water level (0 = none)
  double fordDepth = 0.2;  // metres of water over a ford road (its cells are set to level - fordDepth)
};

struct WaterCarve {
  ElevationRaster raster;             // the carved copy
  std::vector<std::uint8_t> cellKind;  // per cell: 0 other, 1 water (W), 2 shore (S)
  std::vector<std::int32_t> body;      // per cell: index in the bodies for W and S cells, -1 otherwise
  std::vector<double> level;           // per cell: the water level (local metres) for W and S cells, NaN otherwise
  std::vector<double> bodyLevel;       // per body: an area's level; a river's level at its start (NaN: no cell)
  std::vector<double> bodyEndLevel;    // per body: a river's level at its end (areas: as bodyLevel)
  std::vector<double> rise;            // per body: river ground at its end minus at its start (mean of the first and
                                       // last tenth of g), metres; NaN for areas and rivers without cells
  std::vector<std::size_t> waterCells;  // per body: its W cells
  std::size_t shoreCells = 0, bankCells = 0;
  std::size_t underRoadCells = 0, fordCells = 0;  // water cells under a bridge or culvert road; W and S cells on a ford
};

// Cell centres of `raster` in `frame`'s local metres (reprojected when the CRSs differ): E, N
// arrays of raster.grid.cells().
void cellCentresLocal(const ElevationRaster& raster, const LocalFrame& frame, std::vector<double>& E, std::vector<double>& N);

// Carves `bodies` into `raster`. `E`, `N`: cellCentresLocal; `blocked`: empty or one CellCover per
// cell (kHard = another surface lies there, a building: never water nor shore; the road kinds as
// CellCover says; ground beside the shore on any covered cell is not blended down). Throws tg::Error
// when the arrays' sizes do not match the raster.
WaterCarve carveWater(const ElevationRaster& raster, const LocalFrame& frame, const std::vector<double>& E,
                      const std::vector<double>& N, const std::vector<WaterBody>& bodies,
                      const std::vector<std::uint8_t>& blocked, const WaterOptions& options);

// The water surface (role Water): the triangles of `terrain` (re-meshed from carve.raster, with the
// W and S cells at full resolution) whose three vertices are W or S cells and at least one a W
// cell, each vertex raised to its cell's level, with its body's row as feature id. The same
// triangles as the terrain's, so the terrain (linear between the same vertices, at most the level
// at each) is below the water everywhere under it, and meets it at the shore (the S vertices,
// where terrain = level). Vertices are matched to cells by their position (within 1 cm).
Mesh waterSurface(const Mesh& terrain, const WaterCarve& carve, const std::vector<double>& E, const std::vector<double>& N,
                  const std::vector<WaterBody>& bodies);

}  // namespace tg
