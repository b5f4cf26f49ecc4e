// RollGeometry: the two rolls in the cross-section (x, y), as the magnet model needs them.
//
// Coordinates (Mio et al. 2008, Fig. 2; z along the roll axes):
//   - magnet-roll centre at the origin; its sleeve (the surface carriers ride on) has radius
//     magnet_roll_radius_m;
//   - development-roll centre at (R_mag + gap + R_dev, 0): the nip is on the +x axis;
//   - angles on the magnet roll are measured from +x, positive in the magnet sleeve's direction
//     of motion through the nip (towards +y at the nip).
// Defaults are the paper's: roll diameters 20 mm and 16 mm, gap 0.3 mm at the nip.
// The whole-spec `geometry` section (jobs/job_spec.h) fills this struct.
#pragma once

#include "core/vec.h"

namespace magbrush {

struct RollGeometry {
  double magnet_roll_radius_m = 0.010;       // sleeve radius of the magnet roll
  double development_roll_radius_m = 0.008;  // radius of the development roll
  double gap_m = 3.0e-4;                     // closest sleeve-to-roll distance at the nip

  Vec3 magnet_roll_centre_m() const { return Vec3::Zero(); }
  Vec3 development_roll_centre_m() const {
    return Vec3(magnet_roll_radius_m + gap_m + development_roll_radius_m, 0.0, 0.0);
  }
  // The point of the magnet sleeve closest to the development roll.
  Vec3 nip_on_magnet_sleeve_m() const { return Vec3(magnet_roll_radius_m, 0.0, 0.0); }
};

}  // namespace magbrush
