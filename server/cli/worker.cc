// `magbrush worker --server URL [--token T] [--max-jobs N]`: claims jobs from a server over
// HTTP, runs them with the engine (run_job), heartbeats progress, uploads results. Runs next
// to the server (`magbrush serve` starts them) or on any machine that reaches it.
#include "server/http/worker.h"

#include <signal.h>

#include <atomic>
#include <cstdio>

#include "scene/job_runner.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"

namespace magbrush {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

const CommandRegistrar reg("worker", [](CLI::App& app) {
  auto o = std::make_shared<WorkerOptions>();
  auto client = std::make_shared<ClientOptions>();
  CLI::App* c = app.add_subcommand("worker", "Claim and run jobs from a magbrush server");
  client->add_to(*c);
  c->add_option("--max-jobs", o->max_jobs, "Stop after this many jobs (0: never)")
      ->capture_default_str();
  c->add_option("--name", o->name, "Name of this worker in leases (default host-pid)");
  c->add_option("--poll-s", o->poll_s, "Seconds between claims when the queue is empty")
      ->capture_default_str();
  c->add_option("--give-up-s", o->give_up_s, "Stop when the server is unreachable this long")
      ->capture_default_str();
  c->add_option("--work-dir", o->work_dir,
                "Directory for results before upload (default $TMPDIR); workers that share it "
                "resume a dead worker's job from its last checkpoint");
  c->callback([o, client] {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    WorkerOptions options = *o;
    options.server_url = client->server_url();
    options.token = client->bearer_token();
    options.run = run_job;
    options.run_from_state = run_job_from_state;
    options.stop = &g_stop;
    const int n = run_worker(options);
    std::fprintf(stderr, "worker: %d job(s) done\n", n);
  });
});

}  // namespace
}  // namespace magbrush
