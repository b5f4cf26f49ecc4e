// The magnets' field sampled on a regular grid for output: HDF5 datasets and map pictures
// (like Figs 3, 8 and 12 of Mio et al. 2008). Used by `magbrush field` and by job results
// (fields/magnetic).
//
// HDF5 layout of write_sampled_field(group, ...) (all datasets f64 unless stated):
//   x_m [nx], y_m [ny]                     grid axes, units "m"
//   B_x_T, B_y_T, B_abs_T [ny, nx]         flux density components and |B|, units "T";
//                                          element [j, i] at (x_m[i], y_m[j])
//   inside_magnet [ny, nx] (int64)         1 where the point is inside a magnet (the values
//                                          there are mu_0 H of the surface-charge model, not B)
//   magnet_vertices_m [n_magnets, 4, 2]    block outlines (counter-clockwise), units "m"
//   attributes: magnet_names (comma-separated), counter_magnet_included (int64 0/1),
//               model (string), magnets (the magnets section, canonical JSON)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/hdf5_file.h"
#include "magnetics/field_map.h"
#include "magnetics/magnet_assembly.h"
#include "render/heat_map.h"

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

// Writes the datasets and attributes listed above into `group`.
void write_sampled_field(H5Group& group, const SampledField& field, const MagnetAssembly& magnets,
                         bool counter_magnet_included, const std::string& magnets_json);

// A heat-map panel of |B| (grid in T) with the roll outlines, the magnets (N red, S blue),
// field-direction arrows (about 18 columns) and NaN (background) inside the magnets.
HeatMapPanel field_panel(const SampledField& field, const MagnetAssembly& magnets,
                         const RollGeometry& geometry, const std::string& title);

}  // namespace magbrush
