#pragma once
// Internal helpers shared by the grid and adaptive meshers and the terrain queries (query/: the
// same surface), not by the error referee.
#include <cmath>
#include <cstdint>

namespace tg::terrain_detail {

// Triangulates the 2x2 block of cell centres whose top-left cell is (c, r): a = (c, r),
// b = (c+1, r), d = (c, r+1), e = (c+1, r+1) in grid space (row down). Calls emit(i, j, k)
// with the block-local corner ids 0=a 1=b 2=d 3=e, oriented counter-clockwise in (col, -row)
// space, i.e. seen from above for a north-up placement. Full block: split along the diagonal
// whose end heights differ least (thesis 5.1; ties take a-e). Three valid corners: one
// triangle. Fewer: nothing.
template <class Emit>
inline void triangulateBlock(float za, float zb, float zd, float ze, Emit&& emit) {
  const bool va = !std::isnan(za), vb = !std::isnan(zb), vd = !std::isnan(zd), ve = !std::isnan(ze);
  const int n = int(va) + int(vb) + int(vd) + int(ve);
  if (n == 4) {
    if (std::fabs(za - ze) <= std::fabs(zb - zd)) {
      emit(0, 2, 3);  // a d e
      emit(0, 3, 1);  // a e b
    } else {
      emit(0, 2, 1);  // a d b
      emit(1, 2, 3);  // b d e
    }
  } else if (n == 3) {
    if (!va) emit(1, 2, 3);
    else if (!vb) emit(0, 2, 3);
    else if (!vd) emit(0, 3, 1);
    else emit(0, 2, 1);
  }
}

}  // namespace tg::terrain_detail
