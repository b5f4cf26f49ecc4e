#include "magnetics/far_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/error.h"
#include "core/units.h"
#include "engine/magnetics/dipole_test_support.h"
#include "magnetics/dipole_pair.h"
#include "magnetics/dipole_sum.h"
#include "magnetics/induced_dipole.h"

namespace magbrush {
namespace far_field_test {

constexpr double kRadius_m = 2.5e-5;  // carriers of 50 um

// A slab of carriers like the brush on the sleeve: random sequential addition at solid fraction
// phi in a box wide in y, 8 diameters thick in x and one axial period L (10 diameters) long in z
// (periodic), with moments mostly across the slab and a random part, and the box of a model.
struct Slab {
  std::vector<Vec3> x, m;
  std::vector<double> r;
  double L;
  ParticleStore store() const {
    ParticleStore p;
    for (const Vec3& c : x) p.add(c, kRadius_m, 5000.0);
    return p;
  }
  Box box() const {
    Box b;
    b.lo = Vec3(-1e-3, -1e-3, 0.0);
    b.hi = Vec3(2e-3, 2e-2, L);
    b.periodic = {false, false, true};
    return b;
  }
};

Slab slab(int n, double phi, std::uint64_t seed) {
  Slab s;
  s.L = 10.0 * 2.0 * kRadius_m;
  const double thick = 8.0 * 2.0 * kRadius_m;
  const double wide = n * (4.0 / 3.0 * kPi * std::pow(kRadius_m, 3)) / (phi * thick * s.L);
  s.x = dipole_test_support::random_spheres(n, Vec3(thick, wide, s.L), kRadius_m, true, seed);
  std::mt19937_64 rng(seed + 1000);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < n; ++i)
    s.m.push_back(1e-8 * Vec3(1.0 + 0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)));
  s.r.assign(n, kRadius_m);
  return s;
}

using dipole_test_support::relative_difference;

// Every pair and image of the slab, the engine's near pairs (2.5 diameters), and the runs' fast
// far field (cells of 2 diameters, the fewest columns that hold every near pair).
DipoleSumOptions every_pair(const Slab& s) {
  DipoleSumOptions o;
  o.axial_period_m = s.L;
  return o;
}
DipoleSumOptions near_pairs(const Slab& s) {
  DipoleSumOptions o = every_pair(s);
  o.cutoff_diameters = 2.5;
  return o;
}
FarFieldOptions runs_far_field(const Slab& s) {
  FarFieldOptions o;
  o.cutoff_diameters = 2.5;
  o.axial_period_m = s.L;
  o.cell_diameters = 2.0;
  o.stencil_cells = 2;
  return o;
}

// The fast far field against the exact one (dipole_sum.h: every pair and image minus the pairs
// within the cutoff at their minimum image): the columns within the stencil are summed pair by
// pair, so the error is that of the line dipoles beyond (their axial structure and spread),
// measured 0.2 % on the small nip scene; here within 1 %. A wider stencil is nearer.
TEST(FarField, MatchesEveryPairMinusTheNearPairs) {
  const Slab s = slab(600, 0.3, 4);
  std::vector<Vec3> exact = dipole_sum_field_T(s.x, s.r, s.m, every_pair(s));
  const std::vector<Vec3> nf = dipole_sum_field_T(s.x, s.r, s.m, near_pairs(s));
  for (std::size_t i = 0; i < exact.size(); ++i) exact[i] -= nf[i];
  FarFieldOptions o = runs_far_field(s);
  const double err2 = relative_difference(far_dipole_field_T(s.x, s.r, s.m, o), exact);
  o.stencil_cells = 4;
  const double err4 = relative_difference(far_dipole_field_T(s.x, s.r, s.m, o), exact);
  std::printf("far field against every pair: stencil 2: %.4g, stencil 4: %.4g\n", err2, err4);
  EXPECT_LT(err2, 0.01);
  EXPECT_LT(err4, err2);
}

// The axial-image table against the images summed directly (the +-1 images and dipole_sum.h's
// tail): over separations within its range the error is the bilinear interpolation's,
// h^2 / 8 |f''| with h = L / 64 and |f''| / f ~ 12 / r^2 at the nearest image (r >= L / 2):
// ~ 1.5e-3 of the images' field at worst; within 3e-3 of its norm at every point, 1e-3 in the
// root mean square. The field flips with d_z for z-moments, as the images' does.
TEST(AxialImageTable, MatchesTheImagesSummedDirectly) {
  const double L = 10.0 * 2.0 * kRadius_m, rho_max = 8.5 * 2.0 * kRadius_m;
  const AxialImageTable table(L, rho_max);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst = 0.0, sum2 = 0.0, ref2 = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const double rho = rho_max * std::sqrt(0.5 * (u(rng) + 1.0)), phi = kPi * u(rng);
    const Vec3 d(rho * std::cos(phi), rho * std::sin(phi), 0.5 * L * u(rng));
    const Vec3 m(u(rng), u(rng), u(rng));
    const Mat3 t = dipole_tensor_per_m3(d + Vec3(0, 0, L)) +
                   dipole_tensor_per_m3(d - Vec3(0, 0, L)) + image_tail_tensor_per_m3(d, L, 1);
    const Vec3 exact = kMu0Over4Pi * (t * m);
    const Vec3 got = table.field_T(d, m);
    worst = std::max(worst, (got - exact).norm() / exact.norm());
    sum2 += (got - exact).squaredNorm();
    ref2 += exact.squaredNorm();
  }
  std::printf("axial image table: worst %.3g, rms %.3g\n", worst, std::sqrt(sum2 / ref2));
  EXPECT_LT(worst, 3e-3);
  EXPECT_LT(std::sqrt(sum2 / ref2), 1e-3);
  // On the axis (the extrapolated nodes) and at d_z = -L/2.
  for (const Vec3& d : {Vec3(0, 0, 0.3 * L), Vec3(0, 0, -0.3 * L), Vec3(1e-9, 0, 0.5 * L),
                        Vec3(0.2 * L, -0.1 * L, -0.5 * L)}) {
    const Vec3 m(0.3, -0.5, 1.0);
    const Mat3 t = dipole_tensor_per_m3(d + Vec3(0, 0, L)) +
                   dipole_tensor_per_m3(d - Vec3(0, 0, L)) + image_tail_tensor_per_m3(d, L, 1);
    const Vec3 exact = kMu0Over4Pi * (t * m);
    EXPECT_LT((table.field_T(d, m) - exact).norm(), 3e-3 * exact.norm()) << d.transpose();
  }
}

// The table's gradient of the images' field against the gradients of the images n = +-1 ..
// +-2000 summed directly (the rest, ~ 1 / (3 n^3) of the first image's, below 1e-10): the same
// bilinear error as the field's, h^2 / 8 |f''| with |f''| / f ~ 20 / r^2 at the nearest image,
// ~ 2.5e-3 at worst; within 4e-3 of its norm at every point and 1.5e-3 in the root mean square.
// The field read with it is the field read without it, to the bit; the gradient is symmetric and
// traceless (its C and F come from the trace), and it flips with d_z as the images' does.
TEST(AxialImageTable, GradientMatchesTheImagesSummedDirectly) {
  const double L = 10.0 * 2.0 * kRadius_m, rho_max = 8.5 * 2.0 * kRadius_m;
  const AxialImageTable table(L, rho_max, 64, true);
  auto direct = [&](const Vec3& d, const Vec3& m) {
    Mat3 g = Mat3::Zero();
    for (int n = 2000; n >= 1; --n) {  // small terms first
      g += dipole_field_gradient_T_per_m(m, d + Vec3(0, 0, n * L)) +
           dipole_field_gradient_T_per_m(m, d - Vec3(0, 0, n * L));
    }
    return g;
  };
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst = 0.0, sum2 = 0.0, ref2 = 0.0, worst_asym = 0.0, worst_trace = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const double rho = rho_max * std::sqrt(0.5 * (u(rng) + 1.0)), phi = kPi * u(rng);
    const Vec3 d(rho * std::cos(phi), rho * std::sin(phi), 0.5 * L * u(rng));
    const Vec3 m(u(rng), u(rng), u(rng));
    const Mat3 exact = direct(d, m);
    Mat3 got = Mat3::Zero();
    EXPECT_EQ(table.field_T(d, m, got), table.field_T(d, m));
    worst = std::max(worst, (got - exact).norm() / exact.norm());
    sum2 += (got - exact).squaredNorm();
    ref2 += exact.squaredNorm();
    worst_asym = std::max(worst_asym, (got - got.transpose()).norm() / got.norm());
    worst_trace = std::max(worst_trace, std::abs(got.trace()) / got.norm());
  }
  std::printf("axial image table's gradient: worst %.3g, rms %.3g\n", worst,
              std::sqrt(sum2 / ref2));
  EXPECT_LT(worst, 4e-3);
  EXPECT_LT(std::sqrt(sum2 / ref2), 1.5e-3);
  EXPECT_LT(worst_asym, 1e-14);
  EXPECT_LT(worst_trace, 1e-12);
  // On the axis (the extrapolated nodes), at d_z = -L/2, and a gradient added to what it holds.
  for (const Vec3& d : {Vec3(0, 0, 0.3 * L), Vec3(0, 0, -0.3 * L), Vec3(1e-9, 0, 0.5 * L),
                        Vec3(0.2 * L, -0.1 * L, -0.5 * L)}) {
    const Vec3 m(0.3, -0.5, 1.0);
    Mat3 got = Mat3::Identity();
    (void)table.field_T(d, m, got);
    got -= Mat3::Identity();
    const Mat3 exact = direct(d, m);
    EXPECT_LT((got - exact).norm(), 4e-3 * exact.norm()) << d.transpose();
  }
  // add_pair: one look-up for both carriers of a pair, as field_T at d for i and at -d for j.
  for (const Vec3& d : {Vec3(0.3 * L, 0.1 * L, 0.2 * L), Vec3(-0.05 * L, 0.4 * L, -0.45 * L)}) {
    const Vec3 mi(0.3, -0.5, 1.0), mj(-0.7, 0.2, 0.4);
    Vec3 bi = Vec3::Zero(), bj = Vec3::Zero();
    Mat3 gi = Mat3::Zero(), gj = Mat3::Zero(), ei = Mat3::Zero(), ej = Mat3::Zero();
    table.add_pair(d, mi, mj, bi, bj, &gi, &gj);
    const Vec3 fi = table.field_T(d, mj, ei), fj = table.field_T(-d, mi, ej);
    EXPECT_LT((bi - fi).norm(), 1e-14 * fi.norm());
    EXPECT_LT((bj - fj).norm(), 1e-14 * fj.norm());
    EXPECT_LT((gi - ei).norm(), 1e-14 * ei.norm());
    EXPECT_LT((gj - ej).norm(), 1e-14 * ej.norm());
  }
  // A table without the gradient refuses to give one.
  Mat3 g = Mat3::Zero();
  EXPECT_THROW((void)AxialImageTable(L, rho_max).field_T(Vec3(L, 0, 0), Vec3(1, 0, 0), g), Error);
}

// The gradient (far_dipole_field_T's optional output) gives each carrier's far force, G m_i,
// against the exact far force of dipole_sum.h (every pair's force minus the near pairs', at the
// same moments): within 3 % here (the line dipoles' error and the image table's); a map's gradient
// gets 40-80 % wrong on the nip scene (docs/accuracy.md). The gradient is symmetric and traceless,
// as a curl- and divergence-free field's.
TEST(FarField, GradientGivesTheFarForce) {
  const Slab s = slab(600, 0.3, 4);
  const std::vector<FieldSample> none(s.x.size(), FieldSample{Vec3::Zero(), Mat3::Zero()});
  std::vector<Vec3> exact = dipole_sum_force_N(s.x, s.r, s.m, none, every_pair(s));
  const std::vector<Vec3> nf = dipole_sum_force_N(s.x, s.r, s.m, none, near_pairs(s));
  for (std::size_t i = 0; i < exact.size(); ++i) exact[i] -= nf[i];
  const FarFieldOptions o = runs_far_field(s);
  std::vector<Mat3> g;
  const std::vector<Vec3> b = far_dipole_field_T(s.x, s.r, s.m, o, &g);
  EXPECT_EQ(b, far_dipole_field_T(s.x, s.r, s.m, o));  // the field does not depend on it
  std::vector<Vec3> f(s.x.size());
  double worst_asym = 0.0, worst_trace = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    f[i] = g[i] * s.m[i];
    worst_asym = std::max(worst_asym, (g[i] - g[i].transpose()).norm() / g[i].norm());
    worst_trace = std::max(worst_trace, std::abs(g[i].trace()) / g[i].norm());
  }
  const double err = relative_difference(f, exact);
  std::printf("far force from the gradient against every pair's: %.4g\n", err);
  EXPECT_LT(err, 0.03);
  EXPECT_LT(worst_asym, 1e-12);
  EXPECT_LT(worst_trace, 1e-12);
}

// Columns beyond a carrier's stencil act on it as line dipoles (far_field.h), summed as one local
// expansion per column: against the lines summed directly, B = (mu_0 / 4 pi) (2 / (L rho^2))
// (2 n n - I) M and its in-plane gradient, with each carrier alone in its column (so the line
// sits at the carrier), the nearest at the stencil's edge (3 cells off, the expansion's worst
// ratio): within 1e-6 (16 terms: ~ 17 x 0.28^16 / 0.52 ~ 6e-8 of the nearest line's field at
// worst, 16 times that of its gradient).
TEST(FarField, LinesLocalExpansionMatchesTheLinesSummedDirectly) {
  const double L = 10.0 * 2.0 * kRadius_m, cell = 4.0 * kRadius_m;  // cells of 2 diameters
  // The columns start at the smallest x and y: carrier 0 sits there, at its cell's corner (delta
  // at its largest); the others 3 to 9 cells away from it and from one another.
  const std::vector<Vec3> x = {Vec3(0.0, 0.0, 0.1 * L), Vec3(3.3 * cell, 0.5 * cell, 0.4 * L),
                               Vec3(0.99 * cell, 3.5 * cell, 0.0),
                               Vec3(9.2 * cell, 6.1 * cell, 0.7 * L)};
  const std::vector<Vec3> m = {Vec3(1.0, 0.2, -0.1), Vec3(0.3, -1.0, 0.5), Vec3(-0.4, 0.6, 0.2),
                               Vec3(1.0, 1.0, -1.0)};
  const std::vector<double> r(x.size(), kRadius_m);
  FarFieldOptions o;
  o.cutoff_diameters = 2.5;
  o.axial_period_m = L;
  o.cell_diameters = 2.0;
  o.stencil_cells = 2;
  std::vector<Mat3> g;
  const std::vector<Vec3> b = far_dipole_field_T(x, r, m, o, &g);
  const Mat3 own = own_images_tensor_per_m3(L);
  const double K = kMu0Over4Pi * 2.0 / L;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec3 own_b = kMu0Over4Pi * (own * m[i]);  // the carrier's own images, compared apart
    Vec3 want = Vec3::Zero();
    Mat3 want_g = Mat3::Zero();
    for (std::size_t j = 0; j < x.size(); ++j) {
      if (j == i) continue;
      const Vec3 rho(x[i].x() - x[j].x(), x[i].y() - x[j].y(), 0.0);
      const Vec3 M(m[j].x(), m[j].y(), 0.0);
      const double r2 = rho.squaredNorm(), s_m = rho.dot(M);
      want += K * (2.0 * s_m * rho / (r2 * r2) - M / r2);
      // d/drho of the same: K [2 s I + 2 (rho M^T + M rho^T) - 8 s rho rho^T / rho^2] / rho^4.
      Mat3 d = 2.0 * s_m * Mat3::Identity() + 2.0 * (rho * M.transpose() + M * rho.transpose()) -
               (8.0 * s_m / r2) * rho * rho.transpose();
      d(2, 2) = 0.0;
      want_g += K / (r2 * r2) * d;
    }
    EXPECT_LT((b[i] - own_b - want).norm(), 1e-6 * want.norm()) << i;
    EXPECT_LT((g[i] - want_g).norm(), 1e-6 * want_g.norm()) << i;
  }
}

TEST(FarField, RefusesAStencilShortOfTheCutoff) {
  const Slab s = slab(20, 0.3, 1);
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

// The map averages within cells and interpolates between the centres of held cells: a constant
// is read back exactly, a field linear in the cross-section closely (cell means sit at the
// cells' mean points, not their centres: with 40 points per cell ~ 0.05 cell apart, 0.005 of the
// field's range here); an update relaxes towards the new means, and a cell that holds nothing
// at an update is dropped.
TEST(FarFieldMap, ReadsBackConstantsExactlyLinearFieldsCloselyAndRelaxes) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1e-3);
  std::vector<Vec3> x(4000);
  for (Vec3& p : x) p = Vec3(u(rng), u(rng) - 5e-4, 0.5 * u(rng));
  FarFieldMap map(1e-4);
  EXPECT_TRUE(map.empty());
  EXPECT_EQ(map.read(x[0]).B_T, Vec3::Zero());
  map.update(x, std::vector<Vec3>(x.size(), Vec3(1.0, -2.0, 3.0)), 0.5);  // new cells: as they are
  for (const Vec3& p : x) EXPECT_LT((map.read(p).B_T - Vec3(1.0, -2.0, 3.0)).norm(), 1e-12);
  map.update(x, std::vector<Vec3>(x.size(), Vec3(3.0, 0.0, 3.0)), 0.5);  // halfway
  EXPECT_LT((map.read(x[7]).B_T - Vec3(2.0, -1.0, 3.0)).norm(), 1e-12);
  EXPECT_LT(map.read(x[7]).grad_B_T_per_m.norm(), 1e-6);  // a uniform map: rounding only

  std::vector<Vec3> linear(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) linear[i] = Vec3(x[i].x() * 1e3, x[i].y() * 1e3, 0.0);
  FarFieldMap lin(1e-4);
  lin.update(x, linear, 1.0);
  std::vector<Vec3> read(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) read[i] = lin.read(x[i]).B_T;
  EXPECT_LT(relative_difference(read, linear), 0.03);
  // Its gradient: dB_x/dx = dB_y/dy = 1e3 T/m inside (central differences over half a cell).
  const FieldSample mid = lin.read(Vec3(5e-4, 0.0, 0.0));
  EXPECT_NEAR(mid.grad_B_T_per_m(0, 0), 1e3, 100.0);
  EXPECT_NEAR(mid.grad_B_T_per_m(1, 1), 1e3, 100.0);

  // Checkpoints: the map as numbers and back, the same reads.
  FarFieldMap back;
  back.load(lin.save());
  for (std::size_t i = 0; i < x.size(); i += 97) EXPECT_EQ(back.read(x[i]).B_T, read[i]);
  // Only the points of the left half now: the right half's cells are dropped.
  std::vector<Vec3> left;
  for (const Vec3& p : x) {
    if (p.x() < 4e-4) left.push_back(p);
  }
  lin.update(left, std::vector<Vec3>(left.size(), Vec3::Zero()), 1.0);
  EXPECT_EQ(lin.read(Vec3(9e-4, 0.0, 0.0)).B_T, Vec3::Zero());
}

InducedDipoleOptions options(int far_interval) {
  InducedDipoleOptions o;
  o.cutoff_diameters = 2.5;
  o.tolerance = 1e-9;
  o.far_field_interval_steps = far_interval;
  return o;
}

std::vector<Vec3> run_steps(InducedDipoleModel& model, const ParticleStore& p, const Box& box,
                            int first, int steps) {
  std::vector<Vec3> f(p.size()), tq(p.size());
  for (int k = first; k < first + steps; ++k) {
    std::fill(f.begin(), f.end(), Vec3::Zero());
    ForceContext ctx{box, 1e-8, k, k * 1e-8, f, tq};
    model.compute(p, ctx);
  }
  return f;
}

// InducedDipoleModel with the far field (far_field_interval_steps > 0), in a field across the
// slab (x), as the main pole's across the brush. The far field of the sheet demagnetises it
// (docs/accuracy.md): with the cutoff alone the moments are 17 % off every pair's (relative L2;
// a random packing, not the brush's chains); with the map updated at every step they converge on
// every pair's to the map's own error (averaging over cells and along z): 4 % here.
TEST(InducedDipoleFarField, MomentsOfASlabApproachEveryPair) {
  const Slab s = slab(500, 0.35, 3);
  const ParticleStore p = s.store();
  const Vec3 B(0.1, 0.01, 0.0);
  const auto field = std::make_shared<UniformField>(B);
  DipoleSumOptions every;
  every.axial_period_m = s.L;
  const DipoleSumResult ref = solve_dipole_sum(
      s.x, s.r, std::vector<FieldSample>(s.x.size(), FieldSample{B, Mat3::Zero()}), every);

  InducedDipoleModel cutoff_only(field, options(0));
  run_steps(cutoff_only, p, s.box(), 0, 1);
  const double err_cutoff = relative_difference(cutoff_only.moments(), ref.moment_A_m2);

  InducedDipoleOptions mapped = options(1);
  mapped.far_field_mode = InducedDipoleOptions::FarFieldMode::kMap;
  InducedDipoleModel with_far(field, mapped);
  run_steps(with_far, p, s.box(), 0, 12);  // the map from each step's moments, relaxed
  const double err_far = relative_difference(with_far.moments(), ref.moment_A_m2);
  InducedDipoleModel with_own(field, options(1));  // each carrier's own (the default)
  run_steps(with_own, p, s.box(), 0, 12);
  const double err_own = relative_difference(with_own.moments(), ref.moment_A_m2);
  std::printf(
      "moments against every pair: cutoff alone %.4f, with the far-field map %.4f, with each "
      "carrier's own far field %.4f\n",
      err_cutoff, err_far, err_own);
  EXPECT_EQ(with_far.far_field_updates(), 11);  // from the second step: the first has no moments
  EXPECT_GT(err_cutoff, 0.1);
  EXPECT_LT(err_far, 0.06);
  EXPECT_LT(err_far, err_cutoff / 3.0);
  // Each carrier's own far field leaves out no averaging: only the fast far field's own error
  // (0.7 %, FarField.MatchesEveryPairMinusTheNearPairs) and the solve's.
  EXPECT_LT(err_own, 0.02);
}

// kCarriers follows the carriers by id when the store is reordered: the same carriers in the
// reverse order from the fifth step on (between two updates) give the same moments (mapped
// back) as the unpermuted run, within the solve's tolerance.
TEST(InducedDipoleFarField, CarriersModeFollowsAReorderById) {
  const Slab s = slab(200, 0.35, 9);
  const ParticleStore p = s.store();
  ParticleStore reversed;
  for (std::size_t i = p.size(); i-- > 0;) {
    reversed.add(p.position[i], p.radius[i], 5000.0);
    reversed.id.back() = p.id[i];
  }
  const auto field = std::make_shared<UniformField>(Vec3(0.1, 0.0, 0.02));
  InducedDipoleOptions o = options(2);
  o.far_field_mode = InducedDipoleOptions::FarFieldMode::kCarriers;
  InducedDipoleModel a(field, o), b(field, o);
  run_steps(a, p, s.box(), 0, 8);
  run_steps(b, p, s.box(), 0, 4);  // the map's updates fall at steps 1, 3, 5, 7
  run_steps(b, reversed, s.box(), 4, 4);
  std::vector<Vec3> back(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) back[p.size() - 1 - i] = b.moments()[i];
  EXPECT_LT(relative_difference(back, a.moments()), 1e-6);
}

// The map is part of the model's state: a model restored from another's state at step 5 goes on
// bit for bit as the original does.
// Each carrier's own values too (kCarriers).
TEST(InducedDipoleFarField, CheckpointCarriesTheMap) {
  const Slab s = slab(200, 0.35, 7);
  const ParticleStore p = s.store();
  const auto field = std::make_shared<UniformField>(Vec3(0.1, 0.0, 0.02));
  for (const auto mode :
       {InducedDipoleOptions::FarFieldMode::kMap, InducedDipoleOptions::FarFieldMode::kCarriers}) {
    InducedDipoleOptions o = options(3);
    o.far_field_mode = mode;
    InducedDipoleModel a(field, o);
    run_steps(a, p, s.box(), 0, 5);
    StateMap state;
    a.save_state(state);
    EXPECT_EQ(state.count("induced_dipole.far_field_carrier_ids"),
              mode == InducedDipoleOptions::FarFieldMode::kCarriers ? 1u : 0u);
    InducedDipoleModel b(field, o);
    b.load_state(state);
    a.invalidate_neighbors();  // as the run that writes the checkpoint does
    const std::vector<Vec3> fa = run_steps(a, p, s.box(), 5, 7);
    const std::vector<Vec3> fb = run_steps(b, p, s.box(), 5, 7);
    EXPECT_EQ(a.far_field_updates(), b.far_field_updates());
    EXPECT_EQ(fa, fb);
    EXPECT_EQ(a.moments(), b.moments());
  }
}

TEST(InducedDipoleFarField, NeedsAnAxiallyPeriodicBox) {
  const Slab s = slab(50, 0.35, 1);
  const ParticleStore p = s.store();
  Box open = s.box();
  open.periodic = {false, false, false};
  InducedDipoleModel m(std::make_shared<UniformField>(Vec3(0.1, 0, 0)), options(1));
  run_steps(m, p, open, 0, 1);  // the first step solves; the map is due from the second
  EXPECT_THROW(run_steps(m, p, open, 1, 1), Error);
  InducedDipoleOptions bad = options(1);
  bad.far_field_relaxation = 0.0;
  EXPECT_THROW(InducedDipoleModel(std::make_shared<UniformField>(Vec3(0.1, 0, 0)), bad), Error);
}

}  // namespace far_field_test
}  // namespace magbrush
