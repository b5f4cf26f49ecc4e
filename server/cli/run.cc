// `magbrush run SPEC.json -o RESULT.h5 [--initial-state SETTLED.h5]`: one job, locally, with a
// progress bar; prints the summary as one JSON object on stdout. A spec that starts from
// another job's final state (/run/initial_state) needs that job's result (--initial-state).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "core/error.h"
#include "jobs/json_input.h"
#include "scene/job_runner.h"
#include "server/cli/command_registry.h"

namespace magbrush {
namespace {

struct RunOptions {
  std::string spec_path;
  std::string output = "result.h5";
  int threads = 0;            // 0: as the spec says
  std::string initial_state;  // the result of the job /run/initial_state names
};

void print_progress(const JobProgress& p, bool terminal, double elapsed_s) {
  const double eta_s = p.fraction > 0 ? elapsed_s * (1.0 - p.fraction) / p.fraction : 0.0;
  const int width = 30;
  const int filled = static_cast<int>(p.fraction * width);
  char line[256];
  std::snprintf(line, sizeof line, "[%-*s] %5.1f%%  t = %.4g s  %.0f steps/s  ETA %.0f s  %s",
                width, std::string(static_cast<std::size_t>(filled), '#').c_str(),
                100.0 * p.fraction, p.simulated_time_s, p.steps_per_s, eta_s, p.phase.c_str());
  if (terminal) {
    std::fprintf(stderr, "\r%s", line);
  } else {
    std::fprintf(stderr, "%s\n", line);
  }
  std::fflush(stderr);
}

void run(const RunOptions& o) {
  nlohmann::json spec = read_json_file(o.spec_path);
  if (o.threads > 0 && !(spec.is_object() && (!spec.contains("run") || spec["run"].is_object()))) {
    throw Error(Code::kInvalidInput, "--threads needs a spec object whose /run is an object",
                Where{.pointer = "/run"});
  }
  if (o.threads > 0) spec["run"]["threads"] = o.threads;
  const nlohmann::json canonical = canonical_job_spec(spec);
  const bool terminal = isatty(fileno(stderr));
  const auto start = std::chrono::steady_clock::now();
  const ProgressCallback progress = [&](const JobProgress& p) {
    print_progress(p, terminal,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return true;
  };
  const nlohmann::json summary =
      o.initial_state.empty()
          ? run_job(canonical, o.output, progress)
          : run_job_from_state(canonical, o.output, progress, o.initial_state, "");
  if (terminal) std::fprintf(stderr, "\n");
  std::cout << dump_json(summary) << std::endl;
}

const CommandRegistrar kRun("run", [](cli::App& app) {
  auto opts = std::make_shared<RunOptions>();
  auto* c = app.add_subcommand("run", "Run one job spec locally; print its summary as JSON");
  c->add_option("spec", opts->spec_path, "job spec (JSON)")->required();
  c->add_option("-o,--output", opts->output, "result file (HDF5)");
  c->add_option("--threads", opts->threads, "OpenMP threads (overrides /run/threads)")
      ->check(cli::Range(1, 256));
  c->add_option("--initial-state", opts->initial_state,
                "result of the job whose final state the spec starts from "
                "(/run/initial_state/settle_spec_hash)");
  c->callback([opts] { run(*opts); });
});

}  // namespace
}  // namespace magbrush
