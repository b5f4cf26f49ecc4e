// What every contact law shares: the kinematics of one contact, the coefficients a law gives
// for it, and the force of the Voigt model (spring-dashpot in the normal direction, spring-
// dashpot with history and a Coulomb slider in the tangential plane) from those coefficients.
//
// A law is then a small value type that says only `coefficients(overlap, r_eff, m_eff)` and
// `friction()`; the force arithmetic, the hottest code of the engine, is written once here, in
// scalars (no temporaries of 3-vectors), for particle pairs and walls alike.
#pragma once

#include <algorithm>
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
//
// Written on components, branch-free (the Coulomb cap is a select), so that the batched pair
// kernel can evaluate it for several contacts at once in SIMD lanes; voigt_force() below is the
// same arithmetic on 3-vectors. Inputs: n, overlap, v_rel, k, mu, dt; in/out: spring s;
// outputs: f_n and F_t.
inline void voigt_force_xyz(double nx, double ny, double nz, double overlap, double vx,
                            double vy, double vz, const ContactCoefficients& k, double mu,
                            double dt_s, double& sx, double& sy, double& sz, double& f_n,
                            double& ftx, double& fty, double& ftz) {
  const double v_n = vx * nx + vy * ny + vz * nz;
  const double vtx = vx - v_n * nx, vty = vy - v_n * ny, vtz = vz - v_n * nz;
  f_n = k.k_n * overlap - k.c_n * v_n;                          // eq. (3)
  const double sn = sx * nx + sy * ny + sz * nz;
  const double rx = sx + (vtx * dt_s - sn * nx);                // rotated and incremented xi
  const double ry = sy + (vty * dt_s - sn * ny);
  const double rz = sz + (vtz * dt_s - sn * nz);
  const double tx = -(k.k_t * rx + k.c_t * vtx);                // eq. (4), before the cap
  const double ty = -(k.k_t * ry + k.c_t * vty);
  const double tz = -(k.k_t * rz + k.c_t * vtz);
  const double cap = mu * std::abs(f_n);
  const double f2 = tx * tx + ty * ty + tz * tz;
  const bool slides = f2 > cap * cap;
  // The cap as arithmetic rather than a branch: a batched loop of this then vectorises even
  // without masked instructions (SSE2), as no operation that might trap stays conditional.
  // scale = cap / |F_t| < 1 when sliding, else 1 (min(1, NaN) = 1 covers F_t = cap = 0).
  const double scale = std::min(1.0, cap / std::sqrt(f2));
  ftx = tx * scale;
  fty = ty * scale;
  ftz = tz * scale;
  const double inv_kt = 1.0 / k.k_t;
  const double slid_x = -(ftx + k.c_t * vtx) * inv_kt;
  const double slid_y = -(fty + k.c_t * vty) * inv_kt;
  const double slid_z = -(ftz + k.c_t * vtz) * inv_kt;
  sx = slides ? slid_x : rx;
  sy = slides ? slid_y : ry;
  sz = slides ? slid_z : rz;
}

inline ContactForce voigt_force(const Vec3& n, double overlap, const Vec3& v_rel,
                                const ContactCoefficients& k, double mu, double dt_s,
                                Vec3& spring) {
  double sx = spring.x(), sy = spring.y(), sz = spring.z();
  double f_n, ftx, fty, ftz;
  voigt_force_xyz(n.x(), n.y(), n.z(), overlap, v_rel.x(), v_rel.y(), v_rel.z(), k, mu, dt_s,
                  sx, sy, sz, f_n, ftx, fty, ftz);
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
