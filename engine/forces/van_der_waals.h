// VanDerWaals: the attraction between two spheres, Mio et al. (2008) eq. (13):
//
//   F = A d_i d_j / (12 h^2 (d_i + d_j)),  A = sqrt(A_i A_j)
//
// along the line of centres, with h the surface gap, floored at h_min = 0.4 nm (Born repulsion:
// in contact the paper takes h = 0.4 nm). Beyond the cutoff gap the force is dropped; the
// default 0.1 um leaves (0.4 nm / 0.1 um)^2 = 1.6e-5 of the contact value, about 0.5 % of the
// weight of a 50 um ferrite carrier. For a sphere and a wall (d_j -> infinity) the same formula
// gives A d_i / (12 h^2).
#pragma once

#include <algorithm>

#include "core/error.h"
#include "forces/contact_kinematics.h"

namespace magbrush {

struct VanDerWaalsParams {
  double hamaker_J = 7.9e-20;  // A
  double min_gap_m = 0.4e-9;   // h in contact
  double cutoff_gap_m = 1e-7;  // no force beyond this gap
  bool enabled = true;
};

class VanDerWaals {
 public:
  explicit VanDerWaals(const VanDerWaalsParams& p) : p_(p) {
    require_range("hamaker_J", p.hamaker_J, 0.0, 1e-15);
    require_positive("vdw min_gap_m", p.min_gap_m);
    require_range("vdw cutoff_gap_m", p.cutoff_gap_m, p.min_gap_m, 1e-3);
  }

  // Attractive force magnitude (N) for surface gap `gap_m` (negative in overlap); zero beyond
  // the cutoff. `d_harmonic_m` = d_i d_j / (d_i + d_j).
  double attraction(double gap_m, double d_harmonic_m) const {
    if (!p_.enabled || gap_m >= p_.cutoff_gap_m) return 0.0;
    const double h = std::max(gap_m, p_.min_gap_m);
    return p_.hamaker_J * d_harmonic_m / (12.0 * h * h);  // eq. (13)
  }
  // attraction() without branches, for SIMD lanes (the caller checks `enabled`): the division
  // is evaluated in every lane and the result selected.
  template <class T>
  [[gnu::always_inline]] T attraction_select(T gap_m, T d_harmonic_m) const {
    using L = Lanes<T>;
    const T h = L::max(gap_m, L::splat(p_.min_gap_m));
    const T f = L::splat(p_.hamaker_J) * d_harmonic_m / (L::splat(12.0) * h * h);  // eq. (13)
    return L::select(gap_m < L::splat(p_.cutoff_gap_m), f, L::splat(0.0));
  }
  // The gap within which pairs must be listed.
  double reach_m() const { return p_.enabled ? p_.cutoff_gap_m : 0.0; }
  const VanDerWaalsParams& params() const { return p_; }

 private:
  VanDerWaalsParams p_;
};

}  // namespace magbrush
