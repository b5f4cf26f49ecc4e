// The contract between the service and the engine: run a job.
//
// The service (queue, server, workers) knows jobs only through canonical_job_spec (the job
// model, jobs/canonical_spec.h) and run_job (the scene's run driver, engine/scene/run_job.cc).
#pragma once

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/canonical_spec.h"

namespace magbrush {

struct Checkpoint;
struct NipStatistics;
class NipScene;

// Progress of a running job, reported every few seconds of wall time.
struct JobProgress {
  double fraction = 0.0;          // 0..1 of the whole run (warm-up included)
  double simulated_time_s = 0.0;  // simulated time reached
  double steps_per_s = 0.0;       // current speed, wall clock
  std::string phase;              // "fill", "warmup", "statistics", "writing"
};

// Called with progress; returns false to ask the run to stop (a cancel). May be empty.
using ProgressCallback = std::function<bool(const JobProgress&)>;

// Runs one job from its canonical spec. Writes the HDF5 result to `result_path` (through a
// temporary file renamed when complete: no file at `result_path` unless the run succeeded)
// and returns the summary: a flat JSON object, metric name -> number (units in the names).
// Throws Error on failure: kCancelled when `progress` returned false, kInvalidInput for a bad
// spec, a run-failure code (kNonFinite, kExcessiveOverlap, ...) when the run went unstable.
nlohmann::json run_job(const nlohmann::json& canonical_spec, const std::string& result_path,
                       const ProgressCallback& progress);

// What a run takes beside its spec: the state a spec with /run/initial_state starts from, a
// worker's shutdown, and the series a method study (`magbrush study`, server/cli/study.cc)
// may watch.
struct RunExtras {
  // A shutdown (the worker's SIGTERM or SIGINT: Slurm's scancel, preemption or time limit), not
  // a cancel: read at every step. Once it is true, the run goes on to its next scheduled
  // checkpoint when that is due within shutdown_grace_s of wall time at the run's speed, writes
  // it and stops; otherwise it stops at once, at the step boundary, with the last checkpoint it
  // wrote. Either way it throws Error(kCancelled, "stopped for a shutdown ...") and keeps its
  // partial file (ResultWriter::suspend) for the next run of the same result path to resume.
  // Only scheduled checkpoints are written: a checkpoint resets the neighbour lists, so one at
  // another step would make the resumed result differ from an undisturbed run's. A run whose
  // end is due within the grace finishes instead. Null: no shutdown.
  const std::atomic<bool>* shutdown = nullptr;
  double shutdown_grace_s = 20.0;

  // The state that /run/initial_state names (the final checkpoint of the job with that spec
  // hash, read by load_initial_state): the run starts from its carriers (NipScene::start_from,
  // perturbed by /run/initial_state/perturbation_relative) instead of the initial fill.
  // Required exactly when the spec names one. The clock starts at the state's time, so
  // /run/warmup_s and /run/duration_s still count from the original start.
  const Checkpoint* initial_state = nullptr;
  std::string initial_state_source;  // recorded with the result (a path or a job)
  // Receives the statistics the summary was computed from (their series, for block analyses).
  NipStatistics* statistics_out = nullptr;
  // Called at every observation row that the statistics take, with the scene and its speed
  // profile (NipScene::speed_profile) of that row: series of what the summary aggregates.
  std::function<void(const NipScene&, const std::vector<double>& speed_profile)> on_statistics_row;
};

// The final state that a spec's /run/initial_state names, read from `state_result` (the HDF5
// result of the job it names, whose spec must hash to the named hash and have
// /outputs/final_checkpoint). Throws Error(kInvalidInput) naming
// /run/initial_state/settle_spec_hash when the spec names no state, or the file is not that
// job's result or holds no final checkpoint.
Checkpoint load_initial_state(const nlohmann::json& canonical_spec,
                              const std::string& state_result);

// run_job of a spec with /run/initial_state, from the result file of the job it names
// (load_initial_state). `source` is recorded with the result ("" : the file's path); `extras`
// gives the rest (its initial state is set here).
nlohmann::json run_job_from_state(const nlohmann::json& canonical_spec,
                                  const std::string& result_path, const ProgressCallback& progress,
                                  const std::string& state_result, const std::string& source,
                                  RunExtras extras = {});

// run_job with the study's extras (a name of its own: run_job stays one function, which
// the worker passes around). A partial file of the same spec at `result_path` is still
// resumed from its own checkpoint (later than the initial state).
nlohmann::json run_job_with_extras(const nlohmann::json& canonical_spec,
                                   const std::string& result_path, const ProgressCallback& progress,
                                   const RunExtras& extras);

}  // namespace magbrush
