#include "forces/particle_contacts.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <utility>

#include "core/error.h"
#include "forces/linear_contact.h"
#include "forces/voigt_contact.h"
#include "sim/simulation.h"

namespace magbrush {
namespace particle_contacts_test {

constexpr double kR = 25e-6;
constexpr double kInf = std::numeric_limits<double>::infinity();
using PairKey = std::pair<std::uint32_t, std::uint32_t>;

// A dense periodic gas (spacing 1.02 d, fast, spinning, radii within +-10 %), so that after a
// few microseconds many pairs touch, some across the periodic faces, with loaded springs.
ParticleStore dense_gas(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore p;
  const double spacing = 2.04 * kR;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 6; ++k) {
        const std::size_t q =
            p.add(Vec3(i + 0.5, j + 0.5, k + 0.5) * spacing, kR * (1.0 + 0.02 * u(rng)), 5000.0);
        p.velocity[q] = Vec3(u(rng), u(rng), u(rng)) * 0.3;
        p.angular_velocity[q] = Vec3(u(rng), u(rng), u(rng)) * (0.3 / kR);
      }
  return p;
}

Box periodic_cube() {
  Box b;
  b.hi = Vec3::Constant(6 * 2.04 * kR);
  b.periodic = {true, true, true};
  return b;
}

std::map<PairKey, Vec3> springs_by_pair(const ParticleContacts<VoigtContact>& m) {
  std::map<PairKey, Vec3> out;
  const NeighborList& list = m.neighbor_list();
  const std::vector<Vec3> springs = m.springs();
  for (std::size_t i = 0; i + 1 < list.offsets().size(); ++i) {
    for (std::uint32_t s = list.offsets()[i]; s < list.offsets()[i + 1]; ++s) {
      out[{static_cast<std::uint32_t>(i), list.neighbors()[s]}] = springs[s];
    }
  }
  return out;
}

// The batched pair loop (flat SIMD lanes over listed pairs, branch-free minimum image, masks
// instead of branches, springs in place) against a pair-by-pair reference over all N^2 / 2
// pairs, written from the definitions: paper eqs. (3)-(8) through evaluate_contact(), the
// attraction of eq. (13), torques -r n x F_t. Both compute the same operations per pair, but
// the per-particle sums run in another order, so forces agree to rounding: 1e-12 of the
// largest force. The springs after the step must agree to 1e-12 of the largest spring.
// Run with and without the near list (skin 0.1 um within the list's 1 um).
TEST(ParticleContacts, ForcesMatchPairwiseReferenceWithPeriodicImagesAndAttraction) {
  for (const auto& [threads, near_skin_m] :
       {std::pair{1, kInf}, std::pair{2, kInf}, std::pair{1, 1e-7}, std::pair{2, 1e-7}}) {
    SimulationSettings settings;
    settings.dt_s = 1e-8;
    settings.threads = threads;
    const VanDerWaalsParams vdw{};  // on: Hamaker 7.9e-20 J, with its cutoff gap
    Simulation sim(dense_gas(7), periodic_cube(), settings);
    auto& model = sim.add(
        std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact({}), vdw, 1e-6, near_skin_m));
    sim.setup();
    sim.run(1500);  // 15 us: particles travel ~5 um, gaps start at ~1 um
    const ParticleStore p = sim.particles();
    const Box box = sim.box();
    const std::size_t n = p.size();
    const std::map<PairKey, Vec3> before = springs_by_pair(model);

    std::vector<Vec3> force(n, Vec3::Zero()), torque(n, Vec3::Zero());
    ForceContext ctx{box, settings.dt_s, 0, 0.0, force, torque};
    model.compute(p, ctx);
    const std::map<PairKey, Vec3> after = springs_by_pair(model);

    const VoigtContact law({});
    const VanDerWaals attraction(vdw);
    std::vector<Vec3> ref_force(n, Vec3::Zero()), ref_torque(n, Vec3::Zero());
    std::map<PairKey, Vec3> ref_springs;
    int touching = 0, imaged = 0, attracted_apart = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      for (std::uint32_t j = i + 1; j < n; ++j) {
        const Vec3 raw = p.position[i] - p.position[j];
        Vec3 d = raw;
        box.minimum_image(d);
        const double dist = d.norm();
        const double rsum = p.radius[i] + p.radius[j];
        const double overlap = rsum - dist;
        const double r_eff = p.radius[i] * p.radius[j] / rsum;
        const double gap = -overlap;
        const double f_vdw = attraction.attraction_select(gap, 2.0 * r_eff);
        if (overlap <= 0.0 && f_vdw == 0.0) continue;
        const Vec3 n_ij = d / dist;
        Vec3 f = -f_vdw * n_ij;
        if (overlap > 0.0) {
          ++touching;
          if (raw != d) ++imaged;
          const Vec3 v_rel =
              p.velocity[i] - p.velocity[j] -
              (p.radius[i] * p.angular_velocity[i] + p.radius[j] * p.angular_velocity[j])
                  .cross(n_ij);
          const double m_eff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
          auto it = before.find({i, j});
          ASSERT_NE(it, before.end()) << "touching pair " << i << "-" << j << " not listed";
          Vec3 spring = it->second;
          const ContactForce c = evaluate_contact(
              law, ContactKinematics{n_ij, overlap, v_rel, r_eff, m_eff}, settings.dt_s, spring);
          ref_springs[{i, j}] = spring;
          f += c.f_n * n_ij + c.f_t;
          const Vec3 nxt = n_ij.cross(c.f_t);
          ref_torque[i] -= p.radius[i] * nxt;
          ref_torque[j] -= p.radius[j] * nxt;
        } else {
          ++attracted_apart;
        }
        ref_force[i] += f;
        ref_force[j] -= f;
      }
    }
    // The configuration exercises what it should.
    ASSERT_GT(touching, 30);
    ASSERT_GT(imaged, 3);
    ASSERT_GT(attracted_apart, 0);

    double f_max = 0.0, t_max = 0.0, s_max = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      f_max = std::max(f_max, ref_force[i].norm());
      t_max = std::max(t_max, ref_torque[i].norm());
    }
    for (const auto& [key, s] : ref_springs) s_max = std::max(s_max, s.norm());
    ASSERT_GT(s_max, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_LT((force[i] - ref_force[i]).norm(), 1e-12 * f_max) << "particle " << i;
      ASSERT_LT((torque[i] - ref_torque[i]).norm(), 1e-12 * t_max) << "particle " << i;
    }
    for (const auto& [key, s] : after) {
      auto it = ref_springs.find(key);
      const Vec3 expected = it == ref_springs.end() ? Vec3::Zero() : it->second;
      ASSERT_LT((s - expected).norm(), 1e-12 * s_max)
          << "pair " << key.first << "-" << key.second << " threads " << threads;
    }
  }
}

// The near list leaves out only pairs that cannot touch before its next filter, whose force
// is zero and spring reset: a run gives the same bits with it as without it. The gas is fast
// (0.3 m/s, 3 nm per step), so the 0.1 um near list is filtered every ~13 steps, and the list
// itself rebuilt both on its own displacement limit and on the near list's stricter one.
TEST(ParticleContacts, NearListGivesTheSameBitsAsTheWholeList) {
  for (int threads : {1, 2}) {
    auto run = [threads](double near_skin_m) {
      SimulationSettings settings;
      settings.dt_s = 1e-8;
      settings.threads = threads;
      Simulation sim(dense_gas(11), periodic_cube(), settings);
      auto& model = sim.add(std::make_unique<ParticleContacts<VoigtContact>>(
          VoigtContact({}), VanDerWaalsParams{}, 1e-6, near_skin_m));
      sim.setup();
      sim.run(1500);
      return std::make_pair(model.statistics(), sim.particles());
    };
    const auto [whole_stats, whole] = run(kInf);
    const auto [near_stats, near] = run(1e-7);
    EXPECT_EQ(whole_stats.near_pairs, whole_stats.listed_pairs);
    EXPECT_LT(near_stats.near_pairs, near_stats.listed_pairs);
    EXPECT_GT(near_stats.list_builds, 2);  // 119 filters and 14 list builds when written
    EXPECT_GT(near_stats.near_builds, 4 * near_stats.list_builds);
    EXPECT_GT(near_stats.contacts, 30);
    for (std::size_t i = 0; i < whole.size(); ++i) {
      ASSERT_EQ(whole.position[i], near.position[i]) << "particle " << i << " threads " << threads;
      ASSERT_EQ(whole.velocity[i], near.velocity[i]) << "particle " << i;
      ASSERT_EQ(whole.angular_velocity[i], near.angular_velocity[i]) << "particle " << i;
    }
  }
}

// A negative near skin is refused, naming the parameter.
TEST(ParticleContacts, RejectsNegativeNearSkin) {
  try {
    ParticleContacts<LinearContact> m(LinearContact({}), VanDerWaalsParams{.enabled = false}, 1e-6,
                                      -1e-7);
    FAIL() << "accepted a negative near skin";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("near_skin_m"), std::string::npos) << e.what();
  }
}

// The pair pass is compiled for the x86-64 baseline (SSE2) and for AVX2, picked at run time:
// AVX2 without fused multiply-adds rounds every operation as SSE2 does, lane by lane, so a run
// gives the same bits whichever build the CPU picks.
TEST(ParticleContacts, BaselineAndAvx2BuildsGiveTheSameBits) {
  auto run = [](PairKernel kernel) {
    set_pair_kernel(kernel);
    SimulationSettings settings;
    settings.dt_s = 2e-9;
    Simulation sim(dense_gas(3), periodic_cube(), settings);
    sim.add(std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact({}), VanDerWaalsParams{},
                                                             1e-6));
    sim.add(std::make_unique<ParticleContacts<LinearContact>>(
        LinearContact({}), VanDerWaalsParams{.enabled = false}, 1e-6));
    sim.setup();
    sim.run(400);
    const std::string name = pair_kernel_name();
    set_pair_kernel(PairKernel::kAuto);
    return std::make_pair(name, sim.particles());
  };
  const auto [auto_name, a] = run(PairKernel::kAuto);
  const auto [base_name, b] = run(PairKernel::kBaseline);
  EXPECT_EQ(base_name, "baseline");
  if (auto_name == "baseline") GTEST_SKIP() << "this CPU or build has no separate AVX2 pass";
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.position[i], b.position[i]) << "particle " << i;
    ASSERT_EQ(a.velocity[i], b.velocity[i]) << "particle " << i;
    ASSERT_EQ(a.angular_velocity[i], b.angular_velocity[i]) << "particle " << i;
  }
}

}  // namespace particle_contacts_test
}  // namespace magbrush
