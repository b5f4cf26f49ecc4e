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

#include <algorithm>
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
#include "magnetics/far_field.h"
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
  // --far-map H: the far field as a map over the cross-section (cells of H diameters), see
  // far_map_experiment(); 0 = off.
  double far_map_cell_diameters = 0.0;
  double far_map_cutoff_diameters = 2.5;
  int far_map_iterations = 8;
  double far_map_relaxation = 0.5;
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

  // --far-map: would a lab-frame map of the far field (the field of the carriers beyond the
  // cutoff, averaged over cells of the cross-section and along z, read back at the carriers as
  // an external field) give the cutoff's moment solve the moments of every pair? (a) the map
  // of the reference's own far field, once; (b) self-consistently: from the cutoff's own
  // moments, the map of their far field relaxed into the last map, the moments re-solved with
  // it, repeated, as a run that updates the map every so often would do.
  if (o.far_map_cell_diameters > 0.0) {
    const double d = 2.0 * *std::max_element(radius.begin(), radius.end());
    // The map of a far field (FarFieldMap with nothing held before), and its B read back at the
    // carriers.
    auto map_of = [&](const std::vector<Vec3>& far) {
      FarFieldMap map(o.far_map_cell_diameters * d);
      map.update(x, far, 1.0);
      return map;
    };
    auto read_back = [&](const FarFieldMap& map) {
      std::vector<Vec3> out(n);
      for (std::size_t i = 0; i < n; ++i) out[i] = map.read(x[i]).B_T;
      return out;
    };
    auto mapped = [&](const std::vector<Vec3>& far) { return read_back(map_of(far)); };
    DipoleSumOptions near_o = base;
    near_o.cutoff_diameters = o.far_map_cutoff_diameters;
    t0 = std::chrono::steady_clock::now();
    const DipoleFieldSum every(x, radius, base);
    const DipoleFieldSum near(x, radius, near_o);
    auto far_of = [&](const std::vector<Vec3>& m) {
      std::vector<Vec3> far = every.field_T(m);
      const std::vector<Vec3> nf = near.field_T(m);
      for (std::size_t i = 0; i < n; ++i) far[i] -= nf[i];
      return far;
    };
    auto solve_with = [&](const std::vector<Vec3>& extra) {
      std::vector<FieldSample> with = samples;
      for (std::size_t i = 0; i < n; ++i) with[i].B_T += extra[i];
      return solve_dipole_sum(x, radius, with, near_o);
    };
    auto row_of = [&](const std::string& what, const DipoleSumResult& r) {
      return nlohmann::json{
          {"what", what},
          {"moment_error_nip", relative_difference(r.moment_A_m2, ref.moment_A_m2, nip)},
          {"mean_moment_nip_percent",
           percent(mean_norm(r.moment_A_m2, nip), mean_norm(ref.moment_A_m2, nip))},
          {"force_error_nip", relative_difference(r.force_N, ref.force_N, nip)}};
    };
    nlohmann::json far_rows = nlohmann::json::array();
    // (a) The reference's far field as a map, and as it is at each carrier (no map).
    std::vector<Vec3> exact_far = far_of(ref.moment_A_m2);
    far_rows.push_back(row_of("reference's far field, per carrier", solve_with(exact_far)));
    const FarFieldMap exact_map = map_of(exact_far);
    far_rows.push_back(row_of("reference's far field, mapped", solve_with(read_back(exact_map))));
    // The fast far field (far_field.h: columns near by pair, far as line dipoles) of the
    // reference's moments against the exact one, over the nip.
    FarFieldOptions fast_o;
    fast_o.cutoff_diameters = o.far_map_cutoff_diameters;
    fast_o.axial_period_m = base.axial_period_m;
    fast_o.cell_diameters = o.far_map_cell_diameters;
    fast_o.stencil_cells =
        static_cast<int>(std::ceil(o.far_map_cutoff_diameters / o.far_map_cell_diameters - 1e-9)) +
        1;
    auto fast_of = [&](const std::vector<Vec3>& m) {
      return far_dipole_field_T(x, radius, m, fast_o);
    };
    t0 = std::chrono::steady_clock::now();
    const std::vector<Vec3> fast_far = fast_of(ref.moment_A_m2);
    const double fast_wall_s = seconds_since(t0);
    const double fast_error = relative_difference(fast_far, exact_far, nip);
    // (b) Self-consistent, with the exact far field and with the fast one.
    for (const bool fast : {false, true}) {
      DipoleSumResult r = solve_with(std::vector<Vec3>(n, Vec3::Zero()));
      if (!fast) far_rows.push_back(row_of("cutoff only", r));
      std::vector<Vec3> held(n, Vec3::Zero());
      for (int k = 1; k <= o.far_map_iterations; ++k) {
        const std::vector<Vec3> fresh =
            mapped(fast ? fast_of(r.moment_A_m2) : far_of(r.moment_A_m2));
        for (std::size_t i = 0; i < n; ++i) {
          held[i] += o.far_map_relaxation * (fresh[i] - held[i]);
        }
        r = solve_with(held);
        far_rows.push_back(row_of(std::string(fast ? "fast" : "exact") +
                                      " far field, self-consistent map, update " +
                                      std::to_string(k),
                                  r));
      }
    }
    // The far force (eq. (9) beyond the cutoff) at the reference's moments: every pair's force
    // minus the near pairs', against what a run takes from the map of the reference's far
    // field, its gradient (grad B) m, in the nip and at the carriers touching the roll.
    const std::vector<Vec3> near_force =
        dipole_sum_force_N(x, radius, ref.moment_A_m2, samples, near_o);
    std::vector<Vec3> far_force(n), map_force(n);
    for (std::size_t i = 0; i < n; ++i) {
      far_force[i] = ref.force_N[i] - near_force[i];
      map_force[i] = exact_map.read(x[i]).grad_B_T_per_m * ref.moment_A_m2[i];
    }
    // Each carrier's own far force from the fast far field's gradient (far_field.h), no map.
    std::vector<Mat3> fast_gradient;
    const auto t_gradient = std::chrono::steady_clock::now();
    (void)far_dipole_field_T(x, radius, ref.moment_A_m2, fast_o, &fast_gradient);
    const double fast_gradient_wall_s = seconds_since(t_gradient);
    std::vector<Vec3> fast_force(n);
    for (std::size_t i = 0; i < n; ++i) fast_force[i] = fast_gradient[i] * ref.moment_A_m2[i];
    const Loads far_loads = loads(far_force), map_loads = loads(map_force),
                fast_loads = loads(fast_force);
    const nlohmann::json far_force_json = {
        {"map_error_nip", relative_difference(map_force, far_force, nip)},
        {"map_error_tips", relative_difference(map_force, far_force, tips)},
        {"far_over_total_nip", relative_difference(near_force, ref.force_N, nip)},  // |far| / |all|
        {"tip_load_exact_N", far_loads.tip_N},
        {"tip_load_map_N", map_loads.tip_N},
        {"fast_error_nip", relative_difference(fast_force, far_force, nip)},
        {"fast_error_tips", relative_difference(fast_force, far_force, tips)},
        {"tip_load_fast_N", fast_loads.tip_N}};
    result["far_map"] = {{"cell_diameters", o.far_map_cell_diameters},
                         {"far_force", far_force_json},
                         {"cutoff_diameters", o.far_map_cutoff_diameters},
                         {"relaxation", o.far_map_relaxation},
                         {"fast_stencil_cells", fast_o.stencil_cells},
                         {"fast_far_field_error_nip", fast_error},
                         {"fast_far_field_wall_s", fast_wall_s},
                         {"fast_far_field_with_gradient_wall_s", fast_gradient_wall_s},
                         {"wall_s", seconds_since(t0)},
                         {"rows", far_rows}};
    std::cerr << "far field as a map of cells of " << o.far_map_cell_diameters
              << " diameters at a cutoff of " << o.far_map_cutoff_diameters
              << " diameters: moment error in the nip, mean |m| there and force error in the nip "
                 "against every pair\n";
    std::cerr << "  fast far field (columns within " << fast_o.stencil_cells
              << " cells by pair, the rest as line dipoles) against the exact one in the nip: "
              << fast_error << ", " << fast_wall_s << " s (" << fast_gradient_wall_s
              << " s with each carrier's gradient)\n";
    std::cerr << "  far force (every pair minus the near pairs, at the reference's moments) "
                 "against the map's gradient: error in the nip "
              << far_force_json["map_error_nip"].get<double>() << ", at the tips "
              << far_force_json["map_error_tips"].get<double>() << "; tip load " << far_loads.tip_N
              << " N exact, " << map_loads.tip_N
              << " N from the map; far over total force in the nip "
              << far_force_json["far_over_total_nip"].get<double>() << "\n"
              << "  far force from the fast far field's gradient per carrier: error in the nip "
              << far_force_json["fast_error_nip"].get<double>() << ", at the tips "
              << far_force_json["fast_error_tips"].get<double>() << "; tip load "
              << fast_loads.tip_N << " N\n";
    for (const auto& row : far_rows) {
      char line[200];
      std::snprintf(line, sizeof line, "  %-52s %8.4f %+8.2f%% %8.4f\n",
                    row["what"].get<std::string>().c_str(), row["moment_error_nip"].get<double>(),
                    row["mean_moment_nip_percent"].get<double>(),
                    row["force_error_nip"].get<double>());
      std::cerr << line;
    }
  }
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
  c->add_option("--far-map", o->far_map_cell_diameters,
                "also try the far field as a cross-section map of cells of this many diameters")
      ->check(cli::Range(0.0, 1000.0));
  c->add_option("--far-map-cutoff", o->far_map_cutoff_diameters, "the cutoff under the map")
      ->check(cli::Range(1.0, 1.0e6));
  c->add_option("--far-map-iterations", o->far_map_iterations, "map updates")
      ->check(cli::Range(0, 1000));
  c->add_option("--far-map-relaxation", o->far_map_relaxation,
                "each update moves the map this fraction towards the new one")
      ->check(cli::Range(0.0, 1.0));
  c->callback([o] { run_cutoff_bench(*o); });
});

}  // namespace
}  // namespace magbrush
