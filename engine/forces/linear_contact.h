// LinearContact: the constant-stiffness spring-dashpot with tangential history, as in the
// benchmark scene (shared with LAMMPS gran/hooke/history and LIGGGHTS hooke/stiffness):
//
//   F_n = k_n delta - m* gamma_n v_n
//   F_t = -(k_t xi + m* gamma_t v_t), |F_t| <= mu |F_n|
//
// It is the paper's eqs. (3)-(4) with K and eta held constant instead of eqs. (5)-(8). For a
// head-on collision it is a linear damped oscillator in the overlap, with the closed-form
// solution used in the tests: omega_0 = sqrt(k_n / m*), zeta = gamma_n / (2 omega_0).
#pragma once

#include "core/error.h"
#include "forces/contact_kinematics.h"

namespace magbrush {

struct LinearContactParams {
  double k_n_N_per_m = 100.0;
  double k_t_N_per_m = 100.0 * 2.0 / 7.0;
  double gamma_n_per_s = 3.3687e5;
  double gamma_t_per_s = 1.68435e5;
  double friction = 0.58;
};

class LinearContact {
 public:
  explicit LinearContact(const LinearContactParams& p) : p_(p) {
    require_positive("k_n_N_per_m", p.k_n_N_per_m);
    require_positive("k_t_N_per_m", p.k_t_N_per_m);
    require_range("gamma_n_per_s", p.gamma_n_per_s, 0.0, 1e30);
    require_range("gamma_t_per_s", p.gamma_t_per_s, 0.0, 1e30);
    require_range("friction coefficient", p.friction, 0.0, 10.0);
  }

  template <class T>
  [[gnu::always_inline]] BasicContactCoefficients<T> coefficients(T /*overlap*/, T /*r_eff*/,
                                                                  T m_eff) const {
    using L = Lanes<T>;
    return {L::splat(p_.k_n_N_per_m), m_eff * L::splat(p_.gamma_n_per_s), L::splat(p_.k_t_N_per_m),
            m_eff * L::splat(p_.gamma_t_per_s)};
  }
  double friction() const { return p_.friction; }

  double normal_tangent_stiffness(double, double) const { return p_.k_n_N_per_m; }
  double tangential_stiffness(double, double) const { return p_.k_t_N_per_m; }
  double normal_damping(double, double m_eff, double) const { return m_eff * p_.gamma_n_per_s; }
  double tangential_damping(double, double m_eff, double) const { return m_eff * p_.gamma_t_per_s; }
  // Explicit dashpots only: the limit sees the tangential dashpot (VoigtContact has the option).
  double tangential_stability_damping(double r, double m_eff, double o) const {
    return tangential_damping(r, m_eff, o);
  }
  const LinearContactParams& params() const { return p_; }
  static const char* law_name() { return "linear_contact"; }

 private:
  LinearContactParams p_;
};

}  // namespace magbrush
