#include "integrate/velocity_verlet.h"

namespace magbrush {

namespace {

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
    if constexpr (kPendingKick) {  // the previous step's closing half kick, as kick() does it
      v[i] += (half * inv_m[i]) * f[i];
      w[i] += (half * inv_i[i]) * t[i];
    }
    v[i] += (half * inv_m[i]) * f[i];  // eq. (1)
    w[i] += (half * inv_i[i]) * t[i];  // eq. (2)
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
  for (std::size_t i = 0; i < n; ++i) {
    v[i] += (half * inv_m[i]) * f[i];
    w[i] += (half * inv_i[i]) * t[i];
  }
}

}  // namespace magbrush
