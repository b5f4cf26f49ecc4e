// The pictures of a job, drawn once for `magbrush render`, `magbrush field` and the
// dashboard's job page (dashboard.h), through the heat-map renderer (render/heat_map.h):
//   the brush in the cross-section coloured by |v| / v_s from 0.5 to 1.5 (Mio et al. 2008,
//   Figs 5 and 9); the potential with equipotential lines every 100 V (Figs 15-16); the
//   magnets' |B| around the nip, without and with the counter magnet (Fig. 3).
// PNG or SVG by the extension of the output path.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/result_reader.h"
#include "jobs/job_spec.h"
#include "magnetics/field_grid.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {

struct ResultPictureOptions {
  std::int64_t snapshot = -1;                     // negative counts from the end
  std::string view = "velocity";                  // "velocity" or "potential"
  std::optional<std::array<double, 4>> region_m;  // x_min, x_max, y_min, y_max; else around
                                                  // the carriers (velocity view)
  int width_px = 900;
};

// Draws a snapshot of `reader` to `path`. Throws Error(kInvalidInput) for an unknown view, a
// result without velocities (velocity view) or without potential snapshots (potential view).
void render_result_picture(const ResultReader& reader, const ResultPictureOptions& options,
                           const std::string& path);

// One configuration of the magnets and its sampled field, titled for its panel.
struct FieldPictureCase {
  std::string title;
  const MagnetAssembly* magnets = nullptr;
  const SampledField* field = nullptr;
};

// The field map of `cases` (left to right) on one colour scale up to the 99th percentile of
// |B| in air, iso-lines every 20 mT, titled with the counter magnet's angle and ratio.
void render_field_picture(const JobSpec& spec, const std::vector<FieldPictureCase>& cases,
                          const std::string& path);

}  // namespace magbrush
