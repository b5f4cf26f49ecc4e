// `magbrush bench queue`: how fast the service takes a sweep and hands out leases.
//
//   sweep submission: a 1,000-job sweep (the small scene over 1,000 seeds) through
//     POST /api/v1/sweeps on a live loopback server: parse, validate every job with the real
//     job-spec parser, hash, insert in one transaction; wall time per submission (median of
//     --repeats, each into a fresh database).
//   lease claims: --clients HTTP clients claim and complete jobs until the queue is empty;
//     claims per second over the whole drain (each claim is one BEGIN IMMEDIATE transaction);
//     also measured directly on the Queue without HTTP.
//
// The database is a file in a temp dir (WAL, synchronous=NORMAL) on this machine's disk.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "jobs/canonical_spec.h"
#include "jobs/queue.h"
#include "server/cli/bench/bench_registry.h"
#include "server/http/http_server.h"

namespace magbrush {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::string p = (std::filesystem::temp_directory_path() / "magbrush-bench-XXXXXX").string();
    if (!mkdtemp(p.data())) throw std::runtime_error("mkdtemp");
    path = p;
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

json small_spec(const std::string& schemas) {
  std::ifstream in(schemas + "/examples/small.json");
  if (!in) return json::object();  // defaults: the paper's scene
  return json::parse(in);
}

const BenchRegistrar reg("queue", [](CLI::App& bench) {
  auto jobs = std::make_shared<int>(1000);
  auto repeats = std::make_shared<int>(3);
  auto clients = std::make_shared<int>(8);
  auto schemas = std::make_shared<std::string>(std::string("schemas"));
  CLI::App* c = bench.add_subcommand("queue", "Sweep submission time and lease claims per second");
  c->add_option("--jobs", *jobs, "Jobs in the submitted sweep")->capture_default_str();
  c->add_option("--repeats", *repeats, "Submissions timed (median reported)")
      ->capture_default_str();
  c->add_option("--clients", *clients, "Concurrent HTTP clients claiming leases")
      ->capture_default_str();
  c->add_option("--schemas", *schemas, "schemas/ directory (for examples/small.json)")
      ->capture_default_str();
  c->callback([=] {
    const json base = small_spec(*schemas);
    const json sweep{
        {"name", "bench"},
        {"base", base},
        {"axes",
         {{{"pointer", "/run/seed"}, {"range", {{"start", 1}, {"stop", *jobs}, {"step", 1}}}}}}};
    const std::string body = sweep.dump();
    std::vector<double> submit_s;
    double http_claims_per_s = 0.0, queue_claims_per_s = 0.0;
    for (int r = 0; r < std::max(1, *repeats); ++r) {
      TempDir dir;
      Queue queue((dir.path / "q.db").string());
      ApiOptions o;
      o.data_dir = (dir.path / "data").string();
      o.validate = canonical_job_spec;
      ListenOptions l;
      l.port = 0;
      ApiServer server(queue, o, l);
      server.start();
      httplib::Client client("127.0.0.1", server.port());
      const auto t0 = Clock::now();
      auto res = client.Post("/api/v1/sweeps", body, "application/json");
      submit_s.push_back(seconds_since(t0));
      if (!res || res->status != 201)
        throw std::runtime_error("sweep submission failed: " + (res ? res->body : "no reply"));
      if (r > 0) continue;
      // Drain the queue with concurrent HTTP clients: claim, upload a token byte, complete.
      const auto t1 = Clock::now();
      std::vector<std::thread> threads;
      std::vector<int> claimed(std::size_t(*clients), 0);
      for (int w = 0; w < *clients; ++w) {
        threads.emplace_back([&, w] {
          httplib::Client cl("127.0.0.1", server.port());
          const std::string who = "{\"worker\": \"bench-" + std::to_string(w) + "\"}";
          for (;;) {
            auto lease = cl.Post("/api/v1/leases", who, "application/json");
            if (!lease || lease->status != 200) break;
            const std::string token = json::parse(lease->body)["lease"];
            cl.Put(("/api/v1/leases/" + token + "/result").c_str(), "x",
                   "application/octet-stream");
            cl.Post(("/api/v1/leases/" + token + "/complete").c_str(), "{\"summary\": {}}",
                    "application/json");
            ++claimed[std::size_t(w)];
          }
        });
      }
      for (auto& t : threads) t.join();
      int total = 0;
      for (int n : claimed) total += n;
      http_claims_per_s = total / seconds_since(t1);
      // The same on the Queue alone (one thread): claim + complete, no HTTP.
      server.stop();
      Queue direct((dir.path / "direct.db").string());
      {
        std::vector<SubmitOutcome> out;
        const SweepSpec s = parse_sweep_spec(sweep);
        direct.submit_sweep(s, sweep, expand_sweep(s, canonical_job_spec), false, &out);
      }
      const auto t2 = Clock::now();
      int n = 0;
      while (auto lease = direct.claim("bench")) {
        direct.complete(lease->token, "r.h5", json::object());
        ++n;
      }
      queue_claims_per_s = n / seconds_since(t2);
    }
    json out = bench_environment(*clients);
    out["bench"] = "queue";
    out["sweep_jobs"] = *jobs;
    out["sweep_submit_s_median"] = median(submit_s);
    out["sweep_submit_s"] = submit_s;
    out["http_clients"] = *clients;
    out["http_lease_claims_per_s"] = http_claims_per_s;
    out["queue_lease_claims_per_s"] = queue_claims_per_s;
    std::printf("%s\n", out.dump().c_str());
  });
});

}  // namespace
}  // namespace magbrush
