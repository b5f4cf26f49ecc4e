// The normal field on an electrode surface, and the fluctuation of that field over time and
// along the surface.
#pragma once

#include <cstddef>
#include <vector>

#include "electric/poisson_solver.h"

namespace magbrush {

// E . n (V/m) at points c + R (cos a, sin a) of circle electrode `electrode` for polar angles
// a (rad) about its centre, where n is the unit normal pointing from the conductor into the
// free region (E . n > 0 when the electrode is at the higher potential). From the potential of
// the last solve: phi is interpolated (bilinearly) at distances d and 2d along n, d = 2h, and
// E . n = -(4 phi(d) - phi(2d) - 3 V) / (2d), the one-sided second-order derivative through the
// surface value V. Throws Error(kInvalidInput) if a sample's interpolation cells are not all
// free cells of the grid (use normal_field_sample_ok to choose angles).
std::vector<double> normal_field_on_circle(const PoissonSolver& solver, std::size_t electrode,
                                           const std::vector<double>& polar_angles_rad);

// Whether normal_field_on_circle can sample at this polar angle.
bool normal_field_sample_ok(const PoissonSolver& solver, std::size_t electrode,
                            double polar_angle_rad);

// One sample of the surface field: the normal field at fixed surface points at one time.
struct SurfaceFieldSample {
  double time_s = 0.0;
  double electrode_potential_V = 0.0;  // the development-roll potential at that time
  std::vector<double> normal_field_V_per_m;
};

// Field fluctuation over a series of samples, relative to the carrier-free field. With rho = 0
// the field is linear in the bias, so each sample is normalised point by point by the field of
// the same geometry without carriers at the same potential:
//   g(t_k, s_j) = E_n(t_k, s_j) / (V(t_k) e_ref(s_j)),  e_ref = carrier-free field per volt.
// Without carriers g = 1 everywhere. Samples with |V| <= 1e-6 max |V| (no field to normalise)
// are skipped and counted.
struct FieldFluctuation {
  double relative_std = 0.0;      // standard deviation of g over all times and surface points
  double mean_enhancement = 0.0;  // mean of g (> 1: carriers raise the field)
  double time_std = 0.0;          // mean over surface points of the standard deviation over time
  double surface_std = 0.0;       // standard deviation over surface points of the time mean
  std::size_t samples_used = 0;
  std::size_t samples_skipped = 0;
};

// Throws Error(kInvalidInput) if a sample's length differs from the reference's, the reference
// has a zero or non-finite entry, or no sample has a usable potential.
FieldFluctuation field_fluctuation(const std::vector<SurfaceFieldSample>& series,
                                   const std::vector<double>& reference_field_V_per_m_per_V);

}  // namespace magbrush
