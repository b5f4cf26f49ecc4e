// The simulation box: an axis-aligned domain, periodic along chosen axes.
//
// Periodic axes wrap positions into [lo, hi) and use the minimum image for separations. A
// non-periodic axis bounds the domain: a particle outside it has left the domain (a run error),
// the walls that really confine the particles are force models of their own.
#pragma once

#include <array>
#include <cmath>

#include "core/vec.h"

namespace magbrush {

struct Box {
  Vec3 lo = Vec3::Zero();
  Vec3 hi = Vec3::Ones();
  std::array<bool, 3> periodic = {false, false, false};

  Vec3 length() const { return hi - lo; }

  // Minimum-image separation along periodic axes. REQUIRES: |d_k| < 1.5 L_k on periodic axes.
  void minimum_image(Vec3& d) const {
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double len = hi[k] - lo[k];
      if (d[k] > 0.5 * len) {
        d[k] -= len;
      } else if (d[k] < -0.5 * len) {
        d[k] += len;
      }
    }
  }

  // Wraps x into [lo, hi) along periodic axes.
  void wrap(Vec3& x) const {
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double len = hi[k] - lo[k];
      if (x[k] >= hi[k] || x[k] < lo[k]) {
        x[k] -= len * std::floor((x[k] - lo[k]) / len);
        if (x[k] >= hi[k]) x[k] = lo[k];  // rounding guard: floor may land exactly on hi
      }
    }
  }
};

}  // namespace magbrush
