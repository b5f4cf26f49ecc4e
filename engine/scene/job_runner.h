// The contract between the service and the engine: validate a job spec, run a job.
//
// The service (queue, server, workers) knows jobs only through these two functions; the
// engine side implements them (jobs/job_spec.cc: canonical_job_spec; jobs/run_job.cc: run_job).
#pragma once

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

namespace magbrush {

// Progress of a running job, reported every few seconds of wall time.
struct JobProgress {
  double fraction = 0.0;          // 0..1 of the whole run (warm-up included)
  double simulated_time_s = 0.0;  // simulated time reached
  double steps_per_s = 0.0;       // current speed, wall clock
  std::string phase;              // "fill", "warmup", "statistics", "writing"
};

// Called with progress; returns false to ask the run to stop (a cancel). May be empty.
using ProgressCallback = std::function<bool(const JobProgress&)>;

// Validates a job spec and returns its canonical form: every default filled in, no unknown
// keys, every number of a real-valued field stored as a double (so 0.1, 1e-1 and 0.10 give the
// same canonical JSON, and so the same hash). Throws Error(kInvalidInput) whose Where::pointer
// is the JSON pointer of the first offending field and whose message gives value and range.
nlohmann::json canonical_job_spec(const nlohmann::json& spec);

// Runs one job from its canonical spec. Writes the HDF5 result to `result_path` (through a
// temporary file renamed when complete: no file at `result_path` unless the run succeeded)
// and returns the summary: a flat JSON object, metric name -> number (units in the names).
// Throws Error on failure: kCancelled when `progress` returned false, kInvalidInput for a bad
// spec, a run-failure code (kNonFinite, kExcessiveOverlap, ...) when the run went unstable.
nlohmann::json run_job(const nlohmann::json& canonical_spec, const std::string& result_path,
                       const ProgressCallback& progress);

}  // namespace magbrush
