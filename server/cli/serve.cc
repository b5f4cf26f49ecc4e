// `magbrush serve`: the HTTP API on the job database plus N local worker processes.
//
// The server is the only process that opens the database. It restarts local workers that
// die (ending their leases at once), expires the leases of remote workers that stop
// heartbeating, and shuts down on SIGINT/SIGTERM (workers first).
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "core/error.h"
#include "jobs/canonical_spec.h"
#include "jobs/queue.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/local_workers.h"
#include "server/http/http_server.h"
#include "server/http/schema_dir.h"

namespace magbrush {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

struct ServeFlags {
  std::string db = "magbrush.db";
  std::string data = "magbrush-data";
  std::string host = "127.0.0.1";
  int port = 8080;
  int workers = -1;
  std::string token;
  double lease_s = 30.0;
  double heartbeat_s = 2.0;
  int max_attempts = 3;
  std::size_t max_body_bytes = 8u << 20;
  std::size_t max_sweep_jobs = kDefaultMaxSweepJobs;
  std::string schemas;
};

void serve(const ServeFlags& f) {
  namespace fs = std::filesystem;
  if (!(f.heartbeat_s > 0 && f.heartbeat_s < f.lease_s)) {
    throw Error(Code::kInvalidInput, "--heartbeat-s must be positive and shorter than --lease-s (" +
                                         std::to_string(f.lease_s) + ")");
  }
  const int workers =
      f.workers >= 0 ? f.workers : int(std::max(1u, std::thread::hardware_concurrency()));
  const fs::path data = fs::absolute(f.data);
  fs::create_directories(data);
  QueueOptions qo;
  qo.lease_s = f.lease_s;
  qo.max_attempts = f.max_attempts;
  Queue queue(f.db, qo);
  ApiOptions ao;
  ao.data_dir = data.string();
  ao.schema_dir = find_schema_dir(f.schemas);
  ao.token = default_token(f.token);
  ao.max_body_bytes = f.max_body_bytes;
  ao.max_sweep_jobs = f.max_sweep_jobs;
  ao.heartbeat_s = f.heartbeat_s;
  ao.lease_s = f.lease_s;
  ao.validate = canonical_job_spec;
  ListenOptions lo;
  lo.host = f.host;
  lo.port = f.port;
  ApiServer server(queue, ao, lo);
  const int port = server.start();
  const std::string url = "http://" + (f.host == "0.0.0.0" ? std::string("127.0.0.1") : f.host) +
                          ":" + std::to_string(port);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  // The workers stop within 5 s of a SIGTERM (stop_all waits 10 s before SIGKILL).
  LocalWorkers local(
      workers, {"--server", url, "--work-dir", (data / "work").string(), "--stop-grace-s", "5"},
      ao.token);
  local.start_all();
  std::printf("magbrush serve: listening on %s (database %s, data %s, %d local workers)\n",
              url.c_str(), fs::absolute(f.db).string().c_str(), data.string().c_str(), workers);
  std::fflush(stdout);

  auto last_expiry = std::chrono::steady_clock::now();
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    local.poll([&](const std::string& name) { queue.release_owner(name); });
    if (std::chrono::steady_clock::now() - last_expiry > std::chrono::seconds(1)) {
      const int n = queue.expire_leases();
      if (n > 0) std::fprintf(stderr, "magbrush serve: %d expired lease(s) ended\n", n);
      last_expiry = std::chrono::steady_clock::now();
    }
  }
  std::fprintf(stderr, "magbrush serve: stopping\n");
  local.stop_all();
  for (const auto& name : local.names()) {
    if (!name.empty()) queue.release_owner(name);
  }
  server.stop();
}

const CommandRegistrar reg("serve", [](cli::App& app) {
  auto flags = std::make_shared<ServeFlags>();
  cli::App* c = app.add_subcommand("serve", "Run the HTTP API and local workers on a job database");
  c->add_option("--db", flags->db, "SQLite database file (on a local disk)")->capture_default_str();
  c->add_option("--data", flags->data, "Directory for results")->capture_default_str();
  c->add_option("--host", flags->host, "Address to bind (0.0.0.0 for every interface)")
      ->capture_default_str();
  c->add_option("--port", flags->port, "Port (0: any free port, printed at start)")
      ->capture_default_str();
  c->add_option("--workers", flags->workers, "Local worker processes (default: one per core)");
  c->add_option("--token", flags->token, "Bearer token for mutating requests (or MAGBRUSH_TOKEN)");
  c->add_option("--lease-s", flags->lease_s, "Lease length in seconds")->capture_default_str();
  c->add_option("--heartbeat-s", flags->heartbeat_s, "Heartbeat interval told to workers")
      ->capture_default_str();
  c->add_option("--max-attempts", flags->max_attempts,
                "Claims of a job before a lost lease fails it")
      ->capture_default_str();
  c->add_option("--max-body-bytes", flags->max_body_bytes, "Largest JSON request body")
      ->capture_default_str();
  c->add_option("--max-sweep-jobs", flags->max_sweep_jobs, "Largest sweep")->capture_default_str();
  c->add_option("--schemas", flags->schemas, "Directory with openapi.json and the schemas");
  c->callback([flags] { serve(*flags); });
});

}  // namespace
}  // namespace magbrush
