// The HTTP API in process: a real server on a free loopback port, a real SQLite file in a
// temp dir, real HTTP clients, the real job-spec parser. Workers are played by HTTP clients
// here (the worker protocol without running the engine); serve_test.cc runs real workers.
#include "server/http/api.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <thread>

#include "jobs/canonical_spec.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/http_server.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace api_test {

using nlohmann::json;
using testing::load_example;
using testing::TempDir;

// A placeholder result for the protocol tests: the HDF5 signature and a superblock version (what
// the server checks of an upload), then bytes that are no HDF5 file.
const std::string kHdf5Bytes("\x89HDF\r\n\x1a\n\0placeholder", 20);

class ApiTest : public ::testing::Test {
 protected:
  void start(const std::string& token = "", std::size_t max_body = 1 << 20,
             std::size_t max_jobs = 1000) {
    queue_ = std::make_unique<Queue>(dir_.file("magbrush.db"));
    ApiOptions o = testing::test_api_options(dir_);
    o.token = token;
    o.max_body_bytes = max_body;
    o.max_sweep_jobs = max_jobs;
    ListenOptions l;
    l.port = 0;
    server_ = std::make_unique<ApiServer>(*queue_, o, l);
    server_->start();
    token_ = token;
  }
  void TearDown() override {
    if (server_) server_->stop();
  }
  httplib::Client client(const std::string& token = "") {
    httplib::Client c("127.0.0.1", server_->port());
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
  httplib::Result post(const std::string& path, const std::string& body, const std::string& token) {
    return client(token).Post(("/api/v1" + path).c_str(), body, "application/json");
  }
  httplib::Result post(const std::string& path, const json& body) {
    return post(path, body.dump(), token_);
  }
  httplib::Result get(const std::string& path) { return client().Get(("/api/v1" + path).c_str()); }
  static json body(const httplib::Result& r) { return json::parse(r->body); }

  // A sweep of n jobs over the run seed of the small scene: n distinct specs.
  static json seed_sweep(int n) {
    return json{
        {"name", "seeds"},
        {"base", load_example("small.json")},
        {"axes",
         {{{"pointer", "/run/seed"}, {"range", {{"start", 1}, {"stop", n}, {"step", 1}}}}}}};
  }

  TempDir dir_;
  std::unique_ptr<Queue> queue_;
  std::unique_ptr<ApiServer> server_;
  std::string token_;
};

TEST_F(ApiTest, HealthzAndPrometheusMetrics) {
  start();
  auto h = get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(body(h)["status"], "ok");
  ASSERT_EQ(post("/jobs", load_example("small.json"))->status, 201);
  auto m = get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->status, 200);
  EXPECT_NE(m->get_header_value("Content-Type").find("text/plain"), std::string::npos);
  EXPECT_NE(m->body.find("magbrush_jobs{state=\"queued\"} 1\n"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("# TYPE magbrush_job_duration_seconds histogram"), std::string::npos);
  EXPECT_NE(m->body.find("magbrush_workers 0\n"), std::string::npos);
}

TEST_F(ApiTest, SubmitJobGives201WithCacheNoteAndTheCanonicalSpec) {
  start();
  auto r = post("/jobs", load_example("small.json"));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json created = body(r);
  EXPECT_EQ(created["state"], "queued");
  EXPECT_FALSE(created["cache"]["hit"].get<bool>());
  EXPECT_EQ(created["spec_hash"].get<std::string>().size(), 64u);
  auto j = get("/jobs/" + std::to_string(created["id"].get<int>()));
  ASSERT_EQ(j->status, 200);
  EXPECT_EQ(body(j)["spec"], canonical_job_spec(load_example("small.json")));
  EXPECT_EQ(body(j)["state"], "queued");
}

TEST_F(ApiTest, SweepSubmissionListsJobsWithTheirParametersAndCounts) {
  start();
  auto r = post("/sweeps", load_example("small-sweep.json"));
  ASSERT_EQ(r->status, 201) << r->body;
  const json created = body(r);
  EXPECT_EQ(created["job_count"], 3);
  const std::string id = std::to_string(created["id"].get<int>());
  auto s = get("/sweeps/" + id);
  ASSERT_EQ(s->status, 200);
  EXPECT_EQ(body(s)["counts"]["queued"], 3);
  EXPECT_EQ(
      body(s)["axes"],
      json::parse(R"(["/magnets/counter_magnet/installed", "/magnets/counter_magnet/angle_deg"])"));
  auto jobs = get("/jobs?sweep=" + id + "&state=queued");
  ASSERT_EQ(jobs->status, 200);
  ASSERT_EQ(body(jobs)["jobs"].size(), 3u);
  EXPECT_EQ(body(jobs)["jobs"][1]["params"]["/magnets/counter_magnet/angle_deg"], -5.0);
  EXPECT_EQ(body(get("/jobs?sweep=" + id + "&state=running"))["jobs"].size(), 0u);
  EXPECT_EQ(body(get("/sweeps"))["sweeps"].size(), 1u);
}

TEST_F(ApiTest, BadInputGets4xxWithPointerAndLeavesTheDatabaseUnchanged) {
  start("", 64 << 10, 100);
  ASSERT_EQ(post("/sweeps", load_example("small-sweep.json"))->status, 201);
  const auto before = queue_->row_counts();
  struct Case {
    std::string path, body;
    int status;
    std::string code, pointer;
  };
  json wrong_type = load_example("small.json");
  wrong_type["carriers"]["count"] = "many";
  json out_of_range = load_example("small.json");
  out_of_range["run"]["dt_s"] = -1.0;
  json unknown = load_example("small.json");
  unknown["run"]["speed_of_light"] = 1;
  json bad_axis = load_example("small-sweep.json");
  bad_axis["axes"][1]["values"][0] = "north";
  const std::vector<Case> cases = {
      {"/jobs", "{\"run\": ", 400, "malformed_json", ""},
      {"/jobs", "", 400, "malformed_json", ""},
      {"/jobs", wrong_type.dump(), 422, "invalid_spec", "/carriers/count"},
      {"/jobs", out_of_range.dump(), 422, "invalid_spec", "/run/dt_s"},
      {"/jobs", unknown.dump(), 422, "invalid_spec", "/run/speed_of_light"},
      {"/jobs", "[1, 2]", 422, "invalid_spec", ""},
      {"/sweeps", bad_axis.dump(), 422, "invalid_spec", "/axes/1/values/0"},
      {"/sweeps", json{{"base", json::object()}, {"axes", json::array()}}.dump(), 422,
       "invalid_spec", "/axes"},
      {"/sweeps", seed_sweep(101).dump(), 413, "sweep_too_large", "/axes/0/range"},
      {"/jobs", std::string(100 << 10, ' '), 413, "body_too_large", ""},
      {"/leases", "{}", 422, "invalid_request", "/worker"},
  };
  for (const auto& c : cases) {
    auto r = post(c.path, c.body, "");
    ASSERT_TRUE(r) << c.path << " " << c.body.substr(0, 40);
    EXPECT_EQ(r->status, c.status) << c.body.substr(0, 60) << " -> " << r->body;
    const json e = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(e.contains("error")) << r->body;
    EXPECT_EQ(e["error"]["code"], c.code) << r->body;
    if (!c.pointer.empty()) {
      EXPECT_EQ(e["error"]["pointer"], c.pointer) << r->body;
    }
    EXPECT_FALSE(e["error"]["message"].get<std::string>().empty());
  }
  EXPECT_EQ(get("/jobs?state=done")->status, 400);
  EXPECT_EQ(get("/jobs/99")->status, 404);
  EXPECT_EQ(get("/sweeps/99")->status, 404);
  EXPECT_EQ(get("/summary")->status, 400);
  EXPECT_EQ(get("/nothing/here")->status, 404);
  EXPECT_EQ(json::parse(get("/nothing/here")->body)["error"]["code"], "not_found");
  EXPECT_EQ(queue_->row_counts(), before);
}

TEST_F(ApiTest, TokenIsRequiredForMutationsAndWorkersButNotForReads) {
  start("s3cret");
  const std::string spec = load_example("small.json").dump();
  const auto before = queue_->row_counts();
  auto none = post("/jobs", spec, "");
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(json::parse(none->body)["error"]["code"], "unauthorized");
  EXPECT_EQ(post("/jobs", spec, "wrong")->status, 401);
  EXPECT_EQ(post("/leases", "{\"worker\": \"w\"}", "")->status, 401);
  EXPECT_EQ(post("/jobs/1/cancel", "", "")->status, 401);
  EXPECT_EQ(queue_->row_counts(), before);
  EXPECT_EQ(post("/jobs", spec, "s3cret")->status, 201);
  EXPECT_EQ(get("/jobs/1")->status, 200);
  EXPECT_EQ(get("/healthz")->status, 200);
}

TEST_F(ApiTest, WorkerProtocolCarriesProgressUploadAndSummary) {
  // Protocol only: the uploaded bytes are a placeholder, not an engine result.
  start();
  ASSERT_EQ(post("/sweeps", load_example("small-sweep.json"))->status, 201);
  auto lease_r = post("/leases", json{{"worker", "test-worker"}});
  ASSERT_EQ(lease_r->status, 200) << lease_r->body;
  const json lease = body(lease_r);
  const std::string base = "/leases/" + lease["lease"].get<std::string>();
  EXPECT_EQ(lease["spec"], queue_->job(lease["job_id"])->spec);
  auto hb = post(base + "/heartbeat",
                 json{{"fraction", 0.5}, {"phase", "statistics"}, {"simulated_time_s", 0.001}});
  ASSERT_EQ(hb->status, 200);
  EXPECT_FALSE(body(hb)["cancel"].get<bool>());
  EXPECT_EQ(body(get("/jobs/1"))["progress"], 0.5);
  EXPECT_EQ(body(get("/jobs/1"))["progress_detail"]["phase"], "statistics");
  // Completing before uploading is refused.
  EXPECT_EQ(post(base + "/complete", json{{"summary", json::object()}})->status, 409);
  // The HDF5 signature and superblock version first: the server refuses anything else.
  const std::string bytes =
      std::string("\x89HDF\r\n\x1a\n\0placeholder\0\x01\x02", 23) + std::string(300000, 'x');
  auto up = client().Put(("/api/v1" + base + "/result").c_str(), bytes, "application/x-hdf5");
  ASSERT_EQ(up->status, 200) << up->body;
  auto done =
      post(base + "/complete", json{{"summary", {{"carriers_in_nip", 12.5}, {"contacts", 3}}}});
  ASSERT_EQ(done->status, 200) << done->body;
  const json job = body(get("/jobs/1"));
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_EQ(job["summary"]["carriers_in_nip"], 12.5);
  auto result = get("/jobs/1/result");
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->body, bytes);
  EXPECT_EQ(get("/jobs/2/result")->status, 409);  // still queued
  // The lease is over: heartbeats and completions are refused.
  EXPECT_EQ(post(base + "/heartbeat", json{{"fraction", 1.0}})->status, 409);
  // Summary table as JSON and CSV.
  const json table = body(get("/summary?sweep=1"));
  EXPECT_EQ(table["columns"], json::parse(R"(["job_id", "/magnets/counter_magnet/installed",
      "/magnets/counter_magnet/angle_deg", "carriers_in_nip", "contacts"])"));
  ASSERT_EQ(table["rows"].size(), 1u);
  EXPECT_EQ(table["rows"][0][0], 1);
  EXPECT_EQ(table["rows"][0][1], 0);  // false, as SQL stores it
  auto csv = get("/summary?sweep=1&format=csv");
  EXPECT_EQ(csv->body,
            "job_id,/magnets/counter_magnet/installed,/magnets/counter_magnet/angle_deg,"
            "carriers_in_nip,contacts\r\n1,0,0.0,12.5,3\r\n");
  EXPECT_EQ(get("/summary?sweep=1&format=xml")->status, 400);
  // Pages: one row, so no next page; after it, none; a limit out of 1..10000 refused.
  EXPECT_TRUE(table["next_after"].is_null());
  EXPECT_EQ(table["limit"], 1000);
  const json rest = body(get("/summary?sweep=1&after=1"));
  EXPECT_EQ(rest["columns"], table["columns"]);
  EXPECT_TRUE(rest["rows"].empty());
  EXPECT_EQ(get("/summary?sweep=1&limit=0")->status, 400);
  EXPECT_EQ(get("/summary?sweep=1&limit=10001")->status, 400);
  EXPECT_EQ(get("/summary?sweep=99")->status, 404);
  // A failure keeps its code and message.
  const json second = body(post("/leases", json{{"worker", "test-worker"}}));
  ASSERT_EQ(post("/leases/" + second["lease"].get<std::string>() + "/fail",
                 json{{"code", "non_finite"}, {"message", "NaN in contact force at step 12"}})
                ->status,
            200);
  const json failed = body(get("/jobs/" + std::to_string(second["job_id"].get<int>())));
  EXPECT_EQ(failed["state"], "failed");
  EXPECT_EQ(failed["error"]["code"], "non_finite");
}

TEST_F(ApiTest, ResubmittingASucceededSpecIsACacheHitUnlessRerun) {
  start();
  ASSERT_EQ(post("/jobs", load_example("small.json"))->status, 201);
  const json lease = body(post("/leases", json{{"worker", "w"}}));
  const std::string base = "/leases/" + lease["lease"].get<std::string>();
  ASSERT_EQ(client()
                .Put(("/api/v1" + base + "/result").c_str(), kHdf5Bytes, "application/x-hdf5")
                ->status,
            200);
  ASSERT_EQ(post(base + "/complete", json{{"summary", {{"m", 1.0}}}})->status, 200);
  // The same spec with numbers written differently.
  json again = load_example("small.json");
  again["run"]["duration_s"] = json::parse("3.0e-3");
  ASSERT_EQ(again["run"]["duration_s"], load_example("small.json")["run"]["duration_s"]);
  const json hit = body(post("/jobs", again));
  EXPECT_TRUE(hit["cache"]["hit"].get<bool>());
  EXPECT_EQ(hit["cache"]["source_job"], 1);
  EXPECT_EQ(hit["state"], "succeeded");
  EXPECT_EQ(get("/jobs/" + std::to_string(hit["id"].get<int>()) + "/result")->body, kHdf5Bytes);
  auto rerun = client().Post("/api/v1/jobs?rerun=true", again.dump(), "application/json");
  EXPECT_FALSE(body(rerun)["cache"]["hit"].get<bool>());
  EXPECT_EQ(body(rerun)["cache"]["note"], "not cached: rerun requested");
}

TEST_F(ApiTest, CancelOfRunningJobArrivesInTheHeartbeatReply) {
  start();
  ASSERT_EQ(post("/sweeps", seed_sweep(3))->status, 201);
  const json lease = body(post("/leases", json{{"worker", "w"}}));
  auto c = post("/sweeps/1/cancel", json::object());
  ASSERT_EQ(c->status, 200);
  EXPECT_EQ(body(c)["jobs_cancelled"], 3);
  EXPECT_EQ(body(get("/jobs/2"))["state"], "cancelled");
  const std::string base = "/leases/" + lease["lease"].get<std::string>();
  EXPECT_TRUE(body(post(base + "/heartbeat", json{{"fraction", 0.1}}))["cancel"].get<bool>());
  ASSERT_EQ(post(base + "/fail", json{{"code", "cancelled"}, {"message", "cancelled on request"}})
                ->status,
            200);
  EXPECT_EQ(body(get("/jobs/1"))["state"], "cancelled");
  EXPECT_EQ(post("/jobs/1/cancel", json::object())->status, 200);  // cancelled stays cancelled
  EXPECT_EQ(body(get("/sweeps/1"))["finished"], true);
}

TEST_F(ApiTest, EightHttpWorkersRacingFor200JobsNeverShareOne) {
  start("", 8 << 20, 1000);
  ASSERT_EQ(post("/sweeps", seed_sweep(200))->status, 201);
  std::vector<std::vector<int>> claimed(8);
  std::vector<std::thread> threads;
  for (int w = 0; w < 8; ++w) {
    threads.emplace_back([&, w] {
      httplib::Client c("127.0.0.1", server_->port());
      const std::string name = "racer-" + std::to_string(w);
      for (;;) {
        auto r = c.Post("/api/v1/leases", json{{"worker", name}}.dump(), "application/json");
        if (!r || r->status != 200) break;
        const json lease = json::parse(r->body);
        claimed[w].push_back(lease["job_id"].get<int>());
        const std::string base = "/api/v1/leases/" + lease["lease"].get<std::string>();
        c.Put((base + "/result").c_str(), kHdf5Bytes, "application/x-hdf5");
        c.Post((base + "/complete").c_str(), R"({"summary": {}})", "application/json");
      }
    });
  }
  for (auto& t : threads) t.join();
  std::multiset<int> all;
  for (const auto& v : claimed) all.insert(v.begin(), v.end());
  EXPECT_EQ(all.size(), 200u);
  EXPECT_EQ(std::set<int>(all.begin(), all.end()).size(), 200u);
  int workers_used = 0;
  for (const auto& v : claimed) workers_used += v.empty() ? 0 : 1;
  EXPECT_GE(workers_used, 2);
  EXPECT_EQ(body(get("/sweeps/1"))["counts"]["succeeded"], 200);
}

}  // namespace api_test
}  // namespace magbrush
