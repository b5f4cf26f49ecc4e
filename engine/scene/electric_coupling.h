// The electric coupling of a run (eqs 14-16): the nip potential solved at the carriers'
// positions every /electric/solve_every steps, and the surface-field samples from the warm-up
// on for the field fluctuation of the summary. One-way: the potential does not act on the
// carriers (docs/physics.md).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "electric/nip_potential.h"
#include "electric/surface_field.h"
#include "jobs/job_spec.h"
#include "sim/simulation.h"

namespace magbrush {

// What a checkpoint keeps of the coupling (scene/run_checkpoint.h).
struct ElectricState {
  std::vector<double> warm_start;        // the solver's unknowns after the last solve
  double development_potential_V = 0.0;  // of the last solve
  std::vector<SurfaceFieldSample> surface_series;

  bool operator==(const ElectricState& o) const;
};

class ElectricCoupling {
 public:
  // Builds the potential solver from /electric (scene/scene_builder.h, nip_electric_options).
  // Throws Error(kInvalidInput) on bad options.
  ElectricCoupling(const JobSpec& spec, std::int64_t warmup_steps);

  // Whether a solve is due after `step` (every /electric/solve_every steps).
  bool due(std::int64_t step) const { return step % solve_every_ == 0; }
  // Solves at the carriers' current positions and the bias at the current time; from the
  // warm-up on, the surface field is kept as one sample.
  void solve(const Simulation& sim);

  const NipPotential& potential() const { return potential_; }
  const std::vector<SurfaceFieldSample>& surface_series() const { return surface_series_; }
  // The fluctuation of the samples so far (engine/electric/surface_field.h); none without.
  std::optional<FieldFluctuation> fluctuation() const;
  // Wall time spent in solve(), s.
  double seconds() const { return seconds_; }

  ElectricState state() const;
  void restore(const ElectricState& state);

 private:
  NipPotential potential_;
  Grid2D rho_C_per_m3_;  // empty: no space charge
  double slab_length_m_;
  std::int64_t solve_every_;
  std::int64_t warmup_steps_;
  std::vector<SurfaceFieldSample> surface_series_;
  double seconds_ = 0.0;
};

}  // namespace magbrush
