// StabilityMonitor: every N steps, checks that a run is still physical, and otherwise stops it
// with an Error that says what failed, where, the value, the critical time step and a time step
// that should work. Checks: NaN/Inf in positions, velocities, angular velocities and forces;
// overlap / radius above a threshold; kinetic energy growing by more than a factor between
// checks; a particle outside the domain along a non-periodic axis.
//
// N is check_every steps, but at most max_interval_s of simulated time: a fixed step count
// alone spans ever more time as dt grows (1000 steps are 1e-5 s at 1e-8 s but 2e-3 s at 2e-6 s,
// longer than a short run, which then finishes unchecked with a blown-up state; measured on
// the small nip scene, docs/accuracy.md).
#pragma once

#include <cstdint>
#include <vector>

#include "forces/force_model.h"

namespace magbrush {

struct StabilitySettings {
  std::int64_t check_every = 100;           // steps between checks (1 = every step)
  double max_overlap_ratio = 0.1;           // overlap / radius that counts as blown up
  double energy_jump_factor = 100.0;        // KE may grow at most this much between checks...
  double energy_floor_speed_m_per_s = 0.1;  // ...above the KE all particles have at this speed
  double domain_margin_m = 0.0;             // slack around the box on non-periodic axes
  double max_interval_s = 0.0;              // simulated time between checks at most (0 = no limit)
};

class StabilityMonitor {
 public:
  explicit StabilityMonitor(const StabilitySettings& s);

  // Steps between checks at time step dt_s: check_every, capped at max_interval_s / dt_s
  // (at least 1).
  std::int64_t interval_steps(double dt_s) const;

  // Runs the checks when step % interval_steps(dt_s) == 0; throws Error on failure.
  void check(const ParticleStore& p, const Box& box, const std::vector<const ForceModel*>& models,
             std::int64_t step, double dt_s, double critical_dt_s);
  // Runs the checks now, whatever the step (the last state of a run, before its result).
  void check_now(const ParticleStore& p, const Box& box,
                 const std::vector<const ForceModel*>& models, std::int64_t step, double dt_s,
                 double critical_dt_s);

  double last_kinetic_energy_J() const { return last_ke_; }
  const StabilitySettings& settings() const { return s_; }

 private:
  StabilitySettings s_;
  double last_ke_ = -1.0;
};

// A time step to suggest after a failure: half the critical one, or half the current one if
// the current step is already below the critical one.
double suggested_time_step(double dt_s, double critical_dt_s);

}  // namespace magbrush
