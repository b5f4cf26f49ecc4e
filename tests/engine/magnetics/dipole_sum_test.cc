#include "magnetics/dipole_sum.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/units.h"
#include "engine/magnetics/dipole_test_support.h"
#include "magnetics/dipole_pair.h"
#include "magnetics/induced_dipole.h"

namespace magbrush {
namespace dipole_sum_test {

constexpr double kRadius_m = 2.5e-5;  // carriers of 50 um
constexpr double kDensity = 5000.0;
constexpr double kField_T = 0.1;
constexpr double kZeta3 = 1.2020569031595942;
constexpr double kInf = std::numeric_limits<double>::infinity();

double beta_of(double mu_r) { return (mu_r - 1.0) / (mu_r + 2.0); }
double m0_of(double r, double B) {  // eq. (12) in the external field alone
  return 4.0 * kPi / kMu0_H_per_m * beta_of(1e4) * r * r * r * B;
}

std::vector<FieldSample> uniform_samples(std::size_t n, const Vec3& B) {
  return std::vector<FieldSample>(n, FieldSample{B, Mat3::Zero()});
}

// sum over |n| <= images of T(d + n L z), plus image_tail_tensor_per_m3 beyond.
Mat3 summed(const Vec3& d, double L, int images) {
  Mat3 t = image_tail_tensor_per_m3(d, L, images);
  for (int n = -images; n <= images; ++n) t += dipole_tensor_per_m3(d + Vec3(0, 0, n * L));
  return t;
}

// The tail's closed forms (the integral of T over the axis beyond the N-th image, midpoint rule
// with its first Euler-Maclaurin term) against the images summed one by one out to 2e5 periods
// (the remainder beyond is ~ 1 / (2 (2e5)^2) of the sum, 1e-11): with 8 images on each side the
// whole is within 1.0e-6 (measured at most 1.0e-6 at rho = 3 L; 3e-5 with 4 images).
TEST(DipoleSum, ImageTailMatchesTheImagesSummedOneByOne) {
  const double L = 5e-4;
  for (double rho : {0.1 * L, 1.0 * L, 20.0 * L}) {
    for (double dz : {0.0, 0.3 * L, -0.5 * L}) {
      const Vec3 d(0.6 * rho, 0.8 * rho, dz);
      Mat3 brute = Mat3::Zero();
      for (int n = -200000; n <= 200000; ++n) brute += dipole_tensor_per_m3(d + Vec3(0, 0, n * L));
      const Mat3 fast = summed(d, L, 8);
      EXPECT_LT((fast - brute).norm(), 2e-6 * brute.norm())
          << "rho/L " << rho / L << " dz/L " << dz / L;
      // The tail alone is traceless, like T (div B = 0 off the axis).
      EXPECT_NEAR(image_tail_tensor_per_m3(d, L, 8).trace(), 0.0,
                  1e-12 * image_tail_tensor_per_m3(d, L, 8).norm());
    }
  }
}

// Far from the axis the images are a line of dipoles of moment m per period L, whose field is
// the 2D line-dipole field (mu_0 / 4 pi) (2 / (L rho^2)) [2 (m . n) n - m] for m across the line
// and zero for m along it (the integral of T over the axis); the discreteness of the line
// decays as exp(-2 pi rho / L).
TEST(DipoleSum, FarImagesAreALineDipole) {
  const double L = 5e-4, rho = 50.0 * L;
  const Vec3 n(0.6, 0.8, 0.0);
  const Mat3 t = summed(rho * n + Vec3(0, 0, 0.2 * L), L, 8);
  Mat3 line = Mat3::Zero();
  line.topLeftCorner<2, 2>() =
      (2.0 / (L * rho * rho)) *
      (2.0 * n.head<2>() * n.head<2>().transpose() - Eigen::Matrix2d::Identity());
  EXPECT_LT((t - line).norm(), 1e-3 * line.norm());
}

// An infinite straight chain of touching spheres (10 per axial period of 10 diameters): each
// sees the others' axial field 2 k m / (n d)^3 from both sides, so eq. (12) gives
//   along the chain:  m = m0 / (1 - beta zeta(3) / 2),
//   across it:        m = m0 / (1 + beta zeta(3) / 4)   (the field of a side-on dipole is -k m /
//   r^3),
// and by symmetry no force. Every pair and image: the explicit images, the tail and the
// carriers' own images together give the infinite chain.
TEST(DipoleSum, InfiniteChainMatchesClosedForm) {
  const int per_period = 10;
  const double d = 2.0 * kRadius_m, L = per_period * d;
  std::vector<Vec3> x;
  for (int i = 0; i < per_period; ++i) x.push_back(Vec3(0, 0, i * d));
  const std::vector<double> r(x.size(), kRadius_m);
  const double beta = beta_of(1e4);
  DipoleSumOptions o;
  o.axial_period_m = L;
  for (int axis : {2, 0}) {
    Vec3 B = Vec3::Zero();
    B[axis] = kField_T;
    const DipoleSumResult res = solve_dipole_sum(x, r, uniform_samples(x.size(), B), o);
    const double m0 = m0_of(kRadius_m, kField_T);
    const double expected =
        axis == 2 ? m0 / (1.0 - beta * kZeta3 / 2.0) : m0 / (1.0 + beta * kZeta3 / 4.0);
    const double pair_force = 6.0 * kMu0Over4Pi * expected * expected / std::pow(d, 4);
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(res.moment_A_m2[i][axis], expected, 2e-5 * expected) << "axis " << axis;
      EXPECT_LT(res.force_N[i].norm(), 1e-8 * pair_force);  // rounding of 300 pair forces
    }
  }
}

using dipole_test_support::relative_difference;

// Random non-overlapping spheres in a cube of side `side`, periodic along z.
std::vector<Vec3> random_cluster(int n, double side, std::uint64_t seed) {
  return dipole_test_support::random_spheres(n, Vec3::Constant(side), kRadius_m, true, seed);
}

// At a finite cutoff the sum is the engine's: the same pairs (minimum image along a periodic z),
// the same moments and forces as InducedDipoleModel at a tight tolerance, so that a comparison
// of the engine's cutoffs against every pair measures the pairs left out and nothing else.
TEST(DipoleSum, AtTheEnginesCutoffItIsTheEngine) {
  const int n = 400;
  const double side = kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / 0.35);
  const std::vector<Vec3> x = random_cluster(n, side, 5);
  ParticleStore p;
  for (const Vec3& c : x) p.add(c, kRadius_m, kDensity);
  Box box;
  box.hi = Vec3::Constant(side);
  box.periodic = {false, false, true};
  const Vec3 B(0.02, 0.0, kField_T);
  for (double cutoff : {2.0, 3.0}) {
    InducedDipoleOptions eo;
    eo.method = DipoleMethod::kMutual;
    eo.solver = DipoleSolver::kKrylov;
    eo.cutoff_diameters = cutoff;
    eo.tolerance = 1e-11;
    InducedDipoleModel engine(std::make_shared<UniformField>(B), eo);
    std::vector<Vec3> f(n, Vec3::Zero()), tq(n, Vec3::Zero());
    ForceContext ctx{box, 1e-8, 0, 0.0, f, tq};
    engine.compute(p, ctx);

    DipoleSumOptions o;
    o.cutoff_diameters = cutoff;
    o.axial_period_m = side;
    o.tolerance = 1e-11;
    const DipoleSumResult sum =
        solve_dipole_sum(x, std::vector<double>(n, kRadius_m), uniform_samples(n, B), o);
    EXPECT_LT(relative_difference(sum.moment_A_m2, engine.moments()), 1e-9) << cutoff;
    EXPECT_LT(relative_difference(sum.force_N, f), 1e-8) << cutoff;
  }
}

// Every pair against the widest cutoffs: the moments approach the sum over every pair and image
// as the cutoff grows (the error at 2 diameters is the largest), and a cutoff of 1,000 diameters
// (every image within 100 periods) is the sum over every pair to the images' remainder.
TEST(DipoleSum, WideCutoffsApproachEveryPair) {
  const int n = 200;
  const double side = kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / 0.35);
  const std::vector<Vec3> x = random_cluster(n, side, 9);
  const std::vector<double> r(n, kRadius_m);
  const auto samples = uniform_samples(n, Vec3(0, 0, kField_T));
  DipoleSumOptions o;
  o.axial_period_m = side;
  const DipoleSumResult every = solve_dipole_sum(x, r, samples, o);
  o.cutoff_diameters = 2.0;
  const double err2 =
      relative_difference(solve_dipole_sum(x, r, samples, o).moment_A_m2, every.moment_A_m2);
  o.cutoff_diameters = 1000.0;
  o.force_images = 200;
  const DipoleSumResult wide = solve_dipole_sum(x, r, samples, o);
  const double err_wide = relative_difference(wide.moment_A_m2, every.moment_A_m2);
  EXPECT_GT(err2, 0.01);
  EXPECT_LT(err_wide, 1e-3 * err2);
  EXPECT_LT(relative_difference(wide.force_N, every.force_N), 1e-3);
}

// The solved moments satisfy eq. (12) with the field that dipole_sum_field_T sums:
// m_i = (4 pi / mu_0) beta r_i^3 (B_ext + B_dip,i), to the solve's tolerance.
TEST(DipoleSum, FieldOfTheSolvedMomentsIsSelfConsistent) {
  const int n = 150;
  const double side = kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / 0.3);
  const std::vector<Vec3> x = random_cluster(n, side, 3);
  const std::vector<double> r(n, kRadius_m);
  const Vec3 B(0.03, 0.0, kField_T);
  DipoleSumOptions o;
  o.axial_period_m = side;
  o.tolerance = 1e-12;
  const DipoleSumResult res = solve_dipole_sum(x, r, uniform_samples(n, B), o);
  const std::vector<Vec3> field = dipole_sum_field_T(x, r, res.moment_A_m2, o);
  const double c = 4.0 * kPi / kMu0_H_per_m * beta_of(1e4) * std::pow(kRadius_m, 3);
  std::vector<Vec3> implied(n);
  for (int i = 0; i < n; ++i) implied[i] = c * (B + field[i]);
  EXPECT_LT(relative_difference(implied, res.moment_A_m2), 1e-10);
  EXPECT_LT(relative_difference(res.field_T, field), 1e-10);
}

// dipole_sum_force_N (the forces at given moments, from the coupled pairs alone, no kernels) is
// the solve's own force at the solve's moments, to the bit: the same pairs in the same order, at a
// finite cutoff (the minimum image decides whether a pair couples) and at every pair.
TEST(DipoleSum, ForcesAtGivenMomentsAreTheSolvesForces) {
  const int n = 120;
  const double side = kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / 0.3);
  const std::vector<Vec3> x = random_cluster(n, side, 5);
  const std::vector<double> r(n, kRadius_m);
  const std::vector<FieldSample> external = uniform_samples(n, Vec3(0.03, 0.0, kField_T));
  for (const double cutoff : {2.5, std::numeric_limits<double>::infinity()}) {
    DipoleSumOptions o;
    o.axial_period_m = side;
    o.cutoff_diameters = cutoff;
    const DipoleSumResult res = solve_dipole_sum(x, r, external, o);
    EXPECT_EQ(dipole_sum_force_N(x, r, res.moment_A_m2, external, o), res.force_N) << cutoff;
  }
}

TEST(DipoleSum, RefusesBadInput) {
  const std::vector<Vec3> x{Vec3::Zero(), Vec3(0, 0, 1e-4)};
  DipoleSumOptions o;
  EXPECT_THROW(solve_dipole_sum(x, {kRadius_m}, uniform_samples(2, Vec3::UnitZ()), o), Error);
  o.cutoff_diameters = 0.5;
  EXPECT_THROW(solve_dipole_sum(x, {kRadius_m, kRadius_m}, uniform_samples(2, Vec3::UnitZ()), o),
               Error);
}

}  // namespace dipole_sum_test
}  // namespace magbrush
