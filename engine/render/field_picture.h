// The picture of a sampled field (magnetics/field_grid.h): a heat-map panel of |B| for
// render_heat_maps (render/heat_map.h), as drawn by `magbrush field --png/--svg`.
#pragma once

#include <string>

#include "magnetics/field_grid.h"
#include "magnetics/magnet_assembly.h"
#include "magnetics/roll_geometry.h"
#include "render/heat_map.h"

namespace magbrush {

// A heat-map panel of |B| (grid in T) with the roll outlines, the magnets (N red, S blue),
// field-direction arrows (about 18 columns) and NaN (background) inside the magnets.
HeatMapPanel field_panel(const SampledField& field, const MagnetAssembly& magnets,
                         const RollGeometry& geometry, const std::string& title);

}  // namespace magbrush
