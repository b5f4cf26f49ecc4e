// SIGTERM to a real `magbrush worker` mid-job (what Slurm sends on scancel, preemption and at
// the time limit): the worker stops at a checkpoint, keeps its partial file, gives its lease back
// and exits 0; the job is queued again at once, not at the lease's expiry; a second worker
// resumes it from that checkpoint to the result of an undisturbed run, bit for bit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>

#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace worker_signal_test {

using nlohmann::json;
using testing::eventually;
using testing::Process;
using testing::ServeProcess;
using testing::TempDir;

// The small scene with 400 carriers for 1.5e-3 s of simulated time (30,000 steps: seconds on an
// idle core), a checkpoint every 1e-4 s: long enough to be stopped between checkpoints.
json stoppable_spec() {
  json spec = testing::load_example("small.json");
  spec["carriers"]["count"] = 400;
  spec["run"]["warmup_s"] = 1e-4;
  spec["run"]["duration_s"] = 1.5e-3;
  spec["run"]["progress_interval_s"] = 0.1;
  spec["outputs"]["snapshot_interval_s"] = 5e-4;
  spec["outputs"]["checkpoint_interval_s"] = 1e-4;
  return spec;
}

std::unique_ptr<Process> start_worker(const std::string& url, const TempDir& dir,
                                      const std::string& name, int max_jobs,
                                      const std::string& grace_s) {
  return std::make_unique<Process>(
      std::vector<std::string>{MAGBRUSH_BINARY, "worker", "--server", url, "--name", name,
                               "--max-jobs", std::to_string(max_jobs), "--poll-s", "0.2",
                               "--work-dir", dir.file("work"), "--stop-grace-s", grace_s},
      std::vector<std::string>{}, dir.file(name + ".log"));
}

// Wall-clock measures and where the run started differ between runs; every result is equal.
json results_of(json summary) {
  for (const char* not_a_result : {"wall_time_s", "steps_per_s", "resumed_from_step"}) {
    summary.erase(not_a_result);
  }
  return summary;
}

// grace_s "20": the worker runs on to the next scheduled checkpoint and writes it; "0": it stops
// at once and keeps the last checkpoint it wrote.
void sigterm_mid_job_resumes_elsewhere(const std::string& grace_s) {
  TempDir dir;
  // A lease of 120 s: a re-queue within seconds can only be the release.
  ServeProcess serve(dir.path().string(),
                     {"--workers", "0", "--heartbeat-s", "0.2", "--lease-s", "120"});
  ApiClient c(serve.url(), "");
  const json spec = stoppable_spec();
  ASSERT_EQ(c.post("/jobs", spec).status, 201);
  auto first = start_worker(serve.url(), dir, "first", 1, grace_s);
  json job;
  ASSERT_TRUE(eventually(
      [&] {
        job = c.get("/jobs/1").json();
        return job["state"] == "running" && job["progress"].get<double>() >= 0.3;
      },
      120.0))
      << job.dump();
  const double progress_at_signal = job["progress"].get<double>();
  const auto signalled = std::chrono::steady_clock::now();
  ::kill(first->pid(), SIGTERM);
  const int status = first->wait(60.0);
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
  ASSERT_TRUE(WIFEXITED(status)) << "the worker did not exit by itself";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_LT(stop_s, 25.0);  // within the grace and a step, far below Slurm's default KillWait
  std::printf("worker (--stop-grace-s %s) exited %.2f s after SIGTERM at progress %.2f\n",
              grace_s.c_str(), stop_s, progress_at_signal);
  // Queued again at once, the attempt given back, the release noted.
  job = c.get("/jobs/1").json();
  EXPECT_EQ(job["state"], "queued") << job.dump();
  EXPECT_EQ(job["attempts"], 0) << job.dump();
  EXPECT_EQ(job["error"]["code"], "lease_released") << job.dump();
  // The partial file with its checkpoint stays in the work directory for the next worker.
  bool partial = false;
  for (const auto& e : std::filesystem::directory_iterator(dir.file("work"))) {
    partial = partial || e.path().filename().string().rfind("magbrush-job-1.h5.tmp-", 0) == 0;
  }
  EXPECT_TRUE(partial);

  auto second = start_worker(serve.url(), dir, "second", 2, grace_s);
  ASSERT_TRUE(eventually([&] { return c.get("/jobs/1").json()["state"] == "succeeded"; }, 300.0))
      << c.get("/jobs/1").body;
  const json resumed = c.get("/jobs/1").json();
  EXPECT_EQ(resumed["attempts"], 1);
  const auto from_step = resumed["summary"]["resumed_from_step"].get<std::int64_t>();
  const auto steps = resumed["summary"]["steps"].get<std::int64_t>();
  EXPECT_GT(from_step, 0) << resumed.dump();
  if (grace_s != "0") {
    // The checkpoint written on the way out: at or after the progress seen at the signal.
    EXPECT_GE(double(from_step), progress_at_signal * double(steps) - 1.0) << resumed.dump();
  }
  // An undisturbed run of the same spec by the same worker: the same summary, bit for bit.
  ASSERT_EQ(c.post("/jobs?rerun=true", spec).status, 201);
  ASSERT_TRUE(eventually([&] { return c.get("/jobs/2").json()["state"] == "succeeded"; }, 300.0));
  const json undisturbed = c.get("/jobs/2").json()["summary"];
  EXPECT_EQ(undisturbed["resumed_from_step"], 0);
  EXPECT_GT(results_of(undisturbed).size(), 5u);
  EXPECT_EQ(results_of(resumed["summary"]), results_of(undisturbed));
  EXPECT_EQ(WEXITSTATUS(second->wait(30.0)), 0);
  EXPECT_TRUE(std::filesystem::is_empty(dir.file("work")));
}

TEST(WorkerSignal, SigtermRunsOnToTheNextCheckpointReleasesAndTheJobResumesElsewhere) {
  sigterm_mid_job_resumes_elsewhere("20");
}

TEST(WorkerSignal, SigtermWithNoGraceStopsAtOnceFromTheLastCheckpoint) {
  sigterm_mid_job_resumes_elsewhere("0");
}

}  // namespace worker_signal_test
}  // namespace magbrush
