// What a contact law needs to know about one contact, and the tangential spring that every
// contact law shares.
#pragma once

#include <cmath>

#include "core/vec.h"

namespace magbrush {

// One contact between particle i and a partner j (another particle or a wall).
struct ContactKinematics {
  Vec3 n;          // unit normal, from the partner towards i
  double overlap;  // m, > 0 in contact
  double v_n;      // m/s, normal relative velocity (v_i - v_j) . n at the contact (< 0 approaching)
  Vec3 v_t;        // m/s, tangential relative velocity of the contact points (i relative to j)
  double r_eff;    // m, effective radius R* (1/R* = 1/r_i + 1/r_j)
  double m_eff;    // kg, effective mass m* = m_i m_j / (m_i + m_j) (m_i for a wall)
};

// Force on particle i: normal magnitude (along n, > 0 repulsive) and tangential vector.
struct ContactForce {
  double f_n;
  Vec3 f_t;
};

// The tangential spring with history and Coulomb slider (Cundall & Strack 1979; paper eq. (4)).
// `spring` is the accumulated tangential displacement xi of the contact (m), kept per contact.
// Each step it is first rotated into the current tangent plane (projected, then rescaled to its
// old length, so a rolling pair carries its spring along), then incremented by v_t dt. The force
// is F_t = -(k_t xi + c_t v_t), capped at mu |F_n|; when capped, xi is reset to the displacement
// that the capped force implies (xi = -(F_t + c_t v_t) / k_t), so sliding does not store energy.
// The rotation is the projection xi - (xi . n) n, as in LAMMPS and LIGGGHTS: it shortens xi by
// 1 - cos(theta) ~ theta^2 / 2 for a turn theta of the normal per step: for a pair rolling at
// 1 m/s with dt = 1e-7 s, theta = 4e-3 rad and the loss 8e-6 per step, 3e-4 over a 40-step
// contact; the peers' results carry the same approximation.
inline Vec3 tangential_spring_force(const ContactKinematics& c, double k_t, double c_t,
                                    double mu, double f_n, double dt_s, Vec3& spring) {
  spring -= spring.dot(c.n) * c.n;
  spring += c.v_t * dt_s;
  Vec3 f_t = -(k_t * spring + c_t * c.v_t);
  const double cap = mu * std::abs(f_n);
  const double f2 = f_t.squaredNorm();
  if (f2 > cap * cap) {
    f_t *= cap / std::sqrt(f2);
    spring = -(f_t + c_t * c.v_t) / k_t;
  }
  return f_t;
}

}  // namespace magbrush
