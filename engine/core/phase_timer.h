// Phase timer: wall time of the phases of a time step (field sampling, neighbour lists,
// contacts, moment solve, dipole forces, integration, recycling, ...), for `magbrush bench
// full --phases`. Off by default; when off a PhaseScope costs one test of a thread-local flag.
//
//   PhaseTimes::enable(true);  // on the thread that steps the scene
//   { PhaseScope s(Phase::kContactPass); ... }
//   PhaseTimes::seconds(Phase::kContactPass);
//
// Scopes are opened by the thread that drives the step, outside parallel regions, so a phase's
// time is the wall time of its parallel work plus its serial parts. Scopes nest: an inner
// scope's time is taken out of the enclosing one, so the phases never count a second twice and
// their sum is the time spent inside any scope. The accumulators are thread-local: two scenes
// stepped by two threads keep separate times.
#pragma once

#include <omp.h>

#include <array>
#include <cstddef>

namespace magbrush {

enum class Phase : int {
  kIntegrate = 0,     // the kick-drift pass (and a deferred closing kick)
  kFieldSample,       // the magnets' field and gradient at every carrier
  kDipoleList,        // the dipole neighbour list: displacement check and rebuilds
  kDipoleGeometry,    // the solve's pair geometry with the first product of S
  kDipoleProducts,    // the further products of S in the solver
  kDipoleSolverRest,  // the solver's vector updates, right-hand side and moments
  kDipoleForces,      // the dipole forces (at the solve or between solves) and external part
  kContactList,       // contact list: displacement check, near-list filter and rebuilds
  kContactPass,       // the contact pair pass and its scatter
  kWalls,             // the wall contacts
  kMonitor,           // the stability monitor's checks
  kRecycle,           // the supply's recycling of carriers that left the sector
  kReorder,           // the spatial reorder (checkpoint, sort, restore)
  kCount
};

// The phase's name in the benchmark's JSON.
inline const char* phase_name(Phase p) {
  static constexpr const char* kNames[] = {
      "integrate",       "field_sample",    "dipole_list",
      "dipole_geometry", "dipole_products", "dipole_solver_rest",
      "dipole_forces",   "contact_list",    "contact_pass",
      "walls",           "monitor",         "recycle",
      "reorder"};
  static_assert(sizeof(kNames) / sizeof(kNames[0]) == static_cast<std::size_t>(Phase::kCount));
  return kNames[static_cast<int>(p)];
}

class PhaseTimes {
 public:
  static void enable(bool on) { state().enabled = on; }
  static bool enabled() { return state().enabled; }
  static void reset() { state().seconds.fill(0.0); }
  static double seconds(Phase p) { return state().seconds[static_cast<int>(p)]; }

 private:
  friend class PhaseScope;
  struct State {
    bool enabled = false;
    std::array<double, static_cast<std::size_t>(Phase::kCount)> seconds{};
    int open = -1;  // the innermost open phase, -1 when none
  };
  static State& state() {
    static thread_local State s;
    return s;
  }
};

// Times its lifetime into `phase` when PhaseTimes is enabled; an enclosing scope is paused.
class PhaseScope {
 public:
  explicit PhaseScope(Phase phase) {
    PhaseTimes::State& s = PhaseTimes::state();
    if (!s.enabled) return;
    active_ = true;
    phase_ = static_cast<int>(phase);
    start_ = omp_get_wtime();
    outer_ = s.open;
    if (outer_ >= 0) s.seconds[outer_] += start_;  // paused: our span is taken out of it
    s.open = phase_;
  }
  ~PhaseScope() {
    if (!active_) return;
    PhaseTimes::State& s = PhaseTimes::state();
    const double end = omp_get_wtime();
    s.seconds[phase_] += end - start_;
    if (outer_ >= 0) s.seconds[outer_] -= end;
    s.open = outer_;
  }
  PhaseScope(const PhaseScope&) = delete;
  PhaseScope& operator=(const PhaseScope&) = delete;

 private:
  bool active_ = false;
  int phase_ = 0;
  int outer_ = -1;
  double start_ = 0.0;
};

}  // namespace magbrush
