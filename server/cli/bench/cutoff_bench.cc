// `magbrush bench cutoff RESULT.h5`: the dipole cutoff against every pair, on one state of a run.
//
// The carriers of the result's last state (its checkpoint, else its last snapshot) are put in the
// run's field (the tabulated sector field of its spec), and their moments and magnetic forces
// solved once with every pair and every axial image (magnetics/dipole_sum.h: the reference)
// and once per cutoff of --cutoffs (the same solver with only the pairs within the cutoff, which
// dipole_sum_test shows is the engine's sum). For each cutoff it prints how far the moments and
// forces are from the reference: over every carrier, over the carriers in the nip window, and
// for two loads that the nip's metrics follow:
//   - tip load: the magnetic force on the carriers touching the development roll along the
//     roll's inward normal, summed (what presses the brush's tips onto the roll, and so the
//     friction behind the shear per contact);
//   - sleeve pull: the magnetic force on the carriers of the nip window towards the magnet
//     roll's axis, summed (what holds the brush to the sleeve there);
// and the field the cutoff leaves out (every pair minus the pairs within the cutoff, at the
// reference's moments) along the applied field, as a percentage of it, averaged over the nip
// (negative: the far carriers demagnetise the nip).
// Static: the same positions for every cutoff, so this measures the force a cutoff leaves out,
// not how a brush grown under that cutoff differs (docs/accuracy.md).
#include <omp.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <sstream>

#include "core/number_text.h"
#include "io/checkpoint.h"
#include "io/result_reader.h"
#include "jobs/job_spec.h"
#include "magnetics/dipole_sum.h"
#include "scene/nip_scene.h"
#include "scene/scene_builder.h"
#include "server/cli/bench/bench_registry.h"

namespace magbrush {
namespace {

struct CutoffBenchOptions {
  std::string result;
  std::vector<double> cutoffs{2.5, 3.0, 3.5, 4.0, 4.5, 6.0, 8.0, 12.0};
  int threads = 1;
  int images = DipoleSumOptions{}.images;
  int force_images = DipoleSumOptions{}.force_images;
  double tolerance = 1e-6;
  // A carrier touches the development roll when its surface is within this fraction of its
  // radius of the roll's (contacts overlap, so touching carriers are below zero).
  double touch_fraction = 0.02;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Relative L2 difference over the carriers `set`.
double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b,
                           const std::vector<std::size_t>& set) {
  double num = 0.0, den = 0.0;
  for (std::size_t i : set) {
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return den > 0.0 ? std::sqrt(num / den) : 0.0;
}

double mean_norm(const std::vector<Vec3>& a, const std::vector<std::size_t>& set) {
  double sum = 0.0;
  for (std::size_t i : set) sum += a[i].norm();
  return set.empty() ? 0.0 : sum / static_cast<double>(set.size());
}

struct Loads {
  double tip_N = 0.0;     // onto the development roll, summed over the touching carriers
  double sleeve_N = 0.0;  // towards the magnet roll's axis, summed over the nip window
};

void run_cutoff_bench(const CutoffBenchOptions& o) {
  omp_set_num_threads(o.threads);
  const ResultReader reader(o.result);
  const JobSpec spec = parse_job_spec(reader.job_spec());
  // The last state: the checkpoint when the run wrote one (the state after its last step),
  // else the last snapshot.
  std::vector<Vec3> x;
  std::vector<double> radius;
  std::string state_text;
  if (has_checkpoint(reader.file())) {
    const Checkpoint c = read_checkpoint(reader.file());
    x = c.position_m;
    radius = c.radius_m;
    state_text =
        "checkpoint at step " + std::to_string(c.step) + ", t = " + number_text(c.time_s) + " s";
  } else {
    const SnapshotView v = reader.snapshot(-1);
    x = v.position_m;
    radius = v.radius_m;
    state_text = "snapshot " + std::to_string(v.index) + " at step " + std::to_string(v.step) +
                 ", t = " + number_text(v.time_s) + " s";
  }
  const NipScene scene(spec);  // the run's geometry, box and field
  const Box& box = scene.simulation().box();
  const std::size_t n = x.size();
  const RollGeometry& rolls = scene.rolls();
  const auto field = spec_sector_field(spec, scene.outer_radius_m() - rolls.magnet_roll_radius_m);
  std::vector<FieldSample> samples;
  field->sample_many(x, samples);

  // The carriers of the nip window and those touching the development roll.
  const Vec3 dev = rolls.development_roll_centre_m();
  std::vector<std::size_t> all(n), nip, tips;
  std::vector<Vec3> tip_normal(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    all[i] = i;
    const Vec3& xi = x[i];
    if (std::abs(NipScene::angle_deg(xi)) <= spec.outputs.nip_half_angle_deg) nip.push_back(i);
    Vec3 to_dev(dev.x() - xi.x(), dev.y() - xi.y(), 0.0);
    const double gap = to_dev.norm() - rolls.development_roll_radius_m - radius[i];
    if (gap < o.touch_fraction * radius[i]) {
      tips.push_back(i);
      tip_normal[i] = to_dev.normalized();  // from the carrier towards the roll's axis
    }
  }
  auto loads = [&](const std::vector<Vec3>& f) {
    Loads l;
    for (std::size_t i : tips) l.tip_N += f[i].dot(tip_normal[i]);
    for (std::size_t i : nip) {
      const Vec3 inward(-x[i].x(), -x[i].y(), 0.0);
      l.sleeve_N += f[i].dot(inward.normalized());
    }
    return l;
  };

  DipoleSumOptions base;
  base.relative_permeability = spec.dipoles.relative_permeability;
  base.axial_period_m = box.periodic[2] ? box.length().z() : 0.0;
  base.images = o.images;
  base.force_images = o.force_images;
  base.tolerance = o.tolerance;

  auto t0 = std::chrono::steady_clock::now();
  const DipoleSumResult ref = solve_dipole_sum(x, radius, samples, base);
  const double ref_wall_s = seconds_since(t0);
  const Loads ref_loads = loads(ref.force_N);

  nlohmann::json result = bench_environment(o.threads);
  result["bench"] = "cutoff";
  result["result"] = o.result;
  result["particles"] = n;
  result["state"] = state_text;
  result["carriers_in_nip"] = nip.size();
  result["carriers_touching_development_roll"] = tips.size();
  result["axial_period_m"] = base.axial_period_m;
  result["images"] = o.images;
  result["force_images"] = o.force_images;
  result["tolerance"] = o.tolerance;
  result["reference"] = {{"coupled_pairs", ref.coupled_pairs},
                         {"iterations", ref.iterations},
                         {"residual", ref.residual},
                         {"wall_s", ref_wall_s},
                         {"mean_moment_nip_A_m2", mean_norm(ref.moment_A_m2, nip)},
                         {"tip_load_N", ref_loads.tip_N},
                         {"sleeve_pull_N", ref_loads.sleeve_N}};
  // The applied field's direction and size at each carrier of the nip.
  std::vector<Vec3> applied_unit(n, Vec3::Zero());
  std::vector<double> applied_T(n, 0.0);
  for (std::size_t i : nip) {
    applied_T[i] = samples[i].B_T.norm();
    if (applied_T[i] > 0.0) applied_unit[i] = samples[i].B_T / applied_T[i];
  }
  // Mean over the nip of a field's component along the applied field, over the applied field.
  auto along_applied = [&](const std::vector<Vec3>& b) {
    double sum = 0.0;
    for (std::size_t i : nip) {
      if (applied_T[i] > 0.0) sum += b[i].dot(applied_unit[i]) / applied_T[i];
    }
    return nip.empty() ? 0.0 : 100.0 * sum / static_cast<double>(nip.size());
  };
  result["reference"]["dipole_field_along_applied_nip_percent"] = along_applied(ref.field_T);
  std::ostringstream table;
  table << "cutoff (d) | pairs/carrier | moment err all | moment err nip | mean |m| nip | "
           "force err all | force err nip | tip load | sleeve pull | left-out field | wall s\n";
  auto percent = [](double a, double b) { return 100.0 * (a / b - 1.0); };
  nlohmann::json rows = nlohmann::json::array();
  for (double c : o.cutoffs) {
    DipoleSumOptions oc = base;
    oc.cutoff_diameters = c;
    t0 = std::chrono::steady_clock::now();
    const DipoleSumResult r = solve_dipole_sum(x, radius, samples, oc);
    const double wall_s = seconds_since(t0);
    const Loads l = loads(r.force_N);
    // The field the cutoff leaves out, at the reference's moments: every pair minus the pairs
    // within the cutoff.
    std::vector<Vec3> left_out = dipole_sum_field_T(x, radius, ref.moment_A_m2, oc);
    for (std::size_t i = 0; i < n; ++i) left_out[i] = ref.field_T[i] - left_out[i];
    nlohmann::json row = {
        {"cutoff_diameters", c},
        {"coupled_pairs_per_carrier", 2.0 * static_cast<double>(r.coupled_pairs) / n},
        {"moment_error_all", relative_difference(r.moment_A_m2, ref.moment_A_m2, all)},
        {"moment_error_nip", relative_difference(r.moment_A_m2, ref.moment_A_m2, nip)},
        {"mean_moment_nip_percent",
         percent(mean_norm(r.moment_A_m2, nip), mean_norm(ref.moment_A_m2, nip))},
        {"force_error_all", relative_difference(r.force_N, ref.force_N, all)},
        {"force_error_nip", relative_difference(r.force_N, ref.force_N, nip)},
        {"tip_load_percent", percent(l.tip_N, ref_loads.tip_N)},
        {"sleeve_pull_percent", percent(l.sleeve_N, ref_loads.sleeve_N)},
        {"left_out_field_along_applied_nip_percent", along_applied(left_out)},
        {"iterations", r.iterations},
        {"wall_s", wall_s}};
    char line[320];
    std::snprintf(line, sizeof line,
                  "%10.2f | %13.1f | %14.4f | %14.4f | %+11.2f%% | %13.4f | %13.4f | %+7.2f%% | "
                  "%+10.2f%% | %+13.2f%% | %6.1f\n",
                  c, row["coupled_pairs_per_carrier"].get<double>(),
                  row["moment_error_all"].get<double>(), row["moment_error_nip"].get<double>(),
                  row["mean_moment_nip_percent"].get<double>(),
                  row["force_error_all"].get<double>(), row["force_error_nip"].get<double>(),
                  row["tip_load_percent"].get<double>(), row["sleeve_pull_percent"].get<double>(),
                  row["left_out_field_along_applied_nip_percent"].get<double>(), wall_s);
    table << line;
    std::cerr << line << std::flush;
    rows.push_back(row);
  }
  result["cutoffs"] = rows;
  std::cerr << "every pair and image: " << ref.coupled_pairs << " pairs, " << ref.iterations
            << " products, residual " << ref.residual << ", " << ref_wall_s << " s; " << nip.size()
            << " carriers in the nip, " << tips.size()
            << " touching the development roll (tip load " << ref_loads.tip_N << " N, sleeve pull "
            << ref_loads.sleeve_N << " N); the carriers' own field in the "
            << "nip along the applied field: "
            << result["reference"]["dipole_field_along_applied_nip_percent"].get<double>()
            << " % of it\n"
            << table.str();
  std::cout << result.dump() << std::endl;
}

const BenchRegistrar kCutoffBench("cutoff", [](cli::App& bench) {
  auto o = std::make_shared<CutoffBenchOptions>();
  auto* c = bench.add_subcommand(
      "cutoff",
      "The dipole cutoff against every pair and axial image, on the last state of a result");
  c->add_option("result", o->result, "a result file (HDF5) with a checkpoint")->required();
  c->add_option("--cutoffs", o->cutoffs, "cutoffs to compare, in diameters")
      ->delimiter(',')
      ->check(cli::Range(1.0, 1.0e6));
  c->add_option("--threads", o->threads, "OpenMP threads")->check(cli::Range(1, 256));
  c->add_option("--images", o->images, "explicit axial images on each side in the field")
      ->check(cli::Range(0, 10000));
  c->add_option("--force-images", o->force_images, "axial images on each side in the forces")
      ->check(cli::Range(0, 10000));
  c->add_option("--tolerance", o->tolerance, "relative residual of every solve")
      ->check(cli::Range(1e-14, 0.5));
  c->callback([o] { run_cutoff_bench(*o); });
});

}  // namespace
}  // namespace magbrush
