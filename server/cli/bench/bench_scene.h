// The set-up shared by `magbrush bench contact` and `magbrush bench dipole`: the reference
// scene of contact-scene.md as a Simulation, before any model of its own is added.
//
//   ContactScene scene = load_bench_scene(packing, seed, threads);
//   Simulation sim(ParticleStore(scene.particles), scene.box, bench_settings(threads));
//   BenchContactModels m = add_bench_contact_models(sim, scene.box, skin_m);
//   ... sim.add(further models); sim.setup();
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "forces/linear_contact.h"
#include "forces/particle_contacts.h"
#include "forces/walls.h"
#include "server/cli/bench/contact_scene.h"
#include "sim/simulation.h"

namespace magbrush {

// The packing read from `packing` (a LAMMPS data file), or built with `seed` when `packing`
// is empty, with the particles in spatial order (cells of one diameter), as any engine keeps
// them. Throws what read_lammps_packing() throws.
ContactScene load_bench_scene(const std::string& packing, std::uint64_t seed, int threads);

// dt 1e-7 s, `threads` OpenMP threads, stability checks every 1000 steps.
SimulationSettings bench_settings(int threads);

struct BenchContactModels {
  ParticleContacts<LinearContact>& pairs;
  WallContacts<LinearContact>& walls;  // loads()[0] the floor, loads()[1] the ceiling
};

// Adds, in this order, the benchmark contact law between particles (neighbour skin skin_m,
// no van der Waals), the same law against the floor (y = 0) and the ceiling (y = box.hi.y),
// and gravity (9.81 m/s^2 along -y). REQUIRES: sim not set up yet.
// near_skin_m: the pair loop's near list (off by default; see ParticleContacts).
BenchContactModels add_bench_contact_models(
    Simulation& sim, const Box& box, double skin_m,
    double near_skin_m = std::numeric_limits<double>::infinity());

// The timed part of one repetition: `steps` steps of `sim` (set up and warmed up), timed by the
// wall clock and by the CPU time of all threads.
struct TimedSteps {
  double ns_per_particle_step = 0.0;      // wall time
  double cpu_ns_per_particle_step = 0.0;  // CPU time of all threads
  double contacts_per_particle = 0.0;     // per step: particle pairs counted twice, plus walls
  nlohmann::json ns_by_part;              // ns per particle-step of each model and "integrate"
};
TimedSteps run_timed_steps(Simulation& sim, const BenchContactModels& models, int steps);

}  // namespace magbrush
