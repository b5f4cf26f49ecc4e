// Writes a sampled field (magnetics/field_grid.h) into an HDF5 group: fields/magnetic of a
// result file (engine/scene/run_job.cc) and of `magbrush field`.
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

#include <string>

#include "io/hdf5_file.h"
#include "magnetics/field_grid.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {

// Writes the datasets and attributes listed above into `group`.
void write_sampled_field(H5Group& group, const SampledField& field, const MagnetAssembly& magnets,
                         bool counter_magnet_included, const std::string& magnets_json);

}  // namespace magbrush
