// The benchmark scene "contact-only" (and its "dipoles" variant): 10,000 spheres of 50 um in a
// box periodic in x and z (1 mm), between flat walls at y = 0 and y = 1.309 mm, under gravity,
// with the constant-stiffness contact law of the peer codes. Positions come from a LAMMPS data
// file (`Atoms # sphere`: id type diameter density x y z ix iy iz), or, without one, from a
// packing built here by pouring and settling the same number of spheres.
#pragma once

#include <cstdint>
#include <string>

#include "forces/linear_contact.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

struct ContactScene {
  ParticleStore particles;
  Box box;
};

// Reads a LAMMPS data file with an `Atoms # sphere` section; particles ordered by id.
// Throws Error(kIo) naming the file and line on anything it cannot read.
ContactScene read_lammps_packing(const std::string& path);

// Builds a settled bed of `n` spheres like the reference one: a jittered loose lattice that
// falls and settles under gravity with the benchmark's contact law. Deterministic in `seed`.
ContactScene build_contact_packing(int n, std::uint64_t seed, int threads);

// The benchmark's contact law (contact-scene.md) and the box walls' positions.
LinearContactParams benchmark_contact_law();
inline constexpr double kBenchDiameter_m = 5.0e-5;
inline constexpr double kBenchDensity_kg_m3 = 5000.0;
inline constexpr double kBenchBoxX_m = 1.0e-3;
inline constexpr double kBenchBoxY_m = 1.309e-3;
inline constexpr double kBenchBoxZ_m = 1.0e-3;
inline constexpr double kBenchDt_s = 1.0e-7;

}  // namespace magbrush
