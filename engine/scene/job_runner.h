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

// What a method study (`magbrush study`, server/cli/study.cc) or a worker adds to a run. Not
// part of the spec, so not of its hash: a study keeps its results in its own directory, and
// each result records the initial state in parameters/engine.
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

  // Start from the carriers of this state (NipScene::start_from) instead of the initial fill.
  // The clock starts at the state's time, so /run/warmup_s and /run/duration_s still count
  // from the original start: statistics are taken from warmup_s on, as always.
  const Checkpoint* initial_state = nullptr;
  std::string initial_state_source;    // recorded with the result (a path and its hash)
  double perturbation_relative = 0.0;  // of the velocities at the start (start_from)
  // Writes a checkpoint of the last state into the result: a settled state for later runs.
  bool final_checkpoint = false;
  // Receives the statistics the summary was computed from (their series, for block analyses).
  NipStatistics* statistics_out = nullptr;
  // Called at every observation row that the statistics take, with the scene and its speed
  // profile (NipScene::speed_profile) of that row: series of what the summary aggregates.
  std::function<void(const NipScene&, const std::vector<double>& speed_profile)> on_statistics_row;
};

// run_job with the study's extras (a name of its own: run_job stays one function, which
// the worker passes around). A partial file of the same spec at `result_path` is still
// resumed from its own checkpoint (later than the initial state).
nlohmann::json run_job_with_extras(const nlohmann::json& canonical_spec,
                                   const std::string& result_path, const ProgressCallback& progress,
                                   const RunExtras& extras);

}  // namespace magbrush
