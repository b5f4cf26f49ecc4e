#include "neighbors/neighbor_list.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/lanes.h"

namespace magbrush {
namespace neighbor_list_test {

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

// n particles at uniform random positions in the box from the origin to box.hi, radii r0 x
// (0.8 .. 1.2), velocities uniform in [0, 1)^3 m/s times speed(i) (a test's fast few).
template <class Speed>
ParticleStore random_particles(int n, const Box& box, double r0, std::mt19937_64& rng,
                               Speed speed) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleStore p;
  for (int i = 0; i < n; ++i) {
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = u(rng) * box.hi[k];
    p.add(x, r0 * (0.8 + 0.4 * u(rng)), 5000.0);
    const Vec3 v(u(rng), u(rng), u(rng));
    p.velocity.back() = v * speed(i);
  }
  return p;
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

TEST(NeighborList, RebuildNeededOnlyWhenTwoDisplacementsSumPastTheSkin) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  ParticleStore p;
  p.add(Vec3(5e-4, 5e-4, 5e-4), 25e-6, 5000.0);
  p.add(Vec3(5.6e-4, 5e-4, 5e-4), 25e-6, 5000.0);
  p.add(Vec3(2e-4, 2e-4, 2e-4), 25e-6, 5000.0);
  NeighborList nl(NeighborSettings{.skin_m = 4e-6});
  EXPECT_TRUE(nl.needs_rebuild(p, box));
  nl.build(p, box);
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  p.position[0].x() += 3.9e-6;  // one particle alone may move almost the whole skin
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  p.position[2].y() += 0.05e-6;  // 3.95 um for the two largest: still within 4 um
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  p.position[1].x() -= 0.2e-6;  // 3.9 + 0.2 = 4.1 um > skin: a pair may now be missed
  EXPECT_TRUE(nl.needs_rebuild(p, box));
  EXPECT_TRUE(nl.valid(p, box, -0.2e-6));  // with 0.2 um to spare it would hold
}

// Random particles moved in random small steps: whenever valid() holds, every pair within the
// pair cutoff is listed (the exactness of the two-largest-displacements test and of the
// allowances); once it fails, refresh() makes it hold again. With a few fast particles (wide
// allowances) and jumps (patches).
TEST(NeighborList, ValidListsHoldEveryPairWithinTheCutoff) {
  std::mt19937_64 rng(777);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::int64_t checks = 0, patches = 0, wide = 0;
  for (int trial = 0; trial < 12; ++trial) {
    Box box;
    box.hi = Vec3(6e-4, 6e-4, 4e-4);
    box.periodic = {false, trial % 2 == 0, true};
    NeighborSettings s;
    s.radius_scale = trial % 3 == 0 ? 2.5 : 1.0;
    s.extra_m = 1e-6;
    s.skin_m = 2e-6 + 4e-6 * u(rng);
    s.wide_fraction = 4.0 / 150.0;
    ParticleStore p;
    for (int i = 0; i < 150; ++i) {
      Vec3 x;
      for (int k = 0; k < 3; ++k) x[k] = box.lo[k] + u(rng) * (box.hi[k] - box.lo[k]);
      p.add(x, 20e-6 * (0.8 + 0.4 * u(rng)), 5000.0);
      p.velocity.back() = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * (i < 3 ? 8.0 : 1.0);
    }
    NeighborList nl(s);
    nl.build(p, box);
    wide += static_cast<std::int64_t>(nl.wide_particles());
    const double dt = 0.2 * s.skin_m;  // steps of 0.1 skin for the unit speed
    for (int step = 0; step < 40; ++step) {
      for (std::size_t i = 0; i < p.size(); ++i) {
        p.position[i] += dt * p.velocity[i];
        box.wrap(p.position[i]);
        for (int k = 0; k < 2; ++k) {  // keep the open axes' particles inside the box
          if (!box.periodic[k]) p.position[i][k] = std::clamp(p.position[i][k], 0.0, box.hi[k]);
        }
      }
      if (step % 17 == 5) {  // a jump, as the supply's recycling does
        const auto i = static_cast<std::size_t>(u(rng) * p.size());
        for (int k = 0; k < 3; ++k) p.position[i][k] = u(rng) * box.hi[k];
      }
      if (nl.refresh(p, box) == ListChange::kPatched) ++patches;
      ASSERT_TRUE(nl.valid(p, box));
      NeighborSettings at_cutoff = s;
      at_cutoff.skin_m = 0.0;
      const PairSet within = brute_force(p, box, at_cutoff);
      const PairSet in_list = listed(nl);
      for (const auto& pair : within) {
        ASSERT_TRUE(in_list.count(pair)) << "trial " << trial << " step " << step << " pair "
                                         << pair.first << "-" << pair.second;
      }
      ++checks;
    }
  }
  EXPECT_EQ(checks, 12 * 40);
  EXPECT_GT(patches, 0);  // the jumps were patched at least sometimes
  EXPECT_GT(wide, 0);     // and some particles had wide allowances
}

// The listing test with the allowances: exactly the pairs within cutoff + a_i + a_j, with the
// few fast particles' allowances above skin/2 (their pairs found by the wider search).
// The rows of the list exactly (ascending partners) as a brute force over all pairs with the
// list's own allowances gives them.
std::vector<std::vector<std::uint32_t>> brute_force_rows(const ParticleStore& p, const Box& box,
                                                         const NeighborList& nl) {
  std::vector<std::vector<std::uint32_t>> rows(p.size());
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      Vec3 d = p.position[i] - p.position[j];
      box.minimum_image(d);
      const double cut =
          nl.pair_cutoff(p.radius[i], p.radius[j]) + (nl.allowances()[i] + nl.allowances()[j]);
      if (d.norm() < cut) rows[i].push_back(j);
    }
  }
  return rows;
}

std::vector<std::vector<std::uint32_t>> rows_of(const NeighborList& nl) {
  std::vector<std::vector<std::uint32_t>> rows(nl.offsets().size() - 1);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].assign(nl.neighbors().begin() + nl.offsets()[i],
                   nl.neighbors().begin() + nl.offsets()[i + 1]);
  }
  return rows;
}

TEST(NeighborList, WideAllowancesListExactlyThePairsWithinTheirReach) {
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Box box;
    box.hi = Vec3(5e-4, 5e-4, 3e-4);
    for (int k = 0; k < 3; ++k) box.periodic[k] = u(rng) < 0.5;
    NeighborSettings s;
    s.radius_scale = trial % 2 == 0 ? 2.5 : 1.0;
    s.skin_m = 2e-6 + 8e-6 * u(rng);
    s.wide_fraction = 3.0 / 120.0;
    ParticleStore p =
        random_particles(120, box, 20e-6, rng, [](int i) { return i % 40 == 0 ? 20.0 : 1.0; });
    NeighborList nl(s);
    nl.build(p, box);
    ASSERT_GT(nl.wide_particles(), 0u);
    const std::vector<std::vector<std::uint32_t>> rows = brute_force_rows(p, box, nl);
    PairSet expected;
    for (std::uint32_t i = 0; i < p.size(); ++i) {
      for (std::uint32_t j : rows[i]) expected.insert({i, j});
    }
    ASSERT_EQ(listed(nl), expected) << "trial " << trial;
    EXPECT_LE(*std::max_element(nl.allowances().begin(), nl.allowances().end()),
              0.5 * s.skin_m * s.max_allowance_factor * (1.0 + 1e-12));
  }
}

// Dense scenes (many particles per cell, so the build searches cells for the first j > i and
// scans them four at a time), periodic or not along each axis, with wide particles, indexed
// along x (as after a spatial sort) or at random: every row is exactly the brute force's, and
// the AVX2 scan and the baseline scan give the same list, image flags and previous slots.
TEST(NeighborList, DenseScenesListExactlyTheBruteForceRowsWithEitherScan) {
  std::mt19937_64 rng(777);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 24; ++trial) {
    Box box;
    box.hi = Vec3(6e-4, 4e-4, 3e-4);
    for (int k = 0; k < 3; ++k) box.periodic[k] = ((trial >> k) & 1) != 0;
    NeighborSettings s;
    s.radius_scale = trial % 2 == 0 ? 2.5 : 1.0;
    s.extra_m = trial % 2 == 0 ? 0.0 : 1e-6;
    s.skin_m = 2e-6 + 8e-6 * u(rng);
    s.wide_fraction = trial % 3 == 0 ? 0.0 : 0.1;
    const int n = 1500;
    ParticleStore p = random_particles(n, box, 15e-6, rng, [&](int) { return 1.0 + 3.0 * u(rng); });
    if (trial % 4 < 2) {  // index order along x, as after a spatial sort
      std::vector<Vec3> x = p.position;
      std::sort(x.begin(), x.end(), [](const Vec3& a, const Vec3& b) { return a.x() < b.x(); });
      p.position = x;
    }
    NeighborList fast(s), baseline(s);
    fast.build(p, box);
    g_baseline_kernels_only = true;
    baseline.build(p, box);
    g_baseline_kernels_only = false;
    if (s.wide_fraction > 0.0) {
      ASSERT_GT(fast.wide_particles(), 0u);
    }
    ASSERT_EQ(rows_of(fast), brute_force_rows(p, box, fast)) << "trial " << trial;
    EXPECT_EQ(fast.offsets(), baseline.offsets()) << "trial " << trial;
    EXPECT_EQ(fast.neighbors(), baseline.neighbors()) << "trial " << trial;
    EXPECT_EQ(fast.needs_image(), baseline.needs_image()) << "trial " << trial;
    // A second build after small moves: the previous slots of both agree and point at the
    // same pair.
    for (Vec3& x : p.position) x += Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 4e-6;
    for (int k = 0; k < 3; ++k) {
      if (!box.periodic[k]) continue;
      for (Vec3& x : p.position) x[k] = std::clamp(x[k], 0.0, box.hi[k] * (1.0 - 1e-12));
    }
    const std::vector<std::uint32_t> before = fast.neighbors();
    const std::vector<std::uint32_t> before_offsets = fast.offsets();
    fast.build(p, box);
    g_baseline_kernels_only = true;
    baseline.build(p, box);
    g_baseline_kernels_only = false;
    ASSERT_EQ(rows_of(fast), brute_force_rows(p, box, fast)) << "trial " << trial;
    EXPECT_EQ(fast.neighbors(), baseline.neighbors()) << "trial " << trial;
    EXPECT_EQ(fast.previous_slot(), baseline.previous_slot()) << "trial " << trial;
    for (std::uint32_t i = 0; i + 1 < fast.offsets().size(); ++i) {
      for (std::uint32_t t = fast.offsets()[i]; t < fast.offsets()[i + 1]; ++t) {
        const std::uint32_t old = fast.previous_slot()[t];
        if (old == NeighborList::kNoSlot) continue;
        ASSERT_GE(old, before_offsets[i]);
        ASSERT_LT(old, before_offsets[i + 1]);
        ASSERT_EQ(before[old], fast.neighbors()[t]);
      }
    }
  }
}

// A particle moved far away (a recycled carrier) is patched in, not rebuilt: its old pairs go,
// its new ones come, the others keep their slots (previous_slot), and the list is valid.
TEST(NeighborList, JumpedParticleIsPatchedIntoTheList) {
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  ParticleStore p;
  for (int i = 0; i < 5; ++i) p.add(Vec3(1e-4 + i * 49e-6, 5e-4, 5e-4), 25e-6, 5000.0);
  p.add(Vec3(8e-4, 8e-4, 5e-4), 25e-6, 5000.0);
  NeighborList nl(NeighborSettings{.skin_m = 1e-6});
  nl.build(p, box);
  ASSERT_EQ(nl.num_pairs(), 4u);              // the chain 0-1, 1-2, 2-3, 3-4
  p.position[0] = Vec3(8e-4, 8.49e-4, 5e-4);  // 0 jumps next to 5
  EXPECT_TRUE(nl.needs_rebuild(p, box));
  EXPECT_EQ(nl.refresh(p, box), ListChange::kPatched);
  EXPECT_EQ(nl.builds(), 1);
  EXPECT_EQ(nl.patches(), 1);
  EXPECT_FALSE(nl.needs_rebuild(p, box));
  EXPECT_EQ(listed(nl), (PairSet{{0, 5}, {1, 2}, {2, 3}, {3, 4}}));
  const std::vector<std::uint32_t> expected_previous = {NeighborList::kNoSlot, 1, 2, 3};
  EXPECT_EQ(nl.previous_slot(), expected_previous);
  EXPECT_EQ(nl.positions_at_build()[0], p.position[0]);
}

// Patches after patches in dense scenes, periodic or not, with wide particles: the list stays
// exactly the brute force's rows at the reference positions (each particle's position at the
// build or at its patch) with the current allowances, whichever cells the jumped particles
// land in, and particles patched before are found by later patches.
TEST(NeighborList, RepeatedPatchesListExactlyThePairsAtTheReferencePositions) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int patches = 0;
  for (int trial = 0; trial < 16; ++trial) {
    Box box;
    box.hi = Vec3(6e-4, 4e-4, 3e-4);
    for (int k = 0; k < 3; ++k) box.periodic[k] = ((trial >> k) & 1) != 0;
    NeighborSettings s;
    s.radius_scale = trial % 2 == 0 ? 2.5 : 1.0;
    s.skin_m = 4e-6;
    ParticleStore p =
        random_particles(1200, box, 15e-6, rng, [](int i) { return i % 50 == 0 ? 5.0 : 1.0; });
    NeighborList nl(s);
    nl.build(p, box);
    for (int round = 0; round < 4; ++round) {
      // Three particles jump at least 0.15 mm (beyond the listing reach), particle 7 every
      // round (so from round 1 on, one that was patched before).
      for (int t = 0; t < 3; ++t) {
        const auto m = static_cast<std::size_t>(t == 0 ? 7 : u(rng) * 1200);
        const Vec3 from = p.position[m];
        Vec3 d;
        do {
          for (int k = 0; k < 3; ++k) p.position[m][k] = u(rng) * box.hi[k];
          d = p.position[m] - from;
          box.minimum_image(d);
        } while (d.norm() < 1.5e-4);
      }
      ASSERT_EQ(nl.refresh(p, box), ListChange::kPatched) << "trial " << trial;
      ++patches;
      ParticleStore at_reference = p;
      at_reference.position = nl.positions_at_build();
      ASSERT_EQ(rows_of(nl), brute_force_rows(at_reference, box, nl))
          << "trial " << trial << " round " << round;
      EXPECT_FALSE(nl.needs_rebuild(p, box));
    }
  }
  EXPECT_EQ(patches, 64);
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

}  // namespace neighbor_list_test
}  // namespace magbrush
