// `magbrush bench field`: cost of the magnets' field, closed form against the tabulated
// FieldMap (Taylor and bilinear), and the tabulation error, for carriers near the nip.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <random>

#include "core/units.h"
#include "magnetics/field_map.h"
#include "server/cli/bench/bench_registry.h"

namespace magbrush {
namespace {

struct FieldBenchOptions {
  int points = 10000;         // carriers per step, as in the paper
  double thickness_m = 1e-3;  // carriers within this distance of the magnet sleeve
  double sector_deg = 90.0;   // polar angles [-sector, +sector]
  double spacing_m = 5e-5;
  int order = 4;
  int repeat = 5;
  std::uint64_t seed = 1;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Median ns per evaluation of sample_many over `pts`, `repeat` timed passes after one warm-up.
double time_field(const ExternalField& f, const std::vector<Vec3>& pts, int repeat,
                  double& checksum) {
  std::vector<FieldSample> out;
  f.sample_many(pts, out);
  std::vector<double> ns;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f.sample_many(pts, out);
    ns.push_back(seconds_since(t0) * 1e9 / pts.size());
    for (const FieldSample& s : out) checksum += s.B_T.x() + s.grad_B_T_per_m(0, 1);
  }
  return median(ns);
}

nlohmann::json errors(const ExternalField& exact, const ExternalField& map,
                      const std::vector<Vec3>& pts) {
  double eb = 0, eg = 0, mb = 0, mg = 0;
  for (const Vec3& x : pts) {
    const FieldSample a = exact.sample(x), b = map.sample(x);
    const double rb = (a.B_T - b.B_T).norm() / a.B_T.norm();
    const double rg = (a.grad_B_T_per_m - b.grad_B_T_per_m).norm() / a.grad_B_T_per_m.norm();
    eb = std::max(eb, rb);
    eg = std::max(eg, rg);
    mb += rb / pts.size();
    mg += rg / pts.size();
  }
  return {{"max_rel_err_B", eb},
          {"max_rel_err_grad_B", eg},
          {"mean_rel_err_B", mb},
          {"mean_rel_err_grad_B", mg}};
}

void run_field_bench(const FieldBenchOptions& o) {
  const RollGeometry g;
  const MagnetConfig config = default_magnet_config();
  auto exact = std::make_shared<MagnetAssembly>(make_magnet_assembly(config, g, true));

  // Carriers: uniform in the annulus next to the sleeve, outside the development roll.
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vec3 cd = g.development_roll_centre_m();
  std::vector<Vec3> pts;
  while (static_cast<int>(pts.size()) < o.points) {
    const double r = g.magnet_roll_radius_m + o.thickness_m * u(rng);
    const double t = (-o.sector_deg + 2 * o.sector_deg * u(rng)) * kPi / 180;
    const Vec3 x(r * std::cos(t), r * std::sin(t), 0);
    if ((x - cd).norm() >= g.development_roll_radius_m) pts.push_back(x);
  }
  // The same carriers in spatial order (rows of one grid spacing), as a cell-sorted store has.
  std::vector<Vec3> sorted = pts;
  std::sort(sorted.begin(), sorted.end(), [&](const Vec3& a, const Vec3& b) {
    const long ra = std::lround(a.y() / o.spacing_m), rb = std::lround(b.y() / o.spacing_m);
    return ra != rb ? ra < rb : a.x() < b.x();
  });

  const FieldMapGrid grid = annulus_grid(g, o.thickness_m + 2 * o.spacing_m, -o.sector_deg - 2,
                                         o.sector_deg + 2, o.spacing_m);
  auto t0 = std::chrono::steady_clock::now();
  const FieldMap taylor(exact, grid, FieldInterpolation::kTaylor, o.order);
  const double taylor_build_s = seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  const FieldMap bilinear(exact, grid, FieldInterpolation::kBilinear);
  const double bilinear_build_s = seconds_since(t0);

  double checksum = 0;
  nlohmann::json out = bench_environment(1);
  out["bench"] = "field";
  out["points"] = pts.size();
  out["region"] = {{"thickness_m", o.thickness_m}, {"sector_deg", o.sector_deg}};
  out["charged_faces"] = exact->charged_face_count();
  out["repeat"] = o.repeat;
  out["closed_form_ns_per_eval"] = time_field(*exact, sorted, o.repeat, checksum);
  nlohmann::json t = errors(*exact, taylor, pts);
  t["ns_per_eval"] = time_field(taylor, sorted, o.repeat, checksum);
  t["ns_per_eval_random_order"] = time_field(taylor, pts, o.repeat, checksum);
  t["order"] = o.order;
  t["build_s"] = taylor_build_s;
  t["memory_bytes"] = taylor.memory_bytes();
  nlohmann::json b = errors(*exact, bilinear, pts);
  b["ns_per_eval"] = time_field(bilinear, sorted, o.repeat, checksum);
  b["ns_per_eval_random_order"] = time_field(bilinear, pts, o.repeat, checksum);
  b["build_s"] = bilinear_build_s;
  b["memory_bytes"] = bilinear.memory_bytes();
  out["table"] = {{"spacing_m", o.spacing_m}, {"nodes", taylor.node_count()}};
  out["taylor"] = t;
  out["bilinear"] = b;
  out["checksum"] = checksum;  // keeps the timed work observable
  std::cout << out.dump() << std::endl;
}

const BenchRegistrar kFieldBench("field", [](cli::App& bench) {
  auto o = std::make_shared<FieldBenchOptions>();
  auto* c = bench.add_subcommand(
      "field", "Magnet field: closed form vs tabulated (ns per evaluation, interpolation error)");
  c->add_option("--points", o->points, "carrier positions")->check(cli::Range(1, 10000000));
  c->add_option("--thickness", o->thickness_m, "carrier layer above the sleeve (m)")
      ->check(cli::PositiveNumber);
  c->add_option("--sector", o->sector_deg, "half-angle of the sector (deg)")
      ->check(cli::Range(1.0, 180.0));
  c->add_option("--spacing", o->spacing_m, "table node spacing (m)")->check(cli::PositiveNumber);
  c->add_option("--order", o->order, "Taylor order of the table")->check(cli::Range(1, 6));
  c->add_option("--repeat", o->repeat, "timed passes (median reported)")
      ->check(cli::Range(1, 1000));
  c->add_option("--seed", o->seed, "seed of the carrier positions");
  c->callback([o] { run_field_bench(*o); });
});

}  // namespace
}  // namespace magbrush
