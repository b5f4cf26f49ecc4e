// `magbrush serve` as a real process: a real SQLite file in a temp dir, a free loopback port,
// kill -9 of the server and of workers, and the CLI against it. Tests that need the engine
// (real workers running jobs) skip while this build has no `magbrush worker`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <thread>

#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace serve_test {

using nlohmann::json;
using testing::eventually;
using testing::ServeProcess;
using testing::TempDir;

const std::string kExamples = std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/";

json load_example(const std::string& name) {
  std::ifstream in(kExamples + name);
  return json::parse(in);
}

// Runs the CLI to completion; returns exit status and stdout.
std::pair<int, std::string> run_cli(std::vector<std::string> args,
                                    std::vector<std::string> env = {}) {
  args.insert(args.begin(), MAGBRUSH_BINARY);
  return testing::run_to_end(args, env, "/dev/null", 120.0);
}

// True when this build has `magbrush worker` (it needs the engine's run_job).
// The small scene cut to a fraction of a millisecond of simulated time: a real run of the
// engine that takes seconds, for the end-to-end tests.
json tiny_spec() {
  json spec = load_example("small.json");
  spec["run"]["warmup_s"] = 1e-4;
  spec["run"]["duration_s"] = 3e-4;
  spec["outputs"]["snapshot_interval_s"] = 1e-4;
  spec["outputs"]["checkpoint_interval_s"] = 1e-4;
  return spec;
}

json tiny_sweep() {
  json sweep = load_example("small-sweep.json");
  sweep["base"] = tiny_spec();
  return sweep;
}

bool have_worker_command() {
  const std::string help = run_cli({"--help"}).second;
  return help.find("\n  worker ") != std::string::npos;
}

TEST(ServeProcess, ServerKilledAndRestartedLosesNothingAndRunsNothingTwice) {
  TempDir dir;
  std::string lease;
  {
    ServeProcess serve(dir.path().string(), {"--workers", "0", "--lease-s", "30"});
    ApiClient c(serve.url(), "");
    ASSERT_EQ(c.post("/sweeps", load_example("small-sweep.json")).status, 201);
    const HttpReply claim = c.post("/leases", {{"worker", "remote-1"}});
    ASSERT_EQ(claim.status, 200) << claim.body;
    lease = claim.json()["lease"];
    ASSERT_EQ(c.post("/leases/" + lease + "/heartbeat", {{"fraction", 0.4}}).status, 200);
    serve.process().kill_now(SIGKILL);
  }
  ServeProcess serve(dir.path().string(), {"--workers", "0", "--lease-s", "30"});
  ApiClient c(serve.url(), "");
  const json s = c.get("/sweeps/1").json();
  EXPECT_EQ(s["job_count"], 3);
  EXPECT_EQ(s["counts"]["running"], 1);
  EXPECT_EQ(s["counts"]["queued"], 2);
  EXPECT_EQ(c.get("/jobs/1").json()["progress"], 0.4);
  // The remote worker carries on against the restarted server with its lease.
  ASSERT_EQ(c.post("/leases/" + lease + "/heartbeat", {{"fraction", 0.9}}).status, 200);
  const std::string placeholder = dir.file("placeholder.h5");  // what the server checks
  std::ofstream(placeholder, std::ios::binary) << std::string("\x89HDF\r\n\x1a\n\0 bytes", 15);
  ASSERT_EQ(c.put_file("/leases/" + lease + "/result", placeholder).status, 200);
  ASSERT_EQ(c.post("/leases/" + lease + "/complete", {{"summary", {{"m", 1.0}}}}).status, 200);
  const json job = c.get("/jobs/1").json();
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_EQ(job["attempts"], 1);
  // The next claim is job 2, not job 1 again.
  const HttpReply next = c.post("/leases", {{"worker", "remote-1"}});
  ASSERT_EQ(next.status, 200);
  EXPECT_EQ(next.json()["job_id"], 2);
  EXPECT_EQ(c.get("/jobs").json()["jobs"].size(), 3u);
}

TEST(ServeProcess, LeaseOfASilentWorkerExpiresAndTheJobIsRequeued) {
  TempDir dir;
  ServeProcess serve(dir.path().string(),
                     {"--workers", "0", "--lease-s", "1.5", "--heartbeat-s", "0.5"});
  ApiClient c(serve.url(), "");
  ASSERT_EQ(c.post("/jobs", load_example("small.json")).status, 201);
  ASSERT_EQ(c.post("/leases", {{"worker", "gone"}}).status, 200);
  EXPECT_TRUE(eventually([&] { return c.get("/jobs/1").json()["state"] == "queued"; }, 10.0));
  const json job = c.get("/jobs/1").json();
  EXPECT_EQ(job["error"]["code"], "lease_expired");
  EXPECT_EQ(job["attempts"], 1);
}

TEST(ServeProcess, CliSubmitStatusSummaryCancelAgainstALiveServer) {
  TempDir dir;
  ServeProcess serve(dir.path().string(), {"--workers", "0", "--token", "t0ken"});
  const std::vector<std::string> env = {"MAGBRUSH_TOKEN=t0ken"};
  auto [code, out] =
      run_cli({"submit", kExamples + "small-sweep.json", "--server", serve.url()}, env);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("sweep 1: 3 jobs (0 cache hits)"), std::string::npos) << out;
  std::tie(code, out) = run_cli({"status", "--server", serve.url()});
  EXPECT_EQ(code, 0);
  EXPECT_NE(out.find("small scene"), std::string::npos) << out;
  std::tie(code, out) = run_cli({"status", "1", "--server", serve.url()});
  EXPECT_EQ(code, 0);
  EXPECT_NE(out.find("queued"), std::string::npos) << out;
  std::tie(code, out) = run_cli({"summary", "1", "--csv", "--server", serve.url()});
  EXPECT_EQ(code, 0);
  EXPECT_EQ(out, "job_id,/magnets/counter_magnet/installed,/magnets/counter_magnet/angle_deg\r\n")
      << out;
  // Without the token the server refuses; with it the cancel goes through.
  std::tie(code, out) = run_cli({"cancel", "1", "--server", serve.url()});
  EXPECT_NE(code, 0);
  std::tie(code, out) = run_cli({"cancel", "1", "--server", serve.url()}, env);
  EXPECT_EQ(code, 0);
  EXPECT_NE(out.find("3 jobs cancelled"), std::string::npos) << out;
  // A bad spec: exit status 2 and the pointer in the message (on stderr; here just the status).
  const std::string bad = dir.file("bad.json");
  std::ofstream(bad) << R"({"base": {}, "axes": [{"pointer": "/run/dt_s", "values": [-1]}]})";
  std::tie(code, out) = run_cli({"submit", bad, "--server", serve.url()}, env);
  EXPECT_EQ(code, 2);
}

TEST(ServeProcess, SweepEndToEndWithRealWorkersGivesASummaryTable) {
  ASSERT_TRUE(have_worker_command()) << "magbrush --help lists no worker command";
  TempDir dir;
  ServeProcess serve(dir.path().string(), {"--workers", "2", "--heartbeat-s", "0.5"});
  const std::string sweep_file = dir.file("tiny-sweep.json");
  std::ofstream(sweep_file) << tiny_sweep().dump();
  auto [code, out] =
      run_cli({"submit", sweep_file, "--wait", "--poll-s", "0.5", "--server", serve.url()});
  ASSERT_EQ(code, 0) << out;
  ApiClient c(serve.url(), "");
  const json t = c.get("/summary?sweep=1").json();
  ASSERT_EQ(t["rows"].size(), 3u) << t.dump();
  EXPECT_GT(t["columns"].size(), 3u);  // job id, two axes, then metrics
  const HttpReply result = c.get("/jobs/1/result");
  ASSERT_EQ(result.status, 200);
  EXPECT_EQ(result.body.substr(1, 3), "HDF");  // the HDF5 signature \x89HDF
}

TEST(ServeProcess, WorkerKilledMidJobResumesFromItsCheckpointToTheSameResult) {
  ASSERT_TRUE(have_worker_command()) << "magbrush --help lists no worker command";
  TempDir dir;
  ServeProcess serve(dir.path().string(),
                     {"--workers", "1", "--heartbeat-s", "0.2", "--lease-s", "5"});
  ApiClient c(serve.url(), "");
  // Long enough to be killed between checkpoints (every 1e-4 s of 7e-4 s).
  json spec = tiny_spec();
  spec["run"]["duration_s"] = 6e-4;
  spec["run"]["progress_interval_s"] = 0.1;
  ASSERT_EQ(c.post("/jobs", spec).status, 201);
  json job;
  ASSERT_TRUE(eventually(
      [&] {
        job = c.get("/jobs/1").json();
        return job["state"] == "running" && job["progress"].is_number() &&
               job["progress"].get<double>() >= 0.4;
      },
      120.0))
      << job.dump();
  const auto workers = testing::children_of(serve.process().pid());
  ASSERT_EQ(workers.size(), 1u);
  kill(workers[0], SIGKILL);
  // The server sees its worker die, ends the lease, restarts the worker, which takes the job
  // up again from the dead worker's last checkpoint in the shared work directory.
  ASSERT_TRUE(eventually([&] { return c.get("/jobs/1").json()["state"] == "succeeded"; }, 300.0))
      << c.get("/jobs/1").body;
  const json first = c.get("/jobs/1").json();
  EXPECT_EQ(first["attempts"], 2);
  EXPECT_GT(first["summary"]["resumed_from_step"].get<std::int64_t>(), 0) << first.dump();
  // An undisturbed run of the same spec gives the same summary, bit for bit.
  auto r = c.post("/jobs?rerun=true", spec);
  ASSERT_EQ(r.status, 201);
  ASSERT_TRUE(eventually([&] { return c.get("/jobs/2").json()["state"] == "succeeded"; }, 300.0));
  json a = first["summary"], b = c.get("/jobs/2").json()["summary"];
  EXPECT_EQ(b["resumed_from_step"], 0);
  // Wall-clock measures differ between runs, and where the run started; every result equals.
  for (const char* not_a_result : {"wall_time_s", "steps_per_s", "resumed_from_step"}) {
    a.erase(not_a_result);
    b.erase(not_a_result);
  }
  EXPECT_GT(a.size(), 5u);
  EXPECT_EQ(a, b);
  // Nothing of either run (partial file, result, XDMF sidecar) is left in the work directory.
  EXPECT_TRUE(std::filesystem::is_empty(dir.path() / "data" / "work"));
}

TEST(ServeProcess, ServerKilledMidSweepWithRealWorkersFinishesEveryJobOnce) {
  ASSERT_TRUE(have_worker_command()) << "magbrush --help lists no worker command";
  TempDir dir;
  const std::vector<std::string> flags = {"--workers", "1",         "--heartbeat-s",
                                          "0.3",       "--lease-s", "3"};
  {
    ServeProcess serve(dir.path().string(), flags);
    ApiClient c(serve.url(), "");
    ASSERT_EQ(c.post("/sweeps", tiny_sweep()).status, 201);
    // Kill the server while the sweep is part done: one job finished, the next one running.
    ASSERT_TRUE(eventually(
        [&] {
          const json n = c.get("/sweeps/1").json()["counts"];
          return n["succeeded"] == 1 && n["running"] == 1;
        },
        120.0));
    serve.process().kill_now(SIGKILL);  // its worker gets SIGTERM and drops its run
  }
  ServeProcess serve(dir.path().string(), flags);
  ApiClient c(serve.url(), "");
  ASSERT_TRUE(eventually([&] { return c.get("/sweeps/1").json()["finished"] == true; }, 240.0))
      << c.get("/sweeps/1").body;
  const json s = c.get("/sweeps/1").json();
  EXPECT_EQ(s["counts"]["succeeded"], 3) << s.dump();
  const json jobs = c.get("/jobs?sweep=1").json()["jobs"];
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[0]["attempts"], 1);  // finished before the kill: not run again
  // Interrupted: run once more (or, if it finished in the moment before its worker stopped,
  // completed by that worker against the restarted server).
  EXPECT_GE(jobs[1]["attempts"].get<int>(), 1);
  EXPECT_LE(jobs[1]["attempts"].get<int>(), 2);
  EXPECT_EQ(jobs[2]["attempts"], 1);
  EXPECT_EQ(c.get("/summary?sweep=1").json()["rows"].size(), 3u);  // one row per job
  for (int id = 1; id <= 3; ++id)
    EXPECT_EQ(c.get("/jobs/" + std::to_string(id) + "/result").status, 200);
}

}  // namespace serve_test
}  // namespace magbrush
