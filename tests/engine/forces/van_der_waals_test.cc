#include "forces/van_der_waals.h"

#include <gtest/gtest.h>

#include <cmath>

#include "forces/gravity.h"
#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"
#include "sim/simulation.h"

namespace magbrush {
namespace van_der_waals_test {

constexpr double kR = 25e-6;

// eq. (13) for two 50 um spheres at a gap of 10 nm: A d d / (12 h^2 (d + d)) = A d / (24 h^2).
TEST(VanDerWaals, PairForceMatchesEquation13) {
  VanDerWaals vdw(VanDerWaalsParams{});
  const double d = 2 * kR, h = 10e-9;
  EXPECT_NEAR(vdw.attraction(h, d * d / (d + d)), 7.9e-20 * d / (24 * h * h), 1e-12 * 1e-7);
  // In contact (and overlapping) h is floored at 0.4 nm; beyond the cutoff gap, nothing.
  EXPECT_DOUBLE_EQ(vdw.attraction(-1e-7, d / 2), vdw.attraction(0.4e-9, d / 2));
  EXPECT_EQ(vdw.attraction(1.01e-7, d / 2), 0.0);
}

TEST(VanDerWaals, RejectsNegativeHamakerAndCutoffBelowMinimumGap) {
  EXPECT_THROW(VanDerWaals(VanDerWaalsParams{.hamaker_J = -1e-20}), Error);
  EXPECT_THROW(VanDerWaals(VanDerWaalsParams{.cutoff_gap_m = 0.1e-9}), Error);
}

// Pull-off from a wall: in contact the vdW pull is the constant F0 = A r / (6 h0^2) (eq. (13)
// with d_wall -> infinity, h0 = 0.4 nm) and the elastic force balances F0 - F_pull. A steady
// pull below F0 leaves the sphere attached at a smaller overlap; above F0 it detaches, and as
// the gap opens the 1/h^2 attraction only weakens, so it leaves for good. The test pulls with
// 0.97 F0 and with 1.03 F0 (3 % either side: the pull-off force is exactly F0 in this model).
double final_gap_under_pull(double pull_fraction) {
  VanDerWaalsParams vdw;
  const double f0 = vdw.hamaker_J * kR / (6.0 * vdw.min_gap_m * vdw.min_gap_m);
  ParticleStore p;
  p.add(Vec3(0, kR - 1e-8, 0), kR, 5000.0);
  const double g_up = pull_fraction * f0 / p.mass[0];  // the pull, as an upward acceleration
  Box box;
  box.lo = Vec3(-1e-3, -1e-3, -1e-3);
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  SimulationSettings s;
  s.dt_s = 2e-9;
  Simulation sim(std::move(p), box, s);
  sim.add(std::make_unique<WallContacts<VoigtContact>>(VoigtContact(VoigtMaterial{}), vdw,
                                                       std::vector<Wall>{{"floor", PlaneWall{}}}));
  sim.add(std::make_unique<Gravity>(Vec3(0, g_up, 0)));
  sim.setup();
  sim.run(20000);
  return sim.particles().position[0].y() - kR;
}

TEST(VanDerWaals, PullOffForceFromWallIsTheContactAttraction) {
  EXPECT_LT(final_gap_under_pull(0.97), 0.0);   // still in contact (overlap)
  EXPECT_GT(final_gap_under_pull(1.03), 1e-7);  // detached beyond the cutoff gap
}

}  // namespace van_der_waals_test
}  // namespace magbrush
