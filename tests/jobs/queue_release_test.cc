// Queue::release: a worker stopped from outside (SIGTERM) gives its lease back.
#include <gtest/gtest.h>

#include "jobs/queue.h"
#include "temp_dir.h"

namespace magbrush {
namespace queue_release_test {

using nlohmann::json;
using testing::TempDir;

json spec(int seed) { return json{{"run", {{"seed", seed}}}}; }

TEST(QueueRelease, JobIsQueuedAtOnceWithItsAttemptGivenBack) {
  TempDir dir;
  QueueOptions o;
  o.max_attempts = 1;  // an expiry would fail the job; a release must not
  o.lease_s = 3600.0;  // and the re-queue cannot be an expiry
  Queue q(dir.file("q.db"), o);
  q.submit_job(spec(1), false);
  const auto first = q.claim("w1");
  ASSERT_TRUE(first);
  EXPECT_EQ(first->attempt, 1);
  ASSERT_TRUE(q.release(first->token, "released: w1 stopped by SIGTERM"));
  const JobRecord j = *q.job(first->job_id);
  EXPECT_EQ(j.state, JobState::kQueued);
  EXPECT_EQ(j.attempts, 0);
  EXPECT_EQ(j.error_code, "lease_released");
  EXPECT_EQ(j.error_message, "released: w1 stopped by SIGTERM");
  EXPECT_TRUE(j.lease_owner.empty());
  EXPECT_FALSE(q.lease_job(first->token));
  // The released token is dead; the next claim gets the job as its first attempt again.
  EXPECT_FALSE(q.release(first->token, "again"));
  EXPECT_EQ(q.heartbeat(first->token, 0.5, json::object()), HeartbeatReply::kLost);
  const auto second = q.claim("w2");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->job_id, first->job_id);
  EXPECT_EQ(second->attempt, 1);
  EXPECT_TRUE(q.complete(second->token, "results/job-1.h5", json{{"m", 1.0}}));
  EXPECT_EQ(q.job(first->job_id)->state, JobState::kSucceeded);
}

TEST(QueueRelease, JobWithAPendingCancelIsCancelledNotQueued) {
  TempDir dir;
  Queue q(dir.file("q.db"));
  q.submit_job(spec(2), false);
  const auto lease = q.claim("w1");
  ASSERT_TRUE(lease);
  ASSERT_EQ(q.cancel_job(lease->job_id), JobState::kRunning);
  ASSERT_TRUE(q.release(lease->token, "released: w1 stopped"));
  const JobRecord j = *q.job(lease->job_id);
  EXPECT_EQ(j.state, JobState::kCancelled);
  EXPECT_EQ(j.error_code, "cancelled");
  EXPECT_GT(j.finished_at_s, 0.0);
  EXPECT_FALSE(q.claim("w2"));
}

TEST(QueueRelease, FinishedOrUnknownLeaseIsRefused) {
  TempDir dir;
  Queue q(dir.file("q.db"));
  q.submit_job(spec(3), false);
  const auto lease = q.claim("w1");
  ASSERT_TRUE(lease);
  ASSERT_TRUE(q.fail(lease->token, "non_finite", "NaN"));
  EXPECT_FALSE(q.release(lease->token, "late"));
  EXPECT_EQ(q.job(lease->job_id)->state, JobState::kFailed);
  EXPECT_FALSE(q.release("0123456789abcdef", "never issued"));
}

}  // namespace queue_release_test
}  // namespace magbrush
