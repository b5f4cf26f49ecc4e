// Queue::retry_job: a failed or cancelled job goes back to the queue with its attempts reset
// (POST /jobs/{id}/retry); any other state is left as it is.
#include <gtest/gtest.h>

#include "jobs/queue.h"
#include "temp_dir.h"

namespace magbrush {
namespace queue_retry_test {

using nlohmann::json;
using testing::TempDir;

json spec(int seed) { return json{{"run", {{"seed", seed}}}}; }

TEST(QueueRetry, FailedJobIsQueuedAgainWithItsAttemptsResetAndRunsToSuccess) {
  TempDir dir;
  Queue q(dir.file("q.db"));
  const std::int64_t id = q.submit_job(spec(1), false).job_id;
  auto lease = q.claim("w");
  ASSERT_TRUE(lease);
  ASSERT_TRUE(q.fail(lease->token, "io", "no space left on device: ..."));
  ASSERT_EQ(q.job(id)->state, JobState::kFailed);

  EXPECT_EQ(q.retry_job(id), JobState::kFailed);  // the state it had
  JobRecord j = *q.job(id);
  EXPECT_EQ(j.state, JobState::kQueued);
  EXPECT_EQ(j.attempts, 0);
  EXPECT_EQ(j.finished_at_s, 0.0);
  EXPECT_EQ(j.error_code, "io");  // shown until it succeeds
  // The old lease stays dead; a new claim runs it.
  EXPECT_EQ(q.heartbeat(lease->token, 0.5, json::object()), HeartbeatReply::kLost);
  auto again = q.claim("w");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->job_id, id);
  EXPECT_EQ(again->attempt, 1);
  ASSERT_TRUE(q.complete(again->token, "results/job-1.h5", {{"m", 2.0}}));
  j = *q.job(id);
  EXPECT_EQ(j.state, JobState::kSucceeded);
  EXPECT_TRUE(j.error_code.empty());
  EXPECT_EQ(q.summary_table(0).rows.size(), 1u);
}

TEST(QueueRetry, OnlyFailedAndCancelledJobsChange) {
  TempDir dir;
  Queue q(dir.file("q.db"));
  const std::int64_t queued = q.submit_job(spec(1), false).job_id;
  const std::int64_t cancelled = q.submit_job(spec(2), false).job_id;
  ASSERT_EQ(q.cancel_job(cancelled), JobState::kCancelled);
  EXPECT_EQ(q.retry_job(queued), JobState::kQueued);
  EXPECT_EQ(q.retry_job(cancelled), JobState::kCancelled);
  EXPECT_EQ(q.job(cancelled)->state, JobState::kQueued);
  EXPECT_FALSE(q.job(cancelled)->cancel_requested);
  auto lease = q.claim("w");  // the oldest: `queued`
  ASSERT_TRUE(lease);
  EXPECT_EQ(q.retry_job(lease->job_id), JobState::kRunning);
  EXPECT_EQ(q.job(lease->job_id)->state, JobState::kRunning);
  EXPECT_EQ(q.job(lease->job_id)->attempts, 1);
  ASSERT_TRUE(q.complete(lease->token, "results/job-1.h5", {{"m", 1.0}}));
  EXPECT_EQ(q.retry_job(lease->job_id), JobState::kSucceeded);
  EXPECT_EQ(q.job(lease->job_id)->state, JobState::kSucceeded);
  EXPECT_FALSE(q.retry_job(999).has_value());
}

}  // namespace queue_retry_test
}  // namespace magbrush
