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

const CommandRegistrar reg("worker", [](cli::App& app) {
  auto o = std::make_shared<WorkerOptions>();
  auto client = std::make_shared<ClientOptions>();
  cli::App* c = app.add_subcommand("worker", "Claim and run jobs from a magbrush server");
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
  c->add_option("--idle-exit-s", o->idle_exit_s,
                "Stop when the queue has been empty this long (0: never; batch jobs such as "
                "Slurm array tasks set it so that they end with the sweep)")
      ->capture_default_str()
      ->check(cli::NonNegativeNumber);
  c->add_option("--stop-grace-s", o->stop_grace_s,
                "On SIGTERM/SIGINT: run on at most this long to reach the next checkpoint, then "
                "keep it, release the job and exit 0 (keep it below Slurm's KillWait)")
      ->capture_default_str()
      ->check(cli::Range(0.0, 3600.0));
  c->callback([o, client] {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    WorkerOptions options = *o;
    options.server_url = client->server_url();
    options.token = client->bearer_token();
    options.run = run_job_with_extras;
    options.stop = &g_stop;
    const int n = run_worker(options);
    std::fprintf(stderr, "worker: %d job(s) done\n", n);
  });
});

}  // namespace
}  // namespace magbrush
