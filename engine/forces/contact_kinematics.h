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

#include "core/lanes.h"
#include "core/vec.h"

namespace magbrush {

// Stiffness (N/m) and dashpot (N s/m) of one contact, normal and tangential. With
// implicit_t (a law's TangentialDamping::kImplicit) the tangential dashpot is integrated
// implicitly (voigt_force_xyz) and c_t_per_m_t, the dashpot over the contact's tangential
// effective mass m_t (2/7 m* for two solid spheres, 2/7 m against a wall), sets its rate.
template <class T>
struct BasicContactCoefficients {
  T k_n;
  T c_n;
  T k_t;
  T c_t;
  T c_t_per_m_t{};  // 1/s; read only when implicit_t
  bool implicit_t = false;
};

// How the tangential dashpot of eq. (4) is integrated (/run/tangential_damping).
enum class TangentialDamping {
  // With the half-step velocity of velocity Verlet, as the force's other terms: the dashpot is
  // a forward-Euler term of the contact's relative motion (the default; today's results).
  kExplicit,
  // Trapezoidal in the contact's own motion: the dashpot sees the mean of the half-step
  // relative velocity and the one this force will give it one step later (docs/physics.md).
  kImplicit,
};
using ContactCoefficients = BasicContactCoefficients<double>;

// Force on particle i: normal magnitude (along n, > 0 repulsive) and tangential vector.
struct ContactForce {
  double f_n;
  Vec3 f_t;
};

// The Coulomb cap of eq. (4) on the trial force t: F_t = t min(1, mu |f_n| / |t|); returns the
// sliding mask (|t| > mu |f_n|).
template <class T>
[[gnu::always_inline]] inline auto coulomb_cap(T tx, T ty, T tz, T f_n, double mu, T& ftx, T& fty,
                                               T& ftz) {
  using L = Lanes<T>;
  const T cap = L::splat(mu) * L::abs(f_n);
  const T f2 = tx * tx + ty * ty + tz * tz;
  const auto slides = f2 > cap * cap;
  // The cap as arithmetic rather than a branch: a batched loop of this then vectorises even
  // without masked instructions (SSE2), as no operation that might trap stays conditional.
  // scale = cap / |F_t| < 1 when sliding, else 1 (min(1, NaN) = 1 covers F_t = cap = 0).
  const T scale = L::min(L::splat(1.0), cap / L::sqrt(f2));
  ftx = tx * scale;
  fty = ty * scale;
  ftz = tz * scale;
  return slides;
}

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
template <class T>
[[gnu::always_inline]] inline void voigt_force_xyz(T nx, T ny, T nz, T overlap, T vx, T vy, T vz,
                                                   const BasicContactCoefficients<T>& k, double mu,
                                                   double dt_s, T& sx, T& sy, T& sz, T& f_n, T& ftx,
                                                   T& fty, T& ftz) {
  using L = Lanes<T>;
  const T dt = L::splat(dt_s);
  const T v_n = vx * nx + vy * ny + vz * nz;
  const T vtx = vx - v_n * nx, vty = vy - v_n * ny, vtz = vz - v_n * nz;
  f_n = k.k_n * overlap - k.c_n * v_n;  // eq. (3)
  const T sn = sx * nx + sy * ny + sz * nz;
  const T rx = sx + (vtx * dt - sn * nx);  // rotated and incremented xi
  const T ry = sy + (vty * dt - sn * ny);
  const T rz = sz + (vtz * dt - sn * nz);
  T tx = -(k.k_t * rx + k.c_t * vtx);  // eq. (4), before the cap
  T ty = -(k.k_t * ry + k.c_t * vty);
  T tz = -(k.k_t * rz + k.c_t * vtz);
  if (k.implicit_t) {
    // The implicit tangential dashpot. Velocity Verlet's dashpot sees the half-step velocity
    // u_n = v(t + dt/2) (a forward-Euler damping term: with the tangential effective mass m_t it
    // multiplies the contact's relative velocity by 1 - c_t dt / m_t per step, which changes
    // sign above dt = m_t / c_t = 9.6e-8 s for the paper's carrier pair). Instead the dashpot
    // takes the trapezoidal mean (u_n + u_n+1) / 2, u_n+1 = u_n + dt F_t / m_t the velocity this
    // force gives the isolated contact by the next force evaluation:
    //   F_t = -(k_t xi + c_t (u_n + u_n+1) / 2)  =>  F_t = -(k_t xi + c_t u_n) / (1 + g),
    //   g = c_t dt / (2 m_t).
    // For one contact (m_t u' = -k_t xi - c_t u) this is the centred scheme
    //   (1 + g) z^2 - (2 - W^2) z + (1 - g) = 0,  W = dt sqrt(k_t / m_t),
    // second order for the contact alone (first order under the load of its partners and the
    // field, which u_n+1 leaves out), and stable for W < 2 whatever the damping ratio (the
    // explicit dashpot: W < 2 (sqrt(1 + zeta^2) - zeta)); docs/physics.md, "Contacts".
    const T g = k.c_t_per_m_t * L::splat(0.5 * dt_s);
    const T one_g = L::splat(1.0) + g;
    const T inv = L::splat(1.0) / one_g;
    tx = tx * inv, ty = ty * inv, tz = tz * inv;
    const auto slides = coulomb_cap(tx, ty, tz, f_n, mu, ftx, fty, ftz);
    // Sliding: the spring that the capped force implies under this scheme,
    // k_t xi = -(1 + g) F_t - c_t u_n, so that the next step continues from the cap.
    const T inv_kt = L::splat(1.0) / k.k_t;
    sx = L::select(slides, -(one_g * ftx + k.c_t * vtx) * inv_kt, rx);
    sy = L::select(slides, -(one_g * fty + k.c_t * vty) * inv_kt, ry);
    sz = L::select(slides, -(one_g * ftz + k.c_t * vtz) * inv_kt, rz);
    return;
  }
  const auto slides = coulomb_cap(tx, ty, tz, f_n, mu, ftx, fty, ftz);
  const T inv_kt = L::splat(1.0) / k.k_t;
  const T slid_x = -(ftx + k.c_t * vtx) * inv_kt;
  const T slid_y = -(fty + k.c_t * vty) * inv_kt;
  const T slid_z = -(ftz + k.c_t * vtz) * inv_kt;
  sx = L::select(slides, slid_x, rx);
  sy = L::select(slides, slid_y, ry);
  sz = L::select(slides, slid_z, rz);
}

inline ContactForce voigt_force(const Vec3& n, double overlap, const Vec3& v_rel,
                                const ContactCoefficients& k, double mu, double dt_s,
                                Vec3& spring) {
  double sx = spring.x(), sy = spring.y(), sz = spring.z();
  double f_n, ftx, fty, ftz;
  voigt_force_xyz(n.x(), n.y(), n.z(), overlap, v_rel.x(), v_rel.y(), v_rel.z(), k, mu, dt_s, sx,
                  sy, sz, f_n, ftx, fty, ftz);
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
