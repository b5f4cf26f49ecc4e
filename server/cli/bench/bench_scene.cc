#include "server/cli/bench/bench_scene.h"

#include <omp.h>

#include <ctime>
#include <memory>
#include <vector>

#include "forces/gravity.h"
#include "particles/spatial_sort.h"

namespace magbrush {
namespace {

double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

ContactScene load_bench_scene(const std::string& packing, std::uint64_t seed, int threads) {
  ContactScene scene =
      packing.empty() ? build_contact_packing(10000, seed, threads) : read_lammps_packing(packing);
  sort_spatially(scene.particles, scene.box, kBenchDiameter_m);
  return scene;
}

SimulationSettings bench_settings(int threads) {
  SimulationSettings s;
  s.dt_s = kBenchDt_s;
  s.threads = threads;
  s.stability.check_every = 1000;
  return s;
}

BenchContactModels add_bench_contact_models(Simulation& sim, const Box& box, double skin_m,
                                            double near_skin_m) {
  const LinearContact law(benchmark_contact_law());
  const VanDerWaalsParams no_vdw{.enabled = false};
  auto& pairs =
      sim.add(std::make_unique<ParticleContacts<LinearContact>>(law, no_vdw, skin_m, near_skin_m));
  std::vector<Wall> walls{
      {"floor", PlaneWall{}},
      {"ceiling", PlaneWall{.point_m = Vec3(0, box.hi.y(), 0), .normal = -Vec3::UnitY()}}};
  auto& wall_model = sim.add(std::make_unique<WallContacts<LinearContact>>(law, no_vdw, walls));
  sim.add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
  return {pairs, wall_model};
}

TimedSteps run_timed_steps(Simulation& sim, const BenchContactModels& models, int steps) {
  std::vector<double> model_s0;
  for (const auto& t : sim.timings()) model_s0.push_back(t.seconds);
  const double integ0 = sim.integrate_seconds();
  double contact_sum = 0.0;
  const double t0 = omp_get_wtime();
  const double cpu0 = process_cpu_seconds();
  for (int k = 0; k < steps; ++k) {
    sim.step();
    contact_sum += 2.0 * models.pairs.statistics().contacts + models.walls.loads()[0].contacts +
                   models.walls.loads()[1].contacts;
  }
  const double wall_s = omp_get_wtime() - t0;
  const double cpu_s = process_cpu_seconds() - cpu0;
  const double n = static_cast<double>(sim.particles().size());
  TimedSteps out;
  out.ns_per_particle_step = wall_s * 1e9 / (steps * n);
  out.cpu_ns_per_particle_step = cpu_s * 1e9 / (steps * n);
  out.contacts_per_particle = contact_sum / (steps * n);
  out.ns_by_part = nlohmann::json::object();
  for (std::size_t k = 0; k < sim.timings().size(); ++k) {
    out.ns_by_part[sim.timings()[k].model] =
        (sim.timings()[k].seconds - model_s0[k]) * 1e9 / (steps * n);
  }
  out.ns_by_part["integrate"] = (sim.integrate_seconds() - integ0) * 1e9 / (steps * n);
  return out;
}

}  // namespace magbrush
