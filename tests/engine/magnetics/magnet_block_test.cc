// Closed-form field of one magnet block (surface-charge model) against analytic answers.
#include "magnetics/magnet_block.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace magnet_block_test {

// A rectangle centred at the origin, magnetised along +x: faces x = +-h/2, y in [-w/2, w/2].
MagnetBlock centred_rectangle(double w, double h, double br) {
  return MagnetBlock("r", {{-h / 2, -w / 2}, {h / 2, -w / 2}, {h / 2, w / 2}, {-h / 2, w / 2}},
                     Vec2(1, 0), br);
}

TEST(MagnetBlock, RectangleOnAxisMatchesTwoStripFormula) {
  // On the axis, a face y in [-w/2, w/2] with mu0 sigma = +-B_r at distance d gives
  // B_x = (mu0 sigma / pi) atan(w / 2d) (integral of the 2D line-charge field), so
  // B_x(x) = (B_r / pi) [atan(w / 2 d1) - atan(w / 2 d2)], d1 = x - h/2, d2 = x + h/2.
  const double w = 5e-3, h = 4e-3, br = 0.3;
  MagnetAssembly a({centred_rectangle(w, h, br)});
  for (double x : {2.5e-3, 3.2e-3, 5e-3, 2e-2}) {
    const double expected =
        br / kPi * (std::atan(w / (2 * (x - h / 2))) - std::atan(w / (2 * (x + h / 2))));
    const FieldSample s = a.sample(Vec3(x, 0, 0));
    EXPECT_NEAR(s.B_T.x(), expected, 1e-12 * br) << "x = " << x;  // same formula, rounding only
    EXPECT_NEAR(s.B_T.y(), 0.0, 1e-14);                           // symmetric about the axis
    EXPECT_EQ(s.B_T.z(), 0.0);                                    // 2D field
  }
}

TEST(MagnetBlock, FarFieldOfRectangleIsLineDipolePlusOctupole) {
  // Multipole expansion f = (mu0 / 2 pi) sum_k Q_k / z^(k+1), Q_k = int lambda z'^k. For the
  // rectangle Q_0 = 0, Q_1 = m' = M w h (the line dipole), Q_2 = 0 (charge odd under z -> -z),
  // Q_3 = M w h (h^2 - w^2) / 4. So |f - f_dip| / |f_dip| = |h^2 - w^2| / (4 r^2) (1 + O(a/r)^2);
  // at r >= 20 (w, h) the O((a/r)^2) rest is below 0.3 %, so 1 % tolerance.
  const double w = 5e-3, h = 4e-3, br = 0.3;
  const MagnetBlock b = centred_rectangle(w, h, br);
  const Vec2 m = b.line_moment_A_m();
  EXPECT_NEAR(m.x(), br / kMu0_H_per_m * w * h, 1e-12 * m.x());
  MagnetAssembly a({b});
  for (double r : {0.1, 0.3}) {
    for (double deg : {0.0, 30.0, 90.0, 135.0, 200.0}) {
      const double t = deg * kPi / 180;
      const Vec2 rhat(std::cos(t), std::sin(t));
      // 2D line dipole: B = (mu0 / 2 pi r^2) [2 (m . rhat) rhat - m]
      const Vec2 dip = kMu0_H_per_m / (2 * kPi * r * r) * (2 * m.dot(rhat) * rhat - m);
      const FieldSample s = a.sample(Vec3(r * rhat.x(), r * rhat.y(), 0));
      const double err = (Vec2(s.B_T.x(), s.B_T.y()) - dip).norm();
      // |f - f_dip| = |Q_3 / z^4| (1 + O((w/r)^2)): the deviation IS the octupole term.
      const double lead = std::abs(h * h - w * w) / (4 * r * r) * dip.norm();
      EXPECT_NEAR(err, lead, 0.01 * lead) << "r = " << r << ", angle " << deg;
    }
  }
}

TEST(MagnetBlock, FarFieldOfWedgeIsLineDipoleWithinMultipoleBound) {
  // A wedge is not symmetric, so Q_2 != 0. Bound: |Q_k| <= L a^k with L = sum |sigma| length
  // (total |charge|) and a the largest distance of a charge from the centroid, so
  // |f - f_dip| <= (mu0 / 2 pi) L a^2 / (r^3 (1 - a/r)) about the centroid.
  const MagnetBlock b =
      MagnetBlock::on_roll("w", Vec2::Zero(), 0.3, 8.8e-3, 5e-3, 4e-3, true, 0.3, true);
  const Vec2 c = b.centroid_m();
  double total_charge = 0, a = 0;
  for (const ChargedFace& f : b.charged_faces())
    total_charge += std::abs(f.coeff_T) * 2 * kPi / kMu0_H_per_m * std::abs(f.p1_m - f.p0_m);
  for (const Vec2& v : b.vertices_m()) a = std::max(a, (v - c).norm());
  const Vec2 m = b.line_moment_A_m();
  EXPECT_NEAR(m.norm(), 0.3 / kMu0_H_per_m * b.area_m2(), 1e-12 * m.norm());
  MagnetAssembly asm_({b});
  for (double r : {0.05, 0.2}) {
    for (double deg : {10.0, 100.0, 250.0}) {
      const double t = deg * kPi / 180;
      const Vec2 rhat(std::cos(t), std::sin(t));
      const Vec2 dip = kMu0_H_per_m / (2 * kPi * r * r) * (2 * m.dot(rhat) * rhat - m);
      const Vec2 x = c + r * rhat;
      const FieldSample s = asm_.sample(Vec3(x.x(), x.y(), 0));
      const double err = (Vec2(s.B_T.x(), s.B_T.y()) - dip).norm();
      const double bound =
          kMu0_H_per_m / (2 * kPi) * total_charge * a * a / (r * r * r * (1 - a / r));
      EXPECT_LE(err, bound);
      EXPECT_LT(bound, 0.2 * dip.norm());  // the bound is tight enough to mean something
    }
  }
}

TEST(MagnetBlock, SplitBlockGivesSameFieldAsWhole) {
  // Superposition: two halves (split along or across M) have opposite charges on the shared
  // face, which cancel; the sum equals the whole block to rounding (1e-12 relative).
  const double w = 5e-3, h = 4e-3, br = 0.3;
  MagnetAssembly whole({centred_rectangle(w, h, br)});
  MagnetAssembly across(
      {MagnetBlock("a", {{-h / 2, -w / 2}, {0, -w / 2}, {0, w / 2}, {-h / 2, w / 2}}, Vec2(1, 0),
                   br),
       MagnetBlock("b", {{0, -w / 2}, {h / 2, -w / 2}, {h / 2, w / 2}, {0, w / 2}}, Vec2(1, 0),
                   br)});
  MagnetAssembly along(
      {MagnetBlock("a", {{-h / 2, -w / 2}, {h / 2, -w / 2}, {h / 2, 0}, {-h / 2, 0}}, Vec2(1, 0),
                   br),
       MagnetBlock("b", {{-h / 2, 0}, {h / 2, 0}, {h / 2, w / 2}, {-h / 2, w / 2}}, Vec2(1, 0),
                   br)});
  for (const Vec3& x : {Vec3(4e-3, 1e-3, 0), Vec3(-3e-3, -5e-3, 0), Vec3(1e-3, 4e-3, 0)}) {
    const FieldSample s = whole.sample(x);
    for (const MagnetAssembly* parts : {&across, &along}) {
      const FieldSample p = parts->sample(x);
      EXPECT_LT((p.B_T - s.B_T).norm(), 1e-12 * s.B_T.norm());
      EXPECT_LT((p.grad_B_T_per_m - s.grad_B_T_per_m).norm(), 1e-11 * s.grad_B_T_per_m.norm());
    }
  }
}

TEST(MagnetBlock, FieldScalesWithRemanenceAndFlipsWithPolarity) {
  // The field is linear in M: twice B_r doubles it, reversing M reverses it (exact up to the
  // rounding of the scaling, 1e-15 relative).
  const MagnetBlock n =
      MagnetBlock::on_roll("n", Vec2::Zero(), 0.2, 8.8e-3, 5e-3, 4e-3, true, 0.3, true);
  const MagnetBlock n2 =
      MagnetBlock::on_roll("n", Vec2::Zero(), 0.2, 8.8e-3, 5e-3, 4e-3, true, 0.6, true);
  const MagnetBlock s =
      MagnetBlock::on_roll("s", Vec2::Zero(), 0.2, 8.8e-3, 5e-3, 4e-3, true, 0.3, false);
  const Vec3 x(1.0e-2, 2.5e-3, 0);
  const Vec3 b = MagnetAssembly({n}).sample(x).B_T;
  EXPECT_LT((MagnetAssembly({n2}).sample(x).B_T - 2 * b).norm(), 1e-14 * b.norm());
  EXPECT_LT((MagnetAssembly({s}).sample(x).B_T + b).norm(), 1e-14 * b.norm());
}

TEST(MagnetBlock, OnRollPutsOuterFaceAtRadiusAndNorthOutwards) {
  const MagnetBlock b =
      MagnetBlock::on_roll("N2", Vec2::Zero(), 0.0, 8.8e-3, 4.5e-3, 4e-3, false, 0.3, true);
  EXPECT_NEAR(b.area_m2(), 4.5e-3 * 4e-3, 1e-18);
  EXPECT_TRUE(b.contains(Vec2(8.7e-3, 2.2e-3)));
  EXPECT_FALSE(b.contains(Vec2(8.9e-3, 0)));
  EXPECT_FALSE(b.contains(Vec2(4.7e-3, 0)));
  EXPECT_GT(b.mu0_magnetisation_T().x(), 0.0);
  // The flux leaves an N face: B_x > 0 just outside it.
  EXPECT_GT(MagnetAssembly({b}).sample(Vec3(1e-2, 0, 0)).B_T.x(), 0.0);
  // Wedge: the side faces lie on radial lines, so its inner face is narrower by r_in / r_out.
  const MagnetBlock w =
      MagnetBlock::on_roll("w", Vec2::Zero(), 0.0, 8.8e-3, 5e-3, 4e-3, true, 0.3, true);
  EXPECT_NEAR((w.vertices_m()[3] - w.vertices_m()[0]).norm(), 5e-3 * 4.8 / 8.8, 1e-15);
}

TEST(MagnetBlock, OverlapTestSeparatesTouchingAndCatchesCorners) {
  const MagnetBlock a("a", {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, Vec2(1, 0), 0.3);
  const MagnetBlock touching("b", {{1, 0}, {2, 0}, {2, 1}, {1, 1}}, Vec2(1, 0), 0.3);
  const MagnetBlock corner("c", {{0.9, 0.9}, {2, 0.9}, {2, 2}, {0.9, 2}}, Vec2(1, 0), 0.3);
  const MagnetBlock far("d", {{3, 3}, {4, 3}, {4, 4}, {3, 4}}, Vec2(1, 0), 0.3);
  EXPECT_FALSE(blocks_overlap(a, touching));
  EXPECT_TRUE(blocks_overlap(a, corner));
  EXPECT_FALSE(blocks_overlap(a, far));
  EXPECT_DOUBLE_EQ(a.distance_m(Vec2(2, 0.5)), 1.0);
  EXPECT_DOUBLE_EQ(a.distance_m(Vec2(0.5, 0.5)), 0.0);
}

}  // namespace magnet_block_test
}  // namespace magbrush
