// The magnets' field sampled on a regular grid, for output: the HDF5 datasets of
// io/field_grid_writer.h (result files' fields/magnetic, `magbrush field`) and the map
// pictures of render/field_picture.h (like Figs 3, 8 and 12 of Mio et al. 2008).
#pragma once

#include <cstdint>
#include <vector>

#include "magnetics/field_map.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {

struct SampledField {
  std::vector<double> x_m, y_m;
  std::vector<double> B_x_T, B_y_T, B_abs_T;  // [j * nx + i]
  std::vector<std::int64_t> inside_magnet;
  std::size_t nx() const { return x_m.size(); }
  std::size_t ny() const { return y_m.size(); }
};

// Samples the closed form at x_min + i h, y_min + j h (up to x_max, y_max inclusive within
// 1e-9 h). REQUIRES a non-empty box, spacing > 0, at most 2e7 points (Error kInvalidInput).
SampledField sample_field_on_grid(const MagnetAssembly& field, const FieldMapGrid& box);

}  // namespace magbrush
