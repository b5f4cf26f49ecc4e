// `magbrush bench full`: the paper's full scene (server/cli/bench/full_scene.h) from its settled
// state, timed, with the cost of everything else a run of the paper's 0.05 s does (set-up, field
// map, observation rows, snapshots, checkpoints, potential solves) measured on the same state,
// and the projected wall time of the whole run.
#include <omp.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>

#include "core/phase_timer.h"
#include "io/result_writer.h"
#include "jobs/json_input.h"
#include "scene/electric_coupling.h"
#include "scene/nip_scene.h"
#include "scene/result_setup.h"
#include "scene/run_checkpoint.h"
#include "scene/run_observers.h"
#include "scene/scene_builder.h"
#include "server/cli/bench/bench_registry.h"
#include "server/cli/bench/full_scene.h"

namespace magbrush {
namespace {

struct FullBenchOptions {
  int steps = 1000;
  int warmup = 20;
  int threads = 1;
  std::string fidelity = "reference";
  std::string spec_patch;
  std::string cache_dir;
  double settle_s = 3.0e-4;
  bool fill_order = false;
  bool phases = false;
  int far_factor = 1;
  int force_interval = 1;
  int far_field = 0;
};

double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::int64_t steps_of(double interval_s, double dt_s) {
  return std::max<std::int64_t>(1, std::llround(interval_s / dt_s));
}

void run_full_bench(const FullBenchOptions& o) {
  FullSceneRequest request{.fidelity = o.fidelity,
                           .threads = o.threads,
                           .far_update_factor = o.far_factor,
                           .force_interval_steps = o.force_interval,
                           .far_field_interval_steps = o.far_field};
  if (!o.spec_patch.empty()) request.user_patch = read_json_file(o.spec_patch);
  const FullSceneSpecs specs = full_scene_specs(request);
  const std::string cache_dir = o.cache_dir.empty() ? default_full_cache_dir() : o.cache_dir;
  const SettledState settled = settled_state(specs.settle, o.settle_s, cache_dir);

  const JobSpec spec = parse_job_spec(specs.timed);
  const double dt = spec.run.dt_s;
  double t0 = omp_get_wtime();
  NipScene scene(spec);  // as a run: fill, models, initial forces (the set-up of a run)
  const double setup_s = omp_get_wtime() - t0;
  Simulation& sim = scene.simulation();
  scene.restore(settled.checkpoint);
  // A run's carriers are never more than NipScene::kReorderInterval_s from their last spatial
  // reorder; the settled state (cached, possibly from before the scene reordered) is put in
  // that order first, unless --fill-order asks to time the carriers in their fill order.
  if (o.fill_order) {
    scene.set_reorder_interval_steps(0);
  } else {
    scene.reorder();
  }
  const double n = static_cast<double>(sim.particles().size());

  // Output of a run, to a temporary result file that is removed at the end (never finished).
  const std::string result_path = cache_dir + "/full-bench-" + std::to_string(getpid()) + ".h5";
  ResultHeader header = result_header(spec, specs.timed, sim);
  header.write_xdmf = false;
  ResultWriter writer(result_path, header);
  double field_map_s = 0.0;
  if (spec.outputs.field_map.enabled) {
    t0 = omp_get_wtime();
    write_field_map(spec, writer);
    field_map_s = omp_get_wtime() - t0;
  }
  const std::int64_t warmup_steps = std::llround(spec.run.warmup_s / dt);
  std::unique_ptr<ElectricCoupling> electric;
  double electric_first_s = 0.0;
  if (spec.electric.enabled) {
    electric = std::make_unique<ElectricCoupling>(spec, warmup_steps);
    t0 = omp_get_wtime();
    electric->solve(sim);  // a run's first solve, from nothing
    electric_first_s = omp_get_wtime() - t0;
  }

  for (int k = 0; k < o.warmup; ++k) scene.step();

  // The timed steps: scene steps only (the supply's recycling included); potential solves that
  // fall due are made and timed apart.
  std::vector<double> model_s0;
  for (const auto& t : sim.timings()) model_s0.push_back(t.seconds);
  const double integrate0 = sim.integrate_seconds();
  const DipoleSolveStats stats0 = scene.dipoles() ? scene.dipoles()->stats() : DipoleSolveStats{};
  const std::int64_t dipole_builds0 = scene.dipoles() ? scene.dipoles()->neighbor_builds() : 0;
  const std::int64_t dipole_patches0 = scene.dipoles() ? scene.dipoles()->neighbor_patches() : 0;
  const std::int64_t force_updates0 = scene.dipoles() ? scene.dipoles()->force_updates() : 0;
  const ContactStatistics contacts0 = scene.contacts().statistics();
  double step_wall_s = 0.0, electric_s = 0.0, electric_cpu_s = 0.0;
  int electric_solves = 0;
  PhaseTimes::reset();
  PhaseTimes::enable(o.phases);
  const double cpu0 = process_cpu_seconds();
  for (int k = 0; k < o.steps; ++k) {
    t0 = omp_get_wtime();
    scene.step();
    step_wall_s += omp_get_wtime() - t0;
    if (electric && electric->due(sim.step_index())) {
      t0 = omp_get_wtime();
      const double c0 = process_cpu_seconds();
      electric->solve(sim);
      electric_cpu_s += process_cpu_seconds() - c0;
      electric_s += omp_get_wtime() - t0;
      ++electric_solves;
    }
  }
  const double cpu_s = process_cpu_seconds() - cpu0 - electric_cpu_s;
  PhaseTimes::enable(false);
  if (electric && electric_solves == 0) {
    // None fell due in the window: one warm-started solve after the timed steps.
    t0 = omp_get_wtime();
    electric->solve(sim);
    electric_s += omp_get_wtime() - t0;
    ++electric_solves;
  }
  sim.check_stability();

  // The other output of a run, each measured on this state.
  StatisticsObserver statistics(0, static_cast<std::size_t>(spec.outputs.angle_bins));
  constexpr int kRows = 20;
  t0 = omp_get_wtime();
  for (int k = 0; k < kRows; ++k) {
    const NipObservation ob = scene.observe();
    write_observation_row(writer, sim.step_index() + k, sim.time_s(), ob);
    statistics.add(ob, scene.speed_profile());
  }
  const double row_s = (omp_get_wtime() - t0) / kRows;
  const ElectricCoupling* potential = spec.outputs.potential_snapshots ? electric.get() : nullptr;
  constexpr int kSnapshots = 2;
  t0 = omp_get_wtime();
  for (int k = 0; k < kSnapshots; ++k) write_snapshot(writer, scene, potential);
  const double snapshot_s = (omp_get_wtime() - t0) / kSnapshots;
  t0 = omp_get_wtime();
  writer.write_checkpoint(run_checkpoint(scene, statistics, electric.get()));
  const double checkpoint_s = omp_get_wtime() - t0;
  writer.discard();  // timed output only: neither the file nor its checkpoint copy is kept

  // The projection: the paper's duration at this step, with the output of a run per simulated
  // second (rows, snapshots, checkpoints and potential solves at the spec's intervals).
  const std::int64_t total = spec.run.total_steps();
  const double duration = spec.run.duration_s;
  const double step_s = step_wall_s / o.steps;
  const double rows =
      static_cast<double>(total / steps_of(spec.outputs.observables_interval_s, dt));
  const double snaps =
      1.0 + static_cast<double>(total / steps_of(spec.outputs.snapshot_interval_s, dt));
  const double ckpts =
      static_cast<double>((total - 1) / steps_of(spec.outputs.checkpoint_interval_s, dt));
  const double solves = electric ? static_cast<double>(total / spec.electric.solve_every) : 0.0;
  const double electric_solve_s = electric_solves > 0 ? electric_s / electric_solves : 0.0;
  const double output_s = rows * row_s + snaps * snapshot_s + ckpts * checkpoint_s +
                          solves * electric_solve_s + electric_first_s;
  const double projected_s = setup_s + field_map_s + static_cast<double>(total) * step_s + output_s;

  nlohmann::json out = bench_environment(o.threads);
  out["bench"] = "full";
  out["fidelity"] = o.fidelity;
  out["fidelity_source"] = specs.fidelity_source;
  out["spec_patch"] = o.spec_patch.empty() ? nlohmann::json() : nlohmann::json(o.spec_patch);
  out["particles"] = sim.particles().size();
  out["steps"] = o.steps;
  out["warmup"] = o.warmup;
  out["time_step_s"] = dt;
  out["cutoff_diameters"] = spec.dipoles.cutoff_diameters;
  out["update_interval_steps"] = spec.dipoles.update_interval_steps;
  out["electric_solve_every"] = spec.electric.enabled ? spec.electric.solve_every : 0;
  out["ns_per_particle_step"] = step_s * 1e9 / n;
  out["cpu_ns_per_particle_step"] = cpu_s * 1e9 / (o.steps * n);
  out["ms_per_step"] = step_s * 1e3;
  nlohmann::json by_part = nlohmann::json::object();
  for (std::size_t k = 0; k < sim.timings().size(); ++k) {
    by_part[sim.timings()[k].model] =
        (sim.timings()[k].seconds - model_s0[k]) * 1e9 / (o.steps * n);
  }
  by_part["integrate"] = (sim.integrate_seconds() - integrate0) * 1e9 / (o.steps * n);
  out["ns_per_particle_step_by_part"] = by_part;
  if (o.phases) {
    // Wall ms per step in each phase of the step; "other" is the rest of the step's time.
    nlohmann::json phases = nlohmann::json::object();
    double timed_s = 0.0;
    for (int k = 0; k < static_cast<int>(Phase::kCount); ++k) {
      const double s = PhaseTimes::seconds(static_cast<Phase>(k));
      phases[phase_name(static_cast<Phase>(k))] = s * 1e3 / o.steps;
      timed_s += s;
    }
    phases["other"] = (step_wall_s - timed_s) * 1e3 / o.steps;
    out["ms_per_step_by_phase"] = phases;
  }
  if (const InducedDipoleModel* d = scene.dipoles()) {
    const DipoleSolveStats& st = d->stats();
    const double sv = static_cast<double>(st.solves - stats0.solves);
    out["dipole_solves"] = sv;
    out["dipole_products_per_solve"] =
        sv > 0 ? static_cast<double>(st.iterations - stats0.iterations) / sv : 0.0;
    out["dipole_coupled_pairs_per_particle"] = static_cast<double>(st.last_coupled_pairs) / n;
    out["dipole_far_update_factor"] = d->options().far_update_factor;
    out["dipole_far_carriers"] = d->far_carriers();
    out["dipole_force_interval_steps"] = d->options().force_interval_steps;
    out["dipole_far_field_interval_steps"] = d->options().far_field_interval_steps;
    out["dipole_far_field_updates"] = d->far_field_updates();
    out["dipole_force_updates_per_1000_steps"] =
        1000.0 * static_cast<double>(d->force_updates() - force_updates0) / o.steps;
    out["dipole_neighbor_builds_per_1000_steps"] =
        1000.0 * static_cast<double>(d->neighbor_builds() - dipole_builds0) / o.steps;
    out["dipole_neighbor_patches_per_1000_steps"] =
        1000.0 * static_cast<double>(d->neighbor_patches() - dipole_patches0) / o.steps;
  }
  const ContactStatistics& cs = scene.contacts().statistics();
  out["contact_neighbor_builds_per_1000_steps"] =
      1000.0 * static_cast<double>(cs.list_builds - contacts0.list_builds) / o.steps;
  out["contact_neighbor_patches_per_1000_steps"] =
      1000.0 * static_cast<double>(cs.list_patches - contacts0.list_patches) / o.steps;
  out["contact_near_builds_per_1000_steps"] =
      1000.0 * static_cast<double>(cs.near_builds - contacts0.near_builds) / o.steps;
  out["setup_s"] = setup_s;
  out["field_map_s"] = field_map_s;
  out["observation_row_s"] = row_s;
  out["snapshot_s"] = snapshot_s;
  out["checkpoint_s"] = checkpoint_s;
  out["electric_first_solve_s"] = electric_first_s;
  out["electric_solve_s"] = electric_solve_s;
  out["output_s_per_simulated_s"] = output_s / duration;
  out["projected_duration_s"] = duration;
  out["projected_steps"] = total;
  out["projected_wall_s"] = projected_s;
  const MetricError error = max_metric_error_percent(specs);
  out["max_metric_error_percent"] =
      error.percent ? nlohmann::json(*error.percent) : nlohmann::json();
  out["max_metric_error_source"] = error.source;
  // The OpenMP wait policy this process runs under (the executable picks one when neither is
  // set: server/cli/main.cc).
  for (const char* var : {"OMP_WAIT_POLICY", "GOMP_SPINCOUNT"}) {
    const char* v = std::getenv(var);
    out[var] = v ? nlohmann::json(v) : nlohmann::json();
  }
  out["fill_order"] = o.fill_order;
  out["reorders"] = scene.reorders();
  out["settled_state"] = settled.path;
  out["settle_s"] = o.settle_s;
  out["settle_from_cache"] = settled.from_cache;
  out["settle_wall_s"] = settled.settle_wall_s;
  std::cout << out.dump() << std::endl;
}

const BenchRegistrar kFullBench("full", [](cli::App& bench) {
  auto o = std::make_shared<FullBenchOptions>();
  auto* c = bench.add_subcommand(
      "full",
      "The paper's full scene (table1-with) from a settled state: time per step and the "
      "projected wall time of its 0.05 s");
  c->add_option("--steps", o->steps, "timed steps")->check(cli::PositiveNumber);
  c->add_option("--warmup", o->warmup, "untimed steps after the settled state")
      ->check(cli::NonNegativeNumber);
  c->add_option("--threads", o->threads, "OpenMP threads")->check(cli::Range(1, 256));
  c->add_option("--fidelity", o->fidelity, "reference (the paper's settings) or auto (T = 5 %)")
      ->check(cli::IsMember({"reference", "auto"}));
  c->add_option("--spec", o->spec_patch, "JSON merge patch applied to the scene's spec");
  c->add_option("--cache-dir", o->cache_dir,
                "settled states (default $XDG_CACHE_HOME/magbrush or ~/.cache/magbrush)");
  c->add_option("--settle-s", o->settle_s, "simulated time of the settle from the initial fill")
      ->check(cli::Range(1e-9, 1.0));
  c->add_option("--far-factor", o->far_factor,
                "/dipoles/far_update_factor of the timed run (moments of carriers beyond the nip "
                "window and far_margin_deg re-solved this many times less often)")
      ->check(cli::Range(1, 1000000));
  c->add_option("--force-interval", o->force_interval,
                "/dipoles/force_interval_steps of the timed run (the field sample and the dipole "
                "forces computed every this many steps and held in between)")
      ->check(cli::Range(1, 100));
  c->add_option("--far-field", o->far_field,
                "/dipoles/far_field_interval_steps of the timed run (the far field of the dipoles "
                "recomputed every this many steps into a lab-frame map; 0: the spec's own)")
      ->check(cli::Range(0, 1000000000));
  c->add_flag("--fill-order", o->fill_order,
              "time the settled carriers in their fill order, without the scene's spatial reorder "
              "(what the reorder gains)");
  c->add_flag("--phases", o->phases,
              "time the phases of a step (field sampling, lists, contacts, moment solve, dipole "
              "forces, integration, recycling, ...): ms_per_step_by_phase");
  c->callback([o] { run_full_bench(*o); });
});

}  // namespace
}  // namespace magbrush
