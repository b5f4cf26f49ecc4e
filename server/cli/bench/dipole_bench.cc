// `magbrush bench dipole`: the "dipoles" variant of the contact benchmark scene
// (contact-scene.md): the settled bed plus induced dipoles (eq. (12), mu_r = 1e4) in a uniform
// 0.1 T field along +y with mutual interaction within a cutoff, timed with the moment solve.
#include <iostream>

#include "magnetics/induced_dipole.h"
#include "server/cli/bench/bench_registry.h"
#include "server/cli/bench/bench_scene.h"

namespace magbrush {
namespace {

struct DipoleBenchOptions {
  std::string packing;
  double cutoff_diameters = 3.0;
  int update_every = 1;
  std::string solver = "krylov";
  std::string predictor = "previous";
  double tolerance = InducedDipoleOptions{}.tolerance;
  double inner_ratio = 1.0;
  bool assemble = false;
  int threads = 1;
  int warmup = 200;
  int steps = 500;
  int repeat = 1;
  double field_T = 0.1;
  double skin_m = 5e-6;
  double dipole_skin_diameters = InducedDipoleOptions{}.skin_diameters;
  std::uint64_t seed = 1;
};

// Relative L2 difference of two force fields.
double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return den > 0.0 ? std::sqrt(num / den) : 0.0;
}

void run_dipole_bench(const DipoleBenchOptions& o) {
  const ContactScene scene = load_bench_scene(o.packing, o.seed, o.threads);
  InducedDipoleOptions dip;
  dip.method = DipoleMethod::kMutual;
  dip.cutoff_diameters = o.cutoff_diameters;
  dip.update_interval_steps = o.update_every;
  dip.solver = o.solver == "fixed" ? DipoleSolver::kFixedPoint : DipoleSolver::kKrylov;
  dip.on_divergence = DivergencePolicy::kKrylov;
  dip.tolerance = o.tolerance;
  dip.inner_tolerance_ratio = o.inner_ratio;
  dip.assemble_matrix = o.assemble;
  dip.skin_diameters = o.dipole_skin_diameters;
  dip.predictor = o.predictor == "linear" ? InducedDipoleOptions::Predictor::kLinear
                                          : InducedDipoleOptions::Predictor::kPrevious;
  const auto field = std::make_shared<UniformField>(Vec3(0.0, o.field_T, 0.0));

  std::vector<double> ns_samples, cpu_samples;
  nlohmann::json result;
  for (int r = 0; r < o.repeat; ++r) {
    Simulation sim(ParticleStore(scene.particles), scene.box, bench_settings(o.threads));
    const BenchContactModels models = add_bench_contact_models(sim, scene.box, o.skin_m);
    auto& pairs = models.pairs;
    auto& dipoles = sim.add(std::make_unique<InducedDipoleModel>(field, dip));
    sim.setup();
    sim.run(o.warmup);
    const DipoleSolveStats stats0 = dipoles.stats();
    const std::int64_t dip_builds0 = dipoles.neighbor_builds();
    const std::int64_t contact_builds0 = pairs.statistics().list_builds;
    const TimedSteps timed = run_timed_steps(sim, models, o.steps);
    ns_samples.push_back(timed.ns_per_particle_step);
    cpu_samples.push_back(timed.cpu_ns_per_particle_step);
    const double n = static_cast<double>(sim.particles().size());
    const DipoleSolveStats& st = dipoles.stats();
    const double solves = static_cast<double>(st.solves - stats0.solves);

    // Accuracy of the moments used at the next step (frozen between solves when
    // --update-every > 1) against a fresh tight solve at the same positions and cutoff.
    const ParticleStore& p = sim.particles();
    std::vector<Vec3> f_used(p.size(), Vec3::Zero()), f_fresh(p.size(), Vec3::Zero()),
        tq(p.size(), Vec3::Zero());
    {
      InducedDipoleModel probe = dipoles;
      ForceContext ctx{sim.box(), sim.dt_s(), sim.step_index() + 1, sim.time_s(), f_used, tq};
      probe.compute(p, ctx);
      InducedDipoleOptions tight = dip;
      tight.update_interval_steps = 1;
      tight.tolerance = 1e-8;
      InducedDipoleModel fresh(field, tight);
      ForceContext ctx2{sim.box(), sim.dt_s(), sim.step_index() + 1, sim.time_s(), f_fresh, tq};
      fresh.compute(p, ctx2);
    }

    result = bench_environment(o.threads);
    result["bench"] = "dipole";
    result["packing"] =
        o.packing.empty() ? "built (seed " + std::to_string(o.seed) + ")" : o.packing;
    result["particles"] = p.size();
    result["steps"] = o.steps;
    result["warmup"] = o.warmup;
    result["field_T"] = o.field_T;
    result["relative_permeability"] = dip.relative_permeability;
    result["cutoff_diameters"] = o.cutoff_diameters;
    result["update_every"] = o.update_every;
    result["solver"] = o.solver;
    result["solver_used"] = st.last_solver;
    result["predictor"] = o.predictor;
    result["tolerance"] = o.tolerance;
    result["dipole_skin_diameters"] = o.dipole_skin_diameters;
    result["inner_tolerance_ratio"] = o.inner_ratio;
    result["assembled_matrix"] = o.assemble;
    result["solves"] = solves;
    result["iterations_per_solve"] =
        solves > 0 ? static_cast<double>(st.iterations - stats0.iterations) / solves : 0.0;
    result["divergences_detected"] = st.divergences;
    result["coupled_pairs_per_particle"] = static_cast<double>(st.last_coupled_pairs) / n;
    result["dipole_neighbor_builds_per_1000_steps"] =
        1000.0 * static_cast<double>(dipoles.neighbor_builds() - dip_builds0) / o.steps;
    result["contact_neighbor_builds_per_1000_steps"] =
        1000.0 * static_cast<double>(pairs.statistics().list_builds - contact_builds0) / o.steps;
    result["contacts_per_particle"] = timed.contacts_per_particle;
    result["dipole_force_error_vs_fresh_solve"] = relative_difference(f_used, f_fresh);
    result["ns_per_particle_step_by_part"] = timed.ns_by_part;
  }
  result["ns_per_particle_step"] = median(ns_samples);
  result["ns_per_particle_step_samples"] = ns_samples;
  result["cpu_ns_per_particle_step"] = median(cpu_samples);
  std::cout << result.dump() << std::endl;
}

const BenchRegistrar kDipoleBench("dipole", [](cli::App& bench) {
  auto o = std::make_shared<DipoleBenchOptions>();
  auto* c = bench.add_subcommand(
      "dipole", "Contact scene plus induced dipoles with mutual interaction in a 0.1 T field");
  c->add_option("--packing", o->packing, "LAMMPS data file (Atoms # sphere); built if absent");
  c->add_option("--cutoff", o->cutoff_diameters, "mutual cutoff in diameters")
      ->check(cli::Range(1.0, 20.0));
  c->add_option("--update-every", o->update_every, "re-solve the moments every K steps")
      ->check(cli::Range(1, 1000000));
  c->add_option("--solver", o->solver, "moment solver")->check(cli::IsMember({"fixed", "krylov"}));
  c->add_option("--predictor", o->predictor, "initial guess of each solve")
      ->check(cli::IsMember({"previous", "linear"}));
  c->add_option("--tolerance", o->tolerance, "relative residual of the solve")
      ->check(cli::Range(1e-14, 0.5));
  c->add_option("--inner-ratio", o->inner_ratio, "iterating solves go to tolerance x this ratio")
      ->check(cli::Range(1e-6, 1.0));
  c->add_flag("--assemble", o->assemble, "Krylov on an assembled sparse matrix (comparison)");
  c->add_option("--threads", o->threads, "OpenMP threads")->check(cli::Range(1, 256));
  c->add_option("--warmup", o->warmup, "untimed steps first")->check(cli::NonNegativeNumber);
  c->add_option("--steps", o->steps, "timed steps")->check(cli::PositiveNumber);
  c->add_option("--repeat", o->repeat, "timed repetitions (median reported)")
      ->check(cli::Range(1, 100));
  c->add_option("--field", o->field_T, "uniform field along +y (T)")->check(cli::Range(0.0, 2.0));
  c->add_option("--seed", o->seed, "seed of the built packing");
  c->add_option("--dipole-skin", o->dipole_skin_diameters,
                "skin of the dipole neighbour list (diameters)")
      ->check(cli::Range(0.0, 10.0));
  c->callback([o] { run_dipole_bench(*o); });
});

}  // namespace
}  // namespace magbrush
