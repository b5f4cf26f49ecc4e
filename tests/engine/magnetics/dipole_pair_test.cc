#include "magnetics/dipole_pair.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace magbrush {
namespace dipole_pair_test {

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

// A random pair: moments of 0.5-2 x 1e-8 A m^2 and a separation of 0.5-2 x 50 um, in random
// directions (drawn in this order from rng).
struct RandomPair {
  Vec3 mi, mj, r;
};
RandomPair random_pair(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.5, 2.0);
  RandomPair p;
  p.mi = 1e-8 * u(rng) * random_unit(rng);
  p.mj = 1e-8 * u(rng) * random_unit(rng);
  p.r = 5e-5 * u(rng) * random_unit(rng);
  return p;
}

// The central difference of f along axis k at r, step h (of f's own type, not an expression).
template <class F>
auto central_difference(F f, const Vec3& r, int k, double h) {
  using T = decltype(f(r));
  Vec3 e = Vec3::Zero();
  e[k] = h;
  return T((f(r + e) - f(r - e)) / (2.0 * h));
}

TEST(DipolePair, CoaxialPairAttractsWithClosedFormForce) {
  // m_i = m_j = m e_z, r_ij = r e_z: F_i = -(3 mu0 m^2 / (2 pi r^4)) e_z (towards j).
  const double m = 1.6e-8;
  const double r = 5.0e-5;
  const Vec3 f = dipole_pair_force_N(Vec3(0, 0, m), Vec3(0, 0, m), Vec3(0, 0, r));
  const double expected_N = 3.0 * kMu0_H_per_m * m * m / (2.0 * kPi * std::pow(r, 4));
  EXPECT_NEAR(f.z(), -expected_N, 1e-12 * expected_N);  // closed form, round-off only
  EXPECT_NEAR(f.x(), 0.0, 1e-14 * expected_N);
  EXPECT_NEAR(f.y(), 0.0, 1e-14 * expected_N);
}

TEST(DipolePair, SideBySidePairRepelsWithClosedFormForce) {
  // m along z, r along x: U = +k m^2 / r^3, F_i = -dU/dr e_x = 3 k m^2 / r^4 e_x (away from j).
  const double m = 2.0e-8;
  const double r = 7.0e-5;
  const Vec3 f = dipole_pair_force_N(Vec3(0, 0, m), Vec3(0, 0, m), Vec3(r, 0, 0));
  const double expected_N = 3.0 * kMu0Over4Pi * m * m / std::pow(r, 4);
  EXPECT_NEAR(f.x(), expected_N, 1e-12 * expected_N);
  EXPECT_NEAR(f.y(), 0.0, 1e-14 * expected_N);
  EXPECT_NEAR(f.z(), 0.0, 1e-14 * expected_N);
}

TEST(DipolePair, FieldOnAxisIsTwiceAndBesideIsMinusOnceTheDipoleOverR3) {
  // eq. (11): B = k (3 (m.n) n - m) / r^3: on the axis 2 k m / r^3, beside it -k m / r^3.
  const double m = 1.0e-8;
  const double r = 1.0e-4;
  const double unit = kMu0Over4Pi * m / (r * r * r);
  EXPECT_NEAR(dipole_field_T(Vec3(0, 0, m), Vec3(0, 0, r)).z(), 2.0 * unit, 1e-13 * unit);
  EXPECT_NEAR(dipole_field_T(Vec3(0, 0, m), Vec3(0, r, 0)).z(), -unit, 1e-13 * unit);
}

TEST(DipolePair, ForceIsMinusEnergyGradientForRandomPairs) {
  // Central differences of U at fixed moments: truncation ~ (h/r)^2 / 6 * |U'''| h^2 terms, with
  // h = 1e-5 r that is ~1e-10 relative; round-off ~ eps |U| / h ~ 1e-11 relative. Tolerance 1e-7.
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const auto [mi, mj, r] = random_pair(rng);
    const Vec3 f = dipole_pair_force_N(mi, mj, r);
    const double h = 1e-5 * r.norm();
    const auto energy = [&](const Vec3& p) { return dipole_pair_energy_J(mi, mj, p); };
    Vec3 numeric;
    for (int k = 0; k < 3; ++k) numeric[k] = -central_difference(energy, r, k, h);
    EXPECT_LT((numeric - f).norm(), 1e-7 * f.norm()) << "trial " << trial;
  }
}

TEST(DipolePair, FieldGradientIsTheFieldsDerivativeAndGivesTheForce) {
  // Central differences of B_ij in x_i (the same truncation and round-off as above: 1e-7), and
  // G m_i against the closed-form force (rounding only: 1e-12); G symmetric and traceless.
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 50; ++trial) {
    const auto [mi, mj, r] = random_pair(rng);
    const Mat3 g = dipole_field_gradient_T_per_m(mj, r);
    const double h = 1e-5 * r.norm();
    const auto field = [&](const Vec3& p) { return Vec3(dipole_field_T(mj, p)); };
    Mat3 numeric;
    for (int k = 0; k < 3; ++k) numeric.col(k) = central_difference(field, r, k, h);
    EXPECT_LT((numeric - g).norm(), 1e-7 * g.norm()) << "trial " << trial;
    const Vec3 f = dipole_pair_force_N(mi, mj, r);
    EXPECT_LT((g * mi - f).norm(), 1e-12 * f.norm()) << "trial " << trial;
    EXPECT_LT((g - g.transpose()).norm(), 1e-12 * g.norm());
    EXPECT_LT(std::abs(g.trace()), 1e-12 * g.norm());
  }
}

TEST(DipolePair, ForcesAreEqualAndOppositeBitForBit) {
  // F_ji(m_j, m_i, -r) = -F_ij(m_i, m_j, r): every term is odd in n and symmetric in the
  // moments, so the negation is exact in floating point.
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Vec3 mi = 1e-8 * random_unit(rng);
    const Vec3 mj = 3e-8 * random_unit(rng);
    const Vec3 r = 6e-5 * random_unit(rng);
    const Vec3 fij = dipole_pair_force_N(mi, mj, r);
    const Vec3 fji = dipole_pair_force_N(mj, mi, -r);
    EXPECT_EQ(fij.x(), -fji.x());
    EXPECT_EQ(fij.y(), -fji.y());
    EXPECT_EQ(fij.z(), -fji.z());
  }
}

}  // namespace dipole_pair_test
}  // namespace magbrush
