// DipoleSum: the induced moments and dipole forces of one configuration with every pair of
// carriers summed and, on a box periodic along z, every axial image: the reference against which
// the engine's dipole cutoff (induced_dipole.h) is measured (`magbrush bench cutoff`,
// docs/accuracy.md, "The dipole cutoff against every pair").
//
// The physics is InducedDipoleModel's (Mio et al. 2008, eqs (9)-(12)); only the pairs differ.
//   - A pair (i, j) couples through each image x_j + n L z (n integer, L the axial period; only
//     n = 0 when z is not periodic, the separation taken as the minimum image when it is) whose
//     centre distance is below cutoff_diameters (r_i + r_j); with cutoff_diameters = infinity,
//     through every image.
//   - Every image: the field kernel of a pair is T_per(d) = sum_{|n| <= N} T(d + n L z) plus the
//     images |n| > N replaced by the integral of T along the axis beyond (N + 1/2) L, divided by L,
//     and the first Euler-Maclaurin term (the midpoint rule; closed forms in dipole_sum.cc):
//     within 1e-6 of the images summed one by one with N = 8 (dipole_sum_test). T(d) ~ 1/|d|^3,
//     so the images across a sheet of carriers sum like 1/distance and cannot simply be cut off.
//   - A carrier couples to its own images (all: T_self = (2 zeta(3) / L^3) diag(-1, -1, 2); with
//     a finite cutoff, those within it). Its moment's images pull on it equally from both sides,
//     so they add no force.
//   - Forces: the exact pair force of dipole_pair.h over the images |n| <= force_images (within
//     the cutoff), plus (m_i . grad) B_ext. The force of an image falls as 1/|d|^4, so the
//     images beyond force_images L add ~ 1 / (force_images L) of what a sheet's images give,
//     and are left out.
// Solve: S y = b in dipole_coupling.h's symmetric form (S = I - K, K_ij = beta s_i s_j T_ij,
// s_i = r_i^{3/2}, y_i = m_i / s_i, b_i = m0_i / s_i), by conjugate gradients from y = b to
// |b - S y| / |b| <= tolerance; Error(kDiverged) when it is not reached in max_iterations.
// Storage: the summed 3x3 tensor (6 numbers) and the partner of every coupled pair: with every
// pair N (N - 1) / 2 of them (10,000 carriers: 5e7 pairs, 2.8 GB). A tool for reference
// solutions of one state, not for time steps. Deterministic for a fixed thread count (static
// partitions, per-thread sums added in thread order).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "core/vec.h"
#include "magnetics/external_field.h"

namespace magbrush {

struct DipoleSumOptions {
  double relative_permeability = 1.0e4;
  // Pairs (and images) closer than this many (r_i + r_j) couple; infinity: every pair and image.
  double cutoff_diameters = std::numeric_limits<double>::infinity();
  // Axial (z) period of the box, m; 0: not periodic (no images).
  double axial_period_m = 0.0;
  // Explicit images on each side in the field kernel (the rest as the integral, see above).
  int images = 8;
  // Images on each side in the pair forces.
  int force_images = 16;
  double tolerance = 1.0e-8;
  int max_iterations = 2000;
};

struct DipoleSumResult {
  std::vector<Vec3> moment_A_m2;  // per carrier
  std::vector<Vec3> force_N;      // eq. (9): external part and every coupled pair
  std::vector<Vec3> field_T;      // eq. (10)'s dipole part at each carrier (B_i - B_ext(x_i))
  std::size_t coupled_pairs = 0;  // pairs (i < j) with at least one image within the cutoff
  int iterations = 0;             // operator products of the solve
  double residual = 0.0;          // |b - S y| / |b| at the end
};

// The moments and forces of carriers at x_m with radii radius_m in the external field sampled
// at the carriers (external[i] at x_m[i]). Throws Error(kInvalidInput) for mismatched sizes or
// options out of range (cutoff >= 1, images >= 0, period >= 0), Error(kDiverged) when the
// solve does not reach the tolerance.
DipoleSumResult solve_dipole_sum(const std::vector<Vec3>& x_m, const std::vector<double>& radius_m,
                                 const std::vector<FieldSample>& external,
                                 const DipoleSumOptions& options);

// eq. (10)'s dipole part at every carrier for given moments: B_i = (mu_0 / 4 pi) sum_j T_ij m_j
// over the pairs and images of `options` (cutoff, period, images) and the carrier's own images,
// T. With a finite cutoff the near field the engine sums; every pair minus that is the field
// the cutoff leaves out. Throws Error(kInvalidInput) like solve_dipole_sum.
std::vector<Vec3> dipole_sum_field_T(const std::vector<Vec3>& x_m,
                                     const std::vector<double>& radius_m,
                                     const std::vector<Vec3>& moment_A_m2,
                                     const DipoleSumOptions& options);

// The forces of eq. (9) (external part and pairs, as solve_dipole_sum's) at given moments.
std::vector<Vec3> dipole_sum_force_N(const std::vector<Vec3>& x_m,
                                     const std::vector<double>& radius_m,
                                     const std::vector<Vec3>& moment_A_m2,
                                     const std::vector<FieldSample>& external,
                                     const DipoleSumOptions& options);

// The same sum with the pairs built once, for the fields of many sets of moments on one
// configuration (field_T(m) = dipole_sum_field_T(x, r, m, options)).
class DipoleFieldSum {
 public:
  DipoleFieldSum(const std::vector<Vec3>& x_m, const std::vector<double>& radius_m,
                 const DipoleSumOptions& options);
  ~DipoleFieldSum();
  std::vector<Vec3> field_T(const std::vector<Vec3>& moment_A_m2) const;
  std::size_t coupled_pairs() const;

 private:
  class Pairs;
  std::size_t n_;
  std::unique_ptr<const Pairs> pairs_;
};

// The field kernel of a dipole's own axial images (every n != 0): sum T(n L z) =
// (2 zeta(3) / L^3) diag(-1, -1, 2). 1/m^3.
Mat3 own_images_tensor_per_m3(double period_m);

// The field kernel of the images of a dipole beyond the N-th on each side (see above): the
// integral of T(d + s z) over |s| > (N + 1/2) L, divided by L, for |d_z| <= L / 2. 1/m^3.
Mat3 image_tail_tensor_per_m3(const Vec3& d_m, double period_m, int images);

}  // namespace magbrush
