// InducedDipoleModel: carriers as linear, isotropic magnetisable spheres (Mio et al. 2008,
// eqs (9)-(12)).
//
// Moments, eq. (12):  m_i = (4 pi / mu_0) beta r_i^3 B_i,  beta = (mu_r - 1) / (mu_r + 2),
// with B_i the flux density at x_i: eq. (10) B_i = B_ext(x_i) + sum_j B_ij, the sum over the
// other dipoles within the cutoff, each B_ij the point-dipole field of eq. (11).
//   method kExternal: B_i = B_ext(x_i) only (no mutual terms, no neighbour list).
//   method kMutual:   the moments solve the linear system (I - beta D T) m = m0 of
//                     dipole_coupling.h self-consistently, by damped fixed-point (Jacobi)
//                     iteration or by conjugate gradients on its symmetric form, warm-started
//                     from the previous moments, to |b - S y| / |b| <= tolerance.
//
// Force, eq. (9): F_i = (m_i . grad) B_i at fixed moments, from the total field:
//   - external part: grad B_ext(x_i) m_i (in air curl B = 0, so (m . grad) B = grad(m . B)
//     at fixed m and the gradient matrix may be applied either way round);
//   - mutual part: the exact force between two point dipoles (dipole_pair.h), equal and
//     opposite, = -grad of U = -(mu_0/4pi) [3 (m_i.r)(m_j.r)/r^5 - m_i.m_j/r^3] at fixed
//     moments. For self-consistent linear moments this is the full force: the energy is
//     stationary in the moments, so their change with position adds nothing.
//   Pairs beyond the cutoff are dropped both from the moment solve and from the force.
// Torque: none. A linear isotropic sphere's moment is parallel to the field at its centre
// (m_i = c_i B_i), so m_i x B_i = 0. Between solves (update interval > 1) the moments are
// frozen while the field changes, so m x B is not exactly zero then; it is still not applied,
// being an artefact of the frozen moments (the true moments follow the field instantly).
//
// Update interval k: the moments are re-solved every k steps (and at the first step); the
// forces are computed at every step from the current moments and the current positions.
// With kExternal the moments follow the field at every step (its sample is needed anyway).
//
// Far from the region of interest (far_update_factor > 1: F = far_update_factor x
// update_interval_steps, k = update_interval_steps; the near region set by set_near_region():
// |angle about the z axis, from +x| <= a half-angle). At every F-th step (and whenever the dipole
// list rebuilds or is invalidated) the carriers are classified near or far by their positions then,
// and the pairs of the list split into those with a near end and the far-far ones. Then:
//   - every F steps: the full solve above (all moments), and the far-far pair forces computed
//     at the positions and moments of that step and held, per carrier, until the next such
//     step (the held sum also stands for the far-far pairs that enter the cutoff meanwhile);
//   - every k steps in between: only the near moments are re-solved, the far ones held as
//     fixed sources: conjugate gradients on the principal block S_NN y_N = b_N + K_NF y_F (SPD
//     whenever S is), to the same relative residual on |b_N|, warm-started from the last
//     solution; the linear predictor is not used then (the solution history is mixed);
//   - every step: the external part of eq. (9) for every carrier, and the mutual force of
//     every pair with a near end at the current positions and current moments (true distance,
//     as between solves), applied to both ends (near carriers see the far ones' held moments).
// So the far carriers' moments are up to F steps old, and their mutual forces among
// themselves are those of up to F steps ago at the positions of then. When no carrier is far
// at the classification, the steps are exactly those of the default (bit for bit).
//
// Held dipole forces (force_interval_steps J > 1; multiple time stepping). The field sample and
// the whole eq. (9) force per carrier (external part, mutual pairs, and with the far option the
// held far-far part) are computed at a force-update step and added unchanged, per carrier, at
// the steps until the next one; the moments are then solved only at force-update steps. A
// force update falls at every J-th step after the last one, and also at the first step, at a
// moment solve, when the dipole list must be rebuilt (checked every step), when the carriers'
// indices changed (their ids differ from the moments' ids), and at the next step after
// invalidate_neighbors() (a checkpoint, a resume, the scene's reorder) or positions_changed()
// (recycled carriers). The moments are re-solved at a force update at least K =
// max(update_interval_steps, J) steps after the last solve (a solve between force updates would
// change no force), so with J <= update_interval_steps the solve schedule is today's and the
// forces are updated J times as often; with J > update_interval_steps every force update
// re-solves. With far_update_factor F the far solves fall every F x K steps. Error: a zero-order
// hold of a force whose relative change per step is ~ v_rel dt / d (v_rel the speed of a
// carrier relative to its neighbours, d the diameter), so the held force is off by up to
// ~ (J - 1) v_rel dt / d of itself, half that on average (docs/engine.md, "Held dipole
// forces"). J = 1: every step computes as above (bit for bit the default).
//
// The far field (far_field_interval_steps N > 0, method kMutual, z periodic): the pairs beyond
// the cutoff are not left out. Every N steps (the first at the first step after a solve) the
// field of every carrier and axial image beyond the near sum (far_field.h: far_dipole_field_T,
// at the current positions and the last solve's moments) is averaged over square cells of the
// cross-section and along z and relaxed into a map held in the lab frame (FarFieldMap); at every
// field sample, the map's B and gradient at each carrier are added to the external field's, so
// the moments solve with it (eq. (12)) and eq. (9) gives its force. It stands for the mean far
// field of a brush that is statistically steady in the lab frame: the map's error on the nip
// scene is ~7 % of the moments' relative L2 against every pair, the cutoff's alone 46-67 %
// (docs/accuracy.md, "Against every pair"). The map is in checkpoints.
//
// Failure detection: with method kMutual the fixed-point iteration diverges for dense
// arrangements at large mu_r (a touching hexagonal monolayer perpendicular to the field has a
// mode with eigenvalue -beta S / 8 of the iteration matrix, S ~ 11.03, so plain iteration
// diverges above mu_r ~ 9). Divergence = the residual grew in each of the last 3 iterations
// or exceeds 1e3 times its minimum. Then on_divergence decides: kKrylov solves with CG,
// kUnderRelax retries with damping 0.9 * 2 omega / (1 + g) (g the observed growth factor per
// iteration: the largest damping that still contracts the divergent mode, times 0.9), up to 8
// times, kError throws. The fallback then stays in force for the rest of the run (every later
// solve starts with the Krylov solver or the reduced damping), so a dense bed does not pay for
// the detection at every solve. Any solver that ends without reaching the tolerance throws
// Error(kDiverged) naming the step, the solve size, the largest coupled cluster and the
// residual.
//
// Determinism: OpenMP over particles with fixed row partitions (dipole_coupling.h): results
// are bit-identical for a fixed thread count.
//
// The model keeps the moments as its own state (moments()); ParticleStore::magnetic_moment is
// not written because compute() receives the store as const.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/blocked_sum.h"
#include "core/state_map.h"
#include "forces/force_model.h"
#include "magnetics/dipole_coupling.h"
#include "magnetics/external_field.h"
#include "magnetics/far_field.h"
#include "neighbors/neighbor_list.h"

namespace magbrush {

enum class DipoleMethod { kExternal, kMutual };
enum class DipoleSolver { kFixedPoint, kKrylov };
enum class DivergencePolicy { kKrylov, kUnderRelax, kError };

struct InducedDipoleOptions {
  DipoleMethod method = DipoleMethod::kMutual;
  // mu_r >= 1 (paper: 1e4, beta = 0.9997). mu_r = 1 switches magnetism off.
  double relative_permeability = 1.0e4;
  // Pairs interact when |x_i - x_j| < cutoff_diameters (r_i + r_j); >= 1. Larger is more
  // accurate and costs ~cutoff^3 (see docs/physics.md for the measured error).
  double cutoff_diameters = 3.0;
  // Verlet skin of the dipole neighbour list, in diameters of the largest particle; >= 0.
  // Larger: fewer rebuilds, more listed pairs outside the cutoff (each costs a distance test
  // per solve). 0.2 rebuilds the benchmark bed's list every 40 steps instead of every 11 at
  // 0.1, the fastest there (docs/performance.md).
  double skin_diameters = 0.2;
  DipoleSolver solver = DipoleSolver::kKrylov;
  // Every solve ends with a relative residual |b - S y| / |b| <= tolerance; in (0, 0.5]. The
  // default 1e-3 gives dipole forces within ~2e-3 of an exact solve in a dense bed, 70 times
  // below the cutoff error at 3 diameters (~14%, docs/physics.md), at half the products of S
  // that 1e-4 needs.
  double tolerance = 1.0e-3;
  // When the initial guess fails the tolerance, the solve iterates on to tolerance times this
  // ratio, in (0, 1], so that the next solves of a slowly moving bed start within tolerance and
  // cost one operator product (the residual check). 1 = stop at the tolerance itself.
  double inner_tolerance_ratio = 1.0;
  // Iterations per solve (and per fallback attempt) before Error(kDiverged); >= 1.
  int max_iterations = 500;
  // Fixed-point relaxation factor omega in (0, 1]: y <- y + omega (b - S y); 1 = plain Jacobi.
  double damping = 1.0;
  DivergencePolicy on_divergence = DivergencePolicy::kKrylov;
  // Re-solve the moments every update_interval_steps steps; >= 1.
  int update_interval_steps = 1;
  // Far carriers (see "Far from the region of interest" above): the moments of the carriers
  // outside the near region are re-solved, and their mutual forces among themselves
  // recomputed, every far_update_factor x update_interval_steps steps; >= 1. 1 = off: every
  // carrier's moment re-solved every update_interval_steps (today's behaviour, bit for bit).
  int far_update_factor = 1;
  // Dipole forces (field sample and eq. (9), external and mutual) computed every this many
  // steps and held per carrier in between (see "Held dipole forces" above); in [1, 100].
  // 1 = every step (today's behaviour, bit for bit).
  int force_interval_steps = 1;
  // The near region's margin beyond the scene's window of interest, deg (the nip scene: the
  // nip window /outputs/nip_half_angle_deg plus this); in [0, 180].
  double far_margin_deg = 5.0;
  // The far field (see "The far field" above): every this many steps the field the cutoff
  // leaves out is recomputed from the current moments and relaxed into a lab-frame map; in
  // [0, 1e9], 0 = off (the cutoff alone, today's behaviour, bit for bit).
  int far_field_interval_steps = 0;
  // The map's cells (and the columns of far_field.h), in diameters of the largest carrier.
  double far_field_cell_diameters = 2.0;
  // Each update moves the map this fraction of the way to the new far field; in (0, 1].
  double far_field_relaxation = 0.5;
  // Where the far field is held between updates: kCarriers, each carrier's own B and gradient
  // from the update (far_dipole_field_T's, relaxed like the map's, by id), with the map's for a
  // carrier that has none or has moved more than a cell since (a recycled one); kMap, the
  // lab-frame map (its cells' means of B, interpolated, and the map's gradient for the far
  // force). Against every pair the map's gradient misses 40-80 % of the far force, each
  // carrier's own 1-2 % (docs/accuracy.md).
  enum class FarFieldMode { kMap, kCarriers } far_field_mode = FarFieldMode::kCarriers;
  // Initial guess of a solve: kPrevious = the last solution; kLinear = linear extrapolation
  // from the last two solutions, 2 m_n - m_{n-1} (second-order accurate in the time between
  // solves for smooth motion; falls back to kPrevious when only one solution is known).
  enum class Predictor { kPrevious, kLinear } predictor = Predictor::kPrevious;
  // Krylov only: assemble S as an Eigen sparse matrix instead of the matrix-free operator
  // (slower; kept for the benchmark's comparison).
  bool assemble_matrix = false;

  bool operator==(const InducedDipoleOptions&) const = default;
};

// Throws Error(kInvalidInput) naming the first option out of range and its allowed range.
void validate(const InducedDipoleOptions& options);

struct DipoleSolveStats {
  std::int64_t solves = 0;       // moment solves so far (kMutual)
  std::int64_t iterations = 0;   // operator products S y over all solves (the residual
                                 // check of the guess included)
  std::int64_t divergences = 0;  // fixed-point divergences detected (and recovered)
  int last_iterations = 0;
  double last_residual = 0.0;  // |b - S y| / |b| at the end of the last solve
  double last_damping = 1.0;   // omega of the last fixed-point attempt
  std::string last_solver;     // "fixed_point", "cg", "bicgstab", "external"
  std::size_t last_coupled_pairs = 0;
  double iterations_per_solve() const {
    return solves > 0 ? static_cast<double>(iterations) / static_cast<double>(solves) : 0.0;
  }
};

class InducedDipoleModel final : public ForceModel {
 public:
  // Throws kInvalidInput for bad options or a null field.
  InducedDipoleModel(std::shared_ptr<const ExternalField> field, InducedDipoleOptions options);

  std::string name() const override { return "induced_dipole"; }

  // Updates the moments when due (see the header comment) and adds eq. (9) forces.
  // Throws Error(kDiverged) when a solve fails, Error(kNonFinite) for a non-finite moment.
  void compute(const ParticleStore& p, ForceContext& ctx) override;

  // Magnetic stiffness of two touching spheres: |dF/dr| = 4 F / d for the coaxial attraction
  // F = 3 mu_0 m^2 / (2 pi d^4), with d the smallest diameter and m the largest moment (the
  // current moments once solved; before that the moment in the largest external field at a
  // particle times the infinite-chain amplification 1/(1 - beta zeta(3)/2)). Returns
  // 2 sqrt(m_eff / k) (the velocity-Verlet limit for that stiffness), m_eff = half the
  // smallest mass. External-field gradients add a stiffness ~ c |grad B|^2, smaller by
  // (d / field length scale)^2 ~ 1e-4, which is neglected.
  double critical_time_step(const ParticleStore& p) const override;

  // Moments of the last compute(), A m^2, indexed like the particles.
  const std::vector<Vec3>& moments() const { return moments_; }
  const DipoleSolveStats& stats() const { return stats_; }
  const InducedDipoleOptions& options() const { return options_; }
  double beta() const { return beta_; }
  // Builds of the dipole neighbour list so far (0 with kExternal).
  std::int64_t neighbor_builds() const { return list_ ? list_->builds() : 0; }
  std::int64_t neighbor_patches() const { return list_ ? list_->patches() : 0; }
  // Solves the moments now for the given positions (regardless of the update interval) and
  // stores them; compute() calls it when due. `step` is used in error messages.
  void solve_moments(const ParticleStore& p, const Box& box, std::int64_t step);

  // Checkpoints: save_state() adds everything a later compute() depends on (moments and warm
  // start, solve schedule, fallback state, statistics) to `out` under keys "induced_dipole.*";
  // load_state() restores it and makes the next compute() rebuild the neighbour list (the run
  // that wrote the checkpoint calls invalidate_neighbors() at the same step).
  void save_state(StateMap& out) const;
  void load_state(const StateMap& in);
  void invalidate_neighbors() {
    if (list_) list_->invalidate();
    far_refresh_ = true;
    force_refresh_ = true;
  }
  // Carriers were moved other than by the integrator (the scene's recycle): with
  // force_interval_steps > 1 the next compute() updates the held forces.
  void positions_changed() { force_refresh_ = true; }
  // Force updates so far (force_interval_steps > 1; 0 otherwise: every step computes).
  std::int64_t force_updates() const { return force_updates_; }
  // The near region of far_update_factor: carriers with |atan2(y, x)| <= half_angle_deg
  // (the angle about the z axis through the origin, the magnet roll's axis). Unset: every
  // carrier is near, so the option changes nothing.
  void set_near_region(double half_angle_deg) { near_half_angle_deg_ = half_angle_deg; }
  // Far-option counters: carriers far at the last classification, near-only solves, far updates.
  std::size_t far_carriers() const { return far_count_; }
  // Far-field map updates so far (far_field_interval_steps > 0), and the map.
  std::int64_t far_field_updates() const { return far_field_updates_; }
  const FarFieldMap& far_field_map() const { return far_field_map_; }
  std::int64_t near_solves() const { return near_solves_; }
  std::int64_t far_updates() const { return far_updates_; }

 private:
  struct Attempt {
    bool converged = false;
    bool diverged = false;
    int iterations = 0;
    double residual = 0.0;  // relative, at the end
    double growth = 1.0;    // last residual ratio
  };
  void sample_field(const ParticleStore& p);
  // eq. (12) with B_i = B_ext(x_i) (method kExternal), from sample_.
  void set_external_moments(const ParticleStore& p);
  // Builds the dipole neighbour list on first use, then keeps it up to date; true when built.
  bool update_list(const ParticleStore& p, const Box& box);
  void solve_sampled(const ParticleStore& p, const Box& box, std::int64_t step);
  // One step's moments (when due, every `interval` steps) and forces added to `force`: the body
  // of compute() for force_interval_steps = 1 (interval = update_interval_steps, force =
  // ctx.force), and of a force update otherwise.
  void update_and_add(const ParticleStore& p, const ForceContext& ctx, int interval,
                      std::vector<Vec3>& force);
  // compute() for force_interval_steps > 1: a force update when due, else the held forces.
  void compute_held(const ParticleStore& p, ForceContext& ctx);
  // Adds eq. (9) forces of the current moments at the current positions (sample_ current).
  void add_forces(const ParticleStore& p, const Box& box, std::vector<Vec3>& force);
  Attempt fixed_point(double omega, Eigen::VectorXd& y, double b_norm);
  Attempt krylov(Eigen::VectorXd& y, bool bicgstab);
  // Matrix-free CG of krylov() on S y = b, S applied by apply(x, out) (both 3 n doubles).
  template <class Apply>
  Attempt conjugate_gradient(Eigen::VectorXd& y, const Eigen::VectorXd& b, Apply&& apply);
  // The right-hand side b_ of the current sample.
  void fill_rhs(const ParticleStore& p);
  // moments_[i] = s_i y_i for the carriers i with keep(i), in parallel; throws
  // Error(kNonFinite) naming the first carrier (lowest index) whose moment is not finite.
  template <class Keep>
  void set_moments(const std::vector<double>& scale, std::int64_t step, Keep&& keep);
  bool far_enabled() const {
    return options_.method == DipoleMethod::kMutual && options_.far_update_factor > 1;
  }
  // Classifies the carriers near or far, splits the list's pairs, and computes the held far-far
  // forces at the current positions and moments.
  void refresh_far(const ParticleStore& p, const Box& box);
  // The near moments re-solved with the far ones held (see the header comment).
  void solve_near(const ParticleStore& p, const Box& box, std::int64_t step);
  void add_forces_far(const ParticleStore& p, const Box& box, std::vector<Vec3>& force);
  [[noreturn]] void fail(const std::string& what, const Attempt& a, std::int64_t step) const;

  std::shared_ptr<const ExternalField> field_;
  InducedDipoleOptions options_;
  double beta_;
  std::optional<NeighborList> list_;
  DipoleCoupling coupling_;
  std::vector<FieldSample> sample_;
  std::vector<Vec3> moments_;
  std::vector<std::int64_t> moment_ids_;  // ids the moments belong to (warm start check)
  Eigen::VectorXd b_, y_, r_, sy_, p_;    // scaled right-hand side, unknowns, scratch
  bool sy0_current_ = false;              // sy_ holds S y0 from the geometry sweep, unused yet
  Eigen::VectorXd y_previous_;            // the solution before the last (kLinear predictor)
  Eigen::VectorXd y_last_, y0_;           // scratch: last solution, initial guess
  // The solver's dot products and norms, summed in fixed blocks (independent of the threads).
  BlockedSum sums_;
  bool have_previous_ = false;
  bool geometry_current_ = false;       // coupling_ was built at the current positions
  bool near_geometry_current_ = false;  // near_coupling_ was, over the current near rows
  bool use_krylov_fallback_ = false;    // fixed point diverged earlier: go to Krylov
  double damping_now_ = 1.0;            // fixed-point damping after under-relaxation
  std::int64_t applies_ = 0;            // operator applications in the current solve
  std::vector<Vec3> force_sum_;
  std::int64_t last_solve_step_ = 0;
  bool solved_ = false;
  DipoleSolveStats stats_;
  // far_update_factor (see the header comment):
  double near_half_angle_deg_ = std::numeric_limits<double>::infinity();
  bool far_refresh_ = true;  // classify again at the next compute()
  std::int64_t rows_version_ = 0;
  std::int64_t last_far_step_ = 0;
  std::vector<std::uint8_t> near_;  // per carrier, at the last classification
  std::size_t far_count_ = 0;
  std::vector<std::uint32_t> near_offsets_, near_slots_, far_offsets_, far_slots_;
  DipoleCoupling near_coupling_, far_coupling_;
  std::vector<Vec3> far_force_, near_force_;  // held far-far sums; scratch
  Eigen::VectorXd b_near_;                    // b_ with the far rows zero
  std::int64_t near_solves_ = 0, far_updates_ = 0;
  // far_field_interval_steps (see "The far field"): adds the map to sample_, updating it when due.
  void add_far_field(const ParticleStore& p, const ForceContext& ctx);
  FarFieldMap far_field_map_;
  // kCarriers: each carrier's far field at the last update, its position then, and the ids they
  // belong to (the store's order at the last update or the last remap).
  std::vector<Vec3> carrier_far_, carrier_far_at_;
  std::vector<Mat3> carrier_far_grad_;  // and its gradient (the far force is grad m)
  std::vector<std::int64_t> carrier_far_ids_;
  // Reorders carrier_far_ / carrier_far_at_ to p's order by id (a carrier not found gets no
  // value: its position is set to infinity, so the map's B stands in).
  void follow_carrier_far(const ParticleStore& p);
  std::int64_t last_far_field_step_ = 0;
  std::int64_t far_field_updates_ = 0;
  // force_interval_steps (see "Held dipole forces"):
  std::vector<Vec3> held_force_;  // eq. (9) per carrier at the last force update
  bool force_refresh_ = true;     // update at the next compute()
  std::int64_t last_force_step_ = 0;
  std::int64_t force_updates_ = 0;
};

}  // namespace magbrush
