// A full disk under the real executable: `magbrush run` into a tiny tmpfs ends with exit 3 and a
// message that says the file system is full (no crash, no partial file), and a worker whose
// work directory fills up records the job failed with that reason and carries on with the next
// job once space is back. Needs root to mount the tmpfs; skips otherwise.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "engine/io/small_tmpfs.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace disk_full_test {

using nlohmann::json;
using testing::eventually;
using testing::file_text;
using testing::Process;
using testing::ServeProcess;
using testing::SmallTmpfs;
using testing::TempDir;

// Smaller than the first writes of the tiny run (header, field map, first snapshot).
constexpr std::int64_t kFullBytes = 96 * 1024;

json tiny_spec(double duration_s) {
  json spec = testing::load_example("small.json");
  spec["run"]["warmup_s"] = 1e-4;
  spec["run"]["duration_s"] = duration_s;
  spec["outputs"]["snapshot_interval_s"] = 1e-4;
  spec["outputs"]["checkpoint_interval_s"] = 1e-4;
  return spec;
}

bool empty_dir(const std::string& dir) {
  return std::filesystem::directory_iterator(dir) == std::filesystem::directory_iterator();
}

TEST(DiskFullCli, RunOnAFullFileSystemExitsThreeSaysSoAndLeavesNothing) {
  SmallTmpfs out(kFullBytes);
  if (!out.mounted()) GTEST_SKIP() << out.why();
  TempDir dir;
  const std::string spec = dir.file("tiny.json");
  std::ofstream(spec) << tiny_spec(3e-4).dump();
  const std::string result = out.file("r.h5");
  const std::string log = dir.file("stderr.txt");
  Process p({MAGBRUSH_BINARY, "run", spec, "-o", result, "--threads", "1"}, {}, log);
  while (p.read_line(120.0)) {
  }
  const int status = p.wait(120.0);
  const std::string err = file_text(log);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << "\n" << err;
  EXPECT_EQ(WEXITSTATUS(status), 3) << err;
  EXPECT_NE(err.find("no space left on device"), std::string::npos) << err;
  EXPECT_NE(err.find("file system"), std::string::npos) << err;
  EXPECT_NE(err.find(result), std::string::npos) << err;
  EXPECT_TRUE(empty_dir(out.path())) << "a partial file was left in " << out.path();
}

TEST(DiskFullCli, WorkerRecordsTheJobFailedWithNoSpaceAndRunsTheNextOneOnceSpaceIsBack) {
  SmallTmpfs work(kFullBytes);
  if (!work.mounted()) GTEST_SKIP() << work.why();
  TempDir dir;
  ServeProcess serve(dir.path().string(), {"--workers", "0", "--heartbeat-s", "0.5"});
  ApiClient c(serve.url(), "");
  ASSERT_EQ(c.post("/jobs", tiny_spec(3e-4)).status, 201);
  Process worker({MAGBRUSH_BINARY, "worker", "--server", serve.url(), "--work-dir", work.path(),
                  "--max-jobs", "2", "--poll-s", "0.2"},
                 {}, dir.file("worker.log"));
  json job;
  ASSERT_TRUE(eventually(
      [&] {
        job = c.get("/jobs/1").json();
        return job["state"] == "failed";
      },
      120.0))
      << job.dump() << "\n"
      << file_text(dir.file("worker.log"));
  // Failed, not released: every worker of this results directory would find it full too.
  const std::string message = job["error"]["message"].get<std::string>();
  EXPECT_EQ(job["error"]["code"], "io");
  EXPECT_NE(message.find("no space left on device"), std::string::npos) << message;
  EXPECT_NE(message.find(work.path()), std::string::npos) << message;
  EXPECT_TRUE(empty_dir(work.path()));

  // Space comes back; the same worker process runs the next job to success.
  ASSERT_TRUE(work.resize(256 * 1024 * 1024));
  ASSERT_EQ(c.post("/jobs", tiny_spec(2e-4)).status, 201);
  ASSERT_TRUE(eventually([&] { return c.get("/jobs/2").json()["state"] == "succeeded"; }, 180.0))
      << c.get("/jobs/2").json().dump() << "\n"
      << file_text(dir.file("worker.log"));
  const int status = worker.wait(60.0);  // --max-jobs 2: it ends by itself
  ASSERT_TRUE(WIFEXITED(status)) << "worker killed by signal " << WTERMSIG(status) << "\n"
                                 << file_text(dir.file("worker.log"));
  EXPECT_EQ(WEXITSTATUS(status), 0) << file_text(dir.file("worker.log"));
}

}  // namespace disk_full_test
}  // namespace magbrush
