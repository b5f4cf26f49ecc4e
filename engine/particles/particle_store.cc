#include "particles/particle_store.h"

#include "core/error.h"
#include "core/units.h"

namespace magbrush {

std::size_t ParticleStore::add(const Vec3& position_m, double radius_m, double density_kg_m3) {
  require_positive("particle radius_m", radius_m);
  require_positive("particle density_kg_m3", density_kg_m3);
  const double m = density_kg_m3 * 4.0 / 3.0 * kPi * radius_m * radius_m * radius_m;
  const double inertia_kg_m2 = 0.4 * m * radius_m * radius_m;  // solid sphere
  const std::size_t index = size();
  position.push_back(position_m);
  velocity.push_back(Vec3::Zero());
  angular_velocity.push_back(Vec3::Zero());
  force.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  magnetic_moment.push_back(Vec3::Zero());
  radius.push_back(radius_m);
  mass.push_back(m);
  inertia.push_back(inertia_kg_m2);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / inertia_kg_m2);
  id.push_back(static_cast<std::int64_t>(index));
  return index;
}

void ParticleStore::clear_forces() {
  for (auto& f : force) f.setZero();
  for (auto& t : torque) t.setZero();
}

void ParticleStore::reserve(std::size_t n) {
  position.reserve(n);
  velocity.reserve(n);
  angular_velocity.reserve(n);
  force.reserve(n);
  torque.reserve(n);
  magnetic_moment.reserve(n);
  radius.reserve(n);
  mass.reserve(n);
  inertia.reserve(n);
  inv_mass.reserve(n);
  inv_inertia.reserve(n);
  id.reserve(n);
}

}  // namespace magbrush
