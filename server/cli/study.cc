// `magbrush study SPEC.json -o DIR [--threads T]`: the method study of one scene
// (jobs/study_spec.h). Settles the scene once, runs the reference with several seeds from the
// settled state (their spread is the noise), the reference's convergence checks and every
// variant; compares each summary metric with the reference in percent and in combined
// standard errors; writes DIR/study.csv, DIR/noise.csv, DIR/study.svg (and .png), DIR/report.md and
// the runs' HDF5 results under DIR/runs/ (the arithmetic and the outputs: study_report.h).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include "core/error.h"
#include "io/checkpoint.h"
#include "io/hdf5_file.h"
#include "jobs/job_spec.h"
#include "jobs/json_input.h"
#include "jobs/study_spec.h"
#include "scene/job_runner.h"
#include "scene/nip_scene.h"
#include "scene/run_observers.h"
#include "server/cli/command_registry.h"
#include "server/cli/study_report.h"

namespace magbrush {
namespace {

struct StudyOptions {
  std::string spec_path;
  std::string output_dir = "study";
  int threads = 0;  // 0: as the base spec says
};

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

// One run of the study from its settled state; a failure is a result.
StudyRunResult run_one(const StudySpec& study, const StudyRun& run, std::int64_t seed, int threads,
                       const Checkpoint& settled, const std::string& settled_source,
                       const std::filesystem::path& dir) {
  StudyRunResult r;
  r.seed = seed;
  const nlohmann::json spec = canonical_job_spec(study_job_spec(study, run.method, seed, threads));
  r.threads = spec["run"]["threads"].get<int>();
  r.dt_s = spec["run"]["dt_s"].get<double>();
  r.simulated_s = study.reequilibrate_s + study.window_s;
  r.result_path =
      (dir / "runs" / (slug(run.name) + "-seed" + std::to_string(seed) + ".h5")).string();
  NipStatistics statistics;
  RunExtras extras;
  extras.initial_state = &settled;
  extras.initial_state_source = settled_source;
  extras.perturbation_relative = study.perturbation_relative;
  extras.statistics_out = &statistics;
  extras.on_statistics_row = [&r](const NipScene& scene, const std::vector<double>& profile) {
    const std::vector<double> centres = scene.bin_centres_deg();
    const double half = scene.spec().outputs.nip_half_angle_deg;
    double nip = 0, nip_n = 0, up = 0, up_n = 0;
    for (std::size_t b = 0; b < centres.size(); ++b) {
      if (!std::isfinite(profile[b])) continue;  // an empty bin
      if (std::abs(centres[b]) <= half) {
        nip += profile[b];
        nip_n += 1;
      } else if (centres[b] < -half) {
        up += profile[b];
        up_n += 1;
      }
    }
    if (nip_n > 0) r.speed_ratio_nip.push_back(nip / nip_n);
    if (up_n > 0) r.speed_ratio_upstream.push_back(up / up_n);
  };
  const double t0 = wall_now();
  try {
    r.summary = run_job_with_extras(spec, r.result_path, {}, extras);
    r.ok = true;
    r.statistics = std::move(statistics);
  } catch (const Error& e) {
    if (e.code() == Code::kCancelled) throw;
    r.ok = false;
    r.error_code = code_name(e.code());
    r.error_check = e.where().model;
    r.error_step = e.where().step;
    r.error_message = e.message();
    if (e.where().step >= 0) {
      r.simulated_s = static_cast<double>(e.where().step) * r.dt_s - study.settle_s;
    }
  }
  r.wall_s = wall_now() - t0;
  return r;
}

void study(const StudyOptions& o) {
  const std::filesystem::path spec_path(o.spec_path);
  const nlohmann::json j = read_json_file(o.spec_path);
  const StudySpec s = parse_study_spec(j, spec_path.parent_path().string());
  const std::filesystem::path dir(o.output_dir);
  std::filesystem::create_directories(dir / "runs");
  const double wall0 = wall_now();

  // The scenes, each settled once (the first run of a scene gives its method, minus dt_s).
  std::vector<const StudyRun*> all{&s.reference};
  for (const auto& r : s.convergence) all.push_back(&r);
  for (const auto& r : s.variants) all.push_back(&r);
  std::map<std::string, std::pair<Checkpoint, std::string>> settled;
  for (const StudyRun* run : all) {
    const std::string key = scene_key(s, run->method);
    if (settled.count(key)) continue;
    const std::string file =
        (dir / (key.empty() ? std::string("settle.h5") : "settle-" + slug(key) + ".h5")).string();
    std::fprintf(stderr, "settling%s%s: %g s at the base spec's time step -> %s\n",
                 key.empty() ? "" : " ", key.c_str(), s.settle_s, file.c_str());
    const double t0 = wall_now();
    RunExtras extras;
    extras.final_checkpoint = true;
    run_job_with_extras(canonical_job_spec(study_settle_spec(s, run->method, o.threads)), file, {},
                        extras);
    const H5File f = H5File::open_read_only(file);
    Checkpoint c = read_checkpoint(f);
    std::fprintf(stderr, "  settled in %.1f s\n", wall_now() - t0);
    settled.emplace(
        key, std::make_pair(std::move(c), file + " at t = " + std::to_string(s.settle_s) + " s"));
  }

  StudyResults results;
  results.study = &s;
  std::size_t total = s.seeds.size() + (s.convergence.size() + s.variants.size()) *
                                           static_cast<std::size_t>(s.variant_seeds);
  std::size_t done = 0;
  auto run_all = [&](const StudyRun& run, std::size_t seeds) {
    StudyEntry entry;
    entry.run = &run;
    const auto& [state, source] = settled.at(scene_key(s, run.method));
    for (std::size_t k = 0; k < seeds; ++k) {
      StudyRunResult r = run_one(s, run, s.seeds[k], o.threads, state, source, dir);
      ++done;
      std::fprintf(stderr, "[%zu/%zu] %-34s seed %-3lld %s %7.1f s%s%s\n", done, total,
                   run.name.c_str(), static_cast<long long>(r.seed), r.ok ? "ok    " : "FAILED",
                   r.wall_s, r.ok ? "" : "  ", r.ok ? "" : r.error_message.substr(0, 100).c_str());
      entry.seeds.push_back(std::move(r));
    }
    return entry;
  };
  results.reference = run_all(s.reference, s.seeds.size());
  for (const StudyRunResult& r : results.reference.seeds) {
    if (!r.ok) {
      throw Error(Code::kInvalidInput,
                  "the reference failed with seed " + std::to_string(r.seed) + " (" + r.error_code +
                      ", " + r.error_check + " at step " + std::to_string(r.error_step) +
                      "): " + r.error_message + "; choose a reference that runs",
                  Where{.pointer = "/reference"});
    }
  }
  for (const auto& run : s.convergence) {
    results.convergence.push_back(run_all(run, static_cast<std::size_t>(s.variant_seeds)));
  }
  for (const auto& run : s.variants) {
    results.variants.push_back(run_all(run, static_cast<std::size_t>(s.variant_seeds)));
  }
  results.wall_s = wall_now() - wall0;
  analyse(results);
  write_study_csv(results, (dir / "study.csv").string());
  write_noise_csv(results, (dir / "noise.csv").string());
  write_study_chart(results, (dir / "study.svg").string());
  write_study_chart(results, (dir / "study.png").string());  // the same chart, for viewers
  write_study_report(results, (dir / "report.md").string());
  std::fprintf(stderr, "study done in %.1f s: %s/{study.csv, noise.csv, study.svg, report.md}\n",
               results.wall_s, dir.string().c_str());
}

const CommandRegistrar kStudy("study", [](CLI::App& app) {
  auto opts = std::make_shared<StudyOptions>();
  auto* c = app.add_subcommand(
      "study", "Method study of one scene: noise, reference, variants; CSV, chart and report");
  c->add_option("spec", opts->spec_path, "study spec (JSON, schemas/study.schema.json)")
      ->required();
  c->add_option("-o,--output", opts->output_dir, "output directory");
  c->add_option("--threads", opts->threads, "engine threads of every run (overrides /run/threads)")
      ->check(CLI::Range(1, 256));
  c->callback([opts] { study(*opts); });
});

}  // namespace
}  // namespace magbrush
