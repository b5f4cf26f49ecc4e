#include "sim/simulation.h"

#include <omp.h>

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/phase_timer.h"
#include "integrate/velocity_verlet.h"

namespace magbrush {

Simulation::Simulation(ParticleStore particles, Box box, SimulationSettings settings)
    : particles_(std::move(particles)),
      box_(box),
      settings_(settings),
      monitor_(settings.stability) {
  require_positive("dt_s", settings_.dt_s);
  require_range("threads", settings_.threads, 1, 1024);
}

double Simulation::critical_time_step() const {
  double dt = std::numeric_limits<double>::infinity();
  for (const auto& m : models_) dt = std::min(dt, m->critical_time_step(particles_));
  return dt;
}

void Simulation::setup() {
  omp_set_num_threads(settings_.threads);
  critical_dt_s_ = critical_time_step();
  time_step_warning_.clear();
  if (settings_.dt_s > critical_dt_s_) {
    std::ostringstream s;
    s.precision(4);
    s << "dt_s = " << settings_.dt_s << " s exceeds the estimated critical time step "
      << critical_dt_s_ << " s of explicit integration (stiffest contact)";
    if (!settings_.enforce_critical_time_step) {
      time_step_warning_ = s.str() + "; running past the estimate under the stability monitor";
    } else {
      s << "; use dt_s <= " << suggested_time_step(settings_.dt_s, critical_dt_s_) << " s";
      if (!settings_.refusal_override_hint.empty()) s << ", " << settings_.refusal_override_hint;
      throw Error(Code::kInvalidInput, s.str(),
                  Where{.model = "integrator", .pointer = settings_.dt_pointer});
    }
  }
  check_interval_steps_ = monitor_.interval_steps(settings_.dt_s);
  // Uniform body accelerations (gravity) are applied by the integrator's pass.
  body_accel_m_per_s2_.setZero();
  folded_.assign(models_.size(), 0);
  for (std::size_t k = 0; k < models_.size(); ++k) {
    Vec3 a;
    if (models_[k]->uniform_acceleration(a)) {
      body_accel_m_per_s2_ += a;
      folded_[k] = 1;
    }
  }
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    particles_.force[i] = particles_.mass[i] * body_accel_m_per_s2_;
    particles_.torque[i].setZero();
  }
  compute_forces();
  set_up_ = true;
}

void Simulation::recompute_forces() {
  if (!set_up_) throw Error(Code::kInternal, "Simulation::recompute_forces() before setup()");
  settle();
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    particles_.force[i] = particles_.mass[i] * body_accel_m_per_s2_;
    particles_.torque[i].setZero();
  }
  compute_forces();
}

void Simulation::compute_forces() {
  ForceContext ctx{box_, settings_.dt_s, step_, time_s_, particles_.force, particles_.torque};
  for (std::size_t k = 0; k < models_.size(); ++k) {
    if (folded_[k]) continue;
    const double t0 = omp_get_wtime();
    models_[k]->compute(particles_, ctx);
    timings_[k].seconds += omp_get_wtime() - t0;
  }
}

void Simulation::settle() const {
  if (!kick_pending_) return;
  PhaseScope timed(Phase::kIntegrate);
  const double t0 = omp_get_wtime();
  kick(particles_, settings_.dt_s);
  kick_pending_ = false;
  integrate_seconds_ += omp_get_wtime() - t0;
}

void Simulation::step() {
  if (!set_up_) throw Error(Code::kInternal, "Simulation::step() before setup()");
  const double dt = settings_.dt_s;
  const double t0 = omp_get_wtime();
  {
    PhaseScope timed(Phase::kIntegrate);
    kick_drift(particles_, box_, dt, body_accel_m_per_s2_, kick_pending_);
  }
  kick_pending_ = false;
  integrate_seconds_ += omp_get_wtime() - t0;
  ++step_;
  time_s_ = static_cast<double>(step_) * dt;
  compute_forces();
  kick_pending_ = true;  // the closing half kick, done by the next step's pass or settle()
  if (step_ % check_interval_steps_ == 0) check_stability();
}

void Simulation::check_stability() {
  if (!set_up_) throw Error(Code::kInternal, "Simulation::check_stability() before setup()");
  settle();
  PhaseScope timed(Phase::kMonitor);
  std::vector<const ForceModel*> models;
  for (const auto& m : models_) models.push_back(m.get());
  monitor_.check_now(particles_, box_, models, step_, settings_.dt_s, critical_dt_s_);
}

void Simulation::run(std::int64_t steps) {
  for (std::int64_t s = 0; s < steps; ++s) step();
}

double Simulation::kinetic_energy_J() const {
  settle();
  double ke = 0.0;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    ke += 0.5 * particles_.mass[i] * particles_.velocity[i].squaredNorm() +
          0.5 * particles_.inertia[i] * particles_.angular_velocity[i].squaredNorm();
  }
  return ke;
}

}  // namespace magbrush
