// The electric potential of the touchdown nip (Mio et al. 2008, eqs (14)-(16)) as the nip scene
// uses it: geometry of the two rolls, the carriers' permittivity, the bias V(t), the solve, the
// normal field on the development roll and its carrier-free reference.
//
// Frame: the 2D cross-section (x, y) perpendicular to the roll axes. The magnet-roll sleeve
// (radius R_mag, 0 V) is centred at the origin, the development roll (radius R_dev, at V(t)) at
// (R_mag + gap + R_dev, 0); the nip is on the x axis and the axial (periodic) direction is z.
// Carrier centres are given in this frame.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "core/vec.h"
#include "electric/bias_voltage.h"
#include "electric/grid2d.h"
#include "electric/permittivity.h"
#include "electric/poisson_solver.h"
#include "electric/surface_field.h"

namespace magbrush {

struct Rectangle {
  double x_min_m = 0.0, x_max_m = 0.0, y_min_m = 0.0, y_max_m = 0.0;
};

struct NipGeometry {
  double magnet_radius_m = 10e-3;      // magnet-roll sleeve (diameter 20 mm)
  double development_radius_m = 8e-3;  // development roll (diameter 16 mm)
  double gap_m = 0.3e-3;               // surface-to-surface distance at the nip
  double spacing_m = 10e-6;            // grid spacing h (a 50 um carrier spans 5 cells)
  // Default region: y in [-half_height, half_height] and x from the magnet surface to the
  // development surface at y = +-half_height, widened by x_margin_m on both sides, so that the
  // rectangle holds the whole gap over its height. half_height_m = 3 mm spans +-17 deg about
  // the magnet-roll centre, beyond the +-10 deg of the paper's "carriers in the nip".
  double half_height_m = 3e-3;
  double x_margin_m = 0.1e-3;
  std::optional<Rectangle> region;  // overrides the default region

  double development_centre_x_m() const { return magnet_radius_m + gap_m + development_radius_m; }
  // The explicit region, or the default one.
  Rectangle resolved_region() const;
  // Throws Error(kInvalidInput) on non-positive radii, gap or spacing, a default region taller
  // than the smaller roll, or a region that does not contain the gap on the line of centres.
  void validate() const;
};

// Electrode indices in nip_poisson_geometry.
inline constexpr std::size_t kMagnetSleeveElectrode = 0;
inline constexpr std::size_t kDevelopmentRollElectrode = 1;

// The Poisson geometry of the nip: Neumann (zero normal field) on the rectangle's sides, the
// magnet sleeve at 0 V and the development roll at development_potential_V.
PoissonGeometry nip_poisson_geometry(const NipGeometry& geometry, double development_potential_V);

struct NipElectricOptions {
  NipGeometry geometry;
  BiasVoltage bias;
  double carrier_eps_r = 15.0;  // Mio et al. 2008
  MixingRule mixing_rule = MixingRule::kMaxwellGarnett;
  SolverOptions solver;
  // Spacing of the surface-field samples along the development roll (rad); 0: h / R_dev.
  double arc_step_rad = 0.0;
};

// Arc angle theta on the development roll: 0 at the nip (the point nearest the magnet roll),
// positive towards +y; the surface point is (x_dev - R_dev cos theta, R_dev sin theta).
class NipPotential {
 public:
  // Builds the solver and solves once without carriers at 1 V for the reference field.
  // Throws Error(kInvalidInput) on bad options.
  explicit NipPotential(NipElectricOptions options);

  // Sets eps from the carriers (centres in the nip frame, radii, axial slab length) and solves
  // with the development roll at development_potential_V, warm-started. rho_C_per_m3: empty
  // for no charge. Throws as PoissonSolver::solve and carrier_permittivity do.
  SolveStats solve(const std::vector<Vec3>& centres_m, const std::vector<double>& radii_m,
                   double slab_length_m, double development_potential_V,
                   const Grid2D& rho_C_per_m3 = Grid2D());
  // The same at the bias V(t_s).
  SolveStats solve_at(double t_s, const std::vector<Vec3>& centres_m,
                      const std::vector<double>& radii_m, double slab_length_m) {
    return solve(centres_m, radii_m, slab_length_m, options_.bias.at(t_s));
  }

  // Checkpoints: the solver's warm start and the development-roll potential of the last
  // solve (the next solve rescales the warm start by the ratio of the potentials).
  std::vector<double> warm_start() const { return solver_.warm_start(); }
  double development_potential_V() const;
  void restore_warm_start(const std::vector<double>& unknowns, double development_potential_V);

  const NipElectricOptions& options() const { return options_; }
  const PoissonSolver& solver() const { return solver_; }
  const GridLayout& grid() const { return solver_.grid(); }
  const Grid2D& potential() const { return solver_.potential(); }
  const Grid2D& permittivity() const { return eps_r_; }
  // Arc angles (rad) of the surface samples: every sampleable angle within the region.
  const std::vector<double>& arc_angles_rad() const { return arc_angles_rad_; }
  // E . n on the development roll (n into the gap) at arc_angles_rad() for the last solve.
  std::vector<double> surface_normal_field_V_per_m() const;
  // The same for the carrier-free nip, per volt of development potential.
  const std::vector<double>& reference_field_V_per_m_per_V() const { return reference_; }
  // The last solve's surface field as one sample of a fluctuation series.
  SurfaceFieldSample surface_sample(double time_s) const;

 private:
  NipElectricOptions options_;
  PoissonSolver solver_;
  Grid2D eps_r_;
  std::vector<double> arc_angles_rad_;
  std::vector<double> polar_angles_rad_;
  std::vector<double> reference_;
};

}  // namespace magbrush
