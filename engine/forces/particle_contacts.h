// ParticleContacts<Law>: contacts and van der Waals attraction between particles, written once
// for any contact law (VoigtContact, LinearContact).
//
// The model owns a half neighbour list (cutoff r_i + r_j + vdW cutoff gap, plus a skin) and one
// tangential spring per listed pair; springs follow their pairs across rebuilds and patches
// through NeighborList::previous_slot(). A pair's spring is reset when it separates.
//
// Near list (near_skin_m < skin_m): the pair loop runs over the listed pairs within the much
// smaller near skin, filtered from the neighbour list (no cell search). With D'_k the
// displacement since the filter, a pair left out was at least cutoff + near_skin apart, so the
// near list holds while D'_i + D'_j <= near_skin for every pair: it is filtered again when the
// two largest D' sum past near_skin (tested only once some D'_k exceeds near_skin / 2). At the
// filter the neighbour list is refreshed first unless it stays valid with a reserve of
// near_skin (NeighborList::valid()), so no pair that can touch before the next filter is left
// out. With near_skin_m >= skin_m the near list is the whole list, used while the neighbour
// list is valid.
//
// The pair pass runs branch-free in SIMD lanes over blocks of 64 rows (SSE2 on the x86-64
// baseline, AVX2 picked at run time where the CPU has it: the same bits). Threads own row
// ranges; forces across a range boundary are deferred and added by the owning thread after a
// barrier, so a run is bit-identical for a given thread count. How the pass works and what it
// costs: docs/performance.md, "Contact benchmark".
#pragma once

#include <limits>
#include <memory>
#include <vector>

#include "forces/force_model.h"
#include "forces/van_der_waals.h"
#include "neighbors/neighbor_list.h"

namespace magbrush {

struct ContactStatistics {
  std::int64_t contacts = 0;      // particle pairs in contact at the last compute
  std::int64_t listed_pairs = 0;  // pairs in the neighbour list
  std::int64_t list_builds = 0;   // neighbour list builds so far
  std::int64_t list_patches = 0;  // neighbour list patches (jumped particles) so far
  std::int64_t near_pairs = 0;    // pairs in the near list (the pair loop's pairs)
  std::int64_t near_builds = 0;   // near list filters so far
};

// Position and radius of a particle in one 32-byte record (built once per compute()).
struct alignas(32) PaddedSphere {
  double x, y, z, r;
};

// The pair pass's results for one block of slots: force on the row's particle, n x F_t (the
// torques are -r_i and -r_j times it) and the overlap (< 0 apart).
struct PairResults {
  std::vector<double> fx, fy, fz, tx, ty, tz, overlap;
  std::vector<double> geometry;  // the pair geometry between the pass's two loops, 9 per pair
  void reserve(std::size_t pairs);
};

template <class Law>
class ParticleContacts final : public ForceModel {
 public:
  // skin_m: Verlet skin of the neighbour list; near_skin_m: skin of the near list (off, the
  // whole list, when >= skin_m). Throws kInvalidInput for a negative near skin.
  ParticleContacts(const Law& law, const VanDerWaalsParams& vdw, double skin_m,
                   double near_skin_m = std::numeric_limits<double>::infinity());

  std::string name() const override { return std::string(Law::law_name()) + "+van_der_waals"; }
  void compute(const ParticleStore& p, ForceContext& ctx) override;
  double critical_time_step(const ParticleStore& p) const override;
  StabilityReport stability() const override { return stability_; }

  const ContactStatistics& statistics() const { return stats_; }
  const NeighborList& neighbor_list() const { return list_; }
  NeighborList& mutable_neighbor_list() { return list_; }
  // Tangential springs, parallel to neighbor_list().neighbors() (for checkpoints and tests).
  std::vector<Vec3> springs() const;
  // Sets the springs of the current list (one per listed pair; throws on a size mismatch).
  void set_springs(const std::vector<Vec3>& springs);
  // The overlap / radius used to estimate the stiffest Hertz contact in critical_time_step().
  void set_reference_overlap_ratio(double ratio) { reference_overlap_ratio_ = ratio; }

 private:
  Law law_;
  VanDerWaals vdw_;
  NeighborList list_;
  // Tangential springs, one component per array, parallel to the list's slots (up to date at
  // each near-list filter; in between the near list's copies are the current ones).
  std::vector<double> spring_x_, spring_y_, spring_z_;
  // The near list (CSR over rows, as the neighbour list): per entry the row, the partner, the
  // neighbour-list slot and the spring; the positions at the filter.
  double near_skin_m_;
  bool near_valid_ = false;
  std::int64_t near_builds_ = 0;
  std::vector<std::uint32_t> near_offsets_, near_row_, near_partner_, near_slot_;
  std::vector<double> near_sx_, near_sy_, near_sz_;
  std::vector<std::uint8_t> near_keep_;  // filter_near_list(): 1 for the listed slots it keeps
  std::vector<Vec3> near_reference_;
  void filter_near_list(const ParticleStore& p, const Box& box);
  std::vector<PaddedSphere> spheres_;
  // Rows [row_begin_[t], row_begin_[t + 1]) belong to thread t (recomputed at list builds).
  std::vector<std::size_t> row_begin_;
  std::int64_t partition_build_ = -1;  // near_builds_ at the last partition
  int partition_threads_ = 0;
  // A force and torque on a partner owned by a later thread, added after the loop.
  struct Deferred {
    std::uint32_t j;
    double fx, fy, fz, tx, ty, tz;
  };
  // Per-thread scratch: the results of one block's pairs and the deferred contributions.
  struct Scratch {
    PairResults out;
    std::vector<Deferred> deferred;
  };
  std::vector<Scratch> scratch_;
  std::vector<StabilityReport> worst_;  // per thread
  void partition(int threads);
  ContactStatistics stats_;
  StabilityReport stability_;
  double reference_overlap_ratio_ = 0.05;
};

// Which build of the pair pass runs: the CPU's best (AVX2 where the build is for the x86-64
// baseline and the CPU has it) or the baseline build (SSE2 on x86-64). Both give the same
// bits; the choice is process-wide (core/lanes.h: it also picks the build of the dipole forces
// between solves) and exists for tests and benchmarks.
enum class PairKernel { kAuto, kBaseline };
void set_pair_kernel(PairKernel kernel);
// The build the pair pass uses now: "avx2" or "baseline".
const char* pair_kernel_name();

// Critical time step of explicit (central-difference / velocity-Verlet) integration for one
// damped linear oscillator of frequency omega_0 and damping ratio zeta:
//   dt_c = (2 / omega_0) (sqrt(1 + zeta^2) - zeta)   (Belytschko, Liu & Moran 2000, eq. 6.3.29)
double damped_critical_time_step(double omega0_per_s, double zeta);

}  // namespace magbrush
