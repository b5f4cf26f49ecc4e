// ParticleStore: the state of all particles as a structure of arrays.
//
// Each attribute is one contiguous array indexed by particle (Vec3 attributes are arrays of
// 3-vectors, so a neighbour gather touches one cache line per particle). Force models read the
// state through `const ParticleStore&` and write into force/torque (or their own buffers).
// Particles are spheres; `id` is the stable identity kept when particles are reordered.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace magbrush {

struct ParticleStore {
  std::vector<Vec3> position;          // m
  std::vector<Vec3> velocity;          // m/s
  std::vector<Vec3> angular_velocity;  // rad/s
  std::vector<Vec3> force;             // N, total force of the current step
  std::vector<Vec3> torque;            // N m, about the particle centre
  std::vector<Vec3> magnetic_moment;   // A m^2, induced dipole (zero without magnetics)
  std::vector<double> radius;          // m
  std::vector<double> mass;            // kg
  std::vector<double> inertia;         // kg m^2, 2/5 m r^2 for a solid sphere
  std::vector<double> inv_mass;        // 1/kg
  std::vector<double> inv_inertia;     // 1/(kg m^2)
  std::vector<std::int64_t> id;        // stable identity

  std::size_t size() const { return position.size(); }

  // Appends a solid sphere at rest. Throws kInvalidInput for radius or density <= 0.
  // Returns its index.
  std::size_t add(const Vec3& position_m, double radius_m, double density_kg_m3);

  // Sets force and torque of every particle to zero.
  void clear_forces();

  void reserve(std::size_t n);
};

}  // namespace magbrush
