// What every contact law shares: the kinematics of one contact, the coefficients a law gives
// for it, and the force of the Voigt model (spring-dashpot in the normal direction, spring-
// dashpot with history and a Coulomb slider in the tangential plane) from those coefficients.
//
// A law is then a small value type that says only `coefficients(overlap, r_eff, m_eff)` and
// `friction()`; the force arithmetic, the hottest code of the engine, is written once here, in
// scalars (no temporaries of 3-vectors), for particle pairs and walls alike.
#pragma once

#include <cmath>

#include "core/vec.h"

namespace magbrush {

// Stiffness (N/m) and dashpot (N s/m) of one contact, normal and tangential.
struct ContactCoefficients {
  double k_n;
  double c_n;
  double k_t;
  double c_t;
};

// Force on particle i: normal magnitude (along n, > 0 repulsive) and tangential vector.
struct ContactForce {
  double f_n;
  Vec3 f_t;
};

// The Voigt contact force, paper eqs. (3)-(4), for unit normal n (from the partner to i),
// overlap delta > 0 and relative velocity v_rel of the contact points (i relative to partner):
//   F_n = k_n delta - c_n v_n,                v_n = v_rel . n  (< 0 approaching)
//   F_t = -(k_t xi + c_t v_t), |F_t| <= mu |F_n|,  v_t = v_rel - v_n n
// `spring` is the contact's accumulated tangential displacement xi (Cundall & Strack 1979).
// Each step it is first rotated into the current tangent plane, then incremented by v_t dt.
// The rotation is the projection xi - (xi . n) n, as in LAMMPS and LIGGGHTS: it shortens xi by
// 1 - cos(theta) ~ theta^2 / 2 for a turn theta of the normal per step: for a pair rolling at
// 1 m/s with dt = 1e-7 s, theta = 4e-3 rad and the loss 8e-6 per step, 3e-4 over a 40-step
// contact; the peers' results carry the same approximation. When the Coulomb cap applies, xi is
// reset to the displacement the capped force implies (xi = -(F_t + c_t v_t) / k_t), so sliding
// stores no energy.
inline ContactForce voigt_force(const Vec3& n, double overlap, const Vec3& v_rel,
                                const ContactCoefficients& k, double mu, double dt_s,
                                Vec3& spring) {
  const double nx = n.x(), ny = n.y(), nz = n.z();
  const double v_n = v_rel.x() * nx + v_rel.y() * ny + v_rel.z() * nz;
  const double vtx = v_rel.x() - v_n * nx, vty = v_rel.y() - v_n * ny, vtz = v_rel.z() - v_n * nz;
  const double f_n = k.k_n * overlap - k.c_n * v_n;
  double sx = spring.x(), sy = spring.y(), sz = spring.z();
  const double sn = sx * nx + sy * ny + sz * nz;
  sx += vtx * dt_s - sn * nx;
  sy += vty * dt_s - sn * ny;
  sz += vtz * dt_s - sn * nz;
  double ftx = -(k.k_t * sx + k.c_t * vtx);
  double fty = -(k.k_t * sy + k.c_t * vty);
  double ftz = -(k.k_t * sz + k.c_t * vtz);
  const double cap = mu * std::abs(f_n);
  const double f2 = ftx * ftx + fty * fty + ftz * ftz;
  if (f2 > cap * cap) {
    const double scale = cap / std::sqrt(f2);
    ftx *= scale;
    fty *= scale;
    ftz *= scale;
    const double inv_kt = 1.0 / k.k_t;
    sx = -(ftx + k.c_t * vtx) * inv_kt;
    sy = -(fty + k.c_t * vty) * inv_kt;
    sz = -(ftz + k.c_t * vtz) * inv_kt;
  }
  spring = Vec3(sx, sy, sz);
  return {f_n, Vec3(ftx, fty, ftz)};
}

// Kept for laws' own tests: evaluate a law on a contact described as a whole.
struct ContactKinematics {
  Vec3 n;          // unit normal, from the partner towards i
  double overlap;  // m, > 0 in contact
  Vec3 v_rel;      // m/s, relative velocity of the contact points (i relative to partner)
  double r_eff;    // m, effective radius R* (1/R* = 1/r_i + 1/r_j)
  double m_eff;    // kg, effective mass m* = m_i m_j / (m_i + m_j) (m_i for a wall)
};

template <class Law>
ContactForce evaluate_contact(const Law& law, const ContactKinematics& c, double dt_s,
                              Vec3& spring) {
  return voigt_force(c.n, c.overlap, c.v_rel, law.coefficients(c.overlap, c.r_eff, c.m_eff),
                     law.friction(), dt_s, spring);
}

}  // namespace magbrush
