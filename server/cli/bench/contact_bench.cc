// `magbrush bench contact`: the contact-only benchmark scene (contact-scene.md), timed.
#include <omp.h>

#include <cstdlib>
#include <iostream>

#include "server/cli/bench/bench_registry.h"
#include "server/cli/bench/bench_scene.h"

namespace magbrush {
namespace {

struct ContactBenchOptions {
  std::string packing;
  int warmup = 2000;
  int steps = 5000;
  int threads = 1;
  int repeat = 3;
  double skin_m = 1e-6;       // the fastest on the reference scene (docs/performance.md)
  double near_skin_m = 1e-7;  // the pair loop's near list (>= skin: off)
  std::uint64_t seed = 1;
  std::string kernel = "auto";  // the pair pass's build: auto (the CPU's best) or baseline
};

void run_contact_bench(const ContactBenchOptions& o) {
  set_pair_kernel(o.kernel == "baseline" ? PairKernel::kBaseline : PairKernel::kAuto);
  const double t_build0 = omp_get_wtime();
  ContactScene scene = load_bench_scene(o.packing, o.seed, o.threads);
  const double build_s = omp_get_wtime() - t_build0;
  std::vector<double> ns_samples, cpu_samples;
  double contacts_per_particle = 0.0, builds_per_1000 = 0.0, listed_per_particle = 0.0;
  double near_per_particle = 0.0, near_builds_per_1000 = 0.0;
  nlohmann::json breakdown;
  for (int r = 0; r < o.repeat; ++r) {
    Simulation sim(ParticleStore(scene.particles), scene.box, bench_settings(o.threads));
    const BenchContactModels models =
        add_bench_contact_models(sim, scene.box, o.skin_m, o.near_skin_m);
    auto& pairs = models.pairs;
    sim.setup();
    sim.run(o.warmup);
    const std::int64_t builds0 = pairs.statistics().list_builds;
    const std::int64_t near_builds0 = pairs.statistics().near_builds;
    const TimedSteps timed = run_timed_steps(sim, models, o.steps);
    const double n = static_cast<double>(sim.particles().size());
    ns_samples.push_back(timed.ns_per_particle_step);
    cpu_samples.push_back(timed.cpu_ns_per_particle_step);
    contacts_per_particle = timed.contacts_per_particle;
    builds_per_1000 = 1000.0 * (pairs.statistics().list_builds - builds0) / o.steps;
    listed_per_particle = static_cast<double>(pairs.statistics().listed_pairs) / n;
    near_per_particle = static_cast<double>(pairs.statistics().near_pairs) / n;
    near_builds_per_1000 = 1000.0 * (pairs.statistics().near_builds - near_builds0) / o.steps;
    breakdown = timed.ns_by_part;
  }
  nlohmann::json out = bench_environment(o.threads);
  out["bench"] = "contact";
  out["packing"] = o.packing.empty() ? "built (seed " + std::to_string(o.seed) + ")" : o.packing;
  out["particles"] = scene.particles.size();
  out["steps"] = o.steps;
  out["warmup"] = o.warmup;
  out["repeat"] = o.repeat;
  out["ns_per_particle_step"] = median(ns_samples);
  out["ns_per_particle_step_samples"] = ns_samples;
  // CPU time of all threads per particle-step: on a busy machine a steadier figure than wall
  // time (for one thread they agree on an idle machine).
  out["cpu_ns_per_particle_step"] = median(cpu_samples);
  out["contacts_per_particle"] = contacts_per_particle;
  out["neighbor_builds_per_1000_steps"] = builds_per_1000;
  out["listed_pairs_per_particle"] = listed_per_particle;  // half list, at the end
  out["near_skin_m"] = o.near_skin_m;
  out["near_pairs_per_particle"] = near_per_particle;
  out["near_filters_per_1000_steps"] = near_builds_per_1000;
  out["skin_m"] = o.skin_m;
  out["pair_kernel"] = pair_kernel_name();
  // Two threads on a shared machine depend on how idle threads wait at barriers.
  const char* wait_policy = std::getenv("OMP_WAIT_POLICY");
  out["omp_wait_policy"] = wait_policy ? wait_policy : "default";
  out["ns_per_particle_step_by_part"] = breakdown;
  out["setup_s"] = build_s;
  std::cout << out.dump() << std::endl;
}

const BenchRegistrar kContactBench("contact", [](cli::App& bench) {
  auto opts = std::make_shared<ContactBenchOptions>();
  auto* c = bench.add_subcommand("contact", "Contact-only scene: 10,000 spheres settled in a box");
  c->add_option("--packing", opts->packing, "LAMMPS data file (Atoms # sphere); built if absent");
  c->add_option("--warmup", opts->warmup, "untimed steps first")->check(cli::NonNegativeNumber);
  c->add_option("--steps", opts->steps, "timed steps")->check(cli::PositiveNumber);
  c->add_option("--threads", opts->threads, "OpenMP threads")->check(cli::Range(1, 256));
  c->add_option("--repeat", opts->repeat, "timed repetitions (median reported)")
      ->check(cli::Range(1, 100));
  c->add_option("--skin", opts->skin_m, "neighbour skin (m)")->check(cli::PositiveNumber);
  c->add_option("--near-skin", opts->near_skin_m,
                "skin of the pair loop's near list (m; >= skin: off)")
      ->check(cli::NonNegativeNumber);
  c->add_option("--seed", opts->seed, "seed of the built packing");
  c->add_option("--kernel", opts->kernel, "build of the pair pass (same results)")
      ->check(cli::IsMember({"auto", "baseline"}));
  c->callback([opts] { run_contact_bench(*opts); });
});

}  // namespace
}  // namespace magbrush
