// The worker loop: claim a lease over HTTP, run the job, heartbeat its progress, upload the
// result and summary (or report the failure), take the next. The same loop runs next to the
// server (`magbrush serve` starts N of them) or on another machine (`magbrush worker`).
//
// Robust to a server restart: transport failures are retried with back-off (a run in
// progress keeps running); a lease the server no longer knows (409) stops the run and drops
// its result. A job's failure (Error from run_job) is reported with its code and message;
// a cancel arrives in a heartbeat reply and stops the run at its next progress call.
//
// A stop (*stop set by SIGTERM or SIGINT: Slurm's scancel, preemption or time limit, systemd's
// stop) is not a cancel: the run stops at a step boundary (at its next scheduled checkpoint
// when that is within stop_grace_s, RunExtras::shutdown), keeps its partial file with its last
// checkpoint in the work directory, gives the lease back (POST /leases/{lease}/release) so
// the job is queued again at once, and the worker returns. The next worker that shares the
// work directory resumes the job from that checkpoint, to the undisturbed run's result.
#pragma once

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "scene/job_runner.h"

namespace magbrush {

// Runs one job (run_job_with_extras in production); `extras` carries only the shutdown.
using JobRunner = std::function<nlohmann::json(
    const nlohmann::json& canonical_spec, const std::string& result_path,
    const ProgressCallback& progress, const RunExtras& extras)>;

struct WorkerOptions {
  std::string server_url;
  std::string token;
  std::string name;                   // lease owner; empty: host-pid
  int max_jobs = 0;                   // stop after this many jobs; 0: never
  double poll_s = 1.0;                // wait between claims when the queue is empty
  double give_up_s = 600.0;           // stop when the server has been unreachable this long
  double idle_exit_s = 0.0;           // stop when the queue has been empty this long; 0: never
  std::string work_dir;               // where results are written before upload; empty: $TMPDIR
  JobRunner run;                      // run_job_with_extras in production
  std::atomic<bool>* stop = nullptr;  // set from a signal handler: stop, release, return
  double stop_grace_s = 20.0;         // how long a stop may run on to reach a checkpoint
};

// Runs until max_jobs jobs are done, *stop is set, the queue stays empty for idle_exit_s, or
// the server stays unreachable for give_up_s. Returns the number of jobs finished (succeeded or
// reported failed); a job given back on a stop is not counted.
int run_worker(const WorkerOptions& options);

}  // namespace magbrush
