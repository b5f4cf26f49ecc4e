// Gravity: F = m g on every particle, in any direction. Inside a Simulation it is applied by
// the integrator's pass (uniform_acceleration()); compute() serves direct callers.
#pragma once

#include "forces/force_model.h"

namespace magbrush {

class Gravity final : public ForceModel {
 public:
  explicit Gravity(const Vec3& g_m_per_s2) : g_(g_m_per_s2) {}
  std::string name() const override { return "gravity"; }
  void compute(const ParticleStore& p, ForceContext& ctx) override {
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) ctx.force[i] += p.mass[i] * g_;
  }
  const Vec3& acceleration() const { return g_; }
  bool uniform_acceleration(Vec3& a_m_per_s2) const override {
    a_m_per_s2 = g_;
    return true;
  }

 private:
  Vec3 g_;
};

}  // namespace magbrush
