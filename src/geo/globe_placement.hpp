#pragma once
// Where a georeferenced model sits on the globe, for viewers (theatergen view): the ECEF
// (EPSG:4978, metres) matrices that place a local frame (geo/local_frame.hpp) around an origin.
//
// Heights: the origin's z (vertical units) is passed to PROJ as it is; for a 2D projected CRS
// PROJ takes it as an ellipsoidal height (no geoid applied, so a model may float or sink by the
// geoid undulation, ~50 m in France: irrelevant for looking at it, wrong for survey work). A
// compound CRS ("EPSG:3946+5773") has its heights converted with its geoid grid when PROJ has it.
#include <array>

#include "geo/crs.hpp"
#include "geo/ecef.hpp"

namespace tg {

struct GlobePlacement {
  double longitude = 0, latitude = 0, height = 0;  // origin, degrees (WGS 84) and metres
  std::array<double, 3> ecef{};                     // origin, EPSG:4978 metres
  // East-north-up tangent frame at the origin -> ECEF, 4x4 column-major (3D Tiles `transform`
  // convention): columns east, north, up unit vectors and the origin.
  std::array<double, 16> enuToEcef{};
  // The local frame's metres (east, north, up as stored: along the map CRS's grid axes, so
  // rotated from true east by the grid convergence and scaled by the projection's scale factor)
  // -> ECEF, 4x4 column-major: columns are PROJ's ECEF displacement per local metre along the
  // grid x and y axes (central differences over +-50 m), the ellipsoid normal, and the origin.
  // This places a mesh of the local frame more exactly than enuToEcef near the origin.
  std::array<double, 16> frameToEcef{};
  // The one PROJ operation (map CRS -> EPSG:4979, then the exact conversion to ECEF) behind all
  // of the above: the same as a 3D Tiles output's over the same area (geo/ecef.hpp).
  OperationInfo operation;
};

// `origin` in `crs` units (z as PROJ takes it, see above); `unit`: metres per horizontal CRS
// unit (LocalFrame::unit); `area`: the model's extent in `crs` units, which chooses the operation
// (Transformer::best; invalid: the origin alone). Throws tg::Error when `crs` is empty or PROJ
// cannot convert the origin.
GlobePlacement placeOnGlobe(const Crs& crs, const std::array<double, 3>& origin, double unit = 1.0, const Extent& area = {});

}  // namespace tg
