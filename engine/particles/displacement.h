// Whether particles moved far enough since a reference to invalidate a list built then: the
// check behind the Verlet list's rebuilds, the walls' near lists and the contacts' near list.
#pragma once

#include <cstddef>
#include <vector>

#include "core/vec.h"
#include "particles/box.h"

namespace magbrush {

// True when some x[i] lies farther than limit_m from ref[i] (minimum image along periodic
// axes, so a wrap across a periodic face is no displacement). REQUIRES: x.size() == ref.size().
// The minimum image never lengthens a separation, so it is taken only where the raw
// displacement exceeds the limit (rare).
inline bool moved_beyond(const std::vector<Vec3>& x, const std::vector<Vec3>& ref, const Box& box,
                         double limit_m) {
  const double limit2 = limit_m * limit_m;
  const std::size_t n = x.size();
  bool moved = false;
#pragma omp parallel for schedule(static) reduction(|| : moved) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 d = x[i] - ref[i];
    if (d.squaredNorm() > limit2) {
      box.minimum_image(d);
      if (d.squaredNorm() > limit2) moved = true;
    }
  }
  return moved;
}

}  // namespace magbrush
