#include "neighbors/neighbor_list.h"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <utility>

#include "core/error.h"

namespace magbrush {
namespace {

using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

PairSet brute_force(const ParticleStore& p, const Box& box, const NeighborSettings& s) {
  PairSet pairs;
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      Vec3 d = p.position[i] - p.position[j];
      box.minimum_image(d);
      const double cut = s.radius_scale * (p.radius[i] + p.radius[j]) + s.extra_m + s.skin_m;
      if (d.norm() < cut) pairs.insert({i, j});
    }
  }
  return pairs;
}

PairSet listed(const NeighborList& nl) {
  PairSet pairs;
  for (std::uint32_t i = 0; i + 1 < nl.offsets().size(); ++i) {
    for (std::uint32_t s = nl.offsets()[i]; s < nl.offsets()[i + 1]; ++s) {
      const std::uint32_t j = nl.neighbors()[s];
      EXPECT_GT(j, i);
      EXPECT_TRUE(pairs.insert({i, j}).second) << "pair listed twice";
    }
  }
  return pairs;
}

// Random boxes, periodicities, sizes and densities, with particles placed anywhere in the box
// (so many straddle the periodic boundary). The cell list must list exactly the brute-force
// pairs: nothing missed across a boundary, nothing twice on small periodic grids.
TEST(NeighborList, AgreesWithBruteForceOnThousandsOfRandomCases) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int cases = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Box box;
    box.lo = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 1e-3;
    const double r_mean = 25e-6;
    NeighborSettings s;
    s.radius_scale = trial % 3 == 0 ? 3.0 : 1.0;
    s.extra_m = u(rng) * 2e-6;
    s.skin_m = u(rng) * 10e-6;
    const double reach = s.radius_scale * 4.0 * r_mean + s.extra_m + s.skin_m;
    for (int k = 0; k < 3; ++k) {
      box.periodic[k] = u(rng) < 0.5;
      // Between 2 and 8 reaches long: exercises grids of 2..8 cells per axis.
      box.hi[k] = box.lo[k] + reach * (2.0 + 6.0 * u(rng));
    }
    ParticleStore p;
    const int n = 2 + static_cast<int>(u(rng) * 60);
    for (int i = 0; i < n; ++i) {
      Vec3 x;
      for (int k = 0; k < 3; ++k) x[k] = box.lo[k] + u(rng) * (box.hi[k] - box.lo[k]);
      p.add(x, r_mean * (0.5 + u(rng)), 5000.0);
    }
    NeighborList nl(s);
    nl.build(p, box);
    ASSERT_EQ(listed(nl), brute_force(p, box, s)) << "trial " << trial;
    ++cases;
  }
  EXPECT_EQ(cases, 2000);
}

TEST(NeighborList, PairAcrossPeriodicBoundaryIsListed) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 0.5e-3);
  box.periodic = {false, false, true};
  ParticleStore p;
  p.add(Vec3(5e-4, 5e-4, 1e-6), 25e-6, 5000.0);
  p.add(Vec3(5e-4, 5e-4, 0.5e-3 - 1e-6), 25e-6, 5000.0);  // 2 um apart through z = 0
  NeighborList nl(NeighborSettings{.skin_m = 1e-6});
  nl.build(p, box);
  ASSERT_EQ(nl.num_pairs(), 1u);
}

TEST(NeighborList, RebuildNeededOnlyAfterHalfSkinDisplacement) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  ParticleStore p;
  p.add(Vec3(5e-4, 5e-4, 5e-4), 25e-6, 5000.0);
  p.add(Vec3(5.6e-4, 5e-4, 5e-4), 25e-6, 5000.0);
  NeighborList nl(NeighborSettings{.skin_m = 4e-6});
  EXPECT_TRUE(nl.needs_rebuild(p, box));
  nl.build(p, box);
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  p.position[0].x() += 1.9e-6;  // below skin/2 = 2 um
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  p.position[0].x() += 0.2e-6;  // 2.1 um > skin/2
  EXPECT_TRUE(nl.needs_rebuild(p, box));
}

TEST(NeighborList, PreviousSlotFollowsPairsAcrossRebuilds) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  ParticleStore p;
  for (int i = 0; i < 5; ++i) p.add(Vec3(1e-4 + i * 49e-6, 5e-4, 5e-4), 25e-6, 5000.0);
  NeighborList nl(NeighborSettings{.skin_m = 1e-6});
  nl.build(p, box);
  ASSERT_EQ(nl.num_pairs(), 4u);  // a touching chain: 0-1, 1-2, 2-3, 3-4
  p.position[4].x() += 1e-4;      // 4 leaves, nothing else changes
  nl.build(p, box);
  ASSERT_EQ(nl.num_pairs(), 3u);
  for (std::uint32_t s = 0; s < 3; ++s) EXPECT_EQ(nl.previous_slot()[s], s);
}

TEST(NeighborList, RejectsPeriodicBoxShorterThanTwiceTheReach) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 80e-6);
  box.periodic = {false, false, true};
  ParticleStore p;
  p.add(Vec3(5e-4, 5e-4, 1e-5), 25e-6, 5000.0);
  NeighborList nl(NeighborSettings{.skin_m = 1e-6});
  EXPECT_THROW(nl.build(p, box), Error);
}

}  // namespace
}  // namespace magbrush
