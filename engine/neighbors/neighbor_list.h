// NeighborList: a half Verlet list built from a cell list, with a skin.
//
// A pair (i, j), i < j, is listed when |x_i - x_j| < radius_scale (r_i + r_j) + extra_m + skin_m
// (minimum image along periodic axes). The list stays valid until some particle has moved more
// than skin/2 since the build: then needs_rebuild() is true. Contacts use radius_scale = 1 and
// extra_m = the van der Waals cutoff gap; the dipole list uses radius_scale = cutoff in
// diameters.
//
// Storage is CSR: the neighbours of i are neighbors()[offsets()[i] .. offsets()[i + 1]), sorted
// ascending, all > i. Per-pair state of force models (tangential spring history) lives in arrays
// parallel to neighbors(); after each build, previous_slot() maps every new slot to the slot the
// same pair had in the previous list (or kNoSlot), so that state survives rebuilds.
//
// Thread safety: build() uses OpenMP internally; const methods may be called concurrently.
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
  double skin_m = 0.0;        // m, Verlet skin: rebuild once a particle moved skin/2
};

class NeighborList {
 public:
  static constexpr std::uint32_t kNoSlot = std::numeric_limits<std::uint32_t>::max();

  // Throws kInvalidInput for radius_scale <= 0 or negative extra/skin.
  explicit NeighborList(NeighborSettings settings);

  // Builds the list from scratch. Throws kInvalidInput if a periodic box length is below twice
  // the largest pair cutoff (the minimum image would miss pairs).
  void build(const ParticleStore& p, const Box& box);

  // True when never built, when the particle count changed, or when some particle moved more
  // than skin/2 since the last build.
  bool needs_rebuild(const ParticleStore& p, const Box& box) const;
  // The same with another displacement limit than skin/2 (a stricter one, for a list filtered
  // from this one with a smaller skin).
  bool needs_rebuild(const ParticleStore& p, const Box& box, double limit_m) const;

  // Rebuilds when needs_rebuild(); returns whether it did.
  bool update(const ParticleStore& p, const Box& box);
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
  // Positions at the last build (empty before the first), against which needs_rebuild()
  // measures displacements; a caller that already passes over the positions can test the raw
  // displacements itself and call update() only when one exceeds rebuild_distance_m().
  const std::vector<Vec3>& positions_at_build() const { return position_at_build_; }
  // How far (skin / 2) a particle may move before the list needs a rebuild.
  double rebuild_distance_m() const { return 0.5 * settings_.skin_m; }
  std::int64_t builds() const { return builds_; }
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
  std::int64_t builds_ = 0;
  bool stale_ = false;

  // Scratch of the cell list, kept to avoid reallocating at every build.
  std::vector<std::uint32_t> cell_start_;
  std::vector<std::uint32_t> cell_particles_;
  std::vector<std::uint32_t> particle_cell_;
  std::vector<double> cell_x_, cell_y_, cell_z_, cell_r_;  // positions and radii in cell order
  std::vector<std::vector<std::uint32_t>> chunk_pairs_;    // rows of each chunk of the build
};

}  // namespace magbrush
