// Checkpoint: the state a run needs to resume and reach the same result, bit for bit.
//
// Stored as the group `checkpoint` of a result file (docs/results.md). Each write replaces the
// previous checkpoint in place (the datasets are resized, so the file does not grow with every
// checkpoint). The engine decides what goes into `extra` (warm starts of iterative solvers,
// supply state, ...); whatever influences later steps must be in here, or a resumed run will
// differ from an uninterrupted one.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/state_map.h"
#include "core/vec.h"
#include "io/hdf5_file.h"

namespace magbrush {

struct Checkpoint {
  std::int64_t step = 0;  // the next step to run
  double time_s = 0.0;    // simulated time at `step`
  std::vector<std::int64_t> id;
  std::vector<Vec3> position_m;
  std::vector<Vec3> velocity_m_per_s;
  std::vector<Vec3> angular_velocity_rad_per_s;
  std::vector<double> radius_m;
  // Tangential contact history: contact k is between particles contact_pairs[2k] and
  // contact_pairs[2k+1] (the engine's convention for walls, e.g. negative wall ids), with the
  // accumulated tangential spring displacement contact_tangential_m[k].
  std::vector<std::int64_t> contact_pairs;
  std::vector<Vec3> contact_tangential_m;
  std::string rng_state;  // textual state of the random engine (operator<< of std engines)
  StateMap extra;         // any further state, by name (core/state_map.h)

  bool operator==(const Checkpoint&) const = default;
};

// Writes `c` as `parent/checkpoint`, replacing an earlier one. Throws Error(kInvalidInput) when
// the per-particle arrays differ in length or contact arrays disagree, Error(kIo) on failure.
void write_checkpoint(H5Group& parent, const Checkpoint& c);

// True when `parent` holds a complete checkpoint (the `complete` attribute is set last).
bool has_checkpoint(const H5Group& parent);

// Reads `parent/checkpoint`. Throws Error(kIo) when there is none or it is incomplete.
Checkpoint read_checkpoint(const H5Group& parent);

}  // namespace magbrush
