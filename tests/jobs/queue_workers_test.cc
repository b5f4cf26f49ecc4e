// Queue::workers(): the workers the dashboard lists, with the job each holds.
#include <gtest/gtest.h>

#include "jobs/queue.h"

namespace magbrush {
namespace queue_workers_test {

using nlohmann::json;

TEST(QueueWorkers, ListsRecentWorkersWithTheirCurrentJob) {
  double now_s = 1000.0;
  QueueOptions o;
  o.clock = [&now_s] { return now_s; };
  o.lease_s = 10.0;
  Queue q(":memory:", o);
  EXPECT_TRUE(q.workers().empty());
  q.submit_job(json{{"run", {{"seed", 1}}}}, false);
  const auto lease = q.claim("w-busy");
  ASSERT_TRUE(lease);
  EXPECT_FALSE(q.claim("w-idle"));  // nothing left: seen, but holds no job
  auto w = q.workers();
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].name, "w-busy");
  EXPECT_EQ(w[0].current_job, lease->job_id);
  EXPECT_EQ(w[0].jobs_claimed, 1);
  EXPECT_EQ(w[1].name, "w-idle");
  EXPECT_EQ(w[1].current_job, 0);
  EXPECT_EQ(w[1].last_seen_s, 1000.0);
  // The job done, the worker is idle; heartbeats keep w-busy seen.
  ASSERT_TRUE(q.complete(lease->token, "results/job-1.h5", json{{"x", 1.0}}));
  EXPECT_EQ(q.workers()[0].current_job, 0);
  // Past two lease lengths without a claim or heartbeat a worker is no longer listed, as
  // stats().workers_seen counts.
  now_s += 2 * o.lease_s + 1.0;
  EXPECT_TRUE(q.workers().empty());
  EXPECT_EQ(q.stats().workers_seen, 0);
}

}  // namespace queue_workers_test
}  // namespace magbrush
