#include "jobs/queue.h"

#include <sqlite3.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <random>

#include "core/error.h"
#include "jobs/json_input.h"
#include "jobs/spec_hash.h"

namespace magbrush {
namespace {

using nlohmann::json;

// Migration k (1-based) brings the schema from version k-1 to k. Append only; never edit a
// released migration.
const char* const kMigrations[] = {
    // 1: sweeps, jobs, summaries, workers.
    R"sql(
CREATE TABLE sweeps (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  description TEXT NOT NULL,
  spec TEXT NOT NULL,
  mode TEXT NOT NULL,
  axes TEXT NOT NULL,
  job_count INTEGER NOT NULL,
  created_at_s REAL NOT NULL
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  sweep_id INTEGER REFERENCES sweeps(id),
  sweep_index INTEGER NOT NULL DEFAULT 0,
  state INTEGER NOT NULL,
  spec TEXT NOT NULL,
  spec_hash TEXT NOT NULL,
  params TEXT NOT NULL DEFAULT '{}',
  rerun INTEGER NOT NULL DEFAULT 0,
  attempts INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL,
  lease_owner TEXT,
  lease_token TEXT,
  lease_expires_at_s REAL,
  heartbeat_at_s REAL,
  progress REAL NOT NULL DEFAULT 0,
  progress_detail TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  error_code TEXT,
  error_message TEXT,
  result_path TEXT,
  summary TEXT,
  cache_source_job INTEGER,
  cache_note TEXT NOT NULL DEFAULT '',
  created_at_s REAL NOT NULL,
  started_at_s REAL,
  finished_at_s REAL
);
CREATE INDEX jobs_by_state ON jobs(state, id);
CREATE INDEX jobs_by_hash ON jobs(spec_hash, state);
CREATE INDEX jobs_by_sweep ON jobs(sweep_id, state);
CREATE UNIQUE INDEX jobs_by_lease ON jobs(lease_token);
CREATE TABLE summaries (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  sweep_id INTEGER
);
CREATE INDEX summaries_by_sweep ON summaries(sweep_id);
CREATE TABLE workers (
  name TEXT PRIMARY KEY,
  last_seen_s REAL NOT NULL,
  jobs_claimed INTEGER NOT NULL DEFAULT 0
);
)sql",
    // 2: a job that starts from another job's final checkpoint (/run/initial_state) names that
    // job's spec hash; it is claimable once a job with that hash succeeded.
    R"sql(
ALTER TABLE jobs ADD COLUMN needs_hash TEXT;
CREATE INDEX jobs_by_need ON jobs(needs_hash, state) WHERE needs_hash IS NOT NULL;
)sql",
    // 3: the status of a 100,000-job sweep without counting it. sweep_counts holds the jobs of
    // each sweep by state, and how many of them are runs (not cache hits, started: the ETA's
    // rate), kept by triggers on every insert, state change and delete of a job, whatever
    // code makes it. jobs_by_sweep_run finds the ETA's first start in the index and extends
    // jobs_by_sweep (sweep_id, state), which it replaces.
    R"sql(
CREATE INDEX jobs_by_sweep_run ON jobs(sweep_id, state, cache_source_job, started_at_s);
DROP INDEX jobs_by_sweep;
CREATE TABLE sweep_counts (
  sweep_id INTEGER NOT NULL,
  state INTEGER NOT NULL,
  jobs INTEGER NOT NULL,
  runs INTEGER NOT NULL,
  PRIMARY KEY (sweep_id, state)
) WITHOUT ROWID;
INSERT INTO sweep_counts (sweep_id, state, jobs, runs)
  SELECT sweep_id, state, COUNT(*), TOTAL(cache_source_job IS NULL AND started_at_s IS NOT NULL)
  FROM jobs WHERE sweep_id IS NOT NULL GROUP BY sweep_id, state;
CREATE TRIGGER jobs_count_insert AFTER INSERT ON jobs WHEN NEW.sweep_id IS NOT NULL BEGIN
  INSERT INTO sweep_counts (sweep_id, state, jobs, runs)
    VALUES (NEW.sweep_id, NEW.state, 1,
            NEW.cache_source_job IS NULL AND NEW.started_at_s IS NOT NULL)
    ON CONFLICT (sweep_id, state) DO UPDATE SET jobs = jobs + 1, runs = runs + excluded.runs;
END;
CREATE TRIGGER jobs_count_update
AFTER UPDATE OF sweep_id, state, cache_source_job, started_at_s ON jobs BEGIN
  UPDATE sweep_counts
    SET jobs = jobs - 1, runs = runs - (OLD.cache_source_job IS NULL AND OLD.started_at_s IS NOT NULL)
    WHERE OLD.sweep_id IS NOT NULL AND sweep_id = OLD.sweep_id AND state = OLD.state;
  INSERT INTO sweep_counts (sweep_id, state, jobs, runs)
    SELECT NEW.sweep_id, NEW.state, 1,
           NEW.cache_source_job IS NULL AND NEW.started_at_s IS NOT NULL
    WHERE NEW.sweep_id IS NOT NULL
    ON CONFLICT (sweep_id, state) DO UPDATE SET jobs = jobs + 1, runs = runs + excluded.runs;
END;
CREATE TRIGGER jobs_count_delete AFTER DELETE ON jobs WHEN OLD.sweep_id IS NOT NULL BEGIN
  UPDATE sweep_counts
    SET jobs = jobs - 1, runs = runs - (OLD.cache_source_job IS NULL AND OLD.started_at_s IS NOT NULL)
    WHERE sweep_id = OLD.sweep_id AND state = OLD.state;
END;
)sql",
    // 4: the expiry scan of every claim (state = 1 AND lease_expires_at_s < now) read every
    // running job's row through jobs_by_state: 6.4 ms a claim with 5,000 leases out (bench
    // queue's claims alone); on this index it is a range of the expired ones (5 us).
    R"sql(
CREATE INDEX jobs_by_expiry ON jobs(state, lease_expires_at_s);
)sql",
};
constexpr int kSchemaVersion = int(sizeof kMigrations / sizeof kMigrations[0]);

const char* const kJobColumns =
    "id, sweep_id, sweep_index, state, spec, spec_hash, params, rerun, attempts, max_attempts, "
    "lease_owner, lease_expires_at_s, progress, progress_detail, cancel_requested, error_code, "
    "error_message, result_path, summary, cache_source_job, cache_note, created_at_s, "
    "started_at_s, finished_at_s";

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The spec hash of the job whose final state `spec` starts from (/run/initial_state), or "".
std::string needed_hash(const json& spec) {
  const json::json_pointer p("/run/initial_state/settle_spec_hash");
  if (!spec.is_object() || !spec.contains(p) || !spec.at(p).is_string()) return "";
  return spec.at(p).get<std::string>();
}

bool valid_metric_name(const std::string& name) {
  if (name.empty() || name.size() > 128) return false;
  if (!(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_')) return false;
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  const std::string l = lower(name);
  return l != "job_id" && l != "sweep_id";
}

// Axis pointers become column names as they are: they start with "/" (so never clash with a
// metric), printable ASCII, at most 256 characters.
bool valid_param_column(const std::string& pointer) {
  if (pointer.empty() || pointer[0] != '/' || pointer.size() > 256) return false;
  for (char c : pointer) {
    if (c < 0x20 || c > 0x7e) return false;
  }
  return true;
}

std::string random_token() {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (int i = 0; i < 2; ++i) {
    std::uint64_t v = rng();
    for (int k = 0; k < 16; ++k, v >>= 4) out.push_back(kHex[v & 15]);
  }
  return out;
}

json parse_or_null(const std::string& text) {
  if (text.empty()) return json();
  return json::parse(text, nullptr, false);
}

void bind_value(Stmt& s, int index, const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      s.bind_null(index);
      break;
    case json::value_t::boolean:
      s.bind(index, std::int64_t(v.get<bool>() ? 1 : 0));
      break;
    case json::value_t::number_integer:
      s.bind(index, v.get<std::int64_t>());
      break;
    case json::value_t::number_unsigned: {
      const auto u = v.get<std::uint64_t>();
      if (u <= std::uint64_t(INT64_MAX)) {
        s.bind(index, std::int64_t(u));
      } else {
        s.bind(index, double(u));
      }
      break;
    }
    case json::value_t::number_float:
      s.bind(index, v.get<double>());
      break;
    case json::value_t::string:
      s.bind(index, v.get<std::string>());
      break;
    default:
      s.bind(index, dump_json(v));
      break;
  }
}

json column_value(const Stmt& s, int index) {
  switch (s.column_type(index)) {
    case SQLITE_INTEGER:
      return s.int64(index);
    case SQLITE_FLOAT:
      return s.real(index);
    case SQLITE_NULL:
      return json();
    default:
      return s.text(index);
  }
}

// synchronous=FULL for one transaction: its commit fsyncs the WAL, so what it wrote survives
// a power loss too (the connection's NORMAL only survives a crash of the process). For the
// submissions: a job the server answered 201 for is never lost. The pragma cannot change
// inside a transaction: construct before the Transaction, destroy after its commit.
class DurableCommit {
 public:
  explicit DurableCommit(Db& db) : db_(db) { db_.exec("PRAGMA synchronous=FULL"); }
  ~DurableCommit() {
    try {
      db_.exec("PRAGMA synchronous=NORMAL");
    } catch (...) {  // the connection stays FULL: slower, never less durable
    }
  }
  DurableCommit(const DurableCommit&) = delete;
  DurableCommit& operator=(const DurableCommit&) = delete;

 private:
  Db& db_;
};

}  // namespace

const char* state_name(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kSucceeded:
      return "succeeded";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

std::optional<JobState> parse_state(const std::string& name) {
  for (int i = 0; i < kJobStateCount; ++i) {
    if (name == state_name(JobState(i))) return JobState(i);
  }
  return std::nullopt;
}

bool is_finished(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed ||
         state == JobState::kCancelled;
}

Queue::Queue(const std::string& path, QueueOptions options) : options_(std::move(options)) {
  if (options_.max_attempts < 1) {
    throw Error(Code::kInvalidInput,
                "max_attempts must be at least 1, got " + std::to_string(options_.max_attempts));
  }
  require_positive("lease_s", options_.lease_s);
  db_ = std::make_unique<Db>(path, options_.busy_timeout_ms);
  // A checkpoint (WAL -> database, two fsyncs) every 10,000 pages (40 MB) instead of SQLite's
  // 1,000: the index pages that every claim and completion rewrite are copied once per
  // checkpoint, not once per 80 transactions. With synchronous=NORMAL this only widens what a
  // power loss may roll back of leases and completions (a rolled-back lease expires, a
  // rolled-back completion runs again); a submission is fsynced at its commit (DurableCommit).
  db_->exec("PRAGMA wal_autocheckpoint=10000");
  migrate();
  Stmt s(*db_, "SELECT name FROM pragma_table_info('summaries')");
  while (s.step()) summary_columns_.push_back(s.text(0));
}

int Queue::schema_version_supported() { return kSchemaVersion; }

int Queue::schema_version() {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->cached("SELECT version FROM schema_version");
  return s.step() ? int(s.int64(0)) : 0;
}

double Queue::now() const {
  if (options_.clock) return options_.clock();
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void Queue::migrate() {
  Transaction t(*db_);
  db_->exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
  int version = 0;
  {
    Stmt s(*db_, "SELECT version FROM schema_version");
    if (s.step()) {
      version = int(s.int64(0));
    } else {
      Stmt(*db_, "INSERT INTO schema_version (version) VALUES (0)").run();
    }
  }
  if (version > kSchemaVersion) {
    throw Error(Code::kIo, "database " + db_->path() + " has schema version " +
                               std::to_string(version) + ", newer than this magbrush supports (" +
                               std::to_string(kSchemaVersion) + "): upgrade magbrush");
  }
  for (int v = version; v < kSchemaVersion; ++v) db_->exec(kMigrations[v]);
  Stmt(*db_, "UPDATE schema_version SET version = ?").bind(1, kSchemaVersion).run();
  t.commit();
}

JobRecord Queue::read_job(Stmt& s) {
  JobRecord r;
  r.id = s.int64(0);
  r.sweep_id = s.is_null(1) ? 0 : s.int64(1);
  r.sweep_index = s.int64(2);
  r.state = JobState(s.int64(3));
  r.spec = parse_or_null(s.text(4));
  r.spec_hash = s.text(5);
  r.params = parse_or_null(s.text(6));
  r.rerun = s.int64(7) != 0;
  r.attempts = int(s.int64(8));
  r.max_attempts = int(s.int64(9));
  r.lease_owner = s.text(10);
  r.lease_expires_at_s = s.real(11);
  r.progress = s.real(12);
  r.progress_detail = parse_or_null(s.text(13));
  r.cancel_requested = s.int64(14) != 0;
  r.error_code = s.text(15);
  r.error_message = s.text(16);
  r.result_path = s.text(17);
  r.summary = parse_or_null(s.text(18));
  r.cache_source_job = s.is_null(19) ? 0 : s.int64(19);
  r.cache_note = s.text(20);
  r.created_at_s = s.real(21);
  r.started_at_s = s.real(22);
  r.finished_at_s = s.real(23);
  return r;
}

void Queue::ensure_summary_column(const std::string& name) {
  // Every completion names every metric again: the exact name is the common case.
  if (std::find(summary_columns_.begin(), summary_columns_.end(), name) != summary_columns_.end())
    return;
  const std::string l = lower(name);
  for (const auto& c : summary_columns_) {
    if (c == name) return;
    if (lower(c) == l) {
      throw Error(Code::kInvalidInput, "summary column \"" + name +
                                           "\" differs only in case from \"" + c +
                                           "\" (SQL names ignore case)");
    }
  }
  // Untyped column: numbers stay numbers, strings strings (SQLite's dynamic typing).
  db_->exec("ALTER TABLE summaries ADD COLUMN " + quote_identifier(name));
  summary_columns_.push_back(name);
}

void Queue::insert_summary_row(std::int64_t job_id, std::int64_t sweep_id, const json& params,
                               const json& summary) {
  std::vector<std::pair<std::string, const json*>> values;
  for (auto it = params.begin(); it != params.end(); ++it)
    values.emplace_back(it.key(), &it.value());
  if (summary.is_object()) {
    for (auto it = summary.begin(); it != summary.end(); ++it)
      values.emplace_back(it.key(), &it.value());
  }
  std::string sql = "INSERT OR REPLACE INTO summaries (job_id, sweep_id";
  std::string marks = "?, ?";
  for (const auto& [name, value] : values) {
    ensure_summary_column(name);
    sql += ", " + quote_identifier(name);
    marks += ", ?";
  }
  sql += ") VALUES (" + marks + ")";
  Stmt& s = db_->cached(sql);
  s.bind(1, job_id);
  if (sweep_id) {
    s.bind(2, sweep_id);
  } else {
    s.bind_null(2);
  }
  for (std::size_t i = 0; i < values.size(); ++i) bind_value(s, int(i) + 3, *values[i].second);
  s.run();
}

SubmitOutcome Queue::insert_job(const json& spec, const std::string& hash, const json& params,
                                std::int64_t sweep_id, std::int64_t index, bool rerun) {
  SubmitOutcome out;
  const double t = now();
  std::int64_t source = 0;
  std::string source_path, source_summary;
  JobState twin_state = JobState::kQueued;
  std::int64_t twin = 0;
  // A hit's source is the job that ran: a succeeded job that is itself a hit names its own
  // source, so a source is never a hit and its wall time is a run's (study_service.cc and
  // dashboard_study.cc still follow chains written before this, in older databases).
  Stmt& find = db_->cached(
      "SELECT COALESCE(cache_source_job, id), state, result_path, summary FROM jobs "
      "WHERE spec_hash = ? AND state IN (0, 1, 2) ORDER BY state DESC, id DESC LIMIT 1");
  find.bind(1, hash);
  if (find.step()) {
    if (JobState(find.int64(1)) == JobState::kSucceeded) {
      source = find.int64(0);
      source_path = find.text(2);
      source_summary = find.text(3);
    } else {
      twin = find.int64(0);
      twin_state = JobState(find.int64(1));
    }
  }
  find.reset();
  if (source && !rerun) {
    out.state = JobState::kSucceeded;
    out.cache_hit = true;
    out.cache_source_job = source;
    out.cache_note =
        "cache hit: job " + std::to_string(source) + " already succeeded with the same spec hash";
  } else if (rerun) {
    out.cache_note = "not cached: rerun requested";
  } else if (twin) {
    out.cache_note = "not cached yet: job " + std::to_string(twin) +
                     " with the same spec hash is " + state_name(twin_state) +
                     "; this job reuses its result when it succeeds";
  } else {
    out.cache_note = "not cached: no job with this spec hash has succeeded";
  }
  Stmt& ins = db_->cached(
      "INSERT INTO jobs (sweep_id, sweep_index, state, spec, spec_hash, params, rerun, "
      "max_attempts, result_path, summary, cache_source_job, cache_note, progress, created_at_s, "
      "finished_at_s, needs_hash) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (sweep_id) {
    ins.bind(1, sweep_id);
  } else {
    ins.bind_null(1);
  }
  ins.bind(2, index).bind(3, int(out.state)).bind(4, dump_json(spec)).bind(5, hash);
  ins.bind(6, dump_json(params)).bind(7, rerun ? 1 : 0).bind(8, options_.max_attempts);
  if (out.cache_hit) {
    ins.bind(9, source_path).bind(10, source_summary).bind(11, source);
  } else {
    ins.bind_null(9).bind_null(10).bind_null(11);
  }
  ins.bind(12, out.cache_note).bind(13, out.cache_hit ? 1.0 : 0.0).bind(14, t);
  if (out.cache_hit) {
    ins.bind(15, t);
  } else {
    ins.bind_null(15);
  }
  const std::string needs = needed_hash(spec);
  if (needs.empty()) {
    ins.bind_null(16);
  } else {
    ins.bind(16, needs);
  }
  ins.run();
  out.job_id = db_->last_insert_rowid();
  if (out.cache_hit)
    insert_summary_row(out.job_id, sweep_id, params, parse_or_null(source_summary));
  return out;
}

// Fails the queued jobs whose initial state will never exist: no job with the spec hash they
// need is queued, running or succeeded (it failed, was cancelled, or was never submitted).
// Caller holds the mutex and a transaction.
// `+state` keeps SQLite off jobs_by_state, which made this a walk over every queued job (134 ms
// at 100,000 in memory, for every fail, cancel, submission and expired lease): the partial index
// jobs_by_need holds only the jobs that need another's state (EXPLAIN QUERY PLAN: a covering
// range of it; 0.3 ms).
int Queue::fail_orphaned_dependents() {
  Stmt& u = db_->cached(
      "UPDATE jobs SET state = 3, error_code = 'initial_state_failed', error_message = "
      "'its initial state, the final checkpoint of the job with spec hash ' || needs_hash || "
      "', will not exist: ' || COALESCE((SELECT 'job ' || d.id || CASE d.state WHEN 3 THEN "
      "' failed: ' ELSE ' was cancelled: ' END || COALESCE(d.error_message, '') FROM jobs AS d "
      "WHERE d.spec_hash = jobs.needs_hash ORDER BY d.id DESC LIMIT 1), 'no job with that spec "
      "hash was submitted'), finished_at_s = ?1 WHERE needs_hash IS NOT NULL AND +state = 0 AND "
      "NOT EXISTS (SELECT 1 FROM jobs AS d WHERE d.spec_hash = jobs.needs_hash AND d.state IN "
      "(0, 1, 2))");
  u.bind(1, now()).run();
  return db_->changes();
}

// The state of job `id`, none when there is no such job. Caller holds the mutex.
std::optional<JobState> Queue::state_of(std::int64_t id) {
  Stmt& s = db_->cached("SELECT state FROM jobs WHERE id = ?");
  s.bind(1, id);
  std::optional<JobState> state;
  if (s.step()) state = JobState(s.int64(0));
  s.reset();
  return state;
}

SubmitOutcome Queue::submit_job(const json& canonical_spec, bool rerun) {
  std::lock_guard lock(mutex_);
  DurableCommit durable(*db_);
  Transaction t(*db_);
  SubmitOutcome out =
      insert_job(canonical_spec, spec_hash(canonical_spec), json::object(), 0, 0, rerun);
  if (fail_orphaned_dependents() > 0) out.state = state_of(out.job_id).value_or(out.state);
  t.commit();
  return out;
}

std::int64_t Queue::submit_sweep(const SweepSpec& sweep, const json& sweep_spec,
                                 const std::vector<SweepJob>& jobs, bool rerun,
                                 std::vector<SubmitOutcome>* outcomes) {
  json axes = json::array();
  for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
    if (!valid_param_column(sweep.axes[i].pointer)) {
      throw Error(Code::kInvalidInput,
                  "axis pointer \"" + sweep.axes[i].pointer +
                      "\" cannot name a summary column (printable ASCII, at most 256 characters)",
                  Where{-1, -1, "", "/axes/" + std::to_string(i) + "/pointer"});
    }
    axes.push_back(sweep.axes[i].pointer);
  }
  std::lock_guard lock(mutex_);
  DurableCommit durable(*db_);
  Transaction t(*db_);
  Stmt& ins = db_->cached(
      "INSERT INTO sweeps (name, description, spec, mode, axes, job_count, created_at_s) "
      "VALUES (?, ?, ?, ?, ?, ?, ?)");
  ins.bind(1, sweep.name).bind(2, sweep.description).bind(3, dump_json(sweep_spec));
  ins.bind(4, sweep.mode == SweepMode::kZip ? "zip" : "grid").bind(5, dump_json(axes));
  ins.bind(6, std::int64_t(jobs.size())).bind(7, now());
  ins.run();
  const std::int64_t sweep_id = db_->last_insert_rowid();
  // Columns for the axes now, so a sweep's summary columns exist before its first result.
  for (const auto& a : sweep.axes) ensure_summary_column(a.pointer);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    SubmitOutcome o = insert_job(jobs[i].spec, spec_hash(jobs[i].spec), jobs[i].params, sweep_id,
                                 std::int64_t(i), rerun);
    if (outcomes) outcomes->push_back(std::move(o));
  }
  if (fail_orphaned_dependents() > 0 && outcomes) {
    for (SubmitOutcome& o : *outcomes) o.state = state_of(o.job_id).value_or(o.state);
  }
  t.commit();
  return sweep_id;
}

std::optional<JobRecord> Queue::job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->cached(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  JobRecord r = read_job(s);
  s.reset();
  return r;
}

std::vector<JobRecord> Queue::jobs(std::int64_t sweep_id, std::optional<JobState> state,
                                   std::int64_t limit, std::int64_t offset) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->cached(std::string("SELECT ") + kJobColumns +
                        " FROM jobs WHERE (?1 = 0 OR sweep_id = ?1) AND (?2 < 0 OR state = ?2) "
                        "ORDER BY id LIMIT ?3 OFFSET ?4");
  s.bind(1, sweep_id).bind(2, state ? int(*state) : -1).bind(3, limit).bind(4, offset);
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s));
  s.reset();
  return out;
}

std::optional<SweepRecord> Queue::sweep(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_, Transaction::Kind::kDeferred);
  SweepRecord r;
  {
    Stmt& s = db_->cached(
        "SELECT id, name, description, spec, mode, axes, job_count, created_at_s FROM sweeps "
        "WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    r.id = s.int64(0);
    r.name = s.text(1);
    r.description = s.text(2);
    r.spec = parse_or_null(s.text(3));
    r.mode = s.text(4);
    for (const auto& a : parse_or_null(s.text(5))) r.axes.push_back(a.get<std::string>());
    r.job_count = s.int64(6);
    r.created_at_s = s.real(7);
    s.reset();
  }
  double work_done = 0.0;
  std::int64_t runs_ended = 0;  // succeeded or failed runs (not cache hits)
  {
    // The counts kept by the triggers of migration 2 (a few rows, whatever the sweep's size);
    // the progress of the running jobs (few) from their rows.
    Stmt& s = db_->cached("SELECT state, jobs, runs FROM sweep_counts WHERE sweep_id = ?");
    s.bind(1, id);
    while (s.step()) {
      const int state = int(s.int64(0));
      if (state < 0 || state >= kJobStateCount) continue;
      r.counts[state] = s.int64(1);
      if (is_finished(JobState(state))) work_done += double(s.int64(1));
      if (JobState(state) == JobState::kSucceeded || JobState(state) == JobState::kFailed)
        runs_ended += s.int64(2);
    }
    s.reset();
    Stmt& p = db_->cached("SELECT TOTAL(progress) FROM jobs WHERE sweep_id = ? AND state = 1");
    p.bind(1, id);
    if (p.step()) work_done += p.real(0);
    p.reset();
  }
  r.progress = r.job_count ? work_done / double(r.job_count) : 1.0;
  if (runs_ended > 0) {
    // Rate of runs that ended since the first of them started: that start is the first entry
    // of each state's range in jobs_by_sweep_run (an index step, not a scan).
    double first_start_s = 0.0;
    bool found = false;
    for (int state : {int(JobState::kSucceeded), int(JobState::kFailed)}) {
      Stmt& s = db_->cached(
          "SELECT started_at_s FROM jobs WHERE sweep_id = ? AND state = ? AND cache_source_job "
          "IS NULL AND started_at_s IS NOT NULL ORDER BY started_at_s LIMIT 1");
      s.bind(1, id).bind(2, state);
      if (s.step() && (!found || s.real(0) < first_start_s)) {
        first_start_s = s.real(0);
        found = true;
      }
      s.reset();
    }
    const double elapsed_s = now() - first_start_s;
    const double remaining = double(r.job_count) - work_done;
    if (found && elapsed_s > 0) r.eta_s = remaining / (double(runs_ended) / elapsed_s);
  }
  if (r.counts[int(JobState::kQueued)] + r.counts[int(JobState::kRunning)] == 0) r.eta_s = 0.0;
  t.commit();
  return r;
}

bool Queue::sweep_exists(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->cached("SELECT 1 FROM sweeps WHERE id = ?");
  s.bind(1, id);
  const bool found = s.step();
  s.reset();
  return found;
}

std::vector<SweepRecord> Queue::sweeps(std::int64_t limit, std::int64_t offset) {
  std::vector<std::int64_t> ids;
  {
    std::lock_guard lock(mutex_);
    Stmt& s = db_->cached("SELECT id FROM sweeps ORDER BY id LIMIT ? OFFSET ?");
    s.bind(1, limit).bind(2, offset);
    while (s.step()) ids.push_back(s.int64(0));
    s.reset();
  }
  std::vector<SweepRecord> out;
  for (auto id : ids) {
    if (auto r = sweep(id)) out.push_back(std::move(*r));
  }
  return out;
}

void Queue::touch_worker(const std::string& owner, bool claimed) {
  Stmt& s = db_->cached(
      "INSERT INTO workers (name, last_seen_s, jobs_claimed) VALUES (?1, ?2, ?3) "
      "ON CONFLICT(name) DO UPDATE SET last_seen_s = ?2, jobs_claimed = jobs_claimed + ?3");
  s.bind(1, owner).bind(2, now()).bind(3, claimed ? 1 : 0);
  s.run();
}

// With an owner: that owner's leases; without: the expired ones.
int Queue::end_leases(const std::string* owner, const std::string& why) {
  // Caller holds the mutex and a BEGIN IMMEDIATE transaction.
  std::vector<std::tuple<std::int64_t, int, int, bool, std::string>> expired;
  {
    Stmt& s = db_->cached(
        owner ? "SELECT id, attempts, max_attempts, cancel_requested, lease_owner FROM jobs "
                "WHERE state = 1 AND lease_owner = ?"
              : "SELECT id, attempts, max_attempts, cancel_requested, lease_owner FROM jobs "
                "WHERE state = 1 AND lease_expires_at_s < ?");
    if (owner) {
      s.bind(1, *owner);
    } else {
      s.bind(1, now());
    }
    while (s.step()) {
      expired.emplace_back(s.int64(0), int(s.int64(1)), int(s.int64(2)), s.int64(3) != 0,
                           s.text(4));
    }
    s.reset();
  }
  const double t = now();
  for (const auto& [id, attempts, max_attempts, cancel, lease_owner] : expired) {
    const std::string what = "the lease of worker \"" + lease_owner + "\" " + why + " (attempt " +
                             std::to_string(attempts) + " of " + std::to_string(max_attempts) + ")";
    if (cancel) {
      Stmt& u = db_->cached(
          "UPDATE jobs SET state = 4, lease_token = NULL, lease_expires_at_s = NULL, "
          "error_code = 'cancelled', error_message = ?2, finished_at_s = ?3 WHERE id = ?1");
      u.bind(1, id).bind(2, "cancelled; " + what).bind(3, t).run();
    } else if (attempts >= max_attempts) {
      Stmt& u = db_->cached(
          "UPDATE jobs SET state = 3, lease_token = NULL, lease_expires_at_s = NULL, "
          "error_code = 'lease_expired', error_message = ?2, finished_at_s = ?3 WHERE id = ?1");
      u.bind(1, id).bind(2, what + "; no attempts left").bind(3, t).run();
    } else {
      Stmt& u = db_->cached(
          "UPDATE jobs SET state = 0, lease_token = NULL, lease_owner = NULL, "
          "lease_expires_at_s = NULL, progress = 0, progress_detail = NULL, error_code = "
          "'lease_expired', error_message = ?2 WHERE id = ?1");
      u.bind(1, id).bind(2, what + "; re-queued").run();
    }
  }
  return int(expired.size());
}

int Queue::expire_leases() {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  const int n = end_leases(nullptr, "expired");
  if (n > 0) fail_orphaned_dependents();
  t.commit();
  leases_ended_.fetch_add(std::uint64_t(n), std::memory_order_release);
  return n;
}

int Queue::release_owner(const std::string& owner) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  const int n = end_leases(&owner, "ended: the worker process died");
  if (n > 0) fail_orphaned_dependents();
  t.commit();
  leases_ended_.fetch_add(std::uint64_t(n), std::memory_order_release);
  return n;
}

std::optional<Lease> Queue::claim(const std::string& owner) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  const int ended = end_leases(nullptr, "expired");
  if (ended > 0) fail_orphaned_dependents();
  // Oldest queued job, skipping one whose twin (same hash) is running: it will reuse that
  // result. A rerun never waits. A job that needs another's final state waits until a job
  // with that hash succeeded; the lease names that job.
  Stmt& s = db_->cached(
      "SELECT id, spec, attempts, (SELECT d.id FROM jobs AS d WHERE d.spec_hash = j.needs_hash "
      "AND d.state = 2 ORDER BY d.id LIMIT 1) FROM jobs AS j WHERE state = 0 AND (rerun = 1 OR "
      "NOT EXISTS (SELECT 1 FROM jobs AS r WHERE r.spec_hash = j.spec_hash AND r.state = 1)) "
      "AND (j.needs_hash IS NULL OR EXISTS (SELECT 1 FROM jobs AS d WHERE d.spec_hash = "
      "j.needs_hash AND d.state = 2)) ORDER BY id LIMIT 1");
  if (!s.step()) {
    s.reset();
    touch_worker(owner, false);
    t.commit();
    leases_ended_.fetch_add(std::uint64_t(ended), std::memory_order_release);
    return std::nullopt;
  }
  Lease lease;
  lease.job_id = s.int64(0);
  lease.spec_json = s.text(1);
  lease.attempt = int(s.int64(2)) + 1;
  lease.initial_state_job = s.is_null(3) ? 0 : s.int64(3);
  s.reset();
  lease.token = random_token();
  const double t_now = now();
  lease.expires_at_s = t_now + options_.lease_s;
  Stmt& u = db_->cached(
      "UPDATE jobs SET state = 1, attempts = attempts + 1, lease_owner = ?2, lease_token = ?3, "
      "lease_expires_at_s = ?4, heartbeat_at_s = ?5, started_at_s = ?5, progress = 0 "
      "WHERE id = ?1 AND state = 0");
  u.bind(1, lease.job_id).bind(2, owner).bind(3, lease.token).bind(4, lease.expires_at_s);
  u.bind(5, t_now).run();
  if (db_->changes() != 1) throw Error(Code::kInternal, "claimed job changed under the write lock");
  touch_worker(owner, true);
  t.commit();
  leases_ended_.fetch_add(std::uint64_t(ended), std::memory_order_release);
  return lease;
}

HeartbeatReply Queue::heartbeat(const std::string& token, double fraction, const json& detail) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  Stmt& s = db_->cached(
      "SELECT id, cancel_requested, lease_owner FROM jobs WHERE lease_token = ? AND state = 1");
  s.bind(1, token);
  if (!s.step()) {
    s.reset();
    t.commit();
    return HeartbeatReply::kLost;
  }
  const std::int64_t id = s.int64(0);
  const bool cancel = s.int64(1) != 0;
  const std::string owner = s.text(2);
  s.reset();
  const double t_now = now();
  Stmt& u = db_->cached(
      "UPDATE jobs SET lease_expires_at_s = ?2, heartbeat_at_s = ?3, progress = ?4, "
      "progress_detail = ?5 WHERE id = ?1");
  u.bind(1, id).bind(2, t_now + options_.lease_s).bind(3, t_now);
  u.bind(4, std::clamp(fraction, 0.0, 1.0)).bind(5, dump_json(detail)).run();
  touch_worker(owner, false);
  t.commit();
  return cancel ? HeartbeatReply::kCancel : HeartbeatReply::kContinue;
}

std::optional<std::int64_t> Queue::lease_job(const std::string& token) {
  std::lock_guard lock(mutex_);
  Stmt& s = db_->cached("SELECT id FROM jobs WHERE lease_token = ? AND state = 1");
  s.bind(1, token);
  std::optional<std::int64_t> id;
  if (s.step()) id = s.int64(0);
  s.reset();
  return id;
}

bool Queue::complete(const std::string& token, const std::string& result_path,
                     const json& summary) {
  if (!summary.is_object()) {
    throw Error(Code::kInvalidInput,
                std::string("summary must be an object, got ") + summary.type_name(),
                Where{-1, -1, "", "/summary"});
  }
  for (auto it = summary.begin(); it != summary.end(); ++it) {
    if (!valid_metric_name(it.key())) {
      throw Error(Code::kInvalidInput,
                  "metric name \"" + it.key() +
                      "\" is not a valid column name ([A-Za-z_][A-Za-z0-9_]*, at most 128, not "
                      "job_id or sweep_id)",
                  Where{-1, -1, "", "/summary"});
    }
    if (it.value().is_object() || it.value().is_array()) {
      throw Error(Code::kInvalidInput,
                  "metric \"" + it.key() + "\" must be a number, string, bool or null",
                  Where{-1, -1, "", "/summary/" + it.key()});
    }
  }
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  Stmt& s = db_->cached(
      "SELECT id, sweep_id, params, spec_hash FROM jobs WHERE lease_token = ? AND state = 1");
  s.bind(1, token);
  if (!s.step()) {
    s.reset();
    t.commit();
    return false;
  }
  const std::int64_t id = s.int64(0);
  const std::int64_t sweep_id = s.is_null(1) ? 0 : s.int64(1);
  const json params = parse_or_null(s.text(2));
  const std::string hash = s.text(3);
  s.reset();
  const double t_now = now();
  Stmt& u = db_->cached(
      "UPDATE jobs SET state = 2, lease_token = NULL, lease_expires_at_s = NULL, progress = 1, "
      "result_path = ?2, summary = ?3, error_code = NULL, error_message = NULL, finished_at_s = ?4 "
      "WHERE id = ?1");
  u.bind(1, id).bind(2, result_path).bind(3, dump_json(summary)).bind(4, t_now).run();
  insert_summary_row(id, sweep_id, params, summary);
  // Queued twins (same hash, no rerun asked) become cache hits of this run.
  std::vector<std::tuple<std::int64_t, std::int64_t, json>> twins;
  {
    Stmt& q = db_->cached(
        "SELECT id, sweep_id, params FROM jobs WHERE spec_hash = ? AND state = 0 AND rerun = 0");
    q.bind(1, hash);
    while (q.step())
      twins.emplace_back(q.int64(0), q.is_null(1) ? 0 : q.int64(1), parse_or_null(q.text(2)));
    q.reset();
  }
  for (const auto& [twin, twin_sweep, twin_params] : twins) {
    Stmt& w = db_->cached(
        "UPDATE jobs SET state = 2, progress = 1, result_path = ?2, summary = ?3, "
        "cache_source_job = ?4, cache_note = ?5, finished_at_s = ?6 WHERE id = ?1");
    w.bind(1, twin).bind(2, result_path).bind(3, dump_json(summary)).bind(4, id);
    w.bind(5, "cache hit: job " + std::to_string(id) + " with the same spec hash succeeded");
    w.bind(6, t_now).run();
    insert_summary_row(twin, twin_sweep, twin_params, summary);
  }
  t.commit();
  return true;
}

bool Queue::fail(const std::string& token, const std::string& code, const std::string& message) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  Stmt& u = db_->cached(
      "UPDATE jobs SET state = ?2, lease_token = NULL, lease_expires_at_s = NULL, error_code = ?3, "
      "error_message = ?4, finished_at_s = ?5 WHERE lease_token = ?1 AND state = 1");
  const JobState state = code == "cancelled" ? JobState::kCancelled : JobState::kFailed;
  u.bind(1, token).bind(2, int(state)).bind(3, code).bind(4, message).bind(5, now()).run();
  const bool ok = db_->changes() == 1;
  if (ok) fail_orphaned_dependents();
  t.commit();
  return ok;
}

bool Queue::release(const std::string& token, const std::string& message) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  Stmt& u = db_->cached(
      "UPDATE jobs SET state = CASE WHEN cancel_requested = 1 THEN 4 ELSE 0 END, "
      "attempts = CASE WHEN cancel_requested = 1 THEN attempts ELSE MAX(attempts - 1, 0) END, "
      "lease_token = NULL, lease_owner = CASE WHEN cancel_requested = 1 THEN lease_owner END, "
      "lease_expires_at_s = NULL, progress = CASE WHEN cancel_requested = 1 THEN progress ELSE 0 "
      "END, progress_detail = NULL, error_code = CASE WHEN cancel_requested = 1 THEN 'cancelled' "
      "ELSE 'lease_released' END, error_message = ?2, finished_at_s = CASE WHEN "
      "cancel_requested = 1 THEN ?3 END WHERE lease_token = ?1 AND state = 1");
  u.bind(1, token).bind(2, message).bind(3, now()).run();
  const bool ok = db_->changes() == 1;
  t.commit();
  return ok;
}

std::optional<JobState> Queue::cancel_job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  const std::optional<JobState> found = state_of(id);
  if (!found) return std::nullopt;
  JobState state = *found;
  if (state == JobState::kQueued) {
    Stmt& u = db_->cached(
        "UPDATE jobs SET state = 4, error_code = 'cancelled', error_message = 'cancelled before "
        "it ran', finished_at_s = ?2 WHERE id = ?1");
    u.bind(1, id).bind(2, now()).run();
    state = JobState::kCancelled;
    fail_orphaned_dependents();
  } else if (state == JobState::kRunning) {
    Stmt& u = db_->cached("UPDATE jobs SET cancel_requested = 1 WHERE id = ?");
    u.bind(1, id).run();
  }
  t.commit();
  return state;
}

std::optional<JobState> Queue::retry_job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  const std::optional<JobState> found = state_of(id);
  if (!found) return std::nullopt;
  const JobState state = *found;
  if (state == JobState::kFailed || state == JobState::kCancelled) {
    Stmt& u = db_->cached(
        "UPDATE jobs SET state = 0, attempts = 0, cancel_requested = 0, lease_owner = NULL, "
        "lease_token = NULL, lease_expires_at_s = NULL, progress = 0, progress_detail = NULL, "
        "started_at_s = NULL, finished_at_s = NULL WHERE id = ?1 AND state IN (3, 4)");
    u.bind(1, id).run();
  }
  t.commit();
  return state;
}

std::optional<std::int64_t> Queue::cancel_sweep(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction t(*db_);
  Stmt& s = db_->cached("SELECT 1 FROM sweeps WHERE id = ?");
  s.bind(1, id);
  if (!s.step()) {
    s.reset();
    return std::nullopt;
  }
  s.reset();
  Stmt& q = db_->cached(
      "UPDATE jobs SET state = 4, error_code = 'cancelled', error_message = 'sweep cancelled "
      "before the job ran', finished_at_s = ?2 WHERE sweep_id = ?1 AND state = 0");
  q.bind(1, id).bind(2, now()).run();
  std::int64_t n = db_->changes();
  fail_orphaned_dependents();
  Stmt& r = db_->cached("UPDATE jobs SET cancel_requested = 1 WHERE sweep_id = ? AND state = 1");
  r.bind(1, id).run();
  n += db_->changes();
  t.commit();
  return n;
}

SummaryTable Queue::summary_table(std::int64_t sweep_id, std::int64_t after_job_id,
                                  std::int64_t limit) {
  std::lock_guard lock(mutex_);
  // One read transaction: the columns and the page see the same snapshot.
  Transaction t(*db_, Transaction::Kind::kDeferred);
  SummaryTable table;
  // Separate statements for a sweep and for the jobs alone, so both use summaries_by_sweep
  // (an OR of the two conditions would scan the table). The index holds (sweep_id, job_id):
  // a page is a range scan from after_job_id.
  const std::string of_sweep = sweep_id ? "sweep_id = ?1" : "sweep_id IS NULL AND ?1 = 0";
  Stmt s(*db_,
         "SELECT * FROM summaries WHERE " + of_sweep + " AND job_id > ?2 ORDER BY job_id LIMIT ?3");
  s.bind(1, sweep_id).bind(2, after_job_id).bind(3, limit < 0 ? std::int64_t(-1) : limit + 1);
  std::vector<std::vector<json>> page;
  while (s.step()) {
    std::vector<json> row;
    for (int c = 0; c < s.columns(); ++c) row.push_back(column_value(s, c));
    page.push_back(std::move(row));
  }
  if (limit >= 0 && std::int64_t(page.size()) > limit) {
    page.resize(std::size_t(limit));
    table.next_after = page.empty() ? after_job_id : page.back()[0].get<std::int64_t>();
  }
  // Keep job_id, the sweep's axes (in order) and the metrics any row of the sweep has; drop
  // sweep_id and the columns other sweeps added. A metric is in the table when one row of the
  // sweep has it (EXISTS stops at the first such row, so a metric every job reports costs one
  // index step, not a scan of the sweep).
  std::vector<std::string> axes;
  if (sweep_id) {
    Stmt a(*db_, "SELECT axes FROM sweeps WHERE id = ?");
    a.bind(1, sweep_id);
    if (a.step()) {
      for (const auto& p : parse_or_null(a.text(0))) axes.push_back(p.get<std::string>());
    }
  }
  const int n = s.columns();
  std::vector<int> keep = {0};
  for (const auto& axis : axes) {
    for (int c = 0; c < n; ++c) {
      if (s.column_name(c) == axis) keep.push_back(c);
    }
  }
  for (int c = 2; c < n; ++c) {
    const std::string name = s.column_name(c);
    if (name.empty() || name[0] == '/') continue;
    bool used = std::any_of(page.begin(), page.end(),
                            [&](const auto& row) { return !row[std::size_t(c)].is_null(); });
    if (!used) {
      Stmt e(*db_, "SELECT EXISTS (SELECT 1 FROM summaries WHERE " + of_sweep + " AND " +
                       quote_identifier(name) + " IS NOT NULL)");
      e.bind(1, sweep_id);
      used = e.step() && e.int64(0) != 0;
    }
    if (used) keep.push_back(c);
  }
  for (int c : keep) table.columns.push_back(s.column_name(c));
  for (const auto& row : page) {
    std::vector<json> out;
    for (int c : keep) out.push_back(row[std::size_t(c)]);
    table.rows.push_back(std::move(out));
  }
  t.commit();
  return table;
}

std::vector<WorkerRecord> Queue::workers() {
  std::lock_guard lock(mutex_);
  std::vector<WorkerRecord> out;
  Stmt& s = db_->cached(
      "SELECT w.name, w.last_seen_s, w.jobs_claimed, "
      "(SELECT MIN(j.id) FROM jobs AS j WHERE j.state = 1 AND j.lease_owner = w.name) "
      "FROM workers AS w WHERE w.last_seen_s >= ? ORDER BY w.name");
  s.bind(1, now() - 2 * options_.lease_s);
  while (s.step()) {
    WorkerRecord w;
    w.name = s.text(0);
    w.last_seen_s = s.real(1);
    w.jobs_claimed = s.int64(2);
    w.current_job = s.is_null(3) ? 0 : s.int64(3);
    out.push_back(std::move(w));
  }
  s.reset();
  return out;
}

QueueStats Queue::stats() {
  std::lock_guard lock(mutex_);
  Transaction t(*db_, Transaction::Kind::kDeferred);
  QueueStats st;
  {
    Stmt& s = db_->cached("SELECT state, COUNT(*) FROM jobs GROUP BY state");
    while (s.step()) {
      const int state = int(s.int64(0));
      if (state >= 0 && state < kJobStateCount) st.jobs_by_state[state] = s.int64(1);
    }
    s.reset();
  }
  {
    Stmt& s = db_->cached("SELECT COUNT(*) FROM workers WHERE last_seen_s >= ?");
    s.bind(1, now() - 2 * options_.lease_s);
    if (s.step()) st.workers_seen = s.int64(0);
    s.reset();
  }
  {
    Stmt& s = db_->cached(
        "SELECT finished_at_s - started_at_s FROM jobs WHERE state = 2 AND cache_source_job IS "
        "NULL AND started_at_s IS NOT NULL AND finished_at_s IS NOT NULL");
    while (s.step()) st.run_durations_s.push_back(s.real(0));
    s.reset();
  }
  {
    Stmt& s = db_->cached("SELECT COUNT(*) FROM sweeps");
    if (s.step()) st.sweeps = s.int64(0);
    s.reset();
  }
  t.commit();
  return st;
}

std::vector<std::int64_t> Queue::row_counts() {
  std::lock_guard lock(mutex_);
  std::vector<std::int64_t> out;
  for (const char* table : {"sweeps", "jobs", "summaries"}) {
    Stmt s(*db_, std::string("SELECT COUNT(*) FROM ") + table);
    out.push_back(s.step() ? s.int64(0) : -1);
  }
  return out;
}

}  // namespace magbrush
