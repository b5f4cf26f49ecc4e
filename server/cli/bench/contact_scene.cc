#include "server/cli/bench/contact_scene.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "core/error.h"
#include "forces/gravity.h"
#include "forces/particle_contacts.h"
#include "forces/walls.h"
#include "sim/simulation.h"

namespace magbrush {

LinearContactParams benchmark_contact_law() {
  LinearContactParams p;
  p.k_n_N_per_m = 100.0;
  p.k_t_N_per_m = 28.571428571;
  p.gamma_n_per_s = 3.3687e5;
  p.gamma_t_per_s = 1.68435e5;
  p.friction = 0.58;
  return p;
}

namespace {
Box bench_box() {
  Box box;
  box.lo = Vec3::Zero();
  box.hi = Vec3(kBenchBoxX_m, kBenchBoxY_m, kBenchBoxZ_m);
  box.periodic = {true, false, true};
  return box;
}
}  // namespace

ContactScene read_lammps_packing(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(Code::kIo, "cannot open packing file '" + path + "'");
  std::string line;
  int line_no = 0;
  long expected = -1;
  Box box = bench_box();
  bool in_atoms = false;
  struct Row {
    double diameter, density;
    Vec3 x;
  };
  std::map<long, Row> rows;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    const std::string body = line.substr(0, hash);
    std::istringstream s(body);
    if (line.rfind("Atoms", 0) == 0) {
      in_atoms = true;
      continue;
    }
    if (!line.empty() && std::isalpha(static_cast<unsigned char>(line[0]))) {
      in_atoms = false;  // another section (Velocities, ...)
      continue;
    }
    if (in_atoms) {
      long id;
      int type;
      Row r;
      if (!(s >> id)) continue;  // blank line
      if (!(s >> type >> r.diameter >> r.density >> r.x.x() >> r.x.y() >> r.x.z())) {
        throw Error(Code::kIo, path + ":" + std::to_string(line_no) +
                                   ": expected 'id type diameter density x y z' in Atoms");
      }
      rows[id] = r;
      continue;
    }
    double a, b;
    std::string w1, w2;
    if (body.find("atoms") != std::string::npos && (std::istringstream(body) >> expected)) continue;
    if (body.find("xlo") != std::string::npos && (s >> a >> b)) {
      box.lo.x() = a;
      box.hi.x() = b;
    }
    if (body.find("ylo") != std::string::npos && (s >> a >> b)) {
      box.lo.y() = a;
      box.hi.y() = b;
    }
    if (body.find("zlo") != std::string::npos && (s >> a >> b)) {
      box.lo.z() = a;
      box.hi.z() = b;
    }
  }
  if (rows.empty()) throw Error(Code::kIo, "no 'Atoms # sphere' rows in '" + path + "'");
  if (expected >= 0 && static_cast<long>(rows.size()) != expected) {
    throw Error(Code::kIo, "'" + path + "' declares " + std::to_string(expected) +
                               " atoms but lists " + std::to_string(rows.size()));
  }
  ContactScene scene;
  scene.box = box;
  scene.particles.reserve(rows.size());
  for (const auto& [id, r] : rows) {
    Vec3 x = r.x;
    scene.box.wrap(x);
    const std::size_t i = scene.particles.add(x, 0.5 * r.diameter, r.density);
    scene.particles.id[i] = id;
  }
  return scene;
}

ContactScene build_contact_packing(int n, std::uint64_t seed, int threads) {
  // A loose jittered lattice (spacing 1.1 d) over the box's x-z cross-section, tall enough to
  // hold n spheres, then settled under gravity with the benchmark law without friction: the
  // reference bed fills 0.64 of its height (random close packing), which a frictional pour
  // does not reach (2.9 contacts per particle in the timed window against the reference's
  // 3.8; frictionless, 3.3). Settling starts close to the floor, so a few thousand steps at
  // a larger step bring the bed nearly to rest.
  ContactScene scene;
  scene.box = bench_box();
  const double d = kBenchDiameter_m;
  const double spacing = 1.1 * d;
  const int nx = static_cast<int>(kBenchBoxX_m / spacing);
  const int nz = static_cast<int>(kBenchBoxZ_m / spacing);
  const double sx = kBenchBoxX_m / nx, sz = kBenchBoxZ_m / nz;
  const int layers = (n + nx * nz - 1) / (nx * nz);
  const double top_needed = (layers + 0.5) * spacing;
  Box settle_box = scene.box;
  settle_box.hi.y() = std::max(scene.box.hi.y(), top_needed + d);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.04 * d, 0.04 * d);
  ParticleStore p;
  p.reserve(n);
  for (int k = 0; k < n; ++k) {
    const int layer = k / (nx * nz), in_layer = k % (nx * nz);
    const Vec3 x((in_layer % nx + 0.5) * sx + jitter(rng), (layer + 0.5) * spacing + jitter(rng),
                 (in_layer / nx + 0.5) * sz + jitter(rng));
    p.add(x, 0.5 * d, kBenchDensity_kg_m3);
  }
  SimulationSettings s;
  s.dt_s = 2.0 * kBenchDt_s;
  s.threads = threads;
  s.stability.check_every = 1000;
  Simulation sim(std::move(p), settle_box, s);
  LinearContactParams pour = benchmark_contact_law();
  pour.friction = 0.0;
  const LinearContact law(pour);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(
      law, VanDerWaalsParams{.enabled = false}, 5e-6));
  std::vector<Wall> walls{
      {"floor", PlaneWall{}},
      {"ceiling", PlaneWall{.point_m = Vec3(0, settle_box.hi.y(), 0), .normal = -Vec3::UnitY()}}};
  sim.add(std::make_unique<WallContacts<LinearContact>>(law, VanDerWaalsParams{.enabled = false},
                                                        walls));
  sim.add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
  sim.setup();
  // Pour and settle: run until the bed is at rest (mean speed below 1 mm/s) or 60k steps.
  for (int chunk = 0; chunk < 60; ++chunk) {
    sim.run(1000);
    const double mean_v2 =
        2.0 * sim.kinetic_energy_J() / (static_cast<double>(n) * sim.particles().mass[0]);
    if (chunk >= 10 && mean_v2 < 1e-8) break;
  }
  scene.particles = sim.particles();
  for (auto& v : scene.particles.velocity) v.setZero();
  for (auto& w : scene.particles.angular_velocity) w.setZero();
  return scene;
}

}  // namespace magbrush
