#include "integrate/velocity_verlet.h"

namespace magbrush {

namespace {

// Half a kick of one particle: eqs. (1) and (2) over dt/2. One function for kick() and both
// kicks of kick_drift(), so that a deferred kick is the same operations as a separate one.
inline void half_kick(Vec3& v, Vec3& w, const Vec3& f, const Vec3& t, double half, double inv_m,
                      double inv_i) {
  v += (half * inv_m) * f;  // eq. (1)
  w += (half * inv_i) * t;  // eq. (2)
}

template <bool kPendingKick>
void kick_drift_pass(ParticleStore& p, const Box& box, double dt_s,
                     const Vec3& body_accel_m_per_s2) {
  const std::size_t n = p.size();
  const double half = 0.5 * dt_s;
  const Box b = box;  // a local copy: the stores below cannot alias it
  const bool any_periodic = b.periodic[0] || b.periodic[1] || b.periodic[2];
  const Vec3 g = body_accel_m_per_s2;
  Vec3* __restrict x = p.position.data();
  Vec3* __restrict v = p.velocity.data();
  Vec3* __restrict w = p.angular_velocity.data();
  Vec3* __restrict f = p.force.data();
  Vec3* __restrict t = p.torque.data();
  const double* __restrict m = p.mass.data();
  const double* __restrict inv_m = p.inv_mass.data();
  const double* __restrict inv_i = p.inv_inertia.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    // The previous step's closing half kick, then this step's opening one.
    if constexpr (kPendingKick) half_kick(v[i], w[i], f[i], t[i], half, inv_m[i], inv_i[i]);
    half_kick(v[i], w[i], f[i], t[i], half, inv_m[i], inv_i[i]);
    x[i] += dt_s * v[i];
    if (any_periodic) b.wrap(x[i]);
    f[i] = m[i] * g;  // the next step's forces start from the body force
    t[i].setZero();
  }
}

}  // namespace

void kick_drift(ParticleStore& p, const Box& box, double dt_s, const Vec3& body_accel_m_per_s2,
                bool previous_kick_pending) {
  if (previous_kick_pending) {
    kick_drift_pass<true>(p, box, dt_s, body_accel_m_per_s2);
  } else {
    kick_drift_pass<false>(p, box, dt_s, body_accel_m_per_s2);
  }
}

void kick(ParticleStore& p, double dt_s) {
  const std::size_t n = p.size();
  const double half = 0.5 * dt_s;
  Vec3* __restrict v = p.velocity.data();
  Vec3* __restrict w = p.angular_velocity.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
  const double* __restrict inv_m = p.inv_mass.data();
  const double* __restrict inv_i = p.inv_inertia.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) half_kick(v[i], w[i], f[i], t[i], half, inv_m[i], inv_i[i]);
}

}  // namespace magbrush
