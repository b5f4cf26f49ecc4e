// `magbrush bench queue`: how fast the service takes a sweep, hands out leases and answers the
// status and summary of a big sweep (docs/performance.md, "Service").
//
//   sweep submission: a --jobs sweep (the small scene over that many seeds) through
//     POST /api/v1/sweeps on a live loopback server: parse, validate every job with the real
//     job-spec parser, hash, insert in one transaction; wall time per submission (median of
//     --repeats, each into a fresh database).
//   status at scale: GET /api/v1/sweeps/{id} and GET /api/v1/summary?sweep=ID (its first page,
//     and the whole table as CSV) with every job queued, then with every job succeeded and its
//     summary row filled (--requests each, medians).
//   lease claims alone over HTTP: --clients HTTP clients POST /leases as fast as they can
//     (--http-claims leases from the big queue, completed afterwards, untimed); claims per
//     second. The rate the server hands out work at.
//   whole worker cycles over HTTP: --clients HTTP clients claim, upload the smallest result the
//     server accepts and complete (--http-claims more jobs); cycles per second. The clients open
//     a connection per request, as the worker does, unless --keep-alive.
//   lease claims on the Queue: --clients threads claim and complete the remaining jobs on the
//     same database without HTTP; claims per second.
//
// Every job completes with a summary of the engine's 22 metric names, so the summaries table
// has the width of a real study's. The database is a file in a temp dir (WAL,
// synchronous=NORMAL) on this machine's disk.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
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

// CPU seconds (user + system) of this process so far: server and clients together. Per claim,
// a figure a loaded machine changes less than the wall time (2 cores / it bounds the rate).
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto s = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return s(u.ru_utime) + s(u.ru_stime);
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

// A job summary with the metric names run_summary.cc writes, values varying with the job.
json bench_summary(std::int64_t job_id) {
  static const char* const kMetrics[] = {"carriers_in_nip_mean",
                                         "carriers_in_nip_stderr",
                                         "shear_per_contact_uN_mean",
                                         "shear_per_contact_uN_stderr",
                                         "development_roll_contacts_mean",
                                         "development_roll_contacts_stderr",
                                         "development_roll_torque_N_m_mean",
                                         "development_roll_torque_N_m_stderr",
                                         "brush_speed_ratio_nip_mean",
                                         "brush_speed_ratio_upstream_mean",
                                         "field_fluctuation_relative_std",
                                         "field_mean_enhancement",
                                         "statistics_samples",
                                         "block_length_s",
                                         "carriers",
                                         "recycled_carriers",
                                         "supply_max_waiting",
                                         "steps",
                                         "resumed_from_step",
                                         "simulated_time_s",
                                         "critical_time_step_s",
                                         "wall_time_s"};
  json s = json::object();
  double v = double(job_id);
  for (const char* name : kMetrics) s[name] = (v = v * 1.000001 + 0.5);
  return s;
}

// Median wall time in ms of `n` GETs of `path`; throws unless each answers 200.
double median_get_ms(httplib::Client& client, const std::string& path, int n, std::size_t* bytes) {
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, n); ++i) {
    const auto t0 = Clock::now();
    auto res = client.Get(path.c_str());
    ms.push_back(1e3 * seconds_since(t0));
    if (!res || res->status != 200)
      throw std::runtime_error("GET " + path + " failed: " + (res ? res->body : "no reply"));
    if (bytes) *bytes = res->body.size();
  }
  return median(ms);
}

const BenchRegistrar reg("queue", [](cli::App& bench) {
  auto jobs = std::make_shared<int>(1000);
  auto repeats = std::make_shared<int>(3);
  auto clients = std::make_shared<int>(8);
  auto http_claims = std::make_shared<int>(10000);
  auto keep_alive = std::make_shared<bool>(false);
  auto rounds = std::make_shared<int>(1);
  auto requests = std::make_shared<int>(7);
  auto schemas = std::make_shared<std::string>(std::string("schemas"));
  cli::App* c = bench.add_subcommand(
      "queue", "Sweep submission, lease claims per second, sweep status and summary at scale");
  c->add_option("--jobs", *jobs, "Jobs in the submitted sweep (e.g. 100000)")
      ->capture_default_str()
      ->check(cli::Range(1, 10000000));
  c->add_option("--repeats", *repeats, "Submissions timed (median reported)")
      ->capture_default_str();
  c->add_option("--clients", *clients, "Concurrent claimers (HTTP clients, then Queue threads)")
      ->capture_default_str()
      ->check(cli::Range(1, 256));
  c->add_option("--http-claims", *http_claims,
                "Jobs claimed and completed over HTTP (the rest directly on the Queue)")
      ->capture_default_str();
  c->add_option("--rounds", *rounds,
                "Rounds of the two HTTP claim measures on the same queue (medians reported)")
      ->capture_default_str()
      ->check(cli::Range(1, 100));
  c->add_flag("--keep-alive", *keep_alive,
              "HTTP clients keep their connection open between requests (the worker does not)");
  c->add_option("--requests", *requests, "GETs timed per status/summary figure (median)")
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
    json out = bench_environment(*clients);
    out["bench"] = "queue";
    out["sweep_jobs"] = *jobs;
    for (int r = 0; r < std::max(1, *repeats); ++r) {
      TempDir dir;
      Queue queue((dir.path / "q.db").string());
      ApiOptions o;
      o.data_dir = (dir.path / "data").string();
      o.validate = canonical_job_spec;
      o.max_sweep_jobs = std::size_t(*jobs);
      ListenOptions l;
      l.port = 0;
      ApiServer server(queue, o, l);
      server.start();
      httplib::Client client("127.0.0.1", server.port());
      client.set_read_timeout(600);
      const auto t0 = Clock::now();
      auto res = client.Post("/api/v1/sweeps", body, "application/json");
      submit_s.push_back(seconds_since(t0));
      if (!res || res->status != 201)
        throw std::runtime_error("sweep submission failed: " + (res ? res->body : "no reply"));
      if (r > 0) continue;
      const std::int64_t id = json::parse(res->body)["id"];
      const std::string sweep_path = "/api/v1/sweeps/" + std::to_string(id);
      const std::string summary_path = "/api/v1/summary?sweep=" + std::to_string(id);
      std::size_t page_bytes = 0, csv_bytes = 0;
      out["queued_get_sweep_ms_median"] = median_get_ms(client, sweep_path, *requests, nullptr);
      out["queued_get_summary_ms_median"] =
          median_get_ms(client, summary_path, *requests, &page_bytes);

      // Each round: claims alone, then whole cycles; figures per round (NAME_rounds) and their
      // median (NAME).
      const auto rec = [&out](const char* name, double v) {
        out[std::string(name) + "_rounds"].push_back(v);
      };
      // The clients of both HTTP phases: set up as the worker's (server/http/client.cc), and
      // the body of client w's claims.
      const auto as_worker = [&keep_alive](httplib::Client& cl) {
        cl.set_keep_alive(*keep_alive);
        cl.set_read_timeout(120, 0);
      };
      const auto claim_body = [](int w) {
        return "{\"worker\": \"bench-" + std::to_string(w) + "\"}";
      };
      for (int round = 0; round < std::max(1, *rounds); ++round) {
        // Claims alone over HTTP: --clients clients POST /leases as fast as they can, --http-claims
        // leases in all; the leases are completed afterwards on the Queue, untimed.
        std::mutex why_mutex;
        std::string why;  // the first failed request of a phase
        std::vector<std::vector<Lease>> held(static_cast<std::size_t>(*clients));
        std::vector<std::vector<double>> latency_ms(static_cast<std::size_t>(*clients));
        {
          std::atomic<int> left(std::min(*http_claims, *jobs / (2 * std::max(1, *rounds))));
          std::atomic<int> refused(0);
          std::vector<std::thread> threads;
          const auto t1 = Clock::now();
          const double cpu1 = process_cpu_s();
          for (int w = 0; w < *clients; ++w) {
            threads.emplace_back([&, w] {
              httplib::Client cl("127.0.0.1", server.port());
              as_worker(cl);
              const std::string who = claim_body(w);
              while (left.fetch_sub(1) > 0) {
                const auto t = Clock::now();
                auto res = cl.Post("/api/v1/leases", who, "application/json");
                latency_ms[std::size_t(w)].push_back(1e3 * seconds_since(t));
                if (!res || res->status != 200) {
                  ++refused;
                  const std::lock_guard lock(why_mutex);
                  if (why.empty()) {
                    why = res ? "HTTP " + std::to_string(res->status) + " " + res->body
                              : "no reply (" + httplib::to_string(res.error()) + ")";
                  }
                  break;
                }
                const json l = json::parse(res->body);
                Lease lease;
                lease.job_id = l["job_id"];
                lease.token = l["lease"];
                held[std::size_t(w)].push_back(std::move(lease));
              }
            });
          }
          for (auto& t : threads) t.join();
          const double elapsed_s = seconds_since(t1);
          std::size_t total = 0;
          for (const auto& h : held) total += h.size();
          rec("http_claim_only_claims", double(total));
          rec("http_claim_only_per_s", double(total) / elapsed_s);
          rec("http_claim_only_cpu_ms_per_claim", 1e3 * (process_cpu_s() - cpu1) / double(total));
          // The latency of one claim (a checkpoint or a loaded machine shows in the tail).
          std::vector<double> all;
          for (const auto& l : latency_ms) all.insert(all.end(), l.begin(), l.end());
          std::sort(all.begin(), all.end());
          if (!all.empty()) {
            rec("http_claim_only_ms_median", all[all.size() / 2]);
            rec("http_claim_only_ms_p99", all[std::min(all.size() - 1, all.size() * 99 / 100)]);
            rec("http_claim_only_ms_max", all.back());
          }
          if (refused > 0) {
            throw Error(Code::kIo, std::to_string(refused.load()) +
                                       " claims over HTTP failed, the first: " + why +
                                       ": no claim rate to report");
          }
          for (const auto& h : held) {
            for (const Lease& lease : h)
              queue.complete(lease.token, "r.h5", bench_summary(lease.job_id));
          }
        }

        // Whole worker cycles over HTTP with concurrent clients: claim, upload the smallest result
        // the server accepts, complete (--http-claims of them).
        std::atomic<int> left(std::min(*http_claims, *jobs / (2 * std::max(1, *rounds))));
        const auto t1 = Clock::now();
        const double cpu1 = process_cpu_s();
        std::vector<std::thread> threads;
        std::vector<int> claimed(std::size_t(*clients), 0);
        std::atomic<int> failed_cycles(0);
        for (int w = 0; w < *clients; ++w) {
          threads.emplace_back([&, w] {
            httplib::Client cl("127.0.0.1", server.port());
            as_worker(cl);
            const std::string who = claim_body(w);
            const auto failure = [&](const char* what, const httplib::Result& r) {
              ++failed_cycles;  // counted apart: a failed cycle is not a claim rate
              const std::lock_guard lock(why_mutex);
              if (why.empty()) {
                why = std::string(what) + ": " +
                      (r ? "HTTP " + std::to_string(r->status) + " " + r->body
                         : "no reply (" + httplib::to_string(r.error()) + ")");
              }
            };
            while (left.fetch_sub(1) > 0) {
              auto lease = cl.Post("/api/v1/leases", who, "application/json");
              if (!lease || lease->status != 200) {
                failure("claim", lease);
                break;
              }
              const json l = json::parse(lease->body);
              const std::string token = l["lease"];
              const json done{{"summary", bench_summary(l["job_id"])}};
              // The smallest body the server stores as a result: the HDF5 signature and a
              // superblock version (uploads are checked before they replace anything).
              const std::string result("\x89HDF\r\n\x1a\n\0", 9);
              auto put = cl.Put(("/api/v1/leases/" + token + "/result").c_str(), result,
                                "application/octet-stream");
              if (!put || put->status != 200) {
                failure("upload", put);
                break;
              }
              auto complete = cl.Post(("/api/v1/leases/" + token + "/complete").c_str(),
                                      done.dump(), "application/json");
              if (!complete || complete->status != 200) {
                failure("completion", complete);
                break;
              }
              ++claimed[std::size_t(w)];
            }
          });
        }
        for (auto& t : threads) t.join();
        int total = 0;
        for (int n : claimed) total += n;
        out["http_clients"] = *clients;
        out["http_keep_alive"] = *keep_alive;
        rec("http_claims", double(total));
        rec("http_lease_claims_per_s", total / seconds_since(t1));
        rec("http_cycle_cpu_ms", 1e3 * (process_cpu_s() - cpu1) / std::max(total, 1));
        if (failed_cycles > 0) {
          throw Error(Code::kIo, std::to_string(failed_cycles.load()) +
                                     " claim cycles over HTTP failed, the first: " + why +
                                     ": no claim rate to report");
        }
      }
      for (const char* name :
           {"http_claim_only_claims", "http_claim_only_per_s", "http_claim_only_cpu_ms_per_claim",
            "http_claim_only_ms_median", "http_claim_only_ms_p99", "http_claim_only_ms_max",
            "http_claims", "http_lease_claims_per_s", "http_cycle_cpu_ms"}) {
        const std::string key = std::string(name) + "_rounds";
        if (out.contains(key)) out[name] = median(out[key].get<std::vector<double>>());
      }

      std::vector<std::thread> threads;
      // The rest on the Queue itself, from as many threads: claim + complete, no HTTP.
      std::atomic<int> direct(0);
      const auto t2 = Clock::now();
      const double cpu2 = process_cpu_s();
      for (int w = 0; w < *clients; ++w) {
        threads.emplace_back([&, w] {
          const std::string who = "direct-" + std::to_string(w);
          while (auto lease = queue.claim(who)) {
            queue.complete(lease->token, "r.h5", bench_summary(lease->job_id));
            ++direct;
          }
        });
      }
      for (auto& t : threads) t.join();
      out["queue_threads"] = *clients;
      out["queue_claims"] = direct.load();
      out["queue_lease_claims_per_s"] = direct.load() / seconds_since(t2);
      out["queue_cycle_cpu_ms"] = 1e3 * (process_cpu_s() - cpu2) / std::max(direct.load(), 1);

      out["succeeded_get_sweep_ms_median"] = median_get_ms(client, sweep_path, *requests, nullptr);
      out["succeeded_get_summary_ms_median"] =
          median_get_ms(client, summary_path, *requests, &page_bytes);
      out["succeeded_summary_page_bytes"] = page_bytes;
      out["succeeded_get_summary_csv_all_ms_median"] = median_get_ms(
          client, summary_path + "&format=csv", std::max(1, *requests / 2), &csv_bytes);
      out["succeeded_summary_csv_all_bytes"] = csv_bytes;
      server.stop();
    }
    out["sweep_submit_s_median"] = median(submit_s);
    out["sweep_submit_s"] = submit_s;
    std::printf("%s\n", out.dump().c_str());
  });
});

}  // namespace
}  // namespace magbrush
