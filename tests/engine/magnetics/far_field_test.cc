#include "magnetics/far_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/error.h"
#include "core/units.h"
#include "magnetics/dipole_sum.h"

namespace magbrush {
namespace far_field_test {

constexpr double kRadius_m = 2.5e-5;  // carriers of 50 um

// A slab of carriers like the brush on the sleeve: random sequential addition in a box wide in
// y, a few diameters thick in x and one axial period L long in z (periodic), with moments
// mostly across the slab and a random part.
struct Slab {
  std::vector<Vec3> x, m;
  std::vector<double> r;
  double L;
};

Slab slab(int n, std::uint64_t seed) {
  Slab s;
  s.L = 10.0 * 2.0 * kRadius_m;
  const double thick = 8.0 * 2.0 * kRadius_m;
  const double wide = n * (4.0 / 3.0 * kPi * std::pow(kRadius_m, 3)) / (0.3 * thick * s.L);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (static_cast<int>(s.x.size()) < n) {
    const Vec3 c(thick * u(rng), wide * u(rng), s.L * u(rng));
    bool free = true;
    for (const Vec3& y : s.x) {
      Vec3 d = c - y;
      d.z() -= s.L * std::nearbyint(d.z() / s.L);
      if (d.squaredNorm() < 4.0 * kRadius_m * kRadius_m) free = false;
    }
    if (!free) continue;
    s.x.push_back(c);
    s.m.push_back(1e-8 *
                  Vec3(1.0 + 0.3 * (u(rng) - 0.5), 0.3 * (u(rng) - 0.5), 0.3 * (u(rng) - 0.5)));
  }
  s.r.assign(n, kRadius_m);
  return s;
}

double relative_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return std::sqrt(num / den);
}

// The fast far field against the exact one (dipole_sum.h: every pair and image minus the pairs
// within the cutoff at their minimum image): the columns within the stencil are summed pair by
// pair, so the error is that of the line dipoles beyond (their axial structure and spread),
// measured 0.2 % on the small nip scene; here within 1 %. A wider stencil is nearer.
TEST(FarField, MatchesEveryPairMinusTheNearPairs) {
  const Slab s = slab(600, 4);
  DipoleSumOptions every;
  every.axial_period_m = s.L;
  DipoleSumOptions near = every;
  near.cutoff_diameters = 2.5;
  std::vector<Vec3> exact = dipole_sum_field_T(s.x, s.r, s.m, every);
  const std::vector<Vec3> nf = dipole_sum_field_T(s.x, s.r, s.m, near);
  for (std::size_t i = 0; i < exact.size(); ++i) exact[i] -= nf[i];
  FarFieldOptions o;
  o.cutoff_diameters = 2.5;
  o.axial_period_m = s.L;
  o.cell_diameters = 2.0;
  o.stencil_cells = 2;
  const double err2 = relative_difference(far_dipole_field_T(s.x, s.r, s.m, o), exact);
  o.stencil_cells = 4;
  const double err4 = relative_difference(far_dipole_field_T(s.x, s.r, s.m, o), exact);
  std::printf("far field against every pair: stencil 2: %.4g, stencil 4: %.4g\n", err2, err4);
  EXPECT_LT(err2, 0.01);
  EXPECT_LT(err4, err2);
}

TEST(FarField, RefusesAStencilShortOfTheCutoff) {
  const Slab s = slab(20, 1);
  FarFieldOptions o;
  o.axial_period_m = s.L;
  o.cutoff_diameters = 4.5;
  o.cell_diameters = 2.0;
  o.stencil_cells = 2;  // 4 diameters < 4.5: a near pair could fall in a line dipole
  EXPECT_THROW(far_dipole_field_T(s.x, s.r, s.m, o), Error);
  o.axial_period_m = 0.0;
  o.stencil_cells = 3;
  EXPECT_THROW(far_dipole_field_T(s.x, s.r, s.m, o), Error);
}

// The map averages within cells and interpolates between them: a constant is read back exactly,
// and a field linear in the cross-section to within its change over a cell's spread.
TEST(CrossSectionMap, ReadsBackConstantsExactlyAndLinearFieldsClosely) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1e-3);
  std::vector<Vec3> x(4000);
  for (Vec3& p : x) p = Vec3(u(rng), u(rng), 0.5 * u(rng));
  const CrossSectionMap map(x, 1e-4);
  const std::vector<Vec3> constant(x.size(), Vec3(1.0, -2.0, 3.0));
  for (const Vec3& v : map.binned_and_read(x, constant)) {
    EXPECT_LT((v - Vec3(1.0, -2.0, 3.0)).norm(), 1e-12);
  }
  std::vector<Vec3> linear(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) linear[i] = Vec3(x[i].x() * 1e3, x[i].y() * 1e3, 0.0);
  // Cell averages sit at the cells' mean points, not their centres: with 40 points per cell the
  // two differ by ~ cell / sqrt(12 x 40) ~ 0.05 cell, i.e. 0.005 of the field's range here.
  EXPECT_LT(relative_difference(map.binned_and_read(x, linear), linear), 0.03);
}

}  // namespace far_field_test
}  // namespace magbrush
