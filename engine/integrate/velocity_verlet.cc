#include "integrate/velocity_verlet.h"

namespace magbrush {

void kick_drift(ParticleStore& p, const Box& box, double dt_s) {
  const std::size_t n = p.size();
  const double half = 0.5 * dt_s;
  const bool any_periodic = box.periodic[0] || box.periodic[1] || box.periodic[2];
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];                   // eq. (1)
    p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];       // eq. (2)
    p.position[i] += dt_s * p.velocity[i];
    if (any_periodic) box.wrap(p.position[i]);
  }
}

void kick(ParticleStore& p, double dt_s) {
  const std::size_t n = p.size();
  const double half = 0.5 * dt_s;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
    p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
  }
}

}  // namespace magbrush
