// InducedDipoleModel with the far field (far_field_interval_steps > 0): the moments of a slab of
// carriers magnetised across itself approach those of every pair and axial image
// (dipole_sum.h), which the cutoff alone misses by tens of %, and a checkpoint carries the map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/error.h"
#include "core/units.h"
#include "magnetics/dipole_sum.h"
#include "magnetics/induced_dipole.h"

namespace magbrush {
namespace induced_dipole_far_field_test {

constexpr double kRadius_m = 2.5e-5;
constexpr double kDensity = 5000.0;

// A slab like the brush: 8 diameters thick in x, wide in y, one axial period (10 diameters) in z.
struct Slab {
  ParticleStore p;
  Box box;
};

Slab slab(int n, std::uint64_t seed) {
  Slab s;
  const double L = 20.0 * kRadius_m, thick = 16.0 * kRadius_m;
  const double wide = n * (4.0 / 3.0 * kPi * std::pow(kRadius_m, 3)) / (0.35 * thick * L);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (static_cast<int>(s.p.size()) < n) {
    const Vec3 c(thick * u(rng), wide * u(rng), L * u(rng));
    bool free = true;
    for (const Vec3& y : s.p.position) {
      Vec3 d = c - y;
      d.z() -= L * std::nearbyint(d.z() / L);
      if (d.squaredNorm() < 4.0 * kRadius_m * kRadius_m) free = false;
    }
    if (free) s.p.add(c, kRadius_m, kDensity);
  }
  s.box.lo = Vec3(-1e-3, -1e-3, 0.0);
  s.box.hi = Vec3(1e-3 + thick, 1e-3 + wide, L);
  s.box.periodic = {false, false, true};
  return s;
}

InducedDipoleOptions options(int far_interval) {
  InducedDipoleOptions o;
  o.cutoff_diameters = 2.5;
  o.tolerance = 1e-9;
  o.far_field_interval_steps = far_interval;
  return o;
}

std::vector<Vec3> run_steps(InducedDipoleModel& model, const Slab& s, int first, int steps) {
  std::vector<Vec3> f(s.p.size()), tq(s.p.size());
  for (int k = first; k < first + steps; ++k) {
    std::fill(f.begin(), f.end(), Vec3::Zero());
    ForceContext ctx{s.box, 1e-8, k, k * 1e-8, f, tq};
    model.compute(s.p, ctx);
  }
  return f;
}

double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return std::sqrt(num / den);
}

// A field across the slab (x), as the main pole's across the brush. The far field of the sheet
// demagnetises it (docs/accuracy.md): with the cutoff alone the moments are 17 % off every
// pair's (relative L2; a random packing, not the brush's chains); with the map updated at every
// step they converge on every pair's to the map's own error (averaging over cells and along z):
// 4 % here.
TEST(InducedDipoleFarField, MomentsOfASlabApproachEveryPair) {
  const Slab s = slab(500, 3);
  const Vec3 B(0.1, 0.01, 0.0);
  const auto field = std::make_shared<UniformField>(B);
  DipoleSumOptions every;
  every.axial_period_m = s.box.length().z();
  const DipoleSumResult ref = solve_dipole_sum(
      s.p.position, s.p.radius, std::vector<FieldSample>(s.p.size(), FieldSample{B, Mat3::Zero()}),
      every);

  InducedDipoleModel cutoff_only(field, options(0));
  run_steps(cutoff_only, s, 0, 1);
  const double err_cutoff = relative_difference(cutoff_only.moments(), ref.moment_A_m2);

  InducedDipoleModel with_far(field, options(1));
  run_steps(with_far, s, 0, 12);  // the map from the moments of each step's solve, relaxed
  const double err_far = relative_difference(with_far.moments(), ref.moment_A_m2);
  std::printf("moments against every pair: cutoff alone %.4f, with the far-field map %.4f\n",
              err_cutoff, err_far);
  EXPECT_EQ(with_far.far_field_updates(), 11);  // from the second step: the first has no moments
  EXPECT_GT(err_cutoff, 0.1);
  EXPECT_LT(err_far, 0.06);
  EXPECT_LT(err_far, err_cutoff / 3.0);
}

// The map is part of the model's state: a model restored from another's state at step 5 goes on
// bit for bit as the original does.
TEST(InducedDipoleFarField, CheckpointCarriesTheMap) {
  const Slab s = slab(200, 7);
  const auto field = std::make_shared<UniformField>(Vec3(0.1, 0.0, 0.02));
  InducedDipoleModel a(field, options(3));
  run_steps(a, s, 0, 5);
  StateMap state;
  a.save_state(state);
  InducedDipoleModel b(field, options(3));
  b.load_state(state);
  a.invalidate_neighbors();  // as the run that writes the checkpoint does
  const std::vector<Vec3> fa = run_steps(a, s, 5, 7);
  const std::vector<Vec3> fb = run_steps(b, s, 5, 7);
  EXPECT_EQ(a.far_field_updates(), b.far_field_updates());
  EXPECT_EQ(fa, fb);
  EXPECT_EQ(a.moments(), b.moments());
}

TEST(InducedDipoleFarField, NeedsAnAxiallyPeriodicBox) {
  Slab s = slab(50, 1);
  s.box.periodic = {false, false, false};
  InducedDipoleModel m(std::make_shared<UniformField>(Vec3(0.1, 0, 0)), options(1));
  run_steps(m, s, 0, 1);  // the first step solves; the map is due from the second
  EXPECT_THROW(run_steps(m, s, 1, 1), Error);
  InducedDipoleOptions bad = options(1);
  bad.far_field_relaxation = 0.0;
  EXPECT_THROW(InducedDipoleModel(std::make_shared<UniformField>(Vec3(0.1, 0, 0)), bad), Error);
}

}  // namespace induced_dipole_far_field_test
}  // namespace magbrush
