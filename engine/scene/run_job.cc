// run_job: one job from its canonical spec to its HDF5 result and summary
// (scene/job_runner.h). A driver over the run's parts: the scene (scene/nip_scene.h), the
// electric coupling, the observers, the checkpoint and the summary.
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "io/result_writer.h"
#include "jobs/fidelity.h"
#include "scene/electric_coupling.h"
#include "scene/job_runner.h"
#include "scene/nip_scene.h"
#include "scene/result_setup.h"
#include "scene/run_checkpoint.h"
#include "scene/run_observers.h"
#include "scene/run_summary.h"
#include "scene/scene_builder.h"

namespace magbrush {
namespace {

double wall_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::int64_t steps_of(double interval_s, double dt_s) {
  return std::max<std::int64_t>(1, std::llround(interval_s / dt_s));
}

// The writer of `result_path`: an interrupted run of the same spec left a partial file with a
// checkpoint, which the run continues; otherwise a new file.
std::unique_ptr<ResultWriter> open_result(const std::string& result_path,
                                          const ResultHeader& header) {
  std::unique_ptr<ResultWriter> writer = ResultWriter::resume(result_path);
  if (writer) {
    bool same_spec = false;
    try {
      same_spec = nlohmann::json::parse(writer->file().read_string("parameters/job_spec")) ==
                  header.canonical_spec;
    } catch (const std::exception&) {
    }
    if (!same_spec) writer.reset();  // another job's partial file: start afresh
  }
  if (!writer) writer = std::make_unique<ResultWriter>(result_path, header);
  return writer;
}

// An auto-fidelity run: the rule's choices and reasons (jobs/fidelity.h) in the summary row
// and in parameters/fidelity (docs/results.md). The spec is already resolved; resolving it
// again gives the same choices and the record of why.
void record_fidelity(const JobSpec& spec, ResultWriter& writer, nlohmann::json& summary) {
  FidelityRecord record;
  resolve_fidelity(spec, &record);
  summary.update(record.summary_fields());
  H5Group g = writer.file().require_group("parameters").require_group("fidelity");
  g.set_attribute("mode", "auto");
  g.set_attribute("rule_version", std::int64_t{kFidelityRuleVersion});
  g.set_attribute("tolerance_percent", record.tolerance_percent);
  g.set_attribute("metrics", record.metrics);
  g.set_attribute("critical_time_step_s", record.critical_time_step_s);
  g.set_attribute("predicted_error_percent", record.predicted_error_percent);
  for (const FidelityChoice& c : record.choices) {
    g.set_attribute(c.key, c.value);
    g.set_attribute(c.key + "_source", c.given ? "given" : "rule");
    g.set_attribute(c.key + "_reason", c.reason);
  }
  g.set_attribute("record_json", record.to_json().dump());
}

// Ends a run asked to shut down: keeps its partial file for resume and throws kCancelled.
// A file without a checkpoint yet is removed (ResultWriter::suspend): nothing to resume from.
[[noreturn]] void stop_for_shutdown(ResultWriter& writer, std::int64_t step) {
  const bool kept = writer.suspend();
  throw Error(Code::kCancelled,
              std::string("stopped for a shutdown; ") +
                  (kept ? "partial file kept, resumable from its last checkpoint"
                        : "no checkpoint yet, nothing kept"),
              Where{.step = step});
}

}  // namespace

nlohmann::json run_job(const nlohmann::json& canonical_spec, const std::string& result_path,
                       const ProgressCallback& progress) {
  return run_job_with_extras(canonical_spec, result_path, progress, RunExtras{});
}

nlohmann::json run_job_with_extras(const nlohmann::json& canonical_spec,
                                   const std::string& result_path, const ProgressCallback& progress,
                                   const RunExtras& extras) {
  const JobSpec spec = parse_job_spec(canonical_spec);
  const std::string& settle_hash = spec.run.initial_state.settle_spec_hash;
  if (settle_hash.empty() != (extras.initial_state == nullptr)) {
    throw Error(Code::kInvalidInput,
                settle_hash.empty()
                    ? std::string("an initial state was given, but the spec starts from the "
                                  "initial fill (/run/initial_state/settle_spec_hash is \"\")")
                    : "the spec starts from the final checkpoint of the job with spec hash " +
                          settle_hash +
                          ": submit it to the service with that job, or give that job's result "
                          "(magbrush run --initial-state RESULT.h5)",
                Where{.pointer = "/run/initial_state/settle_spec_hash"});
  }
  const double wall0 = wall_seconds();
  NipScene scene(spec);
  Simulation& sim = scene.simulation();
  const double setup_s = wall_seconds() - wall0;

  std::unique_ptr<ResultWriter> writer_ptr =
      open_result(result_path, result_header(spec, canonical_spec, sim));
  ResultWriter& writer = *writer_ptr;
  const bool resuming = writer.resumed_from().has_value();

  try {
    if (spec.outputs.field_map.enabled && !resuming) {
      write_field_map(spec, writer);
    }
    const double dt = spec.run.dt_s;
    const std::int64_t total = spec.run.total_steps();
    const std::int64_t warmup_steps = std::llround(spec.run.warmup_s / dt);
    const std::int64_t every_obs = steps_of(spec.outputs.observables_interval_s, dt);
    const std::int64_t every_snap = steps_of(spec.outputs.snapshot_interval_s, dt);
    const std::int64_t every_checkpoint = steps_of(spec.outputs.checkpoint_interval_s, dt);

    std::unique_ptr<ElectricCoupling> electric;
    if (spec.electric.enabled) electric = std::make_unique<ElectricCoupling>(spec, warmup_steps);
    const ElectricCoupling* potential_snapshots =
        spec.outputs.potential_snapshots ? electric.get() : nullptr;
    StatisticsObserver statistics(warmup_steps, static_cast<std::size_t>(spec.outputs.angle_bins));
    statistics.set_nip_window(scene.bin_centres_deg(), spec.outputs.nip_half_angle_deg);

    double last_report = wall_seconds();
    const double loop0 = last_report;
    if (resuming) {
      resume_run(*writer.resumed_from(), scene, statistics, electric.get());
    } else {
      if (extras.initial_state) {
        scene.start_from(*extras.initial_state, spec.run.initial_state.perturbation_relative);
      }
      if (electric) electric->solve(sim);
      write_snapshot(writer, scene, potential_snapshots);
    }
    const std::int64_t first_step = sim.step_index();
    double shutdown_deadline = -1.0;  // wall time by which a shutdown must stop; < 0: none yet
    while (sim.step_index() < total) {
      if (extras.shutdown && extras.shutdown->load(std::memory_order_relaxed)) {
        const std::int64_t s = sim.step_index();
        const double now = wall_seconds();
        if (shutdown_deadline < 0.0) {
          // Steps to the next scheduled checkpoint (or the end), at the speed so far.
          const std::int64_t next = std::min(total, (s / every_checkpoint + 1) * every_checkpoint);
          const double per_step_s =
              s > first_step ? (now - loop0) / static_cast<double>(s - first_step) : 0.0;
          const bool reachable = s > first_step && static_cast<double>(next - s) * per_step_s <=
                                                       extras.shutdown_grace_s;
          shutdown_deadline = reachable ? now + extras.shutdown_grace_s : now;
        }
        if (now >= shutdown_deadline) {
          stop_for_shutdown(writer, s);
        }
      }
      scene.step();
      const std::int64_t s = sim.step_index();
      if (electric && electric->due(s)) electric->solve(sim);
      if (s % every_obs == 0) {
        const NipObservation o = scene.observe();
        write_observation_row(writer, s, sim.time_s(), o);
        if (statistics.collecting(s)) {
          const std::vector<double> profile = scene.speed_profile();
          statistics.add(o, profile);
          if (extras.on_statistics_row) extras.on_statistics_row(scene, profile);
        }
      }
      if (s % every_snap == 0) write_snapshot(writer, scene, potential_snapshots);
      if (s % every_checkpoint == 0 && s < total) {
        writer.write_checkpoint(run_checkpoint(scene, statistics, electric.get()));
        if (shutdown_deadline >= 0.0) stop_for_shutdown(writer, s);
      }
      const double now = wall_seconds();
      if (progress && now - last_report >= spec.run.progress_interval_s) {
        JobProgress jp;
        jp.fraction = static_cast<double>(s) / static_cast<double>(total);
        jp.simulated_time_s = sim.time_s();
        jp.steps_per_s = static_cast<double>(s - first_step) / (now - loop0);
        jp.phase = s < warmup_steps ? "warmup" : "statistics";
        last_report = now;
        if (!progress(jp)) {
          throw Error(Code::kCancelled, "cancelled at " + std::to_string(sim.time_s()) + " s",
                      Where{.step = s});
        }
      }
    }
    const double loop_s = wall_seconds() - loop0;
    sim.check_stability();  // the last state too, before a result is written from it

    RunFigures f;
    f.observables_every_steps = every_obs;
    f.dt_s = dt;
    f.nip_half_angle_deg = spec.outputs.nip_half_angle_deg;
    f.bin_centres_deg = scene.bin_centres_deg();
    if (electric) f.field = electric->fluctuation();
    f.carriers = static_cast<std::int64_t>(sim.particles().size());
    f.recycled_carriers = scene.recycled();
    f.recycled_above_layer = scene.placed_above_layer();
    f.supply_max_waiting = scene.max_waiting();
    f.steps = sim.step_index();
    f.resumed_from_step = extras.initial_state && !resuming ? 0 : first_step;
    f.simulated_time_s = sim.time_s();
    f.critical_time_step_s = sim.critical_time_step();
    f.stability_warning = sim.time_step_warning();
    f.wall_time_s = wall_seconds() - wall0;
    f.steps_per_s = static_cast<double>(total - first_step) / loop_s;
    if (scene.dipoles()) {
      f.dipole_iterations_per_solve = scene.dipoles()->stats().iterations_per_solve();
    }
    nlohmann::json summary = run_summary(statistics.statistics(), f);
    if (spec.fidelity.mode == FidelityMode::kAuto) record_fidelity(spec, writer, summary);
    if (extras.statistics_out) *extras.statistics_out = statistics.statistics();
    write_statistics_series(writer, statistics.statistics());
    if (spec.outputs.final_checkpoint) {
      writer.write_checkpoint(run_checkpoint(scene, statistics, electric.get()));
    }

    nlohmann::json timings = {{"setup_s", setup_s},
                              {"loop_s", loop_s},
                              {"electric_s", electric ? electric->seconds() : 0.0},
                              {"integrate_s", sim.integrate_seconds()}};
    for (const auto& t : sim.timings()) timings[t.model + "_s"] = t.seconds;
    nlohmann::json engine = {{"threads", spec.run.threads},
                             {"dt_s", dt},
                             {"critical_time_step_s", sim.critical_time_step()},
                             {"stability_check", to_json(spec)["run"]["stability_check"]},
                             {"stability_warning", sim.time_step_warning()},
                             {"contact_skin_m", contact_skin_m(spec.carriers)}};
    if (scene.dipoles()) {
      // /dipoles/force_interval_steps: the held dipole forces' schedule as it ran.
      engine["dipole_force_interval_steps"] = spec.dipoles.force_interval_steps;
      engine["dipole_force_updates"] = scene.dipoles()->force_updates();
    }
    if (extras.initial_state) {
      engine["initial_state"] = {
          {"source", extras.initial_state_source},
          {"time_s", extras.initial_state->time_s},
          {"perturbation_relative", spec.run.initial_state.perturbation_relative}};
    }
    writer.write_engine(engine, timings);
    if (progress) {
      JobProgress jp{1.0, sim.time_s(), static_cast<double>(total - first_step) / loop_s,
                     "writing"};
      progress(jp);
    }
    writer.finish(summary);
    return summary;
  } catch (const Error& e) {
    if (e.code() != Code::kCancelled) writer.fail(e);
    throw;
  }
}

}  // namespace magbrush
