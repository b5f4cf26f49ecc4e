// Issue 14, a full disk under the service: the server's data directory (results/, uploads/) on
// a size-limited tmpfs that the test mounts, real `magbrush serve` and `magbrush worker`
// processes. Jobs whose results do not fit fail with a clear "no space left on device" reason
// in the database (GET /jobs/{id}), no partial or truncated result is ever served, the
// database (on another file system) stays writable, and POST /jobs/{id}/retry runs them to
// success once space is back. With the database on the full file system too, requests fail
// with a clean error and the database is intact and usable once space is back.
// Needs root to mount the tmpfs; skips otherwise.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>

#include "engine/io/small_tmpfs.h"
#include "io/result_reader.h"
#include "jobs/example_specs.h"
#include "jobs/sqlite.h"
#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace disk_full_retry_test {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::eventually;
using testing::file_text;
using testing::Process;
using testing::ServeProcess;
using testing::SmallTmpfs;
using testing::TempDir;

constexpr const char* kToken = "disk-t0ken";

// A run of a few seconds whose result (about a megabyte) does not fit in the small tmpfs.
json small_run(int seed) {
  json spec = testing::load_example("small.json");
  spec["carriers"]["count"] = 60;
  spec["run"]["seed"] = seed;
  spec["run"]["warmup_s"] = 1e-5;
  spec["run"]["duration_s"] = 4e-5;
  spec["outputs"]["snapshot_interval_s"] = 1e-5;
  spec["outputs"]["observables_interval_s"] = 1e-6;
  spec["outputs"]["checkpoint_interval_s"] = 2e-5;
  return spec;
}

std::string integrity(const std::string& db_path) {
  Db db(db_path, 5000);
  Stmt s(db, "PRAGMA integrity_check");
  return s.step() ? s.text(0) : "no answer";
}

// Files below `dir`, recursively.
std::vector<std::string> files_below(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path().string());
  return out;
}

TEST(DiskFullRetry, ResultsDirectoryFullFailsJobsClearlyAndRetrySucceedsOnceSpaceIsBack) {
  SmallTmpfs data(128 * 1024);
  if (!data.mounted()) GTEST_SKIP() << data.why();
  TempDir dir;  // the database and the worker's work directory: another file system
  ServeProcess serve(dir.path().string(), {"--workers", "0", "--heartbeat-s", "0.3", "--data",
                                           data.path() + "/data", "--token", kToken});
  ApiClient c(serve.url(), kToken);
  ASSERT_EQ(c.post("/jobs", small_run(1)).status, 201);
  ASSERT_EQ(c.post("/jobs", small_run(2)).status, 201);
  Process worker({MAGBRUSH_BINARY, "worker", "--server", serve.url(), "--work-dir",
                  dir.file("work"), "--poll-s", "0.2"},
                 {std::string("MAGBRUSH_TOKEN=") + kToken}, dir.file("worker.log"));
  // While the jobs run and fail, their results are never served.
  int result_answers_200 = 0;
  ASSERT_TRUE(eventually(
      [&] {
        for (int id : {1, 2})
          result_answers_200 += c.get("/jobs/" + std::to_string(id) + "/result").status == 200;
        return c.get("/jobs/1").json()["state"] == "failed" &&
               c.get("/jobs/2").json()["state"] == "failed";
      },
      180.0))
      << c.get("/jobs/1").body << "\n"
      << file_text(dir.file("worker.log"));
  EXPECT_EQ(result_answers_200, 0);
  for (int id : {1, 2}) {
    const json job = c.get("/jobs/" + std::to_string(id)).json();
    const std::string message = job["error"]["message"].get<std::string>();
    EXPECT_EQ(job["error"]["code"], "io") << job.dump();
    EXPECT_NE(message.find("no space left on device"), std::string::npos) << message;
    EXPECT_NE(message.find("data directory"), std::string::npos) << message;
    EXPECT_EQ(job["attempts"], 1);  // failed at once, not re-run into the same full disk
    const HttpReply r = c.get("/jobs/" + std::to_string(id) + "/result");
    EXPECT_EQ(r.status, 409) << r.body;
    std::printf("job %d: %s: %s\n", id, job["state"].get<std::string>().c_str(), message.c_str());
  }
  // Nothing partial was kept on the full file system.
  EXPECT_EQ(files_below(data.path() + "/data"), std::vector<std::string>{});
  // The database, on another file system, takes writes as ever.
  const HttpReply third = c.post("/jobs", small_run(3));
  EXPECT_EQ(third.status, 201) << third.body;
  EXPECT_EQ(c.post("/jobs/3/cancel", json::object()).status, 200);
  EXPECT_EQ(integrity(dir.file("magbrush.db")), "ok");

  // A retry needs the token, refuses a job that has not failed, and runs a failed one again.
  EXPECT_EQ(ApiClient(serve.url(), "").post("/jobs/1/retry", json::object()).status, 401);
  ASSERT_TRUE(data.resize(256 * 1024 * 1024));
  for (int id : {1, 2}) {
    const HttpReply r = c.post("/jobs/" + std::to_string(id) + "/retry", json::object());
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.json()["was"], "failed");
  }
  EXPECT_EQ(c.post("/jobs/99/retry", json::object()).status, 404);
  ASSERT_TRUE(eventually(
      [&] {
        return c.get("/jobs/1").json()["state"] == "succeeded" &&
               c.get("/jobs/2").json()["state"] == "succeeded";
      },
      180.0))
      << c.get("/jobs/1").body << "\n"
      << file_text(dir.file("worker.log"));
  EXPECT_EQ(c.post("/jobs/1/retry", json::object()).status, 409);  // succeeded: nothing to retry
  for (int id : {1, 2}) {
    const json job = c.get("/jobs/" + std::to_string(id)).json();
    EXPECT_EQ(job["attempts"], 1) << job.dump();  // attempts start again at the retry
    EXPECT_TRUE(job["error"].is_null()) << job.dump();
    // The served file is the whole result: it opens, says complete, holds the job's summary.
    const std::string got = dir.file("got-" + std::to_string(id) + ".h5");
    ASSERT_EQ(c.download("/jobs/" + std::to_string(id) + "/result", got), 200);
    EXPECT_EQ(fs::file_size(got),
              fs::file_size(data.path() + "/data/results/job-" + std::to_string(id) + ".h5"));
    ResultReader reader(got);
    EXPECT_EQ(reader.status(), "complete");
    EXPECT_EQ(reader.summary()["carriers_in_nip_mean"], job["summary"]["carriers_in_nip_mean"]);
  }
  EXPECT_EQ(integrity(dir.file("magbrush.db")), "ok");
}

TEST(DiskFullRetry, DatabaseOnTheFullFileSystemFailsRequestsCleanlyAndStaysIntact) {
  SmallTmpfs disk(2 * 1024 * 1024);
  if (!disk.mounted()) GTEST_SKIP() << disk.why();
  const std::string db = disk.file("magbrush.db");
  const std::vector<std::string> flags = {"--workers", "0",      "--db",
                                          db,          "--data", disk.file("data")};
  TempDir dir;  // the server's log
  std::vector<std::int64_t> accepted;
  {
    ServeProcess serve(dir.path().string(), flags);
    ApiClient c(serve.url(), "");
    for (int seed = 1; seed <= 3; ++seed) {
      const HttpReply r = c.post("/jobs", small_run(seed));
      ASSERT_EQ(r.status, 201) << r.body;
      accepted.push_back(r.json()["id"].get<std::int64_t>());
    }
    // Fill the file system to the last byte.
    {
      std::ofstream filler(disk.file("filler"), std::ios::binary);
      const std::string block(64 * 1024, 'f');
      while (filler.write(block.data(), std::streamsize(block.size())) && filler.flush()) {
      }
    }
    {
      std::ofstream filler(disk.file("filler"), std::ios::binary | std::ios::app);
      while (filler.put('f') && filler.flush()) {
      }
    }
    // Submissions until one is refused (SQLite may still have a free page or two): each either
    // stored (201) or refused with a clean error that says why; the server keeps answering.
    int refused = 0;
    std::string why;
    for (int seed = 10; seed < 200 && refused == 0; ++seed) {
      const HttpReply r = c.post("/jobs", small_run(seed));
      if (r.status == 201) {
        accepted.push_back(r.json()["id"].get<std::int64_t>());
        continue;
      }
      ++refused;
      why = r.body;
      EXPECT_EQ(r.status, 500) << r.body;
      EXPECT_NE(r.body.find("full"), std::string::npos) << r.body;
    }
    EXPECT_EQ(refused, 1) << "the full file system never refused a submission";
    std::printf("database on the full file system: %s", why.c_str());
    EXPECT_EQ(c.get("/healthz").status, 200);
    EXPECT_EQ(c.get("/jobs/" + std::to_string(accepted[0])).status, 200);  // reads still work
    // Space comes back: writes work again without a restart.
    fs::remove(disk.file("filler"));
    const HttpReply after = c.post("/jobs", small_run(500));
    ASSERT_EQ(after.status, 201) << after.body;
    accepted.push_back(after.json()["id"].get<std::int64_t>());
    serve.process().kill_now(SIGKILL);
  }
  EXPECT_EQ(integrity(db), "ok");
  ServeProcess serve(dir.path().string(), flags);
  ApiClient c(serve.url(), "");
  for (const std::int64_t id : accepted)
    EXPECT_EQ(c.get("/jobs/" + std::to_string(id)).status, 200) << "accepted job " << id << " lost";
  EXPECT_EQ(c.get("/jobs").json()["jobs"].size(), accepted.size());
}

}  // namespace disk_full_retry_test
}  // namespace magbrush
