// NipScene: the paper's simulation (Mio et al. 2008) built from a job spec: carriers on the
// rotating magnet-roll sleeve, in the nip against the development roll.
//
// What it models, and what it leaves out (docs/physics.md "Nip scene"):
//   - a sector [sector_start_deg, sector_end_deg] of the magnet roll around the nip, periodic
//     along the axes (z, length axial_length_m); the magnets are static, the sleeves turn;
//   - walls: the magnet sleeve (cylinder r = R_mag, surface speed v_s) and the development roll
//     (cylinder of radius R_dev at (R_mag + gap + R_dev, 0), surface speed v_d), both with the
//     carriers' contact law (eqs 3-8); van der Waals eq. (13); gravity 9.81 m/s^2 along -y (it
//     is 1e-4 of the magnetic forces and the paper does not give the orientation);
//   - induced dipoles in the magnets' field (eqs 9-12), options from /dipoles;
//   - supply: the carriers start as a layer on the sleeve over the whole sector (thickness from
//     the count, the sector and /supply/solid_fraction); a carrier leaving the sector (past the
//     downstream edge, back past the upstream edge, or beyond the outer radius) re-enters at the
//     upstream edge, at a free spot of the entering layer, moving with the sleeve. The count
//     stays constant and the entering layer is what a doctor blade would deliver. A full
//     layer widens the search downstream (to a quarter of the sector), then above the layer;
//     no spot anywhere: the carrier waits at rest (counted) and is placed at a later recycle.
//     No spot is within a carrier's radius of the development roll.
// Deterministic in the spec's seed and thread count.
//
// Spatial order: every kReorderInterval_s of simulated time (at the steps that are multiples of
// that interval in steps, so a resumed run reorders at the same steps) the carriers are sorted
// by the cell of 2 largest diameters they lie in (particles/spatial_sort.h), every per-carrier
// array and model state with them (through the scene's own checkpoint), so that neighbours in
// space stay neighbours in memory as the brush flows and the supply recycles carriers. Outputs
// name carriers by their ids, which the reorder keeps; indices change at each reorder.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"
#include "io/checkpoint.h"
#include "jobs/job_spec.h"
#include "magnetics/field_map.h"
#include "magnetics/induced_dipole.h"
#include "sim/simulation.h"

namespace magbrush {

// One row of the nip diagnostics, in SI (formatted for output by scene/run_summary.h).
struct NipObservation {
  double carriers_in_nip = 0.0;  // carriers with |theta| <= nip half angle
  double dev_contacts = 0.0;     // carriers touching the development roll
  double dev_shear_sum_N = 0.0;  // sum of |F_t| over the development-roll contacts
  // Sum of the tangential forces along the development roll's surface motion.
  double dev_shear_along_motion_sum_N = 0.0;
  double dev_torque_N_m = 0.0;  // torque of the carriers on the development roll
};

// Centre angle (deg) of each of the speed and height profiles' /outputs/angle_bins bins, equal
// widths over the sector: the bins of a run of `spec` and of its result file's statistics.
std::vector<double> profile_bin_centres_deg(const JobSpec& spec);

class NipScene {
 public:
  // Builds the scene: geometry, field (tabulated), models, initial fill. Throws
  // Error(kInvalidInput) when the carriers do not fit the sector.
  explicit NipScene(const JobSpec& spec);

  // One time step, with the supply (recycling) applied every few steps.
  void step();

  NipObservation observe() const;
  // Mean carrier speed / v_s per angle bin over the sector (NaN in empty bins), and brush
  // height (largest r - R_mag of a carrier centre plus its radius) per bin, in m.
  std::vector<double> speed_profile() const;
  std::vector<double> height_profile_m() const;
  // Centre angle (deg) of each profile bin: profile_bin_centres_deg(spec).
  std::vector<double> bin_centres_deg() const;

  Simulation& simulation() { return *sim_; }
  const Simulation& simulation() const { return *sim_; }
  const InducedDipoleModel* dipoles() const { return dipoles_; }
  const ParticleContacts<VoigtContact>& contacts() const { return *contacts_; }
  const JobSpec& spec() const { return spec_; }
  const RollGeometry& rolls() const { return rolls_; }
  // Carriers placed into the entering layer since the start; of those, placed above the layer
  // because it was full; and the most carriers that waited for a free spot at one time.
  std::int64_t recycled() const { return recycled_; }
  std::int64_t placed_above_layer() const { return placed_above_layer_; }
  std::int64_t max_waiting() const { return max_waiting_; }
  // Polar angle (deg) of a point about the magnet-roll centre.
  static double angle_deg(const Vec3& x);
  double outer_radius_m() const { return outer_radius_m_; }
  // Copies the current moments into the particle store (for snapshots).
  void store_moments();

  // Checkpoints (docs/results.md): the scene's whole state after the current step, with
  // step = the next step to run. Taking one also makes every neighbour list rebuild at the
  // next step, as restore() does, so that a resumed run repeats the original bit for bit.
  Checkpoint checkpoint();
  // Continues from a checkpoint of a scene built from the same spec. Throws Error(kIo) when
  // the checkpoint does not belong to this scene (carrier count or radii differ).
  void restore(const Checkpoint& c);
  // Starts from the carriers of a checkpoint of a scene with the same sector, supply and
  // carrier count but possibly other method settings (time step, dipole method and its
  // options, the electric solve) and another seed: the positions, velocities, angular
  // velocities, ids, radii (masses follow from this spec's density) and the tangential springs
  // of the contacts are taken; the clock is the checkpoint's time rounded to this scene's time
  // step; the forces and the moments are recomputed at that state by this scene's models (the
  // moments re-solved: none of the checkpoint's dipole state is used); the supply's random
  // engine keeps this scene's seed and its counters start from zero. With
  // perturbation_relative > 0 each velocity component is multiplied by (1 + eps u), u uniform
  // in [-1, 1] from the seed's random engine, so that seeds diverge from the same state.
  // Throws Error(kInvalidInput) when the carrier count differs.
  void start_from(const Checkpoint& c, double perturbation_relative);

  // Simulated time between spatial reorders (see the header comment), s.
  static constexpr double kReorderInterval_s = 2.0e-5;
  // Sorts the carriers in space now (step() calls it every kReorderInterval_s).
  void reorder();
  std::int64_t reorders() const { return reorders_; }
  // Steps between reorders (0: never; the default is kReorderInterval_s in steps): for
  // benchmarks that time the fill order.
  void set_reorder_interval_steps(std::int64_t steps) { reorder_every_ = steps; }

 private:
  // The walls, in the order NipScene adds them (indices into WallContacts::loads(), springs()).
  static constexpr std::size_t kMagnetSleeveWall = 0;
  static constexpr std::size_t kDevelopmentRollWall = 1;

  void fill();
  enum class Placement { kLayer, kAboveLayer, kWaiting };
  void recycle();
  Placement place_in_supply(std::size_t i);
  // Whether a carrier at x, at polar angle `angle` (angle_deg(x)), has left the sector.
  bool outside_sector(const Vec3& x, double angle) const;
  // Restores the tangential springs of the checkpoint's contacts at the current positions.
  void restore_springs(const Checkpoint& c);

  JobSpec spec_;
  RollGeometry rolls_;
  double v_sleeve_;
  double outer_radius_m_;
  std::unique_ptr<Simulation> sim_;
  ParticleContacts<VoigtContact>* contacts_ = nullptr;
  WallContacts<VoigtContact>* walls_ = nullptr;
  InducedDipoleModel* dipoles_ = nullptr;
  std::mt19937_64 rng_;
  std::int64_t recycled_ = 0;
  std::int64_t placed_above_layer_ = 0;
  std::int64_t max_waiting_ = 0;
  int recycle_every_ = 20;
  std::vector<double> angle_deg_;      // recycle(): the carriers' angles, deg
  std::vector<std::uint8_t> leaving_;  // recycle(): 1 for the carriers that left the sector
  std::int64_t reorder_every_ = 0;     // steps between reorders (0: never)
  std::int64_t reorders_ = 0;
};

// Applies a permutation of the carriers (new index k holds the carrier that was at old index
// order[k], as particles/spatial_sort.h returns it) to a checkpoint: every per-carrier array,
// the model states saved per carrier (forces, torques, moments and their warm starts) and the
// carrier indices of the contact springs (a pair whose order flips gets its spring negated).
void reorder_checkpoint(Checkpoint& c, const std::vector<std::uint32_t>& order);

}  // namespace magbrush
