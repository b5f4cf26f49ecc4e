// The paper's full scene for `magbrush bench full`: the job specs it times, the settled state
// it starts from (built once and cached) and the table of known metric errors.
//
//   FullSceneSpecs specs = full_scene_specs({.fidelity = "reference", .threads = 2});
//   SettledState s = settled_state(specs.settle, settle_s, cache_dir);
//   NipScene scene(parse_job_spec(specs.timed));
//   scene.restore(s.checkpoint);
//
// The scene is schemas/examples/table1-with.json (Mio et al. 2008, Table I with the counter
// magnet S0 at 0 deg and coercivity ratio 0.45): 10,000 carriers of 50 um over +-30 deg, mutual
// dipoles within 3 diameters, Krylov solve every step, dt 1e-8 s, the electric potential every
// 1000 steps. The settle runs the same scene from its initial fill at a coarse step
// (kSettleDt_s), with the moments re-solved every kSettleUpdateInterval steps within
// kSettleCutoffDiameters and without the electric coupling, for 0.3 ms by default: long enough
// for the chains to form (a carrier pulled by a touching neighbour's dipole force, ~2e-5 N on
// 3.3e-10 kg, closes a gap of a radius in ~30 us), far shorter than the 10 ms warm-up after
// which a run's brush is developed. The timed run continues from that state at its own
// settings (its first step re-solves the moments at the timed cutoff).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "io/checkpoint.h"
#include "particles/box.h"

namespace magbrush {

// The settle's time step (s): below the engine's critical-step estimate for this scene
// (1.8e-7 s), so the settle runs under the default refusal.
inline constexpr double kSettleDt_s = 1.0e-7;
inline constexpr int kSettleUpdateInterval = 10;
inline constexpr double kSettleCutoffDiameters = 2.0;

// The patch of schemas/examples/table1-with.json (the same values as the defaults of
// jobs/job_spec.h; stated so that a change of the defaults does not change the scene).
nlohmann::json full_scene_patch();

// What `--fidelity auto` adds to the spec: the job-spec section of the automatic-fidelity
// rule, {"fidelity": {"mode": "auto", "tolerance_percent": 5}}.
nlohmann::json auto_fidelity_section();

struct FullSceneRequest {
  std::string fidelity = "reference";  // "reference" or "auto"
  nlohmann::json user_patch;           // --spec PATCH.json (JSON merge patch), or null
  int threads = 1;
  // --far-factor: /dipoles/far_update_factor of the timed run only (the settle is the same
  // state for every factor); 1 = the spec's own value.
  int far_update_factor = 1;
  // --force-interval: /dipoles/force_interval_steps of the timed run only; 1 = the spec's own
  // value.
  int force_interval_steps = 1;
  // --far-field: /dipoles/far_field_interval_steps of the timed run only; 0 = the spec's own.
  int far_field_interval_steps = 0;
};

struct FullSceneSpecs {
  nlohmann::json timed;         // canonical spec of the timed run
  nlohmann::json settle;        // canonical spec of the settle (independent of the fidelity)
  std::string fidelity_source;  // "reference" or "spec /fidelity"
  bool paper_scene = true;      // no user patch: the scene of the error table
};

// The specs of a request. Throws Error(kInvalidInput) with the JSON pointer when the patched
// spec is invalid.
FullSceneSpecs full_scene_specs(const FullSceneRequest& request);

// Where the settled states are cached: $XDG_CACHE_HOME/magbrush, else $HOME/.cache/magbrush,
// else build/bench-cache (relative to the working directory).
std::string default_full_cache_dir();

struct SettledState {
  Checkpoint checkpoint;  // step and time reset to the start of a run
  std::string path;       // the cache file
  bool from_cache = false;
  double settle_wall_s = 0.0;  // wall time of the settle (0 when read from the cache)
};

// The state after settle_s of simulated time of the scene `settle_spec` from its initial fill:
// read from `cache_dir`/full-settle-<hash>.h5 (the hash of the spec and settle_s) when present,
// else computed (progress on stderr) and stored there (written to a temporary file and
// renamed, so concurrent benchmarks never read half a file).
SettledState settled_state(const nlohmann::json& settle_spec, double settle_s,
                           const std::string& cache_dir);

// The largest deviation of the summary metrics from the reference, in percent, for the timed
// spec's method settings, from the table in full_scene.cc (the study's figures when they
// exist); nullopt when the table does not know the settings or the scene was patched.
struct MetricError {
  std::optional<double> percent;  // empty: not known (printed as null)
  std::string source;             // where the figure comes from
};
MetricError max_metric_error_percent(const FullSceneSpecs& specs);

}  // namespace magbrush
