// Spatial ordering of particles: neighbours in space become neighbours in memory, so the pair
// loop streams through cache instead of jumping. The order is a function of the positions only
// (deterministic); `id` keeps each particle's identity.
#pragma once

#include <cstdint>
#include <vector>

#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

// Reorders all arrays of `p` so that particles are sorted by the cell (of side `cell_m`) they
// lie in, cells ordered along x fastest, then z, then y. Returns the permutation applied:
// new index k holds the particle that was at old index order[k].
std::vector<std::uint32_t> sort_spatially(ParticleStore& p, const Box& box, double cell_m);

// Applies `order` (new index k <- old index order[k]) to every array of `p`.
void apply_permutation(ParticleStore& p, const std::vector<std::uint32_t>& order);

}  // namespace magbrush
