// A 2 mm box, open on every side, around the origin: room for the few carriers of the force
// tests (collisions, the tangential dashpot) without walls or periodic images.
#pragma once

#include "particles/box.h"

namespace magbrush::testing {

inline Box open_box() {
  Box b;
  b.lo = Vec3(-1e-3, -1e-3, -1e-3);
  b.hi = Vec3(1e-3, 1e-3, 1e-3);
  return b;
}

}  // namespace magbrush::testing
