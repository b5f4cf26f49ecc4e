// Gravity: F = m g on every particle, in any direction.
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

 private:
  Vec3 g_;
};

}  // namespace magbrush
