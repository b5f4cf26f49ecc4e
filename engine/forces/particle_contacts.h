// ParticleContacts<Law>: contacts and van der Waals attraction between particles, written once
// for any contact law (VoigtContact, LinearContact).
//
// The model owns a half neighbour list (cutoff r_i + r_j + vdW cutoff gap, plus a skin) and one
// tangential spring per listed pair, in an array parallel to the list; springs follow their
// pairs across rebuilds through NeighborList::previous_slot(). A pair's spring is reset when it
// separates. Forces on both particles of a pair are accumulated in per-thread buffers that are
// summed in thread order, so a run is bit-identical for a given thread count (the order of
// floating-point sums, and so the last bits, differs between thread counts).
//
// Without van der Waals (the contact-only case, e.g. the benchmark) the pair loop runs in
// blocks of particles, in three passes per block: (1) the list's pairs are tested for
// overlap and the inputs of the overlapping ones gathered into small structure-of-arrays
// buffers; (2) the contact law is evaluated over those buffers in one SIMD loop (no gathers,
// no branches: AVX2/AVX-512 lanes when built for such a CPU, two SSE2 lanes otherwise);
// (3) forces, torques and springs are scattered back in the original pair order, so the sums
// are the same as those of the one-pass loop, which is kept for the van der Waals case and for
// builds with errno-setting sqrt (GCC does not vectorise pass 2 there; see compute()).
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
  std::vector<std::vector<Vec3>> thread_force_, thread_torque_;

  // Per-thread scratch of the blocked contact-only kernel (see the file comment).
  struct ContactBatch {
    std::vector<double> dx, dy, dz, dist2, ri, rj, inv_m_sum;  // geometry and masses
    std::vector<double> dvx, dvy, dvz, wsx, wsy, wsz;          // v_i - v_j, r_i w_i + r_j w_j
    std::vector<double> sx, sy, sz;                             // springs (in and out)
    std::vector<double> fx, fy, fz, tx, ty, tz, overlap;        // results
    std::vector<std::uint32_t> slot, partner;
    std::vector<std::uint32_t> row_end;  // per particle of the block: end of its contacts
    void reserve(std::size_t pairs, std::size_t rows);
  };
  std::vector<ContactBatch> batch_;
  void compute_blocked(const ParticleStore& p, ForceContext& ctx, int threads);
  ContactStatistics stats_;
  StabilityReport stability_;
  double reference_overlap_ratio_ = 0.05;
};

// Critical time step of explicit (central-difference / velocity-Verlet) integration for one
// damped linear oscillator of frequency omega_0 and damping ratio zeta:
//   dt_c = (2 / omega_0) (sqrt(1 + zeta^2) - zeta)   (Belytschko, Liu & Moran 2000, eq. 6.3.29)
double damped_critical_time_step(double omega0_per_s, double zeta);

}  // namespace magbrush
