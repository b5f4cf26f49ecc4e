// `magbrush study SPEC.json -o DIR [--threads T]`: the method study of one scene
// (jobs/study_spec.h), run here. Settles each scene once (a job with
// /outputs/final_checkpoint), runs the reference with several seeds from the settled state
// (their spread is the noise), the reference's convergence checks and every variant, each a
// job with /run/initial_state naming its settle job; compares each summary metric with the
// reference in percent and in combined standard errors; writes DIR/study.csv, DIR/noise.csv,
// DIR/study.svg (and .png), DIR/report.md and the runs' HDF5 results under DIR/runs/ (the
// arithmetic and the outputs: server/http/study_report.h, fed by study_outputs.h).
//
// `magbrush study SPEC.json --submit` submits the same jobs to a server as one sweep, and
// `magbrush study --collect SWEEP_ID -o DIR` writes the same outputs from its finished jobs
// (server/cli/study_service.cc).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "jobs/json_input.h"
#include "jobs/study_spec.h"
#include "scene/job_runner.h"
#include "server/cli/command_registry.h"
#include "server/cli/study_service.h"
#include "server/http/study_outputs.h"

namespace magbrush {
namespace {

double wall_now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string slug(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '-';
    s += keep ? c : '_';
  }
  return s;
}

void study_here(const StudyCommand& o) {
  const std::filesystem::path spec_path(o.spec_path);
  const nlohmann::json j = read_json_file(o.spec_path);
  const StudySpec s = parse_study_spec(j, spec_path.parent_path().string());
  const std::filesystem::path dir(o.output_dir);
  std::filesystem::create_directories(dir / "runs");
  const double wall0 = wall_now();
  const std::vector<StudyJob> jobs = study_jobs(s, o.threads);
  std::vector<StudyJobOutcome> outcomes(jobs.size());
  std::map<std::string, std::string> settled;  // settle spec hash -> its result
  std::size_t total = 0, done = 0;
  for (const StudyJob& job : jobs) total += job.run ? 1 : 0;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    const StudyJob& job = jobs[k];
    StudyJobOutcome& out = outcomes[k];
    const double t0 = wall_now();
    if (!job.run) {
      const std::string file = (dir / (job.scene.empty() ? std::string("settle.h5")
                                                         : "settle-" + slug(job.scene) + ".h5"))
                                   .string();
      std::fprintf(stderr, "settling%s%s: %g s at the base spec's time step -> %s\n",
                   job.scene.empty() ? "" : " ", job.scene.c_str(), s.settle_s, file.c_str());
      run_job(job.spec, file, {});
      std::fprintf(stderr, "  settled in %.1f s\n", wall_now() - t0);
      settled[job.spec_hash] = file;
      out.state = "succeeded";
      out.result_path = file;
      continue;
    }
    const std::string& settle_hash =
        job.spec["run"]["initial_state"]["settle_spec_hash"].get_ref<const std::string&>();
    const std::string& state = settled.at(settle_hash);
    out.result_path =
        (dir / "runs" / (slug(job.run->name) + "-seed" + std::to_string(job.seed) + ".h5"))
            .string();
    try {
      out.summary = run_job_from_state(job.spec, out.result_path, {}, state,
                                       state + " at t = " + std::to_string(s.settle_s) + " s");
      out.state = "succeeded";
    } catch (const Error& e) {
      if (e.code() == Code::kCancelled) throw;
      out.state = "failed";
      out.error_code = code_name(e.code());
      out.error_text = e.what();
    }
    out.wall_s = wall_now() - t0;
    ++done;
    std::fprintf(stderr, "[%zu/%zu] %-34s seed %-3lld %s %7.1f s%s%s\n", done, total,
                 job.run->name.c_str(), static_cast<long long>(job.seed),
                 out.state == "succeeded" ? "ok    " : "FAILED", out.wall_s,
                 out.error_text.empty() ? "" : "  ", out.error_text.substr(0, 100).c_str());
  }
  write_study_outputs(s, jobs, outcomes, wall_now() - wall0, o.output_dir);
}

const CommandRegistrar kStudy("study", [](cli::App& app) {
  auto opts = std::make_shared<StudyCommand>();
  auto* c = app.add_subcommand(
      "study",
      "Method study of one scene: noise, reference, variants; CSV, chart and report (here, or "
      "--submit to a server and --collect its results)");
  c->add_option("spec", opts->spec_path, "study spec (JSON, schemas/study.schema.json)");
  c->add_option("-o,--output", opts->output_dir, "output directory");
  c->add_option("--threads", opts->threads, "engine threads of every run (overrides /run/threads)")
      ->check(cli::Range(1, 256));
  c->add_flag("--submit", opts->submit,
              "submit the study's jobs to the server as one sweep and print its id");
  c->add_option("--collect", opts->collect_sweep,
                "write the outputs of the study submitted as this sweep (its finished jobs)")
      ->check(cli::Range(std::int64_t{1}, INT64_MAX));
  opts->client.add_to(*c);
  c->callback([opts] {
    if (opts->collect_sweep > 0) {
      if (opts->submit || !opts->spec_path.empty()) {
        throw Error(Code::kInvalidInput,
                    "--collect SWEEP_ID takes no study spec and no --submit (the sweep holds the "
                    "study)");
      }
      collect_study(*opts);
    } else if (opts->spec_path.empty()) {
      throw Error(Code::kInvalidInput, "a study spec is needed (or --collect SWEEP_ID)");
    } else if (opts->submit) {
      submit_study(*opts);
    } else {
      study_here(*opts);
    }
  });
});

}  // namespace
}  // namespace magbrush
