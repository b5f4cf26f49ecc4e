// Point-dipole pair interaction: field, energy and force between two magnetic point dipoles.
//
// All functions take r_ij = x_i - x_j (the vector from dipole j to dipole i), r = |r_ij|,
// n = r_ij / r, and moments in A m^2. With k = mu_0 / (4 pi):
//
//   Field of j at i (Mio et al. 2008, eq. (11)):
//     B_ij = k [3 (m_j . n) n - m_j] / r^3 = k T(r_ij) m_j,   T(r) = (3 n n^T - I) / r^3
//   Energy of the pair (fixed moments):
//     U_ij = -m_i . B_ij = -k [3 (m_i . n)(m_j . n) - m_i . m_j] / r^3
//   Force on i (exact for point dipoles, = -grad_{x_i} U_ij at fixed moments, and equal to
//   eq. (9) (m_i . grad) B_ij with only the j-term of the field):
//     F_ij = (3 k / r^4) [(m_i . n) m_j + (m_j . n) m_i + (m_i . m_j) n
//                         - 5 (m_i . n)(m_j . n) n]
//   F_ji = -F_ij exactly: swapping i and j flips n, and every term is odd in n, so the formula
//   gives the bit-exact negative (the engine computes each pair once and applies +-F anyway).
//
// Check: coaxial moments m n and m n attract with |F| = 6 k m^2 / r^4 = 3 mu_0 m^2/(2 pi r^4);
// side-by-side moments (both perpendicular to n, parallel) repel with 3 k m^2 / r^4.
#pragma once

#include <cmath>

#include "core/units.h"
#include "core/vec.h"

namespace magbrush {

inline constexpr double kMu0Over4Pi = kMu0_H_per_m / (4.0 * kPi);  // T m / A (= 1e-7)

// The dipole tensor T(r) = (3 n n^T - I) / r^3, in 1/m^3. REQUIRES r_ij != 0.
inline Mat3 dipole_tensor_per_m3(const Vec3& r_ij_m) {
  const double r2 = r_ij_m.squaredNorm();
  const double inv_r = 1.0 / std::sqrt(r2);
  const double inv_r3 = inv_r * inv_r * inv_r;
  const Vec3 n = r_ij_m * inv_r;
  return inv_r3 * (3.0 * n * n.transpose() - Mat3::Identity());
}

// eq. (11): flux density at x_i from the dipole m_j at x_j.
inline Vec3 dipole_field_T(const Vec3& m_j_A_m2, const Vec3& r_ij_m) {
  return kMu0Over4Pi * (dipole_tensor_per_m3(r_ij_m) * m_j_A_m2);
}

// The gradient of that field at x_i, G(a, b) = dB_ij,a / dx_i,b in T/m:
//   G = (3 k / r^5) [(m_j . r) I + r m_j^T + m_j r^T - 5 (m_j . r) r r^T / r^2],
// symmetric (curl-free) and traceless (divergence-free); G m_i = dipole_pair_force_N (eq. (9)).
inline Mat3 dipole_field_gradient_T_per_m(const Vec3& m_j_A_m2, const Vec3& r_ij_m) {
  const double r2 = r_ij_m.squaredNorm();
  const double inv_r2 = 1.0 / r2;
  const double inv_r5 = inv_r2 * inv_r2 / std::sqrt(r2);
  const double mr = m_j_A_m2.dot(r_ij_m);
  const Mat3 g = mr * Mat3::Identity() + r_ij_m * m_j_A_m2.transpose() +
                 m_j_A_m2 * r_ij_m.transpose() -
                 (5.0 * mr * inv_r2) * (r_ij_m * r_ij_m.transpose());
  return (3.0 * kMu0Over4Pi * inv_r5) * g;
}

// Pair energy of two fixed dipoles, J.
inline double dipole_pair_energy_J(const Vec3& m_i_A_m2, const Vec3& m_j_A_m2, const Vec3& r_ij_m) {
  return -m_i_A_m2.dot(dipole_field_T(m_j_A_m2, r_ij_m));
}

// Force on dipole i from dipole j, N (see the header comment).
inline Vec3 dipole_pair_force_N(const Vec3& m_i_A_m2, const Vec3& m_j_A_m2, const Vec3& r_ij_m) {
  const double r2 = r_ij_m.squaredNorm();
  const double inv_r = 1.0 / std::sqrt(r2);
  const Vec3 n = r_ij_m * inv_r;
  const double mi_n = m_i_A_m2.dot(n);
  const double mj_n = m_j_A_m2.dot(n);
  const double mi_mj = m_i_A_m2.dot(m_j_A_m2);
  const double pre = 3.0 * kMu0Over4Pi * (inv_r * inv_r) * (inv_r * inv_r);
  return pre * (mi_n * m_j_A_m2 + mj_n * m_i_A_m2 + (mi_mj - 5.0 * (mi_n * mj_n)) * n);
}

}  // namespace magbrush
