// The worker loop: claim a lease over HTTP, run the job, heartbeat its progress, upload the
// result and summary (or report the failure), take the next. The same loop runs next to the
// server (`magbrush serve` starts N of them) or on another machine (`magbrush worker`).
//
// Robust to a server restart: transport failures are retried with back-off (a run in
// progress keeps running); a lease the server no longer knows (409) stops the run and drops
// its result. A job's failure (Error from run_job) is reported with its code and message;
// a cancel arrives in a heartbeat reply and stops the run at its next progress call. A job
// whose lease names an initial_state_job runs from that job's result, fetched with
// GET /jobs/{id}/result into the work directory (no shared file system needed).
#pragma once

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "scene/job_runner.h"

namespace magbrush {

using JobRunner =
    std::function<nlohmann::json(const nlohmann::json& canonical_spec,
                                 const std::string& result_path, const ProgressCallback& progress)>;

// Runs a job that starts from another job's final state (/run/initial_state): `state_result`
// is that job's result, fetched from the server; `source` names it for the record.
using StateJobRunner = std::function<nlohmann::json(
    const nlohmann::json& canonical_spec, const std::string& result_path,
    const ProgressCallback& progress, const std::string& state_result, const std::string& source)>;

struct WorkerOptions {
  std::string server_url;
  std::string token;
  std::string name;                   // lease owner; empty: host-pid
  int max_jobs = 0;                   // stop after this many jobs; 0: never
  double poll_s = 1.0;                // wait between claims when the queue is empty
  double give_up_s = 600.0;           // stop when the server has been unreachable this long
  std::string work_dir;               // where results are written before upload; empty: $TMPDIR
  JobRunner run;                      // run_job in production
  StateJobRunner run_from_state;      // run_job_from_state in production
  std::atomic<bool>* stop = nullptr;  // set from a signal handler: finish nothing more
};

// Runs until max_jobs jobs are done, *stop is set, or the server stays unreachable for
// give_up_s. Returns the number of jobs finished (succeeded or reported failed).
int run_worker(const WorkerOptions& options);

}  // namespace magbrush
