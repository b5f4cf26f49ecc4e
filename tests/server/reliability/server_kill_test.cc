// Issue 14, the server killed under load: the real `magbrush serve` process takes submissions
// from several threads and the worker protocol (claim, heartbeats, upload, complete) from
// several more, and is killed with SIGKILL a few times in the middle of it, each time
// restarted on the same database. After each kill: PRAGMA integrity_check is ok; at the end,
// every submission that was answered 2xx has all its jobs in the database, every completion
// that was answered 200 is a succeeded job, and no job was completed twice.
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "jobs/example_specs.h"
#include "jobs/sqlite.h"
#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace server_kill_test {

using nlohmann::json;
using testing::ServeProcess;
using testing::TempDir;

constexpr int kKills = 4;
constexpr int kSubmitters = 3;
constexpr int kWorkers = 3;

// What the clients were told, and the server's address (it changes at each restart).
struct Ledger {
  std::mutex mutex;
  std::string url;
  std::set<std::int64_t> accepted;        // job ids of submissions answered 2xx
  std::map<std::int64_t, int> completed;  // job id -> completions answered 200
  std::atomic<std::int64_t> submissions{0}, heartbeats{0}, refused_or_lost{0};
  std::atomic<bool> stop{false};

  std::string current_url() {
    std::lock_guard lock(mutex);
    return url;
  }
};

std::string integrity(const std::string& db_path) {
  Db db(db_path, 5000);
  Stmt s(db, "PRAGMA integrity_check");
  return s.step() ? s.text(0) : "no answer";
}

// Submits jobs (one alone, or a sweep of three) with distinct seeds until told to stop.
void submitter(Ledger& l, int index) {
  json spec = testing::load_example("small.json");
  std::int64_t seed = 1000000 * (index + 1);
  while (!l.stop) {
    try {
      ApiClient c(l.current_url(), "");
      const bool sweep = seed % 2 == 0;
      HttpReply r;
      if (sweep) {
        json s{{"name", "kill"},
               {"base", spec},
               {"axes", {{{"pointer", "/run/seed"}, {"values", {seed, seed + 1, seed + 2}}}}}};
        seed += 3;
        r = c.post("/sweeps", s);
      } else {
        spec["run"]["seed"] = seed++;
        r = c.post("/jobs", spec);
      }
      ++l.submissions;
      if (r.status / 100 != 2) continue;
      const json reply = r.json();
      std::lock_guard lock(l.mutex);
      if (sweep) {
        for (const auto& j : reply["jobs"]) l.accepted.insert(j["id"].get<std::int64_t>());
      } else {
        l.accepted.insert(reply["id"].get<std::int64_t>());
      }
    } catch (const std::exception&) {  // the server is down: try again
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

// Plays a worker over HTTP: claim, a few heartbeats, upload a placeholder, complete.
void protocol_worker(Ledger& l, int index, const std::string& placeholder) {
  const std::string name = "kill-worker-" + std::to_string(index);
  while (!l.stop) {
    try {
      ApiClient c(l.current_url(), "");
      const HttpReply claim = c.post("/leases", {{"worker", name}});
      if (claim.status != 200) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      const json lease = claim.json();
      const std::string base = "/leases/" + lease["lease"].get<std::string>();
      const std::int64_t job = lease["job_id"].get<std::int64_t>();
      bool lost = false;
      for (int k = 0; k < 5 && !lost; ++k) {
        lost = c.post(base + "/heartbeat", {{"fraction", 0.2 * k}}).status != 200;
        ++l.heartbeats;
      }
      if (lost || c.put_file(base + "/result", placeholder).status != 200) {
        ++l.refused_or_lost;
        continue;
      }
      const HttpReply done = c.post(base + "/complete", {{"summary", {{"m", double(job)}}}});
      if (done.status == 200) {
        std::lock_guard lock(l.mutex);
        ++l.completed[job];
      } else {
        ++l.refused_or_lost;
      }
    } catch (const std::exception&) {  // the server is down mid-exchange: a new claim later
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

TEST(ServerKill, KilledUnderSubmissionAndHeartbeatTrafficLosesNothingAndRunsNothingTwice) {
  TempDir dir;
  const std::string db = dir.file("magbrush.db");
  const std::string placeholder = dir.file("placeholder.h5");  // what the server checks
  std::ofstream(placeholder, std::ios::binary) << std::string("\x89HDF\r\n\x1a\n\0 result", 16);
  const std::vector<std::string> flags = {"--workers",     "0",  "--lease-s", "2",
                                          "--heartbeat-s", "0.5"};
  Ledger l;
  auto serve = std::make_unique<ServeProcess>(dir.path().string(), flags);
  l.url = serve->url();
  std::vector<std::thread> threads;
  for (int i = 0; i < kSubmitters; ++i) threads.emplace_back(submitter, std::ref(l), i);
  for (int i = 0; i < kWorkers; ++i)
    threads.emplace_back(protocol_worker, std::ref(l), i, placeholder);
  std::vector<std::string> checks;
  for (int kill = 0; kill < kKills; ++kill) {
    // Let traffic build up, then kill in the middle of it.
    const std::int64_t before = l.submissions + l.heartbeats;
    testing::eventually([&] { return l.submissions + l.heartbeats > before + 150; }, 30.0);
    serve->process().kill_now(SIGKILL);
    checks.push_back(integrity(db));
    EXPECT_EQ(checks.back(), "ok") << "after kill " << kill + 1;
    serve = std::make_unique<ServeProcess>(dir.path().string(), flags);
    std::lock_guard lock(l.mutex);
    l.url = serve->url();
  }
  const std::int64_t before = l.submissions + l.heartbeats;
  testing::eventually([&] { return l.submissions + l.heartbeats > before + 100; }, 30.0);
  l.stop = true;
  for (auto& t : threads) t.join();

  ApiClient c(serve->url(), "");
  std::int64_t lost = 0, not_succeeded = 0;
  for (const std::int64_t id : l.accepted)
    lost += c.get("/jobs/" + std::to_string(id)).status != 200;
  int twice = 0;
  for (const auto& [job, n] : l.completed) {
    twice += n > 1;
    const json j = c.get("/jobs/" + std::to_string(job)).json();
    not_succeeded += j["state"] != "succeeded";
    EXPECT_EQ(j["summary"]["m"], double(job)) << j.dump();
  }
  EXPECT_EQ(lost, 0) << "accepted jobs missing after the kills";
  EXPECT_EQ(twice, 0) << "jobs completed twice";
  EXPECT_EQ(not_succeeded, 0) << "acknowledged completions missing after the kills";
  EXPECT_GT(l.accepted.size(), 20u);
  EXPECT_GT(l.completed.size(), 10u);
  serve->process().kill_now(SIGKILL);
  EXPECT_EQ(integrity(db), "ok");
  std::printf(
      "server kill: %d kills under load; %lld submissions (%zu jobs accepted, %lld lost), %lld "
      "heartbeats, %zu completions acknowledged (%d twice, %lld not in the database), %lld "
      "leases lost or refused; integrity_check after each kill: %s\n",
      kKills, (long long)l.submissions.load(), l.accepted.size(), (long long)lost,
      (long long)l.heartbeats.load(), l.completed.size(), twice, (long long)not_succeeded,
      (long long)l.refused_or_lost.load(),
      [&] {
        std::string s;
        for (const auto& x : checks) s += (s.empty() ? "" : ", ") + x;
        return s;
      }()
          .c_str());
}

}  // namespace server_kill_test
}  // namespace magbrush
