// NeighborList: a half Verlet list built from a cell list, with per-particle allowances.
//
// Each particle k gets an allowance a_k at the build. A pair (i, j), i < j, is listed when
//     |x_i - x_j| < radius_scale (r_i + r_j) + extra_m + a_i + a_j
// (minimum image along periodic axes). Most particles get a_k = skin/2 (then the listing
// cutoff is the pair cutoff plus the skin); the few far faster than the rest get more (see
// NeighborSettings::max_allowance_factor). Contacts use radius_scale = 1 and extra_m = the van der
// Waals cutoff gap; the dipole list uses radius_scale = cutoff in diameters.
//
// Validity (exact): with D_k the displacement of particle k since its reference position (its
// position at the build), a pair not listed was at least cutoff_ij + a_i + a_j apart then, so it
// is still at least cutoff_ij apart while D_i + D_j <= a_i + a_j, i.e. while the excesses
// e_k = D_k - a_k of the two particles sum to at most 0. valid() tests that for the two largest
// excesses of all particles (so for every pair), without a square root while every D_k <= a_k.
// A stricter test with a reserve (valid(p, box, r): e_1 + e_2 <= -r) serves a list filtered
// from this one (the contacts' near list).
//
// Jumps: a particle moved by more than the listing reach (the supply's recycling puts a carrier
// back upstream) would make every test fail. refresh() instead searches such a particle's pairs
// at its new position against every other particle's reference position, and resets its
// reference and allowance (a_k = skin/2): the list then satisfies the same invariant, so the same
// argument holds. That patch replaces a rebuild when the others' excesses (and the patched
// particles' own, -skin/2) pass the test.
//
// Storage is CSR: the neighbours of i are neighbors()[offsets()[i] .. offsets()[i + 1]), sorted
// ascending, all > i. Per-pair state of force models (tangential spring history) lives in arrays
// parallel to neighbors(); after each build or patch, previous_slot() maps every new slot to the
// slot the same pair had in the previous list (or kNoSlot), so that state survives the change;
// version() changes with every change of the list.
//
// Thread safety: build() and refresh() use OpenMP internally; const methods may be called
// concurrently.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

struct NeighborSettings {
  double radius_scale = 1.0;  // pair cutoff = radius_scale (r_i + r_j) + extra_m
  double extra_m = 0.0;       // m, added to the pair cutoff (e.g. the vdW cutoff gap)
  double skin_m = 0.0;        // m, Verlet skin: the default allowance is skin/2
  // Per-particle allowances: at each build, with K = floor(wide_fraction x n) and v_ref the
  // speed of the (K + 1)-th fastest particle, a particle of speed v > v_ref gets a_k = skin/2 x
  // min(v / v_ref, max_allowance_factor) when that factor is at least kMinWideFactor (so that
  // it lasts about as long as the particles of speed v_ref), and its pairs are searched over a
  // wider stencil of cells. At most K particles; wide_fraction 0 or max_allowance_factor below
  // kMinWideFactor turns them off (every allowance skin/2).
  double max_allowance_factor = 8.0;
  double wide_fraction = 0.1;
};

// What NeighborList::refresh() did.
enum class ListChange { kNone, kPatched, kRebuilt };

class NeighborList {
 public:
  static constexpr std::uint32_t kNoSlot = std::numeric_limits<std::uint32_t>::max();
  // The smallest allowance factor worth a wide search (a particle just above v_ref keeps skin/2).
  static constexpr double kMinWideFactor = 1.2;
  // The most jumped particles one refresh() patches; more and it rebuilds.
  static constexpr std::size_t kMaxPatched = 32;

  // Throws kInvalidInput for radius_scale <= 0 or negative extra/skin.
  explicit NeighborList(NeighborSettings settings);

  // Builds the list from scratch. Throws kInvalidInput if a periodic box length is below twice
  // the largest pair cutoff (the minimum image would miss pairs).
  void build(const ParticleStore& p, const Box& box);

  // Whether the list holds every pair within the pair cutoff at the current positions, and will
  // while the particles move reserve_m further in total per pair: built, not stale, the same
  // particle count, and the two largest excesses (header comment) sum to at most -reserve_m.
  bool valid(const ParticleStore& p, const Box& box, double reserve_m = 0.0) const;
  bool needs_rebuild(const ParticleStore& p, const Box& box) const { return !valid(p, box); }

  // Makes the list valid(p, box, reserve_m) again if it is not: by a patch of the particles that
  // jumped (header comment; at most kMaxPatched of them) when that suffices, else by a build.
  ListChange refresh(const ParticleStore& p, const Box& box, double reserve_m = 0.0);
  // refresh(); returns whether the list changed.
  bool update(const ParticleStore& p, const Box& box) {
    return refresh(p, box) != ListChange::kNone;
  }
  // Makes the next update() rebuild whatever the displacements (checkpoints use it so that a
  // resumed run and the run it continues build their lists at the same steps).
  void invalidate() { stale_ = true; }
  bool stale() const { return stale_; }

  const std::vector<std::uint32_t>& offsets() const { return offsets_; }
  const std::vector<std::uint32_t>& neighbors() const { return neighbors_; }
  const std::vector<std::uint32_t>& previous_slot() const { return previous_slot_; }
  // Per slot: 1 when the pair may need the minimum image before the next rebuild (it was
  // imaged at the build, or one of its particles lies within the skin of a periodic face and
  // may wrap), else 0. Pairs with 0 can use x_i - x_j as it is: most pairs, so the pair loop
  // skips the image arithmetic for them.
  const std::vector<std::uint8_t>& needs_image() const { return needs_image_; }
  std::size_t num_pairs() const { return neighbors_.size(); }
  // Reference positions (at the last build, or at its patch for a patched particle; empty before
  // the first build), against which valid() measures displacements D_k.
  const std::vector<Vec3>& positions_at_build() const { return position_at_build_; }
  // The allowances a_k (header comment). While every D_k <= a_k the list is valid, so a caller
  // that already passes over the positions can test that itself (no square root) and call
  // valid() or refresh() only when some D_k exceeds a_k.
  const std::vector<double>& allowances() const { return allowance_; }
  std::int64_t builds() const { return builds_; }
  std::int64_t patches() const { return patches_; }
  // Changes with every build and patch (a key for caches of the rows).
  std::int64_t version() const { return builds_ + patches_; }
  // Particles with an allowance above skin/2 at the last build.
  std::size_t wide_particles() const { return wide_.size(); }
  const NeighborSettings& settings() const { return settings_; }

  // The listing cutoff of a pair (without the skin).
  double pair_cutoff(double r_i, double r_j) const {
    return settings_.radius_scale * (r_i + r_j) + settings_.extra_m;
  }

 private:
  NeighborSettings settings_;
  std::vector<std::uint32_t> offsets_;
  std::vector<std::uint32_t> neighbors_;
  std::vector<std::uint32_t> previous_slot_;
  std::vector<std::uint8_t> needs_image_;
  std::vector<Vec3> position_at_build_;
  std::vector<double> allowance_;        // a_k
  std::vector<std::uint8_t> near_face_;  // 1: within a_k + a_max of a periodic face at its ref
  std::vector<std::uint32_t> wide_;      // the particles with a_k > skin/2, ascending
  double max_allowance_m_ = 0.0;         // a_max at the last build
  double reach_m_ = 0.0;                 // the grid's listing reach at the last build
  std::int64_t builds_ = 0;
  std::int64_t patches_ = 0;
  bool stale_ = false;

  void assign_allowances(const ParticleStore& p);
  // Patches the particles `jumped` (ascending; see the header comment).
  void patch(const ParticleStore& p, const Box& box, const std::vector<std::uint32_t>& jumped);

  // Scratch of the cell list, kept to avoid reallocating at every build.
  std::vector<std::uint32_t> cell_start_;
  std::vector<std::uint32_t> cell_particles_;
  std::vector<std::uint32_t> particle_cell_;
  std::vector<double> cell_x_, cell_y_, cell_z_, cell_r_;  // positions and radii in cell order
  std::vector<double> cell_a_;                             // allowances in cell order
  std::vector<std::uint8_t> cell_wide_;                    // 1 for a wide particle, cell order
  std::vector<std::vector<std::uint32_t>> chunk_pairs_;    // rows of each chunk of the build
  std::vector<std::uint32_t> spare_neighbors_;             // storage of the list before last
};

}  // namespace magbrush
