// The run's checkpoint: the scene's state (NipScene::checkpoint) completed with the run's own,
// the statistics so far and the electric coupling's state, and the way back. The run's state
// is stored in the checkpoint's extra/ arrays under the names "run.*" (docs/results.md); this
// file is the only one that knows them.
#pragma once

#include <optional>

#include "io/checkpoint.h"
#include "scene/electric_coupling.h"
#include "scene/nip_scene.h"
#include "scene/run_observers.h"

namespace magbrush {

// The run's state beside the scene's.
struct RunState {
  NipStatistics statistics;
  std::optional<ElectricState> electric;  // runs with the electric coupling
};

// Stores `state` in c.extra.
void save_run_state(const RunState& state, Checkpoint& c);
// Reads the run's state back; the electric part when `electric` (the run has the coupling).
// Throws Error(kIo) naming the missing array when the checkpoint lacks one.
RunState load_run_state(const Checkpoint& c, bool electric);

// A checkpoint of the whole run after the current step: the scene's, with the run's state.
Checkpoint run_checkpoint(NipScene& scene, const StatisticsObserver& statistics,
                          const ElectricCoupling* electric);
// Continues from a checkpoint of a run of the same spec: restores the scene, the statistics
// and the electric coupling. Throws Error(kIo) as NipScene::restore and load_run_state do.
void resume_run(const Checkpoint& c, NipScene& scene, StatisticsObserver& statistics,
                ElectricCoupling* electric);

}  // namespace magbrush
