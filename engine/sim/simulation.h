// Simulation: owns the particles, the box and the force models, and advances them in time
// with velocity Verlet (integrate/velocity_verlet.h) under a StabilityMonitor.
//
//   Simulation sim(std::move(particles), box, settings);
//   sim.add(std::make_unique<Gravity>(g));  // returns the Gravity&
//   sim.setup();     // validates dt against the critical time step, computes initial forces
//   sim.run(steps);  // throws Error when the run goes unstable: no silent garbage
//
// One step: half kick + drift, forces from every model in the order added, half kick, then
// the monitor's checks every `check_every` steps (at most `max_interval_s` of simulated time). The
// closing half kick is deferred: when the next step follows directly, its pass does both half kicks
// (the same forces, the same operations in the same order, so the same bits) and one pass over the
// particles is saved; anything that looks at the particles from outside (particles(),
// kinetic_energy_J(), the monitor) first completes it. Models with a uniform acceleration (gravity)
// are not called: the drift pass starts the forces at m a (ForceModel::uniform_acceleration). The
// OpenMP thread count is set by `threads`; results are bit-identical for the same input and thread
// count.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "diagnostics/stability_monitor.h"
#include "forces/force_model.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

struct SimulationSettings {
  double dt_s = 1e-8;  // paper: 1e-8 s
  int threads = 1;
  // Refuse to start when dt exceeds the estimated critical time step. Off: an explicit
  // override; setup() then records the refusal as time_step_warning() and the run relies on the
  // stability monitor to stop it when it goes unstable.
  bool enforce_critical_time_step = true;
  // How the refusal names the time step: Where::pointer of its Error (a job's "/run/dt_s"), and
  // a sentence appended to its message saying how to override it; both may be empty.
  std::string dt_pointer;
  std::string refusal_override_hint;
  StabilitySettings stability;
};

struct ModelTiming {
  std::string model;
  double seconds = 0.0;
};

class Simulation {
 public:
  // Throws kInvalidInput for dt <= 0 or threads < 1.
  Simulation(ParticleStore particles, Box box, SimulationSettings settings);

  // Adds a model; returns a reference to it. Models run in the order added.
  template <class Model>
  Model& add(std::unique_ptr<Model> model) {
    Model& ref = *model;
    models_.push_back(std::move(model));
    timings_.push_back({models_.back()->name(), 0.0});
    return ref;
  }

  // The smallest critical time step over the models (s), +infinity if none sets a limit.
  double critical_time_step() const;

  // Validates the time step and computes the forces of the initial state. Call once before
  // step()/run(); add() after setup is not allowed. A dt above critical_time_step() throws
  // Error(kInvalidInput) with both numbers, unless enforce_critical_time_step is off: then the
  // same text is kept as time_step_warning().
  void setup();

  // The refusal that enforce_critical_time_step = false overrode ("" if dt is within the
  // estimate), set by setup().
  const std::string& time_step_warning() const { return time_step_warning_; }

  void step();
  void run(std::int64_t steps);
  // Runs the stability monitor's checks on the current state now (step() runs them every
  // StabilityMonitor::interval_steps(dt) steps); throws Error as they do. A driver calls it on
  // the last state of a run before writing a result from it.
  void check_stability();
  // Steps between the monitor's checks at this dt (set by setup()).
  std::int64_t check_interval_steps() const { return check_interval_steps_; }

  // The particles at the end of the last step (completes a deferred half kick).
  ParticleStore& particles() {
    settle();
    return particles_;
  }
  const ParticleStore& particles() const {
    settle();
    return particles_;
  }
  Box& box() { return box_; }
  const Box& box() const { return box_; }
  std::int64_t step_index() const { return step_; }
  double time_s() const { return time_s_; }
  double dt_s() const { return settings_.dt_s; }
  const SimulationSettings& settings() const { return settings_; }
  const std::vector<ModelTiming>& timings() const { return timings_; }
  double integrate_seconds() const { return integrate_seconds_; }
  double kinetic_energy_J() const;
  // Restores the step counter and time (for checkpoints).
  void set_clock(std::int64_t step, double time_s) {
    step_ = step;
    time_s_ = time_s;
  }
  // Recomputes the forces of the current state from the body force up, as setup() does (for a
  // state put in place after setup, e.g. a run started from another run's carriers). REQUIRES
  // setup().
  void recompute_forces();

 private:
  void compute_forces();
  // Completes the last step's deferred half kick, if any.
  void settle() const;

  // Mutable for settle(): a pending half kick is part of the last step, done lazily.
  mutable ParticleStore particles_;
  mutable bool kick_pending_ = false;
  mutable double integrate_seconds_ = 0.0;
  Box box_;
  SimulationSettings settings_;
  std::vector<std::unique_ptr<ForceModel>> models_;
  std::vector<ModelTiming> timings_;
  StabilityMonitor monitor_;
  double critical_dt_s_ = 0.0;
  std::string time_step_warning_;
  std::int64_t check_interval_steps_ = 1;
  std::int64_t step_ = 0;
  double time_s_ = 0.0;
  bool set_up_ = false;
  // Sum of the models' uniform accelerations, and which models it replaces (see setup()).
  Vec3 body_accel_m_per_s2_ = Vec3::Zero();
  std::vector<std::uint8_t> folded_;
};

}  // namespace magbrush
