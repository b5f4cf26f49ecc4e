#include "scene/nip_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/units.h"
#include "particles/spatial_sort.h"

namespace magbrush {
namespace nip_scene_test {

// A small, fast scene: 400 carriers on a +-12 deg sector, no electric solve.
JobSpec small_spec(bool counter_magnet = true) {
  nlohmann::json j = {
      {"geometry",
       {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
      {"magnets", {{"counter_magnet", {{"installed", counter_magnet}}}}},
      {"carriers", {{"count", 400}}},
      {"supply", {{"layer_thickness_m", 1.5e-4}}},
      {"dipoles", {{"cutoff_diameters", 2.5}}},
      {"electric", {{"enabled", false}}},
      {"run", {{"duration_s", 1e-4}, {"warmup_s", 0.0}, {"dt_s", 5e-8}}},
      {"outputs",
       {{"snapshot_interval_s", 1e-4},
        {"checkpoint_interval_s", 1e-4},
        {"field_map", {{"enabled", false}}}}}};
  return parse_job_spec(j);
}

constexpr double kDeg = kPi / 180.0;

TEST(NipScene, FillsTheSectorWithTheRequestedCarriersOnTheSleeve) {
  NipScene scene(small_spec());
  const ParticleStore& p = scene.simulation().particles();
  ASSERT_EQ(p.size(), 400u);
  const double r0 = scene.rolls().magnet_roll_radius_m;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double a = NipScene::angle_deg(p.position[i]);
    EXPECT_GE(a, -12.0);
    EXPECT_LE(a, 12.0);
    EXPECT_GE(std::hypot(p.position[i].x(), p.position[i].y()) - p.radius[i], r0 - 1e-12);
  }
}

// Carriers in the nip are those within +-10 deg of the line of centres (the paper's
// definition): put 37 carriers at +-9.5 deg and the rest at -11.5 deg and count.
TEST(NipScene, CountsCarriersWithinTenDegreesOfTheLineOfCentres) {
  NipScene scene(small_spec());
  ParticleStore& p = scene.simulation().particles();
  const double r = scene.rolls().magnet_roll_radius_m + 1e-4;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double a = (i < 37 ? (i % 2 ? 9.5 : -9.5) : -11.5) * kDeg;
    p.position[i] = Vec3(r * std::cos(a), r * std::sin(a), p.position[i].z());
  }
  EXPECT_EQ(scene.observe().carriers_in_nip, 37.0);
}

// Moving with the sleeve, every carrier has speed ratio 1 in its bin.
TEST(NipScene, SpeedProfileIsOneForCarriersMovingWithTheSleeve) {
  NipScene scene(small_spec());
  const std::vector<double> speed = scene.speed_profile();
  int occupied = 0;
  for (double v : speed) {
    if (std::isnan(v)) continue;
    EXPECT_NEAR(v, 1.0, 1e-12);
    ++occupied;
  }
  EXPECT_GT(occupied, 10);
}

// A carrier past the downstream edge re-enters at the upstream edge; the count is constant.
TEST(NipScene, CarriersLeavingDownstreamReEnterUpstream) {
  NipScene scene(small_spec());
  ParticleStore& p = scene.simulation().particles();
  const double r = scene.rolls().magnet_roll_radius_m + 1e-4;
  p.position[5] = Vec3(r * std::cos(12.5 * kDeg), r * std::sin(12.5 * kDeg), 1e-4);
  for (int k = 0; k < 20; ++k) scene.step();  // the supply runs every 20 steps
  EXPECT_EQ(scene.recycled(), 1);
  EXPECT_EQ(p.size(), 400u);
  const double a = NipScene::angle_deg(p.position[5]);
  EXPECT_GE(a, -12.0);
  EXPECT_LT(a, -9.0);
}

// Many carriers leaving at once (more than the first degree of the entering layer holds) all
// re-enter upstream at free spots: no two carriers overlap, none is within its radius of the
// development roll (the entering layer is set thicker than the sleeve-roll distance at the
// sector's start, so that spots under the roll exist and must be refused), none is left
// waiting, and the count is constant.
TEST(NipScene, RecycledCarriersLandAtFreeSpotsClearOfTheDevelopmentRoll) {
  JobSpec spec = small_spec();
  spec.geometry.sector_start_deg = -4.0;
  spec.geometry.sector_end_deg = 4.0;
  spec.carriers.count = 150;
  spec.supply.layer_thickness_m = 4e-4;  // the rolls are ~0.31 mm apart at -4 deg
  NipScene scene(spec);
  ParticleStore& p = scene.simulation().particles();
  // Past the downstream edge on a grid of 4 angles x 6 axial x 5 radial sites, 55 um apart.
  const double r0 = scene.rolls().magnet_roll_radius_m;
  const std::size_t moved = 100;
  for (std::size_t i = 0; i < moved; ++i) {
    const double a = (4.5 + 0.35 * static_cast<double>(i % 4)) * kDeg;
    const double z = (static_cast<double>((i / 4) % 6) + 0.5) * 5e-5;
    const double r = r0 + 3e-5 + 5.5e-5 * static_cast<double>(i / 24);
    p.position[i] = Vec3(r * std::cos(a), r * std::sin(a), z);
  }
  for (int k = 0; k < 20; ++k) scene.step();  // the supply runs every 20 steps
  EXPECT_EQ(scene.recycled(), static_cast<std::int64_t>(moved));
  EXPECT_EQ(scene.max_waiting(), 0);
  EXPECT_EQ(p.size(), 150u);
  const Vec3 dev = scene.rolls().development_roll_centre_m();
  const double r_dev = scene.rolls().development_roll_radius_m;
  for (std::size_t i = 0; i < moved; ++i) {
    const double a = NipScene::angle_deg(p.position[i]);
    EXPECT_GE(a, -4.0) << i;
    EXPECT_LT(a, -1.0) << i;
    // 20 steps of motion at ~0.24 m/s move a carrier 0.24 um: allow that much.
    EXPECT_GT(std::hypot(p.position[i].x() - dev.x(), p.position[i].y() - dev.y()),
              r_dev + p.radius[i] - 1e-6)
        << i;
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (k == i) continue;
      Vec3 d = p.position[i] - p.position[k];
      scene.simulation().box().minimum_image(d);
      EXPECT_GT(d.norm(), 0.9 * (p.radius[i] + p.radius[k])) << i << " " << k;
    }
  }
}

// Brush height: the highest carrier top above the sleeve in each bin.
TEST(NipScene, HeightProfileIsTheHighestCarrierTop) {
  NipScene scene(small_spec());
  ParticleStore& p = scene.simulation().particles();
  const double r0 = scene.rolls().magnet_roll_radius_m;
  const double top = 9e-4;
  p.position[0] = Vec3((r0 + top) * std::cos(0.1 * kDeg), (r0 + top) * std::sin(0.1 * kDeg), 1e-4);
  const std::vector<double> h = scene.height_profile_m();
  const std::vector<double> c = scene.bin_centres_deg();
  for (std::size_t b = 0; b < c.size(); ++b) {
    if (std::abs(c[b] - 0.1) < 0.5 * 24.0 / c.size()) {
      EXPECT_NEAR(h[b], top + p.radius[0], 1e-12);
    }
  }
}

// The profile bins split the sector into /outputs/angle_bins equal widths, centre k at
// start + (k + 1/2) (end - start) / bins: the paper's +-30 deg in 60 bins has centres
// -29.5, -28.5, ..., 29.5 deg; a scene's bins are its spec's.
TEST(NipScene, ProfileBinsAreEqualWidthsOverTheSector) {
  JobSpec spec = small_spec();
  spec.geometry.sector_start_deg = -30.0;
  spec.geometry.sector_end_deg = 30.0;
  spec.outputs.angle_bins = 60;
  const std::vector<double> c = profile_bin_centres_deg(spec);
  ASSERT_EQ(c.size(), 60u);
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_NEAR(c[k], -29.5 + double(k), 1e-12) << k;
  NipScene scene(small_spec());
  EXPECT_EQ(scene.bin_centres_deg(), profile_bin_centres_deg(small_spec()));
  EXPECT_NEAR(scene.bin_centres_deg().front(), -12.0 + 12.0 / small_spec().outputs.angle_bins,
              1e-12);
}

// The spatial reorder (every NipScene::kReorderInterval_s) moves carriers in memory, not in
// space: every carrier keeps, by id, its position, velocity, spin, moment and contact springs
// bit for bit, and afterwards the carriers lie in cell order.
TEST(NipScene, ReorderKeepsEveryCarriersStateByIdAndSortsThemInSpace) {
  NipScene scene(small_spec());
  for (int k = 0; k < 300; ++k) scene.step();  // before the first reorder of its own (400)
  ASSERT_EQ(scene.reorders(), 0);
  auto by_id = [](NipScene& s) {
    const ParticleStore& p = s.simulation().particles();
    std::map<std::int64_t, std::vector<double>> out;
    for (std::size_t i = 0; i < p.size(); ++i) {
      std::vector<double>& v = out[p.id[i]];
      for (const Vec3* a :
           {&p.position[i], &p.velocity[i], &p.angular_velocity[i], &s.dipoles()->moments()[i]}) {
        v.insert(v.end(), a->data(), a->data() + 3);
      }
      v.push_back(p.radius[i]);
    }
    return out;
  };
  auto springs_by_id = [](NipScene& s) {
    const Checkpoint c = s.checkpoint();
    std::map<std::pair<std::int64_t, std::int64_t>, Vec3> out;
    for (std::size_t k = 0; k < c.contact_tangential_m.size(); ++k) {
      const std::int64_t i = c.id[c.contact_pairs[2 * k]];
      const std::int64_t j = c.contact_pairs[2 * k + 1];
      if (j < 0) {
        out[{i, j}] = c.contact_tangential_m[k];
      } else if (i < c.id[j]) {
        out[{i, c.id[j]}] = c.contact_tangential_m[k];
      } else {
        out[{c.id[j], i}] = -c.contact_tangential_m[k];
      }
    }
    return out;
  };
  const auto before = by_id(scene);
  const auto springs_before = springs_by_id(scene);
  const std::vector<std::int64_t> ids_before = scene.simulation().particles().id;
  ASSERT_GT(springs_before.size(), 0u);
  scene.reorder();
  EXPECT_EQ(scene.reorders(), 1);
  EXPECT_NE(scene.simulation().particles().id, ids_before);  // the order did change
  EXPECT_EQ(by_id(scene), before);
  EXPECT_EQ(springs_by_id(scene), springs_before);
  // Sorted: the cell keys of particles/spatial_sort.h never decrease along the indices.
  ParticleStore sorted = scene.simulation().particles();
  const std::vector<std::uint32_t> order = sort_spatially(
      sorted, scene.simulation().box(), 2.0 * scene.spec().carriers.max_diameter_m());
  for (std::size_t k = 0; k < order.size(); ++k) EXPECT_EQ(order[k], k);
  // And it runs on.
  for (int k = 0; k < 10; ++k) scene.step();
  EXPECT_EQ(scene.simulation().particles().size(), 400u);
}

// A checkpoint taken right after a recycle: the recycled carrier still holds the spring of a
// contact it left (zeroed only at the next force pass). Restoring it must drop that spring,
// as the run does, and keep the others. Here carrier i of a spring pair trades places with
// the carrier farthest from it, as a recycle moves it to the upstream edge.
TEST(NipScene, RestoreDropsTheSpringsOfACarrierMovedAwayFromItsContacts) {
  NipScene scene(small_spec());
  Checkpoint c;
  std::size_t pick = 0;
  for (int k = 0; k < 4000; ++k) {  // until chains touch (the fill leaves carriers apart)
    scene.step();
    if (k % 100 != 99) continue;
    c = scene.checkpoint();
    for (pick = 0; pick < c.contact_tangential_m.size(); ++pick) {
      if (c.contact_pairs[2 * pick + 1] >= 0) break;
    }
    if (pick < c.contact_tangential_m.size()) break;
  }
  ASSERT_LT(pick, c.contact_tangential_m.size()) << "no particle pair with a spring";
  const auto i = static_cast<std::size_t>(c.contact_pairs[2 * pick]);
  const auto j = static_cast<std::size_t>(c.contact_pairs[2 * pick + 1]);
  std::size_t far = i;
  for (std::size_t m = 0; m < c.position_m.size(); ++m) {
    if ((c.position_m[m] - c.position_m[i]).norm() > (c.position_m[far] - c.position_m[i]).norm()) {
      far = m;
    }
  }
  std::swap(c.position_m[i], c.position_m[far]);
  const std::int64_t id_i = c.id[i], id_j = c.id[j];
  scene.restore(c);  // threw "checkpoint contact i-j is not a neighbour pair" before
  const Checkpoint after = scene.checkpoint();
  std::size_t pairs_before = 0, pairs_after = 0;
  for (std::size_t k = 0; k < c.contact_tangential_m.size(); ++k) {
    const std::int64_t a = c.contact_pairs[2 * k], b = c.contact_pairs[2 * k + 1];
    if (b >= 0 && a != std::int64_t(i) && b != std::int64_t(i) && a != std::int64_t(far) &&
        b != std::int64_t(far)) {
      ++pairs_before;
    }
  }
  for (std::size_t k = 0; k < after.contact_tangential_m.size(); ++k) {
    const std::int64_t a = after.contact_pairs[2 * k], b = after.contact_pairs[2 * k + 1];
    if (b < 0) continue;
    EXPECT_FALSE((after.id[a] == id_i && after.id[b] == id_j) ||
                 (after.id[a] == id_j && after.id[b] == id_i));
    if (a != std::int64_t(i) && b != std::int64_t(i) && a != std::int64_t(far) &&
        b != std::int64_t(far)) {
      ++pairs_after;
    }
  }
  EXPECT_EQ(pairs_after, pairs_before);       // the springs of the carriers that stayed are kept
  for (int k = 0; k < 10; ++k) scene.step();  // and it runs on
}

// The scene reorders on its own at the steps that are multiples of the interval.
TEST(NipScene, ReordersEveryIntervalOfSimulatedTime) {
  NipScene scene(small_spec());
  const auto every = std::llround(NipScene::kReorderInterval_s / scene.simulation().dt_s());
  for (std::int64_t k = 0; k < every - 1; ++k) scene.step();
  EXPECT_EQ(scene.reorders(), 0);
  scene.step();
  EXPECT_EQ(scene.reorders(), 1);
}

TEST(NipScene, RefusesMoreCarriersThanTheSectorHolds) {
  JobSpec spec = small_spec();
  spec.carriers.count = 200000;
  EXPECT_THROW(NipScene{spec}, Error);
}

}  // namespace nip_scene_test
}  // namespace magbrush
