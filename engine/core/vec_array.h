// Arrays of Vec3 as flat arrays of doubles (x0 y0 z0 x1 ...), for checkpoints and files.
#pragma once

#include <vector>

#include "core/vec.h"

namespace magbrush {

inline std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out(3 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    for (int k = 0; k < 3; ++k) out[3 * i + k] = v[i][k];
  }
  return out;
}

// The inverse of flatten(); a trailing partial triple is dropped.
inline std::vector<Vec3> unflatten(const std::vector<double>& v) {
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}

}  // namespace magbrush
