// ForceModel: one physical interaction (contacts, walls, gravity, dipoles, ...) that adds its
// forces and torques to the particles at every step.
//
// Contract (called by Simulation, in this order, every step after the drift):
//   1. compute(p, ctx) adds this model's force and torque on every particle into ctx.force and
//      ctx.torque (which hold the sum of the models called before it). It must not write p.
//      A model that needs neighbours owns its NeighborList and updates it here.
//   2. Results must not depend on anything but the state, the model's own history and the
//      thread count (bit-identical reruns).
// A model reports its stiffest time scale through critical_time_step() so a run can refuse a
// time step that explicit integration cannot take, and its worst overlap through stability().
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/vec.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

struct ForceContext {
  const Box& box;
  double dt_s;
  std::int64_t step;
  double time_s;
  std::vector<Vec3>& force;   // N, accumulated over models
  std::vector<Vec3>& torque;  // N m, accumulated over models
};

// What a model can say about the health of the last compute().
struct StabilityReport {
  double max_overlap_ratio = 0.0;  // largest overlap / smaller radius of any contact
  std::int64_t particle = -1;      // a particle of that contact
};

class ForceModel {
 public:
  virtual ~ForceModel() = default;
  virtual std::string name() const = 0;
  virtual void compute(const ParticleStore& p, ForceContext& ctx) = 0;

  // The largest time step this model allows explicit integration to take (s), with the
  // reasoning in the implementation; +infinity when the model sets no limit.
  virtual double critical_time_step(const ParticleStore& /*p*/) const {
    return std::numeric_limits<double>::infinity();
  }
  virtual StabilityReport stability() const { return {}; }
  // A model whose force is m a, the same acceleration a for every particle (gravity), may say
  // so by returning true and setting `a`: Simulation then folds it into the integrator's pass
  // over the particles (forces start at m a) and does not call compute().
  virtual bool uniform_acceleration(Vec3& /*a_m_per_s2*/) const { return false; }
};

}  // namespace magbrush
