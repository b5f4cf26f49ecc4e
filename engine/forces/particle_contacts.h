// ParticleContacts<Law>: contacts and van der Waals attraction between particles, written once
// for any contact law (VoigtContact, LinearContact).
//
// The model owns a half neighbour list (cutoff r_i + r_j + vdW cutoff gap, plus a skin) and one
// tangential spring per listed pair, in an array parallel to the list; springs follow their
// pairs across rebuilds through NeighborList::previous_slot(). A pair's spring is reset when it
// separates.
//
// The pair loop (one code path, with or without van der Waals) works on blocks of 64
// particles in three passes per block: (1) every listed pair is tested against its reach
// (r_i + r_j plus the van der Waals cutoff gap) on a position+radius array padded to 4 doubles,
// built once per compute() together with the neighbour list's displacement check; pairs out of
// reach get their spring reset, the inputs of the others are gathered into small structure-of-
// arrays buffers; (2) the contact law and the attraction are evaluated over those buffers in
// one SIMD loop (no gathers, no conditional arithmetic: on an x86-64 baseline build it is
// compiled twice, for SSE2 and for AVX2, and the CPU picks at run time; the results are the
// same); (3) springs, forces and torques are scattered back in pair order.
//
// Threads own contiguous row ranges, balanced by listed pairs at each list build. A thread
// writes the forces of its own rows directly; a contribution to a partner owned by a later
// thread (pairs straddling a range boundary: a thin layer, since particles are kept in spatial
// order) is deferred and added after the parallel region in thread order. So no per-thread
// force arrays and no reduction pass are needed, and a run is bit-identical for a given thread
// count (the order of the floating-point sums, and so the last bits, differs between counts).
#pragma once

#include <memory>
#include <vector>

#include "forces/force_model.h"
#include "forces/van_der_waals.h"
#include "neighbors/neighbor_list.h"

namespace magbrush {

struct ContactStatistics {
  std::int64_t contacts = 0;        // particle pairs in contact at the last compute
  std::int64_t listed_pairs = 0;    // pairs in the neighbour list
  std::int64_t list_builds = 0;     // neighbour list builds so far
};

template <class Law>
class ParticleContacts final : public ForceModel {
 public:
  // skin_m: Verlet skin of the neighbour list.
  ParticleContacts(const Law& law, const VanDerWaalsParams& vdw, double skin_m);

  std::string name() const override { return std::string(Law::law_name()) + "+van_der_waals"; }
  void compute(const ParticleStore& p, ForceContext& ctx) override;
  double critical_time_step(const ParticleStore& p) const override;
  StabilityReport stability() const override { return stability_; }

  const ContactStatistics& statistics() const { return stats_; }
  const NeighborList& neighbor_list() const { return list_; }
  NeighborList& mutable_neighbor_list() { return list_; }
  // Tangential springs, parallel to neighbor_list().neighbors() (for checkpoints and tests).
  const std::vector<Vec3>& springs() const { return springs_; }
  std::vector<Vec3>& mutable_springs() { return springs_; }
  // The overlap / radius used to estimate the stiffest Hertz contact in critical_time_step().
  void set_reference_overlap_ratio(double ratio) { reference_overlap_ratio_ = ratio; }

 private:
  Law law_;
  VanDerWaals vdw_;
  NeighborList list_;
  std::vector<Vec3> springs_;
  // Position and radius of each particle, one 32-byte record (built once per compute()).
  struct alignas(32) Sphere {
    double x, y, z, r;
  };
  std::vector<Sphere> spheres_;
  // Rows [row_begin_[t], row_begin_[t + 1]) belong to thread t (recomputed at list builds).
  std::vector<std::size_t> row_begin_;
  std::int64_t partition_build_ = -1;
  int partition_threads_ = 0;
  // A force and torque on a partner owned by a later thread, added after the loop.
  struct Deferred {
    std::uint32_t j;
    double fx, fy, fz, tx, ty, tz;
  };
  // Per-thread scratch: the candidate pairs of one block and the deferred contributions.
  struct Scratch {
    std::vector<std::uint32_t> slot, partner, row_end;
    std::vector<double> dx, dy, dz, dist2, ri, rj, inv_m_sum;  // geometry and masses
    std::vector<double> dvx, dvy, dvz, wsx, wsy, wsz;          // v_i - v_j, r_i w_i + r_j w_j
    std::vector<double> sx, sy, sz;                             // springs (in and out)
    std::vector<double> fx, fy, fz, tx, ty, tz, overlap;        // results
    std::vector<Deferred> deferred;
    void reserve(std::size_t pairs, std::size_t rows);
  };
  std::vector<Scratch> scratch_;
  std::vector<StabilityReport> worst_;  // per thread
  void partition(int threads);
  ContactStatistics stats_;
  StabilityReport stability_;
  double reference_overlap_ratio_ = 0.05;
};

// Critical time step of explicit (central-difference / velocity-Verlet) integration for one
// damped linear oscillator of frequency omega_0 and damping ratio zeta:
//   dt_c = (2 / omega_0) (sqrt(1 + zeta^2) - zeta)   (Belytschko, Liu & Moran 2000, eq. 6.3.29)
double damped_critical_time_step(double omega0_per_s, double zeta);

}  // namespace magbrush
