// run_job: one job from its canonical spec to its HDF5 result and summary (jobs/job_runner.h).
#include <chrono>
#include <cmath>

#include "core/build_info.h"
#include "core/error.h"
#include "electric/nip_potential.h"
#include "io/result_writer.h"
#include "jobs/block_average.h"
#include "jobs/job_runner.h"
#include "jobs/job_spec.h"
#include "jobs/nip_scene.h"
#include "magnetics/field_grid.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace {

double wall_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::int64_t steps_of(double interval_s, double dt_s) {
  return std::max<std::int64_t>(1, std::llround(interval_s / dt_s));
}

NipElectricOptions electric_options(const JobSpec& spec) {
  NipElectricOptions o;
  const RollGeometry rolls = spec.geometry.roll_geometry();
  o.geometry.magnet_radius_m = rolls.magnet_roll_radius_m;
  o.geometry.development_radius_m = rolls.development_roll_radius_m;
  o.geometry.gap_m = rolls.gap_m;
  o.geometry.spacing_m = spec.electric.grid_spacing_m;
  o.geometry.half_height_m = spec.electric.region_half_height_m;
  o.geometry.x_margin_m = spec.electric.region_margin_m;
  o.bias.offset_V = spec.electric.offset_V;
  o.bias.amplitude_V = spec.electric.amplitude_V;
  o.bias.frequency_Hz = spec.electric.frequency_Hz;
  o.carrier_eps_r = spec.carriers.relative_permittivity;
  o.mixing_rule = spec.electric.mixing_rule;
  o.solver.relative_tolerance = spec.electric.tolerance;
  o.solver.max_iterations = static_cast<int>(spec.electric.max_iterations);
  return o;
}

void add_average(nlohmann::json& summary, const std::string& name,
                 const std::vector<double>& series) {
  const BlockAverage a = block_average(series);
  summary[name + "_mean"] = a.mean;
  summary[name + "_stderr"] = a.stderr_of_mean;
}

}  // namespace

nlohmann::json run_job(const nlohmann::json& canonical_spec, const std::string& result_path,
                       const ProgressCallback& progress) {
  const JobSpec spec = parse_job_spec(canonical_spec);
  const double wall0 = wall_seconds();
  NipScene scene(spec);
  Simulation& sim = scene.simulation();
  const double setup_s = wall_seconds() - wall0;

  ResultHeader header;
  header.creator_version = version();
  header.creator_git_revision = git_revision();
  header.box = sim.box();
  header.content.velocity = spec.outputs.snapshot_fields.velocity;
  header.content.angular_velocity = spec.outputs.snapshot_fields.angular_velocity;
  header.content.magnetic_moment = spec.outputs.snapshot_fields.magnetic_moment;
  header.content.force = spec.outputs.snapshot_fields.force;
  header.deflate_level = static_cast<int>(spec.outputs.deflate_level);
  header.canonical_spec = canonical_spec;
  header.write_xdmf = spec.outputs.xdmf;
  // An interrupted run of the same spec left a partial file with a checkpoint: continue it.
  std::unique_ptr<ResultWriter> writer_ptr = ResultWriter::resume(result_path);
  if (writer_ptr) {
    bool same_spec = false;
    try {
      same_spec = nlohmann::json::parse(writer_ptr->file().read_string("parameters/job_spec")) ==
                  canonical_spec;
    } catch (const std::exception&) {
    }
    if (!same_spec) writer_ptr.reset();  // another job's partial file: start afresh
  }
  const bool resuming = writer_ptr != nullptr;
  if (!writer_ptr) writer_ptr = std::make_unique<ResultWriter>(result_path, header);
  ResultWriter& writer = *writer_ptr;

  try {
    const RollGeometry rolls = spec.geometry.roll_geometry();
    if (spec.outputs.field_map.enabled && !resuming) {
      const auto& m = spec.outputs.field_map;
      const MagnetAssembly magnets = make_magnet_assembly(spec.magnets, rolls);
      const SampledField f = sample_field_on_grid(
          magnets, FieldMapGrid{m.x_min_m, m.x_max_m, m.y_min_m, m.y_max_m, m.spacing_m});
      H5Group fields = writer.fields();
      H5Group magnetic = fields.create_group("magnetic");
      write_sampled_field(magnetic, f, magnets, spec.magnets.counter_magnet.installed,
                          to_json(spec.magnets).dump());
    }
    std::unique_ptr<NipPotential> electric;
    if (spec.electric.enabled) electric = std::make_unique<NipPotential>(electric_options(spec));
    Grid2D rho;
    if (electric && spec.electric.charge_density_C_m3 != 0.0) {
      rho = Grid2D(electric->grid(), spec.electric.charge_density_C_m3);
    }

    const double dt = spec.run.dt_s;
    const std::int64_t total = spec.run.total_steps();
    const std::int64_t warmup_steps = std::llround(spec.run.warmup_s / dt);
    const std::int64_t every_obs = steps_of(spec.outputs.observables_interval_s, dt);
    const std::int64_t every_snap = steps_of(spec.outputs.snapshot_interval_s, dt);
    const std::int64_t every_solve = spec.electric.solve_every;
    const std::int64_t every_checkpoint = steps_of(spec.outputs.checkpoint_interval_s, dt);
    std::vector<double> nip_series, shear_series, contact_series, torque_series, drag_series;
    std::vector<SurfaceFieldSample> surface_series;
    std::vector<double> speed_sum(static_cast<std::size_t>(spec.outputs.angle_bins), 0.0);
    std::vector<double> speed_count(speed_sum.size(), 0.0);
    double electric_s = 0.0;
    double last_report = wall_seconds();
    const double loop0 = last_report;

    auto snapshot = [&] {
      scene.store_moments();
      writer.append_snapshot(sim.step_index(), sim.time_s(), sim.particles());
      writer.append_vector("brush_speed_ratio", sim.step_index(), sim.time_s(),
                           scene.speed_profile(), "1");
      writer.append_vector("brush_height", sim.step_index(), sim.time_s(),
                           scene.height_profile_m(), "m");
      if (electric && spec.outputs.potential_snapshots) {
        const GridLayout& l = electric->grid();
        writer.append_potential(sim.step_index(), sim.time_s(),
                                Grid2DInfo{l.nx, l.ny, l.x_m(0), l.y_m(0), l.spacing_m, l.spacing_m},
                                electric->potential().values());
      }
    };
    auto solve_electric = [&] {
      const double t0 = wall_seconds();
      const ParticleStore& p = sim.particles();
      electric->solve(p.position, p.radius, spec.geometry.axial_length_m,
                      electric->options().bias.at(sim.time_s()), rho);
      electric_s += wall_seconds() - t0;
      if (sim.step_index() >= warmup_steps) surface_series.push_back(electric->surface_sample(sim.time_s()));
    };

    // The run's own state beside the scene's, for checkpoints: the statistics so far and the
    // electric solver's warm start.
    auto save_run_state = [&](Checkpoint& c) {
      c.extra["run.nip"] = nip_series;
      c.extra["run.shear"] = shear_series;
      c.extra["run.contacts"] = contact_series;
      c.extra["run.torque"] = torque_series;
      c.extra["run.drag"] = drag_series;
      c.extra["run.speed_sum"] = speed_sum;
      c.extra["run.speed_count"] = speed_count;
      if (electric) {
        c.extra["run.electric_warm_start"] = electric->warm_start();
        c.extra["run.electric_potential_V"] = {electric->development_potential_V()};
        std::vector<double>& flat = c.extra["run.surface_series"];
        for (const SurfaceFieldSample& f : surface_series) {
          flat.push_back(f.time_s);
          flat.push_back(f.electrode_potential_V);
          flat.push_back(static_cast<double>(f.normal_field_V_per_m.size()));
          flat.insert(flat.end(), f.normal_field_V_per_m.begin(), f.normal_field_V_per_m.end());
        }
      }
    };
    auto restore_run_state = [&](const Checkpoint& c) {
      nip_series = state_at(c.extra, "run.nip");
      shear_series = state_at(c.extra, "run.shear");
      contact_series = state_at(c.extra, "run.contacts");
      torque_series = state_at(c.extra, "run.torque");
      drag_series = state_at(c.extra, "run.drag");
      speed_sum = state_at(c.extra, "run.speed_sum");
      speed_count = state_at(c.extra, "run.speed_count");
      if (electric) {
        electric->restore_warm_start(state_at(c.extra, "run.electric_warm_start"),
                                     state_at(c.extra, "run.electric_potential_V").at(0));
        const std::vector<double>& flat = state_at(c.extra, "run.surface_series");
        for (std::size_t k = 0; k + 3 <= flat.size();) {
          SurfaceFieldSample f;
          f.time_s = flat[k];
          f.electrode_potential_V = flat[k + 1];
          const auto len = static_cast<std::size_t>(flat[k + 2]);
          f.normal_field_V_per_m.assign(flat.begin() + static_cast<std::ptrdiff_t>(k + 3),
                                        flat.begin() + static_cast<std::ptrdiff_t>(k + 3 + len));
          surface_series.push_back(std::move(f));
          k += 3 + len;
        }
      }
    };

    if (resuming) {
      const Checkpoint& c = *writer.resumed_from();
      scene.restore(c);
      restore_run_state(c);
    } else {
      if (electric) solve_electric();
      snapshot();
    }
    const std::int64_t first_step = sim.step_index();
    while (sim.step_index() < total) {
      scene.step();
      const std::int64_t s = sim.step_index();
      if (electric && s % every_solve == 0) solve_electric();
      if (s % every_obs == 0) {
        const NipObservation o = scene.observe();
        const double t = sim.time_s();
        writer.append_scalar("carriers_in_nip", s, t, o.carriers_in_nip, "1");
        writer.append_scalar("shear_per_contact", s, t, o.shear_per_contact_uN, "uN");
        writer.append_scalar("development_roll_contacts", s, t, o.dev_contacts, "1");
        writer.append_scalar("development_roll_torque", s, t, o.dev_torque_N_m, "N m");
        if (s >= warmup_steps) {
          nip_series.push_back(o.carriers_in_nip);
          contact_series.push_back(o.dev_contacts);
          torque_series.push_back(o.dev_torque_N_m);
          if (o.dev_contacts > 0) {
            shear_series.push_back(o.shear_per_contact_uN);
            drag_series.push_back(o.dev_drag_per_contact_uN);
          }
          const std::vector<double> speed = scene.speed_profile();
          for (std::size_t b = 0; b < speed.size(); ++b) {
            if (!std::isnan(speed[b])) {
              speed_sum[b] += speed[b];
              speed_count[b] += 1.0;
            }
          }
        }
      }
      if (s % every_snap == 0) snapshot();
      if (s % every_checkpoint == 0 && s < total) {
        Checkpoint c = scene.checkpoint();
        save_run_state(c);
        writer.write_checkpoint(c);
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

    nlohmann::json summary;
    add_average(summary, "carriers_in_nip", nip_series);
    add_average(summary, "shear_per_contact_uN", shear_series);
    add_average(summary, "development_roll_contacts", contact_series);
    add_average(summary, "development_roll_torque_N_m", torque_series);
    add_average(summary, "development_roll_drag_per_contact_uN", drag_series);
    // Brush speed / v_s: in the nip window and just before it (the paper's Fig. 5 contrast).
    const std::vector<double> centres = scene.bin_centres_deg();
    double nip_sum = 0, nip_n = 0, pre_sum = 0, pre_n = 0;
    for (std::size_t b = 0; b < centres.size(); ++b) {
      if (speed_count[b] == 0) continue;
      const double v = speed_sum[b] / speed_count[b];
      if (std::abs(centres[b]) <= spec.outputs.nip_half_angle_deg) {
        nip_sum += v;
        nip_n += 1;
      } else if (centres[b] < -spec.outputs.nip_half_angle_deg) {
        pre_sum += v;
        pre_n += 1;
      }
    }
    summary["brush_speed_ratio_nip_mean"] = nip_n > 0 ? nip_sum / nip_n : 0.0;
    summary["brush_speed_ratio_upstream_mean"] = pre_n > 0 ? pre_sum / pre_n : 0.0;
    if (electric && !surface_series.empty()) {
      const FieldFluctuation ff =
          field_fluctuation(surface_series, electric->reference_field_V_per_m_per_V());
      summary["field_fluctuation_relative_std"] = ff.relative_std;
      summary["field_mean_enhancement"] = ff.mean_enhancement;
    }
    summary["statistics_samples"] = static_cast<std::int64_t>(nip_series.size());
    summary["block_length_s"] =
        static_cast<double>(block_average(nip_series).block_samples) * every_obs * dt;
    summary["carriers"] = static_cast<std::int64_t>(sim.particles().size());
    summary["recycled_carriers"] = scene.recycled();
    summary["recycled_above_layer"] = scene.placed_above_layer();
    summary["supply_max_waiting"] = scene.max_waiting();
    summary["steps"] = sim.step_index();
    summary["resumed_from_step"] = first_step;  // 0: not resumed
    summary["simulated_time_s"] = sim.time_s();
    summary["critical_time_step_s"] = sim.critical_time_step();
    // /run/stability_check "monitor" let a dt above the estimate run: say so in the result.
    if (!sim.time_step_warning().empty()) summary["stability_warning"] = sim.time_step_warning();
    summary["wall_time_s"] = wall_seconds() - wall0;
    summary["steps_per_s"] = static_cast<double>(total - first_step) / loop_s;
    if (scene.dipoles()) {
      summary["dipole_iterations_per_solve"] = scene.dipoles()->stats().iterations_per_solve();
    }

    nlohmann::json timings = {{"setup_s", setup_s}, {"loop_s", loop_s}, {"electric_s", electric_s},
                              {"integrate_s", sim.integrate_seconds()}};
    for (const auto& t : sim.timings()) timings[t.model + "_s"] = t.seconds;
    writer.write_engine({{"threads", spec.run.threads}, {"dt_s", dt},
                         {"critical_time_step_s", sim.critical_time_step()},
                         {"stability_check", to_json(spec)["run"]["stability_check"]},
                         {"stability_warning", sim.time_step_warning()},
                         {"contact_skin_m", 0.04 * spec.carriers.max_diameter_m()}},
                        timings);
    if (progress) {
      JobProgress jp{1.0, sim.time_s(), static_cast<double>(total - first_step) / loop_s, "writing"};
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
