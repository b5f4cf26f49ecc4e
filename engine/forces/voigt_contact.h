// VoigtContact: the paper's contact law, Mio et al. (2008) eqs. (3)-(8).
//
//   F_n = K_n delta + eta_n d(delta)/dt                                   eq. (3)
//   F_t = min{mu_f |F_n|, K_t xi + eta_t d(xi)/dt}                         eq. (4)
//   K_n = (2/3) E / (1 - nu^2) b                                          eq. (5)
//   K_t = 8 b G / (2 (2 - nu)),  G = E / (2 (1 + nu))                     eq. (6)
//   eta_n = 2 zeta sqrt(m K_n)   (zeta = damping_ratio, 1 in the paper)    eq. (7)
//   eta_t = eta_n sqrt(K_t / K_n)                                         eq. (8)
//
// b, the radius of the contact area, is Hertz's b = sqrt(R* delta) (Johnson 1985, eq. 4.22), so
// K_n delta = (4/3) E* sqrt(R*) delta^(3/2) with E* = E / (2 (1 - nu^2)) for two bodies of one
// material: the Hertz force. K_n is thus the secant stiffness; its tangent is 1.5 K_n. K_t is
// Mindlin's tangential stiffness 8 G* b with G* = G / (2 (2 - nu)). m in eq. (7) is taken as the
// effective mass m* of the pair (m for a wall), which makes the normal dashpot exactly critical
// (damping ratio 1 against the secant stiffness) for every pair; the paper writes "mass of a
// particle", which for two equal particles would be 2 m* and give a ratio of sqrt(2).
// damping_ratio zeta scales both dashpots (eq. (8) keeps eta_t / eta_n). With K_n ~ delta^(1/2)
// and eta_n ~ delta^(1/4) (Tsuji et al. 1992) the restitution coefficient depends on zeta only,
// not on the impact speed; zeta = 0 is elastic.
#pragma once

#include <cmath>

#include "core/error.h"
#include "forces/contact_kinematics.h"

namespace magbrush {

struct VoigtMaterial {
  double young_modulus_Pa = 1.0e8;  // E, paper: 0.1 GPa
  double poisson_ratio = 0.3;       // nu
  double friction = 0.58;           // mu_f
  double damping_ratio = 1.0;       // zeta in eq. (7); paper: 1 (critical)
  // How the tangential dashpot is integrated (contact_kinematics.h; /run/tangential_damping).
  TangentialDamping tangential_damping = TangentialDamping::kExplicit;
};

class VoigtContact {
 public:
  explicit VoigtContact(const VoigtMaterial& m) : material_(m) {
    require_positive("young_modulus_Pa", m.young_modulus_Pa);
    require_range("poisson_ratio", m.poisson_ratio, 0.0, 0.5);
    require_range("friction coefficient", m.friction, 0.0, 10.0);
    require_range("damping_ratio", m.damping_ratio, 0.0, 10.0);
    const double e = m.young_modulus_Pa, nu = m.poisson_ratio;
    kn_per_b_ = 2.0 / 3.0 * e / (1.0 - nu * nu);                    // eq. (5)
    kt_per_b_ = 8.0 / (2.0 * (1.0 + nu)) * e / (2.0 * (2.0 - nu));  // eq. (6)
    eta_ratio_ = std::sqrt(kt_per_b_ / kn_per_b_);                  // eq. (8)
  }

  // eqs. (5)-(8) at overlap delta: b = sqrt(R* delta).
  template <class T>
  [[gnu::always_inline]] BasicContactCoefficients<T> coefficients(T overlap, T r_eff,
                                                                  T m_eff) const {
    using L = Lanes<T>;
    const T b = L::sqrt(r_eff * overlap);   // Hertz contact radius
    const T k_n = L::splat(kn_per_b_) * b;  // eq. (5)
    const T eta_n = L::splat(2.0 * material_.damping_ratio) * L::sqrt(m_eff * k_n);  // eq. (7)
    BasicContactCoefficients<T> c{k_n, eta_n, L::splat(kt_per_b_) * b,
                                  eta_n * L::splat(eta_ratio_)};  // eqs. (6), (8)
    if (material_.tangential_damping == TangentialDamping::kImplicit) {
      // c_t / m_t with m_t = (2/7) m*: the contact point of two solid spheres (or of one
      // against a wall, m* = m) moves under a tangential force F as F (1/m* + r_i^2/I_i +
      // r_j^2/I_j) = (7/2) F / m*, I = (2/5) m r^2.
      c.c_t_per_m_t = c.c_t * L::splat(3.5) / m_eff;
      c.implicit_t = true;
    }
    return c;
  }
  double friction() const { return material_.friction; }

  // Normal and tangential stiffness (tangent, N/m) and dashpots at a given overlap, for the
  // critical time step.
  double normal_tangent_stiffness(double r_eff, double overlap) const {
    return 1.5 * kn_per_b_ * std::sqrt(r_eff * overlap);
  }
  double tangential_stiffness(double r_eff, double overlap) const {
    return kt_per_b_ * std::sqrt(r_eff * overlap);
  }
  double normal_damping(double r_eff, double m_eff, double overlap) const {
    return 2.0 * material_.damping_ratio *
           std::sqrt(m_eff * kn_per_b_ * std::sqrt(r_eff * overlap));
  }
  double tangential_damping(double r_eff, double m_eff, double overlap) const {
    return normal_damping(r_eff, m_eff, overlap) * eta_ratio_;
  }
  // The tangential damping that limits the explicit step (critical_time_step): the dashpot's
  // for the explicit scheme; 0 for the implicit one, whose limit for one contact is the
  // undamped 2 / omega_t at any damping ratio (contact_kinematics.h, voigt_force_xyz).
  double tangential_stability_damping(double r_eff, double m_eff, double overlap) const {
    return material_.tangential_damping == TangentialDamping::kImplicit
               ? 0.0
               : tangential_damping(r_eff, m_eff, overlap);
  }
  const VoigtMaterial& material() const { return material_; }
  static const char* law_name() { return "voigt_contact"; }

 private:
  VoigtMaterial material_;
  double kn_per_b_;
  double kt_per_b_;
  double eta_ratio_;
};

}  // namespace magbrush
