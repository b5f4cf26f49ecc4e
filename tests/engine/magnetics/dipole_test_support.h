// Helpers the dipole tests share: the relative L2 difference of two vector fields, and random
// non-overlapping spheres in a box.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "core/vec.h"

namespace magbrush::dipole_test_support {

// |a - b| / |b| over all entries (L2).
inline double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return std::sqrt(num / den);
}

// Random sequential addition of n spheres of `radius` in [0, size) (componentwise), none
// overlapping another, along z through the periodic face when periodic_z.
inline std::vector<Vec3> random_spheres(int n, const Vec3& size, double radius, bool periodic_z,
                                        std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> x;
  while (static_cast<int>(x.size()) < n) {
    const Vec3 c(size.x() * u(rng), size.y() * u(rng), size.z() * u(rng));
    bool free = true;
    for (const Vec3& y : x) {
      Vec3 d = c - y;
      if (periodic_z) d.z() -= size.z() * std::nearbyint(d.z() / size.z());
      if (d.squaredNorm() < 4.0 * radius * radius) {
        free = false;
        break;
      }
    }
    if (free) x.push_back(c);
  }
  return x;
}

}  // namespace magbrush::dipole_test_support
