#include "jobs/queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>

#include "jobs/spec_hash.h"
#include "temp_dir.h"

namespace magbrush {
namespace queue_test {

using nlohmann::json;
using testing::TempDir;

// A clock the test moves by hand, for lease expiry without waiting.
struct ManualClock {
  double t = 1000.0;
  std::function<double()> fn() {
    return [this] { return t; };
  }
};

QueueOptions options(ManualClock& clock, int max_attempts = 3) {
  QueueOptions o;
  o.clock = clock.fn();
  o.max_attempts = max_attempts;
  o.lease_s = 10.0;
  return o;
}

json spec(int seed) { return json{{"run", {{"seed", seed}}}}; }

TEST(Queue, FreshDatabaseIsAtLatestSchemaAndReopensWithData) {
  TempDir dir;
  {
    Queue q(dir.file("q.db"));
    EXPECT_EQ(q.schema_version(), Queue::schema_version_supported());
    q.submit_job(spec(1), false);
  }
  Queue q(dir.file("q.db"));
  EXPECT_EQ(q.schema_version(), Queue::schema_version_supported());
  ASSERT_TRUE(q.job(1).has_value());
  EXPECT_EQ(q.job(1)->spec, spec(1));
  EXPECT_EQ(q.job(1)->spec_hash, spec_hash(spec(1)));
}

TEST(Queue, DatabaseFromNewerSchemaIsRefused) {
  TempDir dir;
  { Queue q(dir.file("q.db")); }
  {
    Db db(dir.file("q.db"), 1000);
    db.exec("UPDATE schema_version SET version = 999");
  }
  try {
    Queue q(dir.file("q.db"));
    FAIL() << "opened a newer schema";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 999"), std::string::npos) << e.what();
  }
}

TEST(Queue, StatesArePersistedWithTheirDocumentedNumbers) {
  // The numbers are on disk: a renumbering would silently change old databases.
  EXPECT_EQ(int(JobState::kQueued), 0);
  EXPECT_EQ(int(JobState::kRunning), 1);
  EXPECT_EQ(int(JobState::kSucceeded), 2);
  EXPECT_EQ(int(JobState::kFailed), 3);
  EXPECT_EQ(int(JobState::kCancelled), 4);
  EXPECT_EQ(parse_state("cancelled"), JobState::kCancelled);
  EXPECT_FALSE(parse_state("done").has_value());
}

TEST(Queue, ClaimsOldestFirstAndNeverTheSameJobTwice) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  for (int i = 0; i < 3; ++i) q.submit_job(spec(i), false);
  auto a = q.claim("w1"), b = q.claim("w2"), c = q.claim("w1");
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(a->job_id, 1);
  EXPECT_EQ(b->job_id, 2);
  EXPECT_EQ(c->job_id, 3);
  EXPECT_NE(a->token, b->token);
  EXPECT_FALSE(q.claim("w3").has_value());
  EXPECT_EQ(q.job(2)->state, JobState::kRunning);
  EXPECT_EQ(q.job(2)->lease_owner, "w2");
  EXPECT_EQ(q.job(2)->attempts, 1);
}

// A job that starts from another's final state (/run/initial_state/settle_spec_hash).
json dependent_spec(int seed, const std::string& settle_hash) {
  return json{{"run", {{"seed", seed}, {"initial_state", {{"settle_spec_hash", settle_hash}}}}}};
}

TEST(Queue, JobWithAnInitialStateWaitsUntilTheJobThatProducesItSucceeded) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  const std::string settle_hash = spec_hash(spec(1));
  q.submit_job(spec(1), false);
  q.submit_job(dependent_spec(2, settle_hash), false);
  q.submit_job(spec(3), false);
  const auto settle = q.claim("w1");
  ASSERT_TRUE(settle);
  EXPECT_EQ(settle->job_id, 1);
  EXPECT_EQ(settle->initial_state_job, 0);
  const auto other = q.claim("w2");  // job 2 waits: the next runnable one is job 3
  ASSERT_TRUE(other);
  EXPECT_EQ(other->job_id, 3);
  EXPECT_FALSE(q.claim("w3").has_value());
  EXPECT_EQ(q.job(2)->state, JobState::kQueued);
  ASSERT_TRUE(q.complete(settle->token, "results/1.h5", json::object()));
  const auto dependent = q.claim("w3");
  ASSERT_TRUE(dependent);
  EXPECT_EQ(dependent->job_id, 2);
  EXPECT_EQ(dependent->initial_state_job, 1);  // whose result the worker fetches
}

TEST(Queue, JobWithAnInitialStateFailsWithTheReasonWhenItsProducerFails) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  q.submit_job(dependent_spec(2, spec_hash(spec(1))), false);
  const auto settle = q.claim("w1");
  ASSERT_TRUE(settle);
  ASSERT_TRUE(q.fail(settle->token, "non_finite", "non_finite at step 7: position"));
  const JobRecord j = *q.job(2);
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_EQ(j.error_code, "initial_state_failed");
  EXPECT_NE(j.error_message.find("job 1 failed: non_finite at step 7: position"), std::string::npos)
      << j.error_message;
  EXPECT_FALSE(q.claim("w2").has_value());
}

TEST(Queue, JobNamingAnInitialStateNoJobProducesFailsAtOnce) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  const SubmitOutcome out = q.submit_job(dependent_spec(2, std::string(64, 'a')), false);
  EXPECT_EQ(out.state, JobState::kFailed);
  const JobRecord j = *q.job(out.job_id);
  EXPECT_EQ(j.state, JobState::kFailed);
  EXPECT_EQ(j.error_code, "initial_state_failed");
  EXPECT_NE(j.error_message.find("no job with that spec hash was submitted"), std::string::npos);
}

TEST(Queue, ExpiredLeaseRequeuesThenFailsAfterMaxAttempts) {
  ManualClock clock;
  Queue q(":memory:", options(clock, 2));
  q.submit_job(spec(1), false);
  auto first = q.claim("w1");
  ASSERT_TRUE(first);
  clock.t += 9.0;  // within the 10 s lease
  EXPECT_EQ(q.expire_leases(), 0);
  clock.t += 2.0;
  EXPECT_EQ(q.expire_leases(), 1);
  EXPECT_EQ(q.job(1)->state, JobState::kQueued);
  EXPECT_EQ(q.job(1)->error_code, "lease_expired");
  // The old holder has lost it.
  EXPECT_EQ(q.heartbeat(first->token, 0.5, json::object()), HeartbeatReply::kLost);
  EXPECT_FALSE(q.complete(first->token, "x.h5", json::object()));
  auto second = q.claim("w2");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->attempt, 2);
  clock.t += 11.0;
  // claim() expires leases itself; attempt 2 of 2 -> failed with the reason.
  EXPECT_FALSE(q.claim("w3").has_value());
  const auto j = q.job(1);
  EXPECT_EQ(j->state, JobState::kFailed);
  EXPECT_EQ(j->error_code, "lease_expired");
  EXPECT_NE(j->error_message.find("no attempts left"), std::string::npos) << j->error_message;
}

TEST(Queue, HeartbeatExtendsLeaseStoresProgressAndDeliversCancel) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  auto lease = q.claim("w1");
  for (int i = 0; i < 3; ++i) {
    clock.t += 8.0;  // 24 s in all, more than one lease, each beat within one
    EXPECT_EQ(q.heartbeat(lease->token, 0.25 * (i + 1), json{{"phase", "warmup"}}),
              HeartbeatReply::kContinue);
    EXPECT_EQ(q.expire_leases(), 0);
  }
  EXPECT_DOUBLE_EQ(q.job(1)->progress, 0.75);
  EXPECT_EQ(q.job(1)->progress_detail["phase"], "warmup");
  EXPECT_EQ(q.cancel_job(1), JobState::kRunning);  // asked; it stops at the next beat
  EXPECT_EQ(q.heartbeat(lease->token, 0.8, json::object()), HeartbeatReply::kCancel);
  EXPECT_TRUE(q.fail(lease->token, "cancelled", "cancelled on request"));
  EXPECT_EQ(q.job(1)->state, JobState::kCancelled);
}

TEST(Queue, CancelOfQueuedJobIsImmediateAndFinishedJobStays) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  q.submit_job(spec(2), false);
  EXPECT_EQ(q.cancel_job(1), JobState::kCancelled);
  auto lease = q.claim("w");
  ASSERT_TRUE(lease);
  EXPECT_EQ(lease->job_id, 2);  // the cancelled job is not handed out
  ASSERT_TRUE(q.complete(lease->token, "r.h5", json{{"m", 1.0}}));
  EXPECT_EQ(q.cancel_job(2), JobState::kSucceeded);
  EXPECT_FALSE(q.cancel_job(99).has_value());
}

TEST(Queue, SucceededHashIsACacheHitUnlessRerun) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  const auto first = q.submit_job(spec(7), false);
  EXPECT_FALSE(first.cache_hit);
  EXPECT_NE(first.cache_note.find("no job with this spec hash has succeeded"), std::string::npos);
  auto lease = q.claim("w");
  ASSERT_TRUE(q.complete(lease->token, "/data/r1.h5", json{{"carriers_in_nip", 42.0}}));
  const auto again = q.submit_job(spec(7), false);
  EXPECT_TRUE(again.cache_hit);
  EXPECT_EQ(again.state, JobState::kSucceeded);
  EXPECT_EQ(again.cache_source_job, first.job_id);
  const auto j = q.job(again.job_id);
  EXPECT_EQ(j->result_path, "/data/r1.h5");
  EXPECT_EQ(j->summary["carriers_in_nip"], 42.0);
  // A hit of a hit names the job that ran, not the newer hit.
  const auto third = q.submit_job(spec(7), false);
  EXPECT_TRUE(third.cache_hit);
  EXPECT_EQ(third.cache_source_job, first.job_id);
  EXPECT_NE(third.cache_note.find("job " + std::to_string(first.job_id) + " already succeeded"),
            std::string::npos)
      << third.cache_note;
  const auto rerun = q.submit_job(spec(7), true);
  EXPECT_FALSE(rerun.cache_hit);
  EXPECT_EQ(rerun.cache_note, "not cached: rerun requested");
  EXPECT_EQ(q.job(rerun.job_id)->state, JobState::kQueued);
}

TEST(Queue, QueuedTwinWaitsForRunningJobThenReusesItsResult) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  auto lease = q.claim("w1");
  const auto twin = q.submit_job(spec(1), false);
  EXPECT_NE(twin.cache_note.find("is running"), std::string::npos) << twin.cache_note;
  q.submit_job(spec(2), false);
  auto other = q.claim("w2");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->job_id, 3);  // the twin is skipped: it would repeat job 1
  EXPECT_FALSE(q.claim("w3").has_value());
  ASSERT_TRUE(q.complete(lease->token, "r.h5", json{{"m", 2.0}}));
  const auto j = q.job(twin.job_id);
  EXPECT_EQ(j->state, JobState::kSucceeded);
  EXPECT_EQ(j->cache_source_job, 1);
  EXPECT_EQ(j->summary["m"], 2.0);
}

TEST(Queue, SummaryRowsHaveParameterAndMetricColumnsForPlainSql) {
  TempDir dir;
  ManualClock clock;
  Queue q(dir.file("q.db"), options(clock));
  const json sweep_json = json::parse(R"({"name": "s", "base": {"m": {"angle_deg": 0.0}},
    "axes": [{"pointer": "/m/angle_deg", "values": [-5.0, 5.0]}, {"pointer": "/k", "values": ["a"]}]})");
  const SweepSpec sweep = parse_sweep_spec(sweep_json);
  const auto jobs = expand_sweep(sweep, [](const json& s) { return s; });
  std::vector<SubmitOutcome> outcomes;
  const auto sweep_id = q.submit_sweep(sweep, sweep_json, jobs, false, &outcomes);
  ASSERT_EQ(outcomes.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    auto lease = q.claim("w");
    ASSERT_TRUE(
        q.complete(lease->token, "r.h5", json{{"carriers_in_nip", 10.0 * (i + 1)}, {"ok", true}}));
  }
  const SummaryTable t = q.summary_table(sweep_id);
  EXPECT_EQ(t.columns,
            (std::vector<std::string>{"job_id", "/m/angle_deg", "/k", "carriers_in_nip", "ok"}));
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[1][1], 5.0);
  EXPECT_EQ(t.rows[1][2], "a");
  EXPECT_EQ(t.rows[1][3], 20.0);
  // Plain SQL on the same file (a second connection, read only here).
  Db db(dir.file("q.db"), 1000);
  Stmt s(db, "SELECT carriers_in_nip FROM summaries WHERE sweep_id = ? AND \"/m/angle_deg\" > 0");
  s.bind(1, sweep_id);
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.real(0), 20.0);
  const auto r = q.sweep(sweep_id);
  EXPECT_EQ(r->counts[int(JobState::kSucceeded)], 2);
  EXPECT_DOUBLE_EQ(r->progress, 1.0);
}

TEST(Queue, SummaryPagesFollowTheCursorAndKeepTheSweepsColumns) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  const json sweep_json = json::parse(
      R"({"name": "s", "base": {}, "axes": [{"pointer": "/a", "values": [1, 2, 3, 4, 5]}]})");
  const SweepSpec sweep = parse_sweep_spec(sweep_json);
  const auto jobs = expand_sweep(sweep, [](const json& s) { return s; });
  const auto sweep_id = q.submit_sweep(sweep, sweep_json, jobs, false, nullptr);
  // A job alone with a metric of its own: not a column of the sweep's table.
  q.submit_job(spec(99), false);
  for (int i = 0; i < 6; ++i) {
    auto lease = q.claim("w");
    ASSERT_TRUE(lease);
    json summary{{"m", double(lease->job_id)}};
    if (lease->job_id == 5) summary["late"] = 1;  // only the last job of the sweep has it
    if (lease->job_id == 6) summary = json{{"other", 1}};
    ASSERT_TRUE(q.complete(lease->token, "r.h5", summary));
  }
  const SummaryTable all = q.summary_table(sweep_id);
  EXPECT_EQ(all.columns, (std::vector<std::string>{"job_id", "/a", "m", "late"}));
  ASSERT_EQ(all.rows.size(), 5u);
  EXPECT_EQ(all.next_after, 0);
  // Pages of 2: the same columns on every page (page 1 has no "late" value, still a column),
  // next_after the last job id of a page that has more after it, 0 on the last page.
  std::vector<std::vector<json>> rows;
  std::vector<std::int64_t> cursors;
  std::int64_t after = 0;
  do {
    const SummaryTable page = q.summary_table(sweep_id, after, 2);
    EXPECT_EQ(page.columns, all.columns);
    EXPECT_LE(page.rows.size(), 2u);
    rows.insert(rows.end(), page.rows.begin(), page.rows.end());
    after = page.next_after;
    cursors.push_back(after);
  } while (after != 0 && cursors.size() < 10);
  EXPECT_EQ(cursors, (std::vector<std::int64_t>{2, 4, 0}));
  EXPECT_EQ(rows, all.rows);
  EXPECT_TRUE(all.rows[0][3].is_null());
  EXPECT_EQ(all.rows[4][3], 1);
  // The jobs submitted alone (sweep 0) have their own columns.
  EXPECT_EQ(q.summary_table(0).columns, (std::vector<std::string>{"job_id", "other"}));
  // A page exactly at the end: no next page.
  EXPECT_EQ(q.summary_table(sweep_id, 4, 1).next_after, 0);
  EXPECT_EQ(q.summary_table(sweep_id, 3, 1).next_after, 4);
}

// Issue 14: the status of a 100,000-job sweep is never counted row by row. The counts the
// triggers keep equal a recount after every kind of state change, and the ETA's first start
// is an index step.
TEST(Queue, Issue14SweepCountsKeptByTriggersEqualARecount) {
  TempDir dir;
  ManualClock clock;
  Queue q(dir.file("q.db"), options(clock, 1));
  const json sweep_json = json::parse(
      R"({"name": "s", "base": {}, "axes": [{"pointer": "/a", "values": [1, 2, 3, 4, 5, 6]}]})");
  const SweepSpec sweep = parse_sweep_spec(sweep_json);
  const auto jobs = expand_sweep(sweep, [](const json& s) { return s; });
  const auto sweep_id = q.submit_sweep(sweep, sweep_json, jobs, false, nullptr);
  Db db(dir.file("q.db"), 1000);
  const auto expect_recount = [&](const char* when) {
    const auto r = q.sweep(sweep_id);
    ASSERT_TRUE(r);
    std::int64_t recount[kJobStateCount] = {};
    Stmt s(db, "SELECT state, COUNT(*) FROM jobs WHERE sweep_id = ? GROUP BY state");
    s.bind(1, sweep_id);
    while (s.step()) recount[s.int64(0)] = s.int64(1);
    for (int i = 0; i < kJobStateCount; ++i) EXPECT_EQ(r->counts[i], recount[i]) << when << i;
  };
  expect_recount("submitted");
  auto a = q.claim("w"), b = q.claim("w"), c = q.claim("w"), d = q.claim("w");
  ASSERT_TRUE(a && b && c && d);
  expect_recount("claimed");
  clock.t += 1.0;
  ASSERT_TRUE(q.complete(a->token, "r.h5", json{{"m", 1}}));
  ASSERT_TRUE(q.fail(b->token, "non_finite", "NaN"));
  q.cancel_job(c->job_id);
  ASSERT_EQ(q.heartbeat(c->token, 0.5, json()), HeartbeatReply::kCancel);
  ASSERT_TRUE(q.fail(c->token, "cancelled", "cancelled"));
  expect_recount("completed, failed, cancelled");
  clock.t += 100.0;  // d's lease expires; one attempt only: it fails
  EXPECT_EQ(q.expire_leases(), 1);
  q.cancel_sweep(sweep_id);
  expect_recount("expired, sweep cancelled");
  const auto r = q.sweep(sweep_id);
  EXPECT_EQ(r->counts[int(JobState::kSucceeded)], 1);
  EXPECT_EQ(r->counts[int(JobState::kFailed)], 2);
  EXPECT_EQ(r->counts[int(JobState::kCancelled)], 3);
  ASSERT_TRUE(r->eta_s);
  EXPECT_EQ(*r->eta_s, 0.0);
  Stmt plan(db,
            "EXPLAIN QUERY PLAN SELECT started_at_s FROM jobs WHERE sweep_id = 1 AND state = 2 "
            "AND cache_source_job IS NULL AND started_at_s IS NOT NULL ORDER BY started_at_s "
            "LIMIT 1");
  std::string detail;
  while (plan.step()) detail += plan.text(3) + "\n";
  EXPECT_NE(detail.find("COVERING INDEX jobs_by_sweep_run"), std::string::npos) << detail;
  EXPECT_EQ(detail.find("TEMP B-TREE"), std::string::npos) << detail;  // no sort: index order
}

TEST(Queue, SchemaVersionOneDatabaseGetsTheSweepIndexAndKeepsItsJobs) {
  TempDir dir;
  const json sweep_json =
      json::parse(R"({"name": "s", "base": {}, "axes": [{"pointer": "/a", "values": [1, 2]}]})");
  {
    Queue q(dir.file("q.db"));
    q.submit_job(spec(1), false);
    const SweepSpec sweep = parse_sweep_spec(sweep_json);
    q.submit_sweep(sweep, sweep_json, expand_sweep(sweep, [](const json& s) { return s; }), false,
                   nullptr);
    auto lease = q.claim("w");  // job 1, alone
    ASSERT_TRUE(q.complete(lease->token, "r.h5", json{{"m", 1}}));
    lease = q.claim("w");  // job 2, the sweep's first
    ASSERT_TRUE(q.complete(lease->token, "r.h5", json{{"m", 2}}));
  }
  {  // Back to version 1 as it was released: its index, its version number.
    Db db(dir.file("q.db"), 1000);
    db.exec(
        "DROP INDEX jobs_by_expiry; DROP TRIGGER jobs_count_insert; DROP TRIGGER "
        "jobs_count_update; DROP TRIGGER "
        "jobs_count_delete; DROP TABLE sweep_counts; DROP INDEX jobs_by_sweep_run; CREATE INDEX "
        "jobs_by_sweep ON jobs(sweep_id, state); DROP INDEX jobs_by_need; ALTER TABLE jobs DROP "
        "COLUMN needs_hash; UPDATE schema_version SET version = 1");
  }
  Queue q(dir.file("q.db"));
  EXPECT_EQ(q.schema_version(), Queue::schema_version_supported());
  EXPECT_EQ(q.job(1)->spec, spec(1));
  Db db(dir.file("q.db"), 1000);
  Stmt s(db, "SELECT name FROM sqlite_master WHERE type = 'index' AND name LIKE 'jobs_by_sweep%'");
  std::vector<std::string> names;
  while (s.step()) names.push_back(s.text(0));
  EXPECT_EQ(names, (std::vector<std::string>{"jobs_by_sweep_run"}));
  // The sweep's counts were filled from its jobs by the migration.
  const auto r = q.sweep(1);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->counts[int(JobState::kSucceeded)], 1);
  EXPECT_EQ(r->counts[int(JobState::kQueued)], 1);
  EXPECT_DOUBLE_EQ(r->progress, 0.5);
  ASSERT_TRUE(r->eta_s);
}

TEST(Queue, BadMetricNameIsRefusedAndChangesNothing) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  auto lease = q.claim("w");
  const auto before = q.row_counts();
  EXPECT_THROW(q.complete(lease->token, "r.h5", json{{"bad name; DROP TABLE jobs", 1.0}}), Error);
  EXPECT_THROW(q.complete(lease->token, "r.h5", json{{"job_id", 1.0}}), Error);
  EXPECT_EQ(q.row_counts(), before);
  EXPECT_EQ(q.job(1)->state, JobState::kRunning);
}

TEST(Queue, WorkerDeathReleasesItsLeasesAtOnce) {
  ManualClock clock;
  Queue q(":memory:", options(clock));
  q.submit_job(spec(1), false);
  q.claim("local-1");
  EXPECT_EQ(q.release_owner("local-1"), 1);
  EXPECT_EQ(q.job(1)->state, JobState::kQueued);
  EXPECT_NE(q.job(1)->error_message.find("died"), std::string::npos);
}

TEST(Queue, ConnectionsRacingForLeasesNeverShareAJob) {
  // Four connections to one file, two threads each: BEGIN IMMEDIATE serialises the claims
  // across connections, the mutex within one.
  TempDir dir;
  {
    Queue setup(dir.file("q.db"));
    for (int i = 0; i < 200; ++i) setup.submit_job(spec(i), false);
  }
  std::vector<std::unique_ptr<Queue>> queues;
  for (int i = 0; i < 4; ++i) queues.push_back(std::make_unique<Queue>(dir.file("q.db")));
  std::vector<std::vector<std::int64_t>> claimed(8);
  std::vector<std::thread> threads;
  for (int w = 0; w < 8; ++w) {
    threads.emplace_back([&, w] {
      Queue& q = *queues[w % 4];
      std::string name = "w";
      name += std::to_string(w);  // not "w" + ...: g++ 12 warns falsely (-Wrestrict)
      while (auto lease = q.claim(name)) {
        claimed[w].push_back(lease->job_id);
        if (!q.complete(lease->token, "r.h5", json::object())) claimed[w].push_back(-1);
      }
    });
  }
  for (auto& t : threads) t.join();
  std::multiset<std::int64_t> all;
  for (const auto& c : claimed) all.insert(c.begin(), c.end());
  EXPECT_EQ(all.size(), 200u);
  EXPECT_EQ(std::set<std::int64_t>(all.begin(), all.end()).size(), 200u);
  EXPECT_EQ(all.count(-1), 0u);
}

}  // namespace queue_test
}  // namespace magbrush
