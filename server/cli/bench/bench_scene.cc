#include "server/cli/bench/bench_scene.h"

#include <memory>
#include <vector>

#include "forces/gravity.h"
#include "particles/spatial_sort.h"

namespace magbrush {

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
  auto& pairs = sim.add(std::make_unique<ParticleContacts<LinearContact>>(law, no_vdw, skin_m,
                                                                              near_skin_m));
  std::vector<Wall> walls{
      {"floor", PlaneWall{}},
      {"ceiling", PlaneWall{.point_m = Vec3(0, box.hi.y(), 0), .normal = -Vec3::UnitY()}}};
  auto& wall_model = sim.add(std::make_unique<WallContacts<LinearContact>>(law, no_vdw, walls));
  sim.add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
  return {pairs, wall_model};
}

}  // namespace magbrush
