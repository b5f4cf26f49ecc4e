// MagnetBlock: one long permanent magnet (uniform along z) with a convex polygonal cross-section,
// uniformly magnetised, and its closed-form field in the magnetic surface-charge model.
//
// Model. A uniformly magnetised body with magnetisation M (A/m) and no free currents has
// H = -grad phi with magnetic charges sigma = M . n on its faces (n the outward normal) and none
// inside (div M = 0). Outside the magnet B = mu_0 H; this is exact for a magnet of relative
// (recoil) permeability 1 (ferrites: 1.05-1.2). Inside, mu_0 H is returned, not B.
// With mu_0 M = B_r (the remanence) along the magnet's axis (Furlani, "Permanent Magnet and
// Electromechanical Devices", Academic Press 2001, ch. 4, the charge model).
//
// Closed form (2D, derived here). A line charge lambda (A per unit length along z) at z0 gives
// mu_0 H = (mu_0 lambda / 2 pi) (r - r0) / |r - r0|^2; in complex notation z = x + i y,
//   f(z) := B_x - i B_y = (mu_0 lambda / 2 pi) / (z - z0),
// an analytic function of z outside the charges. A straight face from P0 to P1 (unit tangent
// tau = (P1 - P0)/L as a complex number) with uniform sigma integrates this over its length:
//   f(z) = (mu_0 sigma / 2 pi) conj(tau) ln[(z - P0) / (z - P1)]            (1)
//        = (mu_0 sigma / 2 pi) conj(tau) [ ln(|z-P0| / |z-P1|) + i theta ],
// theta the angle the face subtends at z (signed, |theta| < pi off the face). Summed over the
// faces with sigma != 0 (two for a rectangle along its axis, four for a wedge). Derivatives:
//   f'(z)  = (mu_0 sigma / 2 pi) conj(tau) [1/(z-P0) - 1/(z-P1)]             (2)
//   f^(k)(z) = (mu_0 sigma / 2 pi) conj(tau) (-1)^(k-1) (k-1)! [1/(z-P0)^k - 1/(z-P1)^k].
// Because f is analytic, with f' = p + i q:
//   dB_x/dx = p,  dB_y/dx = dB_x/dy = -q,  dB_y/dy = -p           (div B = curl B = 0),
// so the gradient costs two complex divisions per face, no finite differences.
// Check: a face y = 0, x in [-a, a], seen from (0, d): B_y = (mu_0 sigma / pi) atan(a / d).
//
// Far field: the block is a 2D (line) dipole of moment per unit length m' = M * area (A m),
// f -> (mu_0 / 2 pi) m' / (z - z_c)^2 with m' = m'_x + i m'_y, i.e.
// B = (mu_0 / 2 pi r^2) [2 (m' . r_hat) r_hat - m'] (two line charges +-lambda a distance d apart).
#pragma once

#include <Eigen/Core>
#include <complex>
#include <string>
#include <vector>

namespace magbrush {

using Vec2 = Eigen::Vector2d;

// One charged face: f(z) += coeff * ln[(z - p0) / (z - p1)], coeff = (mu_0 sigma / 2pi) conj(tau).
struct ChargedFace {
  std::complex<double> p0_m, p1_m;
  std::complex<double> coeff_T;
};

class MagnetBlock {
 public:
  // vertices_m: convex polygon, counter-clockwise, at least 3 vertices (not checked for
  // convexity here: validate_magnet_config() checks what it builds). magnetisation_dir: the
  // direction of M (normalised here). remanence_T = mu_0 |M|, >= 0.
  MagnetBlock(std::string name, std::vector<Vec2> vertices_m, const Vec2& magnetisation_dir,
              double remanence_T);

  // A block on a roll: axis along the radial line at angle_rad from `roll_centre_m`, outer face
  // (width_m wide) at outer_radius_m, extending height_m inwards; wedge = side faces on the
  // radial lines through the outer corners. outward = true: M points away from the roll centre
  // (N pole on the outer face). REQUIRES 0 < height_m < outer_radius_m, width_m > 0.
  static MagnetBlock on_roll(std::string name, const Vec2& roll_centre_m, double angle_rad,
                             double outer_radius_m, double width_m, double height_m, bool wedge,
                             double remanence_T, bool outward);

  const std::string& name() const { return name_; }
  const std::vector<Vec2>& vertices_m() const { return vertices_; }
  // mu_0 M, T.
  Vec2 mu0_magnetisation_T() const { return remanence_T_ * dir_; }
  double remanence_T() const { return remanence_T_; }
  double area_m2() const;
  Vec2 centroid_m() const;
  // Dipole moment per unit length along z, M * area, in A m (= A m^2 per m).
  Vec2 line_moment_A_m() const;
  // True if p is inside or on the boundary.
  bool contains(const Vec2& p_m) const;
  // Distance from p to the block (0 inside or on the boundary).
  double distance_m(const Vec2& p_m) const;
  // The faces with nonzero charge (|sigma| above 1e-12 of |M|), equation (1).
  std::vector<ChargedFace> charged_faces() const;

 private:
  std::string name_;
  std::vector<Vec2> vertices_;
  Vec2 dir_;
  double remanence_T_;
};

// True if the interiors of two convex blocks intersect (separating-axis test; blocks that only
// touch along an edge or at a corner, within 1e-12 m, do not overlap).
bool blocks_overlap(const MagnetBlock& a, const MagnetBlock& b);

}  // namespace magbrush
