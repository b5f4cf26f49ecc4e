// InducedDipoleOptions::far_update_factor: the far carriers' moments and their mutual
// forces among themselves held between far updates (magnetics/induced_dipole.h).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "core/error.h"
#include "core/units.h"
#include "magnetics/dipole_pair.h"
#include "magnetics/induced_dipole.h"

namespace magbrush {
namespace induced_dipole_far_test {

constexpr double kRadius_m = 2.5e-5;  // carriers of 50 um diameter
constexpr double kDensity = 5000.0;   // kg/m^3
constexpr double kField_T = 0.1;
constexpr double kRoll_m = 1.0e-3;  // the carriers sit near x = 1 mm, about the z axis

double beta_of(double mu_r) { return (mu_r - 1.0) / (mu_r + 2.0); }
double m0_of(double r, double B) { return 4.0 * kPi / kMu0_H_per_m * beta_of(1e4) * r * r * r * B; }
double angle_deg(const Vec3& x) { return std::atan2(x.y(), x.x()) * 180.0 / kPi; }

std::vector<Vec3> forces(InducedDipoleModel& model, const ParticleStore& p, std::int64_t step) {
  std::vector<Vec3> f(p.size(), Vec3::Zero()), t(p.size(), Vec3::Zero());
  const Box box;
  ForceContext ctx{box, 1e-8, step, step * 1e-8, f, t};
  model.compute(p, ctx);
  return f;
}

InducedDipoleOptions options(int interval, int far_factor) {
  InducedDipoleOptions o;
  o.method = DipoleMethod::kMutual;
  o.cutoff_diameters = 2.5;
  o.tolerance = 1e-10;
  o.update_interval_steps = interval;
  o.far_update_factor = far_factor;
  return o;
}

// A random bed of n carriers (volume fraction 0.3 for 300) in a cube 0.4 mm wide around
// (1 mm, 0, 0): angles about the z axis up to about +-14 deg.
ParticleStore bed(int n, std::uint64_t seed) {
  const double side = 4.0e-4;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5 * side, 0.5 * side);
  ParticleStore p;
  while (static_cast<int>(p.size()) < n) {
    const Vec3 x(kRoll_m + u(rng), u(rng), u(rng));
    bool free = true;
    for (const Vec3& y : p.position)
      free = free && (x - y).squaredNorm() >= 4.0 * kRadius_m * kRadius_m;
    if (free) p.add(x, kRadius_m, kDensity);
  }
  return p;
}

// Forces and moments of `steps` steps, the carriers jittered between steps.
std::vector<std::vector<Vec3>> history(const InducedDipoleOptions& o, double near_half_angle_deg,
                                       int steps, std::size_t* far = nullptr) {
  ParticleStore p = bed(300, 3);
  InducedDipoleModel model(std::make_shared<UniformField>(Vec3(0.0, 0.02, kField_T)), o);
  if (near_half_angle_deg >= 0.0) model.set_near_region(near_half_angle_deg);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.01 * kRadius_m, 0.01 * kRadius_m);
  std::vector<std::vector<Vec3>> out;
  for (int step = 0; step < steps; ++step) {
    out.push_back(forces(model, p, step));
    out.push_back(model.moments());
    for (Vec3& x : p.position) x += Vec3(u(rng), u(rng), u(rng));
  }
  if (far) *far = model.far_carriers();
  return out;
}

TEST(InducedDipoleFar, FactorOneIsTheDefaultBitForBit) {
  const auto reference = history(options(3, 1), -1.0, 10);
  EXPECT_EQ(history(options(3, 1), 1.0, 10), reference);  // a third of the bed outside
}

TEST(InducedDipoleFar, NoCarrierOutsideTheNearRegionChangesNothingForAnyInterval) {
  const auto reference = history(options(2, 1), -1.0, 13);
  for (int far : {2, 3, 20}) {
    std::size_t far_count = 1;
    EXPECT_EQ(history(options(2, far), 20.0, 13, &far_count), reference) << far;
    EXPECT_EQ(far_count, 0u);
  }
  // Unset region: every carrier is near.
  EXPECT_EQ(history(options(2, 4), -1.0, 13), reference);
}

TEST(InducedDipoleFar, SomeCarriersFarChangeTheResultAndAreCounted) {
  std::size_t far_count = 0;
  const auto far = history(options(2, 4), 5.0, 13, &far_count);
  EXPECT_GT(far_count, 50u);
  EXPECT_LT(far_count, 250u);
  EXPECT_NE(far, history(options(2, 1), -1.0, 13));
}

// A touching pair along the field (along y) across the near region's edge: carrier 0 near,
// carrier 1 far. Step 0 solves both: m = m0 / (1 - beta / 4) each (two touching spheres on the
// field axis). At step 1 carrier 0 moves away to d = 2.1 r: only its moment is re-solved, with
// the far moment m_F held as a fixed source, so eq. (12) with the field of j at i, 2 k m_F / d^3:
//   m_N = m0 + beta r^3 (2 / d^3) m_F,
// and the pair attracts with the coaxial force |F| = 6 k m_N m_F / d^4 (dipole_pair.h).
TEST(InducedDipoleFar, NearMomentSolvedAgainstTheHeldFarMomentInClosedForm) {
  ParticleStore p;
  const double y0 = 0.05e-3;
  p.add(Vec3(kRoll_m, y0, 0.0), kRadius_m, kDensity);
  p.add(Vec3(kRoll_m, y0 + 2.0 * kRadius_m, 0.0), kRadius_m, kDensity);
  InducedDipoleModel model(std::make_shared<UniformField>(Vec3(0.0, kField_T, 0.0)), options(1, 4));
  model.set_near_region(angle_deg(Vec3(kRoll_m, y0 + kRadius_m, 0.0)));
  const double beta = beta_of(1e4);
  const double m0 = m0_of(kRadius_m, kField_T);
  forces(model, p, 0);
  const double m_pair = m0 / (1.0 - beta / 4.0);
  EXPECT_NEAR(model.moments()[1].y(), m_pair, 1e-9 * m_pair);
  EXPECT_EQ(model.far_carriers(), 1u);
  const Vec3 m_far = model.moments()[1];
  p.position[0].y() -= 0.1 * kRadius_m;
  const double d = 2.1 * kRadius_m;
  const std::vector<Vec3> f = forces(model, p, 1);
  EXPECT_EQ(model.near_solves(), 1);
  EXPECT_EQ(model.moments()[1], m_far);  // held bit for bit
  const double m_near = m0 + beta * std::pow(kRadius_m, 3) * 2.0 / std::pow(d, 3) * m_far.y();
  // Solve tolerance 1e-10 on a 1x1 block (one CG iteration is exact up to rounding).
  EXPECT_NEAR(model.moments()[0].y(), m_near, 1e-10 * m_near);
  EXPECT_NEAR(model.moments()[0].x(), 0.0, 1e-12 * m_near);
  const double pull = 6.0 * kMu0Over4Pi * m_near * m_far.y() / std::pow(d, 4);
  EXPECT_NEAR(f[0].y(), pull, 1e-9 * pull);  // towards the far carrier, +y
  EXPECT_NEAR(f[1].y(), -pull, 1e-9 * pull);
  // At step 4 the far moment is re-solved as well.
  for (int step = 2; step <= 4; ++step) forces(model, p, step);
  EXPECT_EQ(model.far_updates(), 2);
  EXPECT_NE(model.moments()[1], m_far);
}

// Two far carriers touching along the field, at 30 deg, and one near at 0 deg far beyond the
// cutoff. Between far updates the far pair's force is held: moving the pair apart at step 1
// (by less than half the list's skin, so that the list is not rebuilt, which would classify
// again) leaves its force as it was at step 0, bit for bit; the far update at step 3
// recomputes it.
TEST(InducedDipoleFar, FarPairForceIsHeldUntilTheFarUpdate) {
  const Vec3 far0 = kRoll_m * Vec3(std::cos(kPi / 6.0), std::sin(kPi / 6.0), 0.0);
  ParticleStore p;
  p.add(Vec3(kRoll_m, 0.0, 0.0), kRadius_m, kDensity);
  p.add(far0, kRadius_m, kDensity);
  p.add(far0 + Vec3(0.0, 0.0, 2.0 * kRadius_m), kRadius_m, kDensity);
  InducedDipoleModel model(std::make_shared<UniformField>(Vec3(0.0, 0.0, kField_T)), options(1, 3));
  model.set_near_region(10.0);
  const std::vector<Vec3> f0 = forces(model, p, 0);
  EXPECT_EQ(model.far_carriers(), 2u);
  ASSERT_LT(f0[2].z(), 0.0);  // attraction
  p.position[2].z() += 0.15 * kRadius_m;
  const std::vector<Vec3> f1 = forces(model, p, 1);
  EXPECT_EQ(f1[1], f0[1]);
  EXPECT_EQ(f1[2], f0[2]);
  forces(model, p, 2);
  const std::vector<Vec3> f3 = forces(model, p, 3);
  const Vec3 expected =
      dipole_pair_force_N(model.moments()[2], model.moments()[1], p.position[2] - p.position[1]);
  EXPECT_LT((f3[2] - expected).norm(), 1e-12 * expected.norm());
  EXPECT_LT(std::abs(f3[2].z()), 0.8 * std::abs(f0[2].z()));  // (2 / 2.15)^4 = 0.75 of before
}

void expect_invalid(const InducedDipoleOptions& o, const std::string& text) {
  try {
    InducedDipoleModel model(std::make_shared<UniformField>(Vec3(0, 0, kField_T)), o);
    FAIL() << "accepted " << text;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(InducedDipoleFar, RejectsBadIntervalsAndMargins) {
  expect_invalid(options(1, 0), "far_update_factor = 0");
  expect_invalid(options(4, -2), "far_update_factor = -2");
  InducedDipoleOptions o = options(1, 4);
  o.far_margin_deg = 181.0;
  expect_invalid(o, "far_margin_deg = 181");
  o.far_margin_deg = -1.0;
  expect_invalid(o, "far_margin_deg = -1");
}

}  // namespace induced_dipole_far_test
}  // namespace magbrush
