// The job queue: sweeps, jobs, leases and summaries in one SQLite database.
//
// The server is the only process that opens the database; workers reach it over HTTP. The file
// must be on a local disk: SQLite's WAL mode needs shared memory between connections, which
// network file systems (NFS, SMB) do not provide reliably.
//
// Schema (versioned migrations, table schema_version; docs/service.md has the details):
//   sweeps     one row per submitted sweep (its spec, mode, axes)
//   jobs       one row per job: state, canonical spec and its hash, attempts, lease owner,
//              token and expiry, progress, error code and text, result path, summary JSON,
//              the cache note (hit, or why not)
//   summaries  one row per succeeded job: job_id, sweep_id, then one column per swept
//              parameter (named by its JSON pointer, e.g. "/magnets/counter_magnet/angle_deg")
//              and one per metric (named by the metric), added with ALTER TABLE as new names
//              appear, so plain SQL queries it:
//                SELECT "/magnets/counter_magnet/angle_deg", carriers_in_nip FROM summaries
//                WHERE sweep_id = 3 ORDER BY 1;
//   workers    workers seen, for the metrics
//
// Concurrency: one connection, guarded by a mutex, so every public method is thread-safe and
// atomic. Every method that reads and then writes runs in BEGIN IMMEDIATE.
//
// Leases: claim() gives the oldest runnable queued job to a worker with a random token and an
// expiry; heartbeat() extends it and reports progress; complete()/fail() end it. A lease that
// expires (worker died or hung) puts the job back in the queue, or fails it after
// max_attempts claims. A job whose spec hash is running elsewhere waits for that run and then
// reuses its result (unless it asked for a rerun).
//
// Dependencies: a job whose spec starts from another job's final checkpoint
// (/run/initial_state/settle_spec_hash, column needs_hash) is not claimable until a job with
// that spec hash succeeded; its lease names that job (Lease::initial_state_job), whose result
// the worker fetches. When no job with that hash is queued, running or succeeded any more (it
// failed or was cancelled, or none was submitted), the waiting jobs fail with code
// "initial_state_failed" and that job's error in their message.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "jobs/sqlite.h"
#include "jobs/sweep.h"

namespace magbrush {

// Persisted in the jobs table: do not renumber.
enum class JobState : int {
  kQueued = 0,
  kRunning = 1,
  kSucceeded = 2,
  kFailed = 3,
  kCancelled = 4,
};
inline constexpr int kJobStateCount = 5;

const char* state_name(JobState state);
// "queued" -> kQueued, ...; nullopt for an unknown name.
std::optional<JobState> parse_state(const std::string& name);
bool is_finished(JobState state);

struct QueueOptions {
  int max_attempts = 3;           // claims of one job before an expired lease fails it
  double lease_s = 30.0;          // lease length; heartbeats extend it by this much
  int busy_timeout_ms = 10000;    // SQLite busy timeout (another connection holding the lock)
  std::function<double()> clock;  // seconds since the epoch; empty: the system clock
};

struct JobRecord {
  std::int64_t id = 0;
  std::int64_t sweep_id = 0;  // 0 for a job submitted alone
  std::int64_t sweep_index = 0;
  JobState state = JobState::kQueued;
  nlohmann::json spec;  // canonical
  std::string spec_hash;
  nlohmann::json params = nlohmann::json::object();  // {axis pointer: value}
  bool rerun = false;
  int attempts = 0;
  int max_attempts = 0;
  std::string lease_owner;
  double lease_expires_at_s = 0.0;
  double progress = 0.0;           // 0..1
  nlohmann::json progress_detail;  // {simulated_time_s, steps_per_s, phase} or null
  bool cancel_requested = false;
  std::string error_code;  // code_name() of the Error, or a service code ("lease_expired")
  std::string error_message;
  std::string result_path;
  nlohmann::json summary;             // null until succeeded
  std::int64_t cache_source_job = 0;  // the job whose result this one reuses, 0 if none
  std::string cache_note;
  double created_at_s = 0.0, started_at_s = 0.0, finished_at_s = 0.0;  // 0: not yet
};

// What happened to a submitted job with respect to the cache.
struct SubmitOutcome {
  std::int64_t job_id = 0;
  JobState state = JobState::kQueued;
  bool cache_hit = false;
  std::int64_t cache_source_job = 0;
  std::string cache_note;  // "cache hit: ..." or why not
};

struct SweepRecord {
  std::int64_t id = 0;
  std::string name, description, mode;
  nlohmann::json spec;
  std::vector<std::string> axes;  // pointers, in order
  std::int64_t job_count = 0;
  std::int64_t counts[kJobStateCount] = {};  // by JobState
  double progress = 0.0;        // 0..1: finished jobs count 1, running ones their progress
  std::optional<double> eta_s;  // from the rate of finished runs; none before the first
  double created_at_s = 0.0;
};

struct Lease {
  std::int64_t job_id = 0;
  std::string token;
  // The canonical spec as stored (JSON text): the claim route sends it as it is, without a
  // parse and a dump per claim.
  std::string spec_json;
  int attempt = 0;
  double expires_at_s = 0.0;
  std::int64_t initial_state_job = 0;  // the succeeded job whose final state it starts from
};

enum class HeartbeatReply { kContinue, kCancel, kLost };

struct SummaryTable {
  std::vector<std::string> columns;               // job_id, params..., metrics...
  std::vector<std::vector<nlohmann::json>> rows;  // one per succeeded job, by job id
  // With a limit: the last job id of this page when more rows follow (the `after` of the next
  // page), 0 when this page ends the table.
  std::int64_t next_after = 0;
};

// A worker seen in the last two lease lengths, with the job it holds a lease on (0 if none).
struct WorkerRecord {
  std::string name;
  double last_seen_s = 0.0;
  std::int64_t jobs_claimed = 0;
  std::int64_t current_job = 0;
};

struct QueueStats {
  std::int64_t jobs_by_state[kJobStateCount] = {};
  std::int64_t workers_seen = 0;        // workers seen in the last 2 lease lengths
  std::vector<double> run_durations_s;  // of jobs that ran and succeeded
  std::int64_t sweeps = 0;
};

class Queue {
 public:
  // Opens or creates the database and applies pending migrations. Throws Error(kIo) if the
  // file cannot be opened or was written by a newer schema.
  explicit Queue(const std::string& path, QueueOptions options = {});
  Queue(const Queue&) = delete;
  Queue& operator=(const Queue&) = delete;

  static int schema_version_supported();
  int schema_version();

  // Adds one job (canonical spec). Cache: a job whose hash already succeeded is recorded as
  // succeeded with that result unless `rerun`.
  SubmitOutcome submit_job(const nlohmann::json& canonical_spec, bool rerun);
  // Adds a sweep and all its jobs in one transaction. Throws Error(kInvalidInput) for an axis
  // pointer that cannot be a summary column.
  std::int64_t submit_sweep(const SweepSpec& sweep, const nlohmann::json& sweep_spec,
                            const std::vector<SweepJob>& jobs, bool rerun,
                            std::vector<SubmitOutcome>* outcomes);

  std::optional<JobRecord> job(std::int64_t id);
  // Jobs by id; sweep_id 0 = any sweep; state empty = any state.
  std::vector<JobRecord> jobs(std::int64_t sweep_id, std::optional<JobState> state,
                              std::int64_t limit, std::int64_t offset);
  std::optional<SweepRecord> sweep(std::int64_t id);
  bool sweep_exists(std::int64_t id);
  std::vector<SweepRecord> sweeps(std::int64_t limit, std::int64_t offset);

  // Gives the oldest runnable job to `owner`; nullopt when none. Expires stale leases first.
  std::optional<Lease> claim(const std::string& owner);
  // Extends the lease and stores the progress. kCancel when a cancel was requested, kLost when
  // the token no longer holds the job (it expired and went to someone else, or finished).
  HeartbeatReply heartbeat(const std::string& token, double fraction, const nlohmann::json& detail);
  // The job of a live lease, or nullopt.
  std::optional<std::int64_t> lease_job(const std::string& token);
  // Ends the lease with success: stores result path and summary (flat object name -> value,
  // names [A-Za-z_][A-Za-z0-9_]*), fills the summaries row, and completes queued jobs with the
  // same hash as cache hits. False when the lease was lost. Throws Error(kInvalidInput) for a
  // bad summary.
  bool complete(const std::string& token, const std::string& result_path,
                const nlohmann::json& summary);
  // Ends the lease with failure (kCancelled -> cancelled). False when the lease was lost.
  bool fail(const std::string& token, const std::string& code, const std::string& message);
  // Gives the lease back before it ends: the worker was stopped from outside (SIGTERM from
  // Slurm or systemd) and kept its partial file. The job is queued again at once, without
  // waiting for the lease to expire, and the claim does not count as an attempt (the job did not
  // fail); a job whose cancel was requested is cancelled instead. `message` is stored as the
  // job's note (error_message, code "lease_released"). False when the lease was lost.
  bool release(const std::string& token, const std::string& message);

  // Cancels a queued job at once, asks a running one to stop at its next heartbeat. Returns
  // the state after the call; nullopt if no such job. A finished job is left as it is.
  std::optional<JobState> cancel_job(std::int64_t id);
  // Puts a failed or cancelled job back in the queue with its attempts reset (the error of the
  // failed run is shown until the job succeeds). Returns the state before the call (only a
  // failed or cancelled one changed); nullopt if no such job.
  std::optional<JobState> retry_job(std::int64_t id);
  // Cancels every unfinished job of the sweep; nullopt if no such sweep, else jobs affected.
  std::optional<std::int64_t> cancel_sweep(std::int64_t id);

  // Re-queues (or fails, after max_attempts; or cancels, if asked) jobs whose lease expired.
  // Returns how many leases it ended.
  int expire_leases();
  // Ends every lease of `owner` now as if expired (the server saw that local worker die).
  int release_owner(const std::string& owner);
  // How many leases expire_leases(), release_owner() and claim() have ended since the Queue was
  // opened (lock-free). The claim route looks for the uploads of ended leases only when this
  // changed, instead of listing the upload directory on every claim.
  std::uint64_t leases_ended() const { return leases_ended_.load(std::memory_order_acquire); }

  // The summary rows of a sweep (0: the jobs submitted alone) with job id > after_job_id, by
  // job id, at most `limit` of them (negative: all). The columns are the same on every page:
  // job_id, the sweep's axes, and the metrics any row of the sweep has.
  SummaryTable summary_table(std::int64_t sweep_id, std::int64_t after_job_id = 0,
                             std::int64_t limit = -1);
  QueueStats stats();
  // The workers stats() counts (seen in the last two lease lengths), by name.
  std::vector<WorkerRecord> workers();
  // Row counts of sweeps, jobs and summaries (tests check that refused requests change none).
  std::vector<std::int64_t> row_counts();

 private:
  double now() const;
  void migrate();
  JobRecord read_job(Stmt& s);
  SubmitOutcome insert_job(const nlohmann::json& spec, const std::string& hash,
                           const nlohmann::json& params, std::int64_t sweep_id, std::int64_t index,
                           bool rerun);
  void insert_summary_row(std::int64_t job_id, std::int64_t sweep_id, const nlohmann::json& params,
                          const nlohmann::json& summary);
  void ensure_summary_column(const std::string& name);
  int end_leases(const std::string* owner, const std::string& why);
  std::optional<JobState> state_of(std::int64_t id);  // caller holds the mutex
  int fail_orphaned_dependents();
  void touch_worker(const std::string& owner, bool claimed);

  QueueOptions options_;
  std::mutex mutex_;
  std::unique_ptr<Db> db_;
  std::vector<std::string> summary_columns_;    // lower-case names of existing columns
  std::atomic<std::uint64_t> leases_ended_{0};  // see leases_ended(); counted at commit
};

}  // namespace magbrush
