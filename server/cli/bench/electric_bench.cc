// `magbrush bench electric`: cost of one nip potential solve on the default grid (10 um
// cells), cold and warm-started, with carriers that move between solves as in a run, for
// each preconditioner; and the cost of filling the permittivity from the carriers.
#include <ctime>
#include <iostream>
#include <memory>
#include <random>

#include "core/units.h"
#include "electric/nip_potential.h"
#include "server/cli/bench/bench_registry.h"

namespace magbrush {
namespace {

struct ElectricBenchOptions {
  int carriers = 5000;  // carriers inside the region
  double radius_m = 25e-6;
  double slab_m = 0.5e-3;
  double spacing_m = 10e-6;
  int solves = 20;              // warm solves timed
  int steps_between = 1000;     // DEM steps of 1e-8 s between solves
  double speed_m_per_s = 0.24;  // carrier speed along the sleeve
  std::uint64_t seed = 1;
};

double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Carriers uniformly in the free part of the region (overlaps allowed: only the fill counts).
std::vector<Vec3> random_carriers(const NipGeometry& g, const ElectricBenchOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Rectangle r = g.resolved_region();
  std::vector<Vec3> c;
  while (static_cast<int>(c.size()) < o.carriers) {
    const Vec3 x(r.x_min_m + (r.x_max_m - r.x_min_m) * u(rng),
                 r.y_min_m + (r.y_max_m - r.y_min_m) * u(rng), o.slab_m * u(rng));
    const double dm = std::hypot(x.x(), x.y()) - g.magnet_radius_m;
    const double dd =
        std::hypot(x.x() - g.development_centre_x_m(), x.y()) - g.development_radius_m;
    if (dm > o.radius_m && dd > o.radius_m) c.push_back(x);
  }
  return c;
}

void run_electric_bench(const ElectricBenchOptions& o) {
  nlohmann::json out = bench_environment(1);
  out["bench"] = "electric";
  out["carriers"] = o.carriers;
  out["spacing_m"] = o.spacing_m;
  out["solves"] = o.solves;
  out["interval_s"] = o.steps_between * 1e-8;
  const BiasVoltage bias;
  for (Preconditioner pc : {Preconditioner::kJacobi, Preconditioner::kIncompleteCholesky,
                            Preconditioner::kModifiedIncompleteCholesky}) {
    NipElectricOptions no;
    no.geometry.spacing_m = o.spacing_m;
    no.solver.preconditioner = pc;
    double t0 = cpu_seconds();
    NipPotential nip(no);
    const double setup_s = cpu_seconds() - t0;
    std::vector<Vec3> c = random_carriers(no.geometry, o);
    const std::vector<double> radii(c.size(), o.radius_m);
    t0 = cpu_seconds();
    const Grid2D eps = carrier_permittivity(nip.grid(), c, radii, o.slab_m, 15.0);
    const double fill_s = cpu_seconds() - t0;
    t0 = cpu_seconds();
    const SolveStats cold = nip.solve_at(0.0, c, radii, o.slab_m);
    const double cold_s = cpu_seconds() - t0;
    // Each carrier moves along its circle about the magnet-roll centre by v dt between solves.
    const double dt = o.steps_between * 1e-8;
    std::vector<double> warm_ms, warm_it;
    for (int k = 1; k <= o.solves; ++k) {
      for (Vec3& x : c) {
        const double r = std::hypot(x.x(), x.y());
        const double a = std::atan2(x.y(), x.x()) + o.speed_m_per_s * dt / r;
        x = Vec3(r * std::cos(a), r * std::sin(a), x.z());
      }
      t0 = cpu_seconds();
      const SolveStats st = nip.solve_at(k * dt, c, radii, o.slab_m);
      warm_ms.push_back(1e3 * (cpu_seconds() - t0));
      warm_it.push_back(st.iterations);
    }
    out[pc == Preconditioner::kJacobi               ? "jacobi"
        : pc == Preconditioner::kIncompleteCholesky ? "ic0"
                                                    : "mic0"] = {
        {"unknowns", nip.solver().unknown_count()}, {"setup_ms", 1e3 * setup_s},
        {"permittivity_fill_ms", 1e3 * fill_s},     {"cold_solve_ms", 1e3 * cold_s},
        {"cold_iterations", cold.iterations},       {"warm_solve_ms_median", median(warm_ms)},
        {"warm_iterations_median", median(warm_it)}};
    (void)eps;
  }
  std::cout << out.dump() << std::endl;
}

const BenchRegistrar kElectricBench("electric", [](cli::App& bench) {
  auto o = std::make_shared<ElectricBenchOptions>();
  auto* c = bench.add_subcommand(
      "electric", "Nip potential: CPU ms per solve (cold, warm) per preconditioner, fill cost");
  c->add_option("--carriers", o->carriers, "carriers in the region")->check(cli::Range(0, 1000000));
  c->add_option("--spacing", o->spacing_m, "grid spacing (m)")->check(cli::PositiveNumber);
  c->add_option("--solves", o->solves, "warm solves timed (median reported)")
      ->check(cli::Range(1, 100000));
  c->add_option("--steps-between", o->steps_between, "DEM steps of 1e-8 s between solves")
      ->check(cli::Range(1, 100000000));
  c->add_option("--seed", o->seed, "seed of the carrier positions");
  c->callback([o] { run_electric_bench(*o); });
});

}  // namespace
}  // namespace magbrush
