// The magnet roll's field (MagnetAssembly): Maxwell in air, gradient, symmetry, layout.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include "core/units.h"
#include "magnetics/magnet_assembly.h"
#include "magnetics/magnet_config.h"

namespace magbrush {
namespace field_assembly_test {

Vec3 polar(double r_m, double deg) {
  return Vec3(r_m * std::cos(deg * kPi / 180), r_m * std::sin(deg * kPi / 180), 0);
}

// Points in air where carriers live: on and just outside the magnet sleeve all round the roll,
// across the gap at the nip, on the development-roll surface. All are >= 0.6 mm from a magnet.
std::vector<Vec3> air_points(const RollGeometry& g) {
  std::vector<Vec3> p;
  const Vec3 cd = g.development_roll_centre_m();
  for (double deg = -180; deg < 180; deg += 7.5) {
    for (double dr : {0.0, 2e-4, 1e-3}) {
      const Vec3 x = polar(g.magnet_roll_radius_m + dr, deg);
      if ((x - cd).norm() >= g.development_roll_radius_m) p.push_back(x);  // not in the roll
    }
  }
  for (double y = -2e-3; y <= 2e-3; y += 5e-4)
    p.push_back(Vec3(g.magnet_roll_radius_m + 0.5 * g.gap_m, y, 0));
  for (double deg = -30; deg <= 30; deg += 10)
    p.push_back(cd + polar(g.development_roll_radius_m, 180 - deg));
  return p;
}

// Central-difference Jacobian J(a, b) = dB_a/dx_b with step h.
Mat3 central_jacobian(const ExternalField& f, const Vec3& x, double h) {
  Mat3 j = Mat3::Zero();
  for (int b = 0; b < 2; ++b) {
    Vec3 e = Vec3::Zero();
    e[b] = h;
    j.col(b) = (f.sample(x + e).B_T - f.sample(x - e).B_T) / (2 * h);
  }
  return j;
}

// Finite-difference step and tolerance (test only, never in the engine). The nearest
// singularity (a magnet corner or face) is d >= 0.6 mm away; the field there behaves like
// |d^k f / dz^k| ~ k! |f| / d^k, so the central-difference truncation error relative to
// |grad B| ~ |B| / d is (h / d)^2 = 3e-6 for h = 1 um. Rounding: B is summed from ~30 terms
// of ~0.05 T with relative error 1e-16, absolute ~1e-15 T, so 1e-15 / h = 1e-9 T/m against
// gradients of 10-100 T/m. Tolerance 1e-5 of the local gradient scale |grad B| + |B| / 1 mm.
constexpr double kStep_m = 1e-6;
double tolerance(const FieldSample& s) {
  return 1e-5 * (s.grad_B_T_per_m.norm() + s.B_T.norm() / 1e-3);
}

TEST(FieldAssembly, DivergenceAndCurlVanishInAirByCentralDifferences) {
  const RollGeometry g;
  const MagnetAssembly a = make_magnet_assembly(default_magnet_config(), g, true);
  for (const Vec3& x : air_points(g)) {
    ASSERT_FALSE(a.inside_magnet(x));
    const Mat3 j = central_jacobian(a, x, kStep_m);
    const double tol = tolerance(a.sample(x));
    EXPECT_NEAR(j(0, 0) + j(1, 1), 0.0, tol) << "div B at " << x.transpose();
    EXPECT_NEAR(j(1, 0) - j(0, 1), 0.0, tol) << "curl B at " << x.transpose();
  }
}

TEST(FieldAssembly, ClosedFormGradientMatchesCentralDifferences) {
  const RollGeometry g;
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.angle_deg = 6.0;
  const MagnetAssembly a = make_magnet_assembly(c, g, true);
  for (const Vec3& x : air_points(g)) {
    const FieldSample s = a.sample(x);
    const Mat3 j = central_jacobian(a, x, kStep_m);
    EXPECT_LT((s.grad_B_T_per_m - j).norm(), tolerance(s)) << "at " << x.transpose();
    // and the closed form is symmetric and traceless by construction (air)
    EXPECT_EQ(s.grad_B_T_per_m(0, 1), s.grad_B_T_per_m(1, 0));
    EXPECT_EQ(s.grad_B_T_per_m.trace(), 0.0);
  }
}

TEST(FieldAssembly, ComplexDerivativesAgreeWithSampleAndCentralDifferences) {
  // out[0] = B_x - i B_y, out[1] = f' (= p + i q with dBx/dx = p, dBx/dy = -q); out[2] against
  // the central difference of out[1] along x (for analytic f, d/dz = d/dx), same step and
  // tolerance reasoning as above one derivative higher (scale |f'| + |f| / 1 mm, per metre).
  const RollGeometry g;
  const MagnetAssembly a = make_magnet_assembly(default_magnet_config(), g, true);
  for (const Vec3& x : air_points(g)) {
    std::complex<double> d[4], dp[4], dm[4];
    a.complex_derivatives(x.x(), x.y(), 3, d);
    const FieldSample s = a.sample(x);
    EXPECT_NEAR(d[0].real(), s.B_T.x(), 1e-13);
    EXPECT_NEAR(-d[0].imag(), s.B_T.y(), 1e-13);
    EXPECT_NEAR(d[1].real(), s.grad_B_T_per_m(0, 0), 1e-10);
    EXPECT_NEAR(-d[1].imag(), s.grad_B_T_per_m(0, 1), 1e-10);
    a.complex_derivatives(x.x() + kStep_m, x.y(), 3, dp);
    a.complex_derivatives(x.x() - kStep_m, x.y(), 3, dm);
    for (int k = 2; k <= 3; ++k) {
      const std::complex<double> fd = (dp[k - 1] - dm[k - 1]) / (2 * kStep_m);
      const double tol = 1e-5 * (std::abs(d[k]) + std::abs(d[k - 1]) / 1e-3);
      EXPECT_LT(std::abs(fd - d[k]), tol) << "order " << k << " at " << x.transpose();
    }
  }
}

// A roll that is its own mirror image in y -> -y: N2 at 0 deg, S poles at +-60 deg.
MagnetConfig symmetric_config(double counter_deg) {
  MagnetConfig c = default_magnet_config();
  c.magnet_roll.poles = {c.magnet_roll.poles[0], c.magnet_roll.poles[1], c.magnet_roll.poles[1]};
  c.magnet_roll.poles[1].angle_deg = 60.0;
  c.magnet_roll.poles[2].name = "S4";
  c.magnet_roll.poles[2].angle_deg = -60.0;
  c.counter_magnet.angle_deg = counter_deg;
  return c;
}

TEST(FieldAssembly, MirrorImageRollGivesMirroredField) {
  // Mirroring the magnets in y -> -y (counter magnet theta_c -> -theta_c) mirrors the charges,
  // so B_x(x, -y) = B'_x(x, y) and B_y(x, -y) = -B'_y(x, y): equal up to rounding of the
  // mirrored vertex coordinates (cos/sin of +-angles: 1e-15 relative, tolerance 1e-12 T).
  const RollGeometry g;
  validate_magnet_config(symmetric_config(8.0), g);
  const MagnetAssembly plus = make_magnet_assembly(symmetric_config(8.0), g, true);
  const MagnetAssembly minus = make_magnet_assembly(symmetric_config(-8.0), g, true);
  const MagnetAssembly zero = make_magnet_assembly(symmetric_config(0.0), g, true);
  for (const Vec3& x : air_points(g)) {
    const Vec3 xm(x.x(), -x.y(), 0);
    const Vec3 b = plus.sample(x).B_T, bm = minus.sample(xm).B_T;
    EXPECT_NEAR(b.x(), bm.x(), 1e-12);
    EXPECT_NEAR(b.y(), -bm.y(), 1e-12);
    const Vec3 b0 = zero.sample(x).B_T, b0m = zero.sample(xm).B_T;
    EXPECT_NEAR(b0.x(), b0m.x(), 1e-12);
    EXPECT_NEAR(b0.y(), -b0m.y(), 1e-12);
  }
}

TEST(FieldAssembly, SuperpositionOfPolesAndCounterMagnet) {
  // The assembly is the sum of its blocks: roll + counter = roll alone + counter alone.
  // Rounding of a sum of ~30 terms: 1e-14 T.
  const RollGeometry g;
  const MagnetConfig c = default_magnet_config();
  const std::vector<MagnetBlock> all = make_magnet_blocks(c, g, true);
  const MagnetAssembly whole(all);
  const MagnetAssembly roll = make_magnet_assembly(c, g, false);
  const MagnetAssembly counter({all.back()});
  ASSERT_EQ(all.back().name(), "counter");
  for (const Vec3& x : air_points(g)) {
    const FieldSample s = whole.sample(x), r = roll.sample(x), k = counter.sample(x);
    EXPECT_LT((s.B_T - r.B_T - k.B_T).norm(), 1e-14);
    EXPECT_LT((s.grad_B_T_per_m - r.grad_B_T_per_m - k.grad_B_T_per_m).norm(), 1e-11);
  }
}

TEST(FieldAssembly, DefaultRollHasPolePatternOnSleeve) {
  // The radial field on the sleeve at each pole's angle has the pole's sign (flux leaves N,
  // enters S), and in the S2-S3 release gap (190 deg, same polarity on both sides) it is
  // small compared with every pole: that is what lets the developer fall off the sleeve.
  const RollGeometry g;
  const MagnetConfig c = default_magnet_config();
  const MagnetAssembly a = make_magnet_assembly(c, g, false);
  double weakest_pole_T = 1.0;
  for (const PoleConfig& p : c.magnet_roll.poles) {
    const Vec3 x = polar(g.magnet_roll_radius_m, p.angle_deg);
    const double br = a.sample(x).B_T.dot(x.normalized());
    EXPECT_EQ(br > 0, p.polarity == Polarity::kNorth) << p.name;
    weakest_pole_T = std::min(weakest_pole_T, std::abs(br));
  }
  const Vec3 gap = polar(g.magnet_roll_radius_m, 190.0);
  EXPECT_LT(std::abs(a.sample(gap).B_T.dot(gap.normalized())), 0.3 * weakest_pole_T);
}

TEST(FieldAssembly, CounterMagnetStrengthensNipFieldAndFollowsItsAngle) {
  // S0 faces the N2 main pole across the gap: its field adds to N2's along +x in the gap.
  // Moved downstream (theta_c > 0) the extra field on the development-roll surface moves to +y.
  const RollGeometry g;
  MagnetConfig c = default_magnet_config();
  const Vec3 nip(g.magnet_roll_radius_m + 0.5 * g.gap_m, 0, 0);
  const double without = make_magnet_assembly(c, g, false).sample(nip).B_T.x();
  const double with = make_magnet_assembly(c, g, true).sample(nip).B_T.x();
  EXPECT_GT(without, 0.0);
  EXPECT_GT(with, without * 1.2);
  c.counter_magnet.angle_deg = 10.0;
  const MagnetAssembly counter({make_magnet_blocks(c, g, true).back()});
  // Normal component on the development-roll surface (|B| itself peaks near the face edges,
  // where the tangential field of a charged face grows logarithmically).
  const Vec3 cd = g.development_roll_centre_m();
  auto normal_T = [&](double deg) {
    const Vec3 n = polar(1.0, deg);
    return std::abs(counter.sample(cd + g.development_roll_radius_m * n).B_T.dot(n));
  };
  EXPECT_GT(normal_T(170), 2 * normal_T(190));
  EXPECT_GT(counter.blocks()[0].centroid_m().y(), 0.0);
}

TEST(FieldAssembly, UniformFieldHasZeroGradientAndDefaultBatchLoops) {
  const UniformField u(Vec3(0, 0.1, 0));
  std::vector<FieldSample> out;
  u.sample_many({Vec3(1, 2, 3), Vec3(-1, 0, 0)}, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].B_T, Vec3(0, 0.1, 0));
  EXPECT_EQ(out[0].grad_B_T_per_m, Mat3::Zero());
}

}  // namespace field_assembly_test
}  // namespace magbrush
