#include "magnetics/induced_dipole.h"

#include <Eigen/IterativeLinearSolvers>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>
#include <unordered_map>

#include "core/error.h"
#include "core/number_text.h"
#include "core/phase_timer.h"
#include "core/units.h"
#include "core/vec_array.h"
#include "magnetics/dipole_operator.h"
#include "magnetics/dipole_pair.h"

namespace magbrush {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kZeta3 = 1.2020569031595942;  // Apery's constant, sum 1/k^3
constexpr std::size_t kSampleChunk = 1024;     // particles per ExternalField::sample_many call
constexpr int kGrowthWindow = 3;               // residual rises in a row that mean divergence
constexpr double kBlowUp = 1.0e3;              // or: residual above this times its minimum
constexpr int kUnderRelaxAttempts = 8;

// eq. (12): beta = (mu_r - 1) / (mu_r + 2).
double beta_of(double mu_r) { return (mu_r - 1.0) / (mu_r + 2.0); }

// (4 pi / mu_0) beta: m = that * r^3 * B, in A m^2 / (m^3 T).
double moment_factor(double beta) { return 4.0 * kPi / kMu0_H_per_m * beta; }

}  // namespace

void validate(const InducedDipoleOptions& o) {
  require_range("dipoles relative_permeability", o.relative_permeability, 1.0, 1.0e12);
  require_range("dipoles cutoff_diameters", o.cutoff_diameters, 1.0, 1.0e6);
  require_range("dipoles skin_diameters", o.skin_diameters, 0.0, 10.0);
  require_positive("dipoles tolerance", o.tolerance);
  require_range("dipoles tolerance", o.tolerance, 0.0, 0.5);
  require_range("dipoles max_iterations", o.max_iterations, 1, 1.0e6);
  require_positive("dipoles damping", o.damping);
  require_range("dipoles damping", o.damping, 0.0, 1.0);
  require_positive("dipoles inner_tolerance_ratio", o.inner_tolerance_ratio);
  require_range("dipoles inner_tolerance_ratio", o.inner_tolerance_ratio, 0.0, 1.0);
  require_range("dipoles update_interval_steps", o.update_interval_steps, 1, 1.0e9);
  require_range("dipoles far_update_factor", o.far_update_factor, 1, 1.0e6);
  require_range("dipoles far_margin_deg", o.far_margin_deg, 0.0, 180.0);
  require_range("dipoles force_interval_steps", o.force_interval_steps, 1, 100);
  require_range("dipoles far_field_interval_steps", o.far_field_interval_steps, 0, 1.0e9);
  require_range("dipoles far_field_cell_diameters", o.far_field_cell_diameters, 0.5, 100.0);
  require_positive("dipoles far_field_relaxation", o.far_field_relaxation);
  require_range("dipoles far_field_relaxation", o.far_field_relaxation, 0.0, 1.0);
}

InducedDipoleModel::InducedDipoleModel(std::shared_ptr<const ExternalField> field,
                                       InducedDipoleOptions options)
    : field_(std::move(field)), options_(options), beta_(0.0) {
  validate(options_);
  if (!field_) {
    throw Error(Code::kInvalidInput, "induced dipoles need an external field (got none)",
                Where{.model = "induced_dipole"});
  }
  beta_ = beta_of(options_.relative_permeability);
  damping_now_ = options_.damping;
}

void InducedDipoleModel::sample_field(const ParticleStore& p) {
  PhaseScope timed(Phase::kFieldSample);
  const std::size_t n = p.size();
  sample_.resize(n);
  const std::size_t chunks = (n + kSampleChunk - 1) / kSampleChunk;
#pragma omp parallel
  {
    std::vector<Vec3> x;
    std::vector<FieldSample> out;
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t lo = c * kSampleChunk;
      const std::size_t hi = std::min(n, lo + kSampleChunk);
      x.assign(p.position.begin() + lo, p.position.begin() + hi);
      field_->sample_many(x, out);
      std::copy(out.begin(), out.end(), sample_.begin() + lo);
    }
  }
}

void InducedDipoleModel::set_external_moments(const ParticleStore& p) {
  const double c = moment_factor(beta_);
  moments_.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    moments_[i] = c * r * r * r * sample_[i].B_T;  // eq. (12) with B_i = B_ext(x_i)
  }
  moment_ids_ = p.id;
}

bool InducedDipoleModel::update_list(const ParticleStore& p, const Box& box) {
  PhaseScope timed(Phase::kDipoleList);
  if (!list_) {
    double r_max = 0.0;
    for (double r : p.radius) r_max = std::max(r_max, r);
    list_.emplace(NeighborSettings{.radius_scale = options_.cutoff_diameters,
                                   .extra_m = 0.0,
                                   .skin_m = options_.skin_diameters * 2.0 * r_max});
  }
  return list_->update(p, box);
}

void InducedDipoleModel::compute(const ParticleStore& p, ForceContext& ctx) {
  if (p.size() == 0) return;
  if (options_.force_interval_steps > 1) return compute_held(p, ctx);
  update_and_add(p, ctx, options_.update_interval_steps, ctx.force);
}

void InducedDipoleModel::compute_held(const ParticleStore& p, ForceContext& ctx) {
  const std::size_t n = p.size();
  const int interval = std::max(options_.update_interval_steps, options_.force_interval_steps);
  const bool mutual = options_.method == DipoleMethod::kMutual;
  const bool due = force_refresh_ || held_force_.size() != n || moment_ids_ != p.id ||
                   ctx.step < last_force_step_ ||
                   ctx.step - last_force_step_ >= options_.force_interval_steps ||
                   (mutual && (!solved_ || ctx.step - last_solve_step_ >= interval)) ||
                   (mutual && list_ && list_->needs_rebuild(p, ctx.box));
  if (!due) {
    PhaseScope timed(Phase::kDipoleForces);
    std::vector<Vec3>& force = ctx.force;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) force[i] += held_force_[i];
    return;
  }
  held_force_.assign(n, Vec3::Zero());
  update_and_add(p, ctx, interval, held_force_);
  {
    PhaseScope timed(Phase::kDipoleForces);
    std::vector<Vec3>& force = ctx.force;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) force[i] += held_force_[i];
  }
  force_refresh_ = false;
  last_force_step_ = ctx.step;
  ++force_updates_;
}

void InducedDipoleModel::update_and_add(const ParticleStore& p, const ForceContext& ctx,
                                        int interval, std::vector<Vec3>& force) {
  geometry_current_ = near_geometry_current_ = false;
  sample_field(p);
  if (options_.far_field_interval_steps > 0 && options_.method == DipoleMethod::kMutual) {
    add_far_field(p, ctx);
  }
  if (options_.method == DipoleMethod::kExternal) {
    set_external_moments(p);
    stats_.last_solver = "external";
  } else {
    const bool same_particles = moment_ids_ == p.id;
    const bool due = !solved_ || !same_particles || ctx.step - last_solve_step_ >= interval ||
                     ctx.step < last_solve_step_;
    const bool rebuilt = update_list(p, ctx.box);
    if (!far_enabled()) {
      if (due) {
        PhaseScope timed(Phase::kDipoleSolverRest);
        solve_sampled(p, ctx.box, ctx.step);
        last_solve_step_ = ctx.step;
      }
    } else {
      const bool far_due =
          due && (!solved_ || !same_particles || ctx.step < last_far_step_ ||
                  ctx.step - last_far_step_ >=
                      static_cast<std::int64_t>(options_.far_update_factor) * interval);
      far_refresh_ = far_refresh_ || rebuilt;
      if (far_due) {
        PhaseScope timed(Phase::kDipoleSolverRest);
        solve_sampled(p, ctx.box, ctx.step);
        last_solve_step_ = last_far_step_ = ctx.step;
        ++far_updates_;
        far_refresh_ = true;
      } else if (due) {
        PhaseScope timed(Phase::kDipoleSolverRest);
        if (far_refresh_) refresh_far(p, ctx.box);
        if (far_count_ > 0) {
          solve_near(p, ctx.box, ctx.step);
        } else {
          solve_sampled(p, ctx.box, ctx.step);
        }
        last_solve_step_ = ctx.step;
      }
      // After the step's solve: the held far-far forces are those of the new moments.
      if (far_refresh_) {
        PhaseScope timed(Phase::kDipoleSolverRest);
        refresh_far(p, ctx.box);
      }
      if (far_count_ > 0) {
        PhaseScope timed(Phase::kDipoleForces);
        return add_forces_far(p, ctx.box, force);
      }
    }
  }
  PhaseScope timed(Phase::kDipoleForces);
  add_forces(p, ctx.box, force);
}

void InducedDipoleModel::add_far_field(const ParticleStore& p, const ForceContext& ctx) {
  const std::size_t n = p.size();
  const std::int64_t interval = options_.far_field_interval_steps;
  // The interval first: the ids' comparison (O(N)) only at steps that are due by it.
  const bool due = (far_field_updates_ == 0 || ctx.step < last_far_field_step_ ||
                    ctx.step - last_far_field_step_ >= interval) &&
                   solved_ && moment_ids_ == p.id;
  if (due) {
    PhaseScope timed(Phase::kDipoleSolverRest);
    if (!ctx.box.periodic[2]) {
      throw Error(Code::kInvalidInput,
                  "dipoles far_field_interval_steps needs a box periodic along z (the axis), "
                  "whose images it sums",
                  Where{.model = "induced_dipole"});
    }
    double r_max = 0.0;
    for (double r : p.radius) r_max = std::max(r_max, r);
    FarFieldOptions fo;
    fo.cutoff_diameters = options_.cutoff_diameters;
    fo.axial_period_m = ctx.box.length().z();
    fo.cell_diameters = options_.far_field_cell_diameters;
    // The fewest columns by pair that hold every near pair (far_field.h).
    fo.stencil_cells = static_cast<int>(
        std::ceil(options_.cutoff_diameters / options_.far_field_cell_diameters - 1e-9));
    if (far_field_map_.empty()) {
      far_field_map_ = FarFieldMap(options_.far_field_cell_diameters * 2.0 * r_max);
    }
    const bool own = options_.far_field_mode == InducedDipoleOptions::FarFieldMode::kCarriers;
    std::vector<Mat3> gradient;
    const std::vector<Vec3> far =
        far_dipole_field_T(p.position, p.radius, moments_, fo, own ? &gradient : nullptr);
    far_field_map_.update(p.position, far, options_.far_field_relaxation);
    if (own) {
      // Each carrier's values relaxed like the map's; a carrier new to them takes them as they are.
      const bool had = !carrier_far_ids_.empty();
      if (had) follow_carrier_far(p);
      carrier_far_.resize(n, Vec3::Zero());
      carrier_far_grad_.resize(n, Mat3::Zero());
      carrier_far_at_.resize(n, Vec3::Constant(std::numeric_limits<double>::infinity()));
      const double r = options_.far_field_relaxation;
      for (std::size_t i = 0; i < n; ++i) {
        const bool old = had && std::isfinite(carrier_far_at_[i].x());
        carrier_far_[i] = old ? Vec3(carrier_far_[i] + r * (far[i] - carrier_far_[i])) : far[i];
        carrier_far_grad_[i] =
            old ? Mat3(carrier_far_grad_[i] + r * (gradient[i] - carrier_far_grad_[i]))
                : gradient[i];
        carrier_far_at_[i] = p.position[i];
      }
      carrier_far_ids_ = p.id;
    }
    last_far_field_step_ = ctx.step;
    ++far_field_updates_;
  }
  if (far_field_map_.empty()) return;
  const bool carriers = !carrier_far_ids_.empty();
  if (carriers) follow_carrier_far(p);
  // A carrier further than a cell from where its value was taken (recycled) reads the map.
  const double moved2 = far_field_map_.cell_m() * far_field_map_.cell_m();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (carriers && (p.position[i] - carrier_far_at_[i]).squaredNorm() <= moved2) {
      sample_[i].B_T += carrier_far_[i];
      sample_[i].grad_B_T_per_m += carrier_far_grad_[i];
    } else {
      const FieldSample f = far_field_map_.read(p.position[i]);
      sample_[i].B_T += f.B_T;
      sample_[i].grad_B_T_per_m += f.grad_B_T_per_m;
    }
  }
}

void InducedDipoleModel::follow_carrier_far(const ParticleStore& p) {
  if (carrier_far_ids_ == p.id) return;
  std::unordered_map<std::int64_t, std::size_t> at;
  at.reserve(carrier_far_ids_.size());
  for (std::size_t j = 0; j < carrier_far_ids_.size(); ++j) at.emplace(carrier_far_ids_[j], j);
  std::vector<Vec3> value(p.size(), Vec3::Zero());
  std::vector<Mat3> grad(p.size(), Mat3::Zero());
  std::vector<Vec3> where(p.size(), Vec3::Constant(std::numeric_limits<double>::infinity()));
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (auto it = at.find(p.id[i]); it != at.end()) {
      value[i] = carrier_far_[it->second];
      grad[i] = carrier_far_grad_[it->second];
      where[i] = carrier_far_at_[it->second];
    }
  }
  carrier_far_ = std::move(value);
  carrier_far_grad_ = std::move(grad);
  carrier_far_at_ = std::move(where);
  carrier_far_ids_ = p.id;
}

void InducedDipoleModel::refresh_far(const ParticleStore& p, const Box& box) {
  const std::size_t n = p.size();
  far_refresh_ = false;
  near_geometry_current_ = false;  // new near rows
  ++rows_version_;
  near_.resize(n);
  std::size_t far = 0;
  std::uint8_t* near = near_.data();
  const Vec3* x = p.position.data();
  const double half_deg = near_half_angle_deg_;
#pragma omp parallel for schedule(static) reduction(+ : far)
  for (std::size_t i = 0; i < n; ++i) {
    near[i] = std::abs(std::atan2(x[i].y(), x[i].x())) * (180.0 / kPi) <= half_deg;
    far += near[i] ? 0 : 1;
  }
  far_count_ = far;
  if (far_count_ == 0) return;
  // The list's slots split by their pairs: a near end, or both far (each row's slots in list
  // order). Counted per row in parallel, the rows' starts, then the copy in parallel.
  const std::uint32_t* off = list_->offsets().data();
  const std::uint32_t* nb = list_->neighbors().data();
  near_offsets_.assign(n + 1, 0);
  far_offsets_.assign(n + 1, 0);
  std::uint32_t* near_off = near_offsets_.data();
  std::uint32_t* far_off = far_offsets_.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t k = 0;
    for (std::uint32_t s = off[i]; s < off[i + 1]; ++s) k += near[i] || near[nb[s]] ? 1 : 0;
    near_off[i + 1] = k;
    far_off[i + 1] = off[i + 1] - off[i] - k;
  }
  for (std::size_t i = 0; i < n; ++i) {
    near_off[i + 1] += near_off[i];
    far_off[i + 1] += far_off[i];
  }
  near_slots_.resize(near_off[n]);
  far_slots_.resize(far_off[n]);
  std::uint32_t* near_slots = near_slots_.data();
  std::uint32_t* far_slots = far_slots_.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t a = near_off[i], b = far_off[i];
    for (std::uint32_t s = off[i]; s < off[i + 1]; ++s) {
      const std::uint32_t j = nb[s];
      if (near[i] || near[j]) {
        near_slots[a++] = j;
      } else {
        far_slots[b++] = j;
      }
    }
  }
  PhaseScope timed(Phase::kDipoleForces);
  far_coupling_.pair_forces_at(p, box, PairRows{&far_offsets_, &far_slots_, rows_version_},
                               options_.cutoff_diameters, moments_, far_force_);
}

void InducedDipoleModel::add_forces_far(const ParticleStore& p, const Box& box,
                                        std::vector<Vec3>& force) {
  // force += G m + (near + far), added in the near forces' sum loop.
  const ForceAdd add{force.data(), sample_.data(), far_force_.data()};
  if (near_geometry_current_) {
    // Right after the near solve at these positions: its pair geometry, the same forces.
    near_coupling_.pair_forces_at_build(moments_, near_force_, &add);
    return;
  }
  near_coupling_.pair_forces_at(p, box, PairRows{&near_offsets_, &near_slots_, rows_version_},
                                options_.cutoff_diameters, moments_, near_force_, &add);
}

void InducedDipoleModel::solve_near(const ParticleStore& p, const Box& box, std::int64_t step) {
  const std::size_t n = p.size();
  fill_rhs(p);
  {
    PhaseScope timed(Phase::kDipoleGeometry);
    near_coupling_.build(p, box, PairRows{&near_offsets_, &near_slots_, rows_version_}, beta_,
                         options_.cutoff_diameters);
    near_geometry_current_ = true;
  }
  // b_near_ = b_ with the far rows zero, and its squared norm.
  b_near_.resize(3 * static_cast<Eigen::Index>(n));
  const double* b = b_.data();
  double* bn = b_near_.data();
  const std::uint8_t* near = near_.data();
  const double b_near2 = sums_.reduce(3 * n, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t k = lo; k < hi; ++k) bn[k] = near[k / 3] ? b[k] : 0.0;
    return block_dot(bn, bn, lo, hi);
  });
  // S_NN restricted to the near rows: the product over the pairs with a near end gives, in the
  // near rows, y_N - K_NN y_N - K_NF y_F; the far rows are set to 0, so that with b_N the
  // residual is that of S_NN y_N = b_N + K_NF y_F and the iterates keep y_F.
  auto apply = [&](const double* x, double* out) {
    near_coupling_.apply(x, out);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!near_[i]) out[3 * i] = out[3 * i + 1] = out[3 * i + 2] = 0.0;
    }
  };
  applies_ = 0;
  sy0_current_ = false;
  Attempt a;
  if (b_near2 == 0.0) {
    a.converged = true;
  } else {
    a = conjugate_gradient(y_, b_near_, apply);
  }
  stats_.last_solver = "cg_near";
  if (!a.converged) {
    fail("cg on the near carriers did not converge within max_iterations = " +
             std::to_string(options_.max_iterations),
         a, step);
  }
  have_previous_ = false;  // the history mixes near and full solves: no linear predictor
  set_moments(near_coupling_.scale(), step, [near](std::size_t i) { return near[i] != 0; });
  ++near_solves_;
  ++stats_.solves;
  stats_.iterations += applies_;
  stats_.last_iterations = static_cast<int>(applies_);
  stats_.last_residual = a.residual;
  stats_.last_coupled_pairs = near_coupling_.coupled_pairs();
}

void InducedDipoleModel::solve_moments(const ParticleStore& p, const Box& box, std::int64_t step) {
  if (p.size() == 0) return;
  sample_field(p);
  if (options_.method == DipoleMethod::kExternal) {
    set_external_moments(p);
    return;
  }
  update_list(p, box);
  solve_sampled(p, box, step);
  last_solve_step_ = step;
}

void InducedDipoleModel::fill_rhs(const ParticleStore& p) {
  const std::size_t n = p.size();
  const double c = moment_factor(beta_);
  b_.resize(3 * n);
  double* b = b_.data();
  const double* r = p.radius.data();
  const FieldSample* sample = sample_.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    // b_i = m0_i / s_i = c r_i^3 B_ext / r_i^{3/2} = c s_i B_ext(x_i), s_i = r_i^{3/2} as in
    // DipoleCoupling::scale()
    const Vec3 bi = c * (r[i] * std::sqrt(r[i])) * sample[i].B_T;
    for (int k = 0; k < 3; ++k) b[3 * i + k] = bi[k];
  }
}

template <class Keep>
void InducedDipoleModel::set_moments(const std::vector<double>& scale, std::int64_t step,
                                     Keep&& keep) {
  const std::size_t n = scale.size();
  moments_.resize(n);
  Vec3* m = moments_.data();
  const double* s = scale.data();
  const double* y = y_.data();
  std::size_t bad = n;  // the lowest index of a non-finite moment
#pragma omp parallel for schedule(static) reduction(min : bad)
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep(i)) continue;
    m[i] = s[i] * Vec3(y[3 * i], y[3 * i + 1], y[3 * i + 2]);
    if (!m[i].allFinite()) bad = std::min(bad, i);
  }
  if (bad < n) {
    throw Error(
        Code::kNonFinite, "induced magnetic moment",
        Where{.step = step, .particle = static_cast<std::int64_t>(bad), .model = "induced_dipole"});
  }
}

void InducedDipoleModel::solve_sampled(const ParticleStore& p, const Box& box, std::int64_t step) {
  const std::size_t n = p.size();
  const bool warm = moment_ids_ == p.id && moments_.size() == n && solved_;
  if (!warm) have_previous_ = false;
  fill_rhs(p);
  // y_ still holds the last solution when warm.
  Eigen::VectorXd& last = y_last_;
  if (warm) {
    last = y_;
    if (options_.predictor == InducedDipoleOptions::Predictor::kLinear && have_previous_) {
      y_ = 2.0 * last - y_previous_;
    }
  } else {
    y_ = b_;
  }
  const double* bv = b_.data();
  const double b_norm = std::sqrt(sums_.reduce(
      3 * n, [bv](std::size_t lo, std::size_t hi) { return block_dot(bv, bv, lo, hi); }));
  applies_ = 0;
  // Every solver starts with S y0 (the residual of the guess): it comes with the pair
  // geometry from the same sweep over the pairs. The assembled-matrix path forms its own.
  sy0_current_ = b_norm != 0.0 && !options_.assemble_matrix;
  if (sy0_current_) {
    PhaseScope timed(Phase::kDipoleGeometry);
    sy_.resize(3 * n);
    coupling_.build_and_apply(p, box, *list_, beta_, options_.cutoff_diameters, y_.data(),
                              sy_.data());
  } else {
    PhaseScope timed(Phase::kDipoleGeometry);
    coupling_.build(p, box, *list_, beta_, options_.cutoff_diameters);
  }
  const std::vector<double>& s = coupling_.scale();
  Attempt a;
  if (b_norm == 0.0) {
    y_.setZero();
    a.converged = true;
    stats_.last_solver = "none";
  } else {
    y0_ = y_;
    const Eigen::VectorXd& y0 = y0_;
    if (options_.solver == DipoleSolver::kFixedPoint && use_krylov_fallback_) {
      a = krylov(y_, false);  // the fixed point diverged at an earlier solve
    } else if (options_.solver == DipoleSolver::kFixedPoint) {
      double omega = damping_now_;
      a = fixed_point(omega, y_, b_norm);
      stats_.last_solver = "fixed_point";
      if (a.diverged) {
        ++stats_.divergences;
        switch (options_.on_divergence) {
          case DivergencePolicy::kError:
            fail("fixed-point iteration diverged (damping " + number_text(omega) + ")", a, step);
          case DivergencePolicy::kUnderRelax:
            for (int t = 0; t < kUnderRelaxAttempts && a.diverged; ++t) {
              // The divergent mode has S-eigenvalue sigma = (1 + g) / omega; the iteration
              // contracts it for omega' < 2 / sigma. Take 0.9 of that.
              omega = 0.9 * 2.0 * omega / (1.0 + std::max(a.growth, 1.0));
              y_ = y0;
              a = fixed_point(omega, y_, b_norm);
            }
            if (a.diverged) {
              fail("fixed-point iteration diverged even under-relaxed (damping " +
                       number_text(omega) + ")",
                   a, step);
            }
            damping_now_ = omega;
            break;
          case DivergencePolicy::kKrylov:
            y_ = y0;
            use_krylov_fallback_ = true;
            a = krylov(y_, false);
            break;
        }
      }
      stats_.last_damping = omega;
      if (!a.converged && !a.diverged && stats_.last_solver == "fixed_point") {
        fail("fixed-point iteration did not converge within max_iterations = " +
                 std::to_string(options_.max_iterations) + " (damping " + number_text(omega) + ")",
             a, step);
      }
    } else {
      a = krylov(y_, false);
    }
    if (!a.converged && (stats_.last_solver == "cg")) {
      y_ = y0;
      a = krylov(y_, true);
    }
    if (!a.converged) {
      fail(stats_.last_solver + " did not converge within max_iterations = " +
               std::to_string(options_.max_iterations),
           a, step);
    }
  }
  if (warm) {
    y_previous_.swap(last);
    have_previous_ = true;
  }
  geometry_current_ = true;
  set_moments(s, step, [](std::size_t) { return true; });
  moment_ids_ = p.id;
  solved_ = true;
  ++stats_.solves;
  stats_.iterations += applies_;
  stats_.last_iterations = static_cast<int>(applies_);
  stats_.last_residual = a.residual;
  stats_.last_coupled_pairs = coupling_.coupled_pairs();
}

InducedDipoleModel::Attempt InducedDipoleModel::fixed_point(double omega, Eigen::VectorXd& y,
                                                            double b_norm) {
  Attempt a;
  sy_.resize(y.size());
  double previous = kInf;
  double minimum = kInf;
  int rises = 0;
  double target = options_.tolerance;
  for (;;) {
    if (sy0_current_) {
      sy0_current_ = false;  // sy_ = S y0, from build_and_apply()
    } else {
      PhaseScope timed(Phase::kDipoleProducts);
      coupling_.apply(y.data(), sy_.data());
    }
    ++applies_;
    ++a.iterations;
    // r = b - S y and |r| (summed in fixed blocks: independent of the thread count).
    r_.resize(y.size());
    double* r = r_.data();
    const double* bv = b_.data();
    const double* q = sy_.data();
    const double res = std::sqrt(sums_.reduce(static_cast<std::size_t>(y.size()),
                                              [&](std::size_t lo, std::size_t hi) {
                                                for (std::size_t k = lo; k < hi; ++k) {
                                                  r[k] = bv[k] - q[k];
                                                }
                                                return block_dot(r, r, lo, hi);
                                              })) /
                       b_norm;
    a.residual = res;
    if (res <= target) {
      a.converged = true;
      return a;
    }
    // The guess fails the tolerance: iterate to the tighter inner tolerance.
    target = options_.tolerance * options_.inner_tolerance_ratio;
    rises = res > previous ? rises + 1 : 0;
    minimum = std::min(minimum, res);
    if (rises >= kGrowthWindow || res > kBlowUp * minimum || !std::isfinite(res)) {
      a.diverged = true;
      a.growth = std::isfinite(res) && previous > 0.0 ? res / previous : 10.0;
      return a;
    }
    if (a.iterations >= options_.max_iterations) return a;
    // y <- y + omega (b - S y): damped Jacobi (the diagonal of S is 1)
    double* yv = y.data();
#pragma omp parallel for schedule(static)
    for (Eigen::Index k = 0; k < y.size(); ++k) yv[k] += omega * r[k];
    previous = res;
  }
}

template <class Apply>
InducedDipoleModel::Attempt InducedDipoleModel::conjugate_gradient(Eigen::VectorXd& y,
                                                                   const Eigen::VectorXd& b,
                                                                   Apply&& apply) {
  // Conjugate gradients on S y = b with the identity preconditioner (= Jacobi, diag S = 1), the
  // iteration of Eigen's ConjugateGradient, but starting from the product S y0 that came with
  // the pair geometry, so that a solve of k iterations costs k + 1 products and k + 1 sweeps
  // over the pairs (the first one shared with the geometry). Stops when |r|^2 < tol^2 |b|^2 on
  // the updated residual r, like Eigen's; a breakdown (p . S p <= 0: S not positive definite,
  // or non-finite) ends the attempt unconverged.
  //
  // The vector updates run in parallel, fused with the dot products that follow them; the dot
  // products are summed in fixed blocks (BlockedSum), so the iterates do not depend on the
  // thread count. Each entry's update is Eigen's expression (y + alpha p, r - alpha q, r + beta
  // p), so only the order of the sums differs from Eigen's.
  Attempt a;
  const Eigen::Index size = y.size();
  const std::size_t m = static_cast<std::size_t>(size);
  sy_.resize(size);
  r_.resize(size);
  p_.resize(size);
  if (sy0_current_) {
    sy0_current_ = false;
  } else {
    PhaseScope timed(Phase::kDipoleProducts);
    apply(y.data(), sy_.data());
  }
  ++applies_;
  double* yv = y.data();
  double* r = r_.data();
  double* pv = p_.data();
  double* q = sy_.data();
  const double* bv = b.data();
  // r = b - S y0, p = r; |b|^2 and |r|^2.
  double b2 = 0.0, r2 = 0.0;
  sums_.reduce2(
      m,
      [&](std::size_t lo, std::size_t hi, double& sb, double& sr) {
        for (std::size_t k = lo; k < hi; ++k) {
          r[k] = bv[k] - q[k];
          pv[k] = r[k];
        }
        sb = block_dot(bv, bv, lo, hi);
        sr = block_dot(r, r, lo, hi);
      },
      b2, r2);
  const double target = options_.tolerance * options_.inner_tolerance_ratio;
  const double threshold = std::max(target * target * b2, std::numeric_limits<double>::min());
  // A guess within the (outer) tolerance needs no iteration.
  const double accept = options_.tolerance * options_.tolerance * b2;
  if (r2 <= accept || r2 < threshold) {
    a.converged = true;
    a.residual = std::sqrt(r2 / b2);
    return a;
  }
  for (int it = 0; it < options_.max_iterations; ++it) {
    {
      PhaseScope timed(Phase::kDipoleProducts);
      apply(pv, q);
    }
    ++applies_;
    ++a.iterations;
    // The iteration's vector work in one parallel region: p . q; y += alpha p, r -= alpha q and
    // |r|^2; p = r + beta p. Every thread gets the same sums, so all take the same branches.
    double pq = 0.0, r2_new = 0.0;
    sums_.prepare(m);
#pragma omp parallel
    {
      unsigned turn = 0;
      const double pq_t = sums_.in_region(
          turn, [pv, q](std::size_t lo, std::size_t hi) { return block_dot(pv, q, lo, hi); });
      double r2_t = 0.0;
      if (pq_t > 0.0 && std::isfinite(pq_t)) {
        const double alpha = r2 / pq_t;
        r2_t = sums_.in_region(turn, [&](std::size_t lo, std::size_t hi) {
          for (std::size_t k = lo; k < hi; ++k) {
            yv[k] += alpha * pv[k];
            r[k] -= alpha * q[k];
          }
          return block_dot(r, r, lo, hi);
        });
        if (!(r2_t < threshold)) {
          const double beta_cg = r2_t / r2;
#pragma omp for schedule(static)
          for (std::size_t k = 0; k < m; ++k) pv[k] = r[k] + beta_cg * pv[k];
        }
      }
#pragma omp master
      {
        pq = pq_t;
        r2_new = r2_t;
      }
    }
    if (!(pq > 0.0) || !std::isfinite(pq)) break;  // breakdown
    a.residual = std::sqrt(r2_new / b2);
    if (r2_new < threshold) {
      a.converged = true;
      return a;
    }
    r2 = r2_new;
  }
  a.residual = std::sqrt(r2 / b2);
  return a;
}

InducedDipoleModel::Attempt InducedDipoleModel::krylov(Eigen::VectorXd& y, bool bicgstab) {
  Attempt a;
  stats_.last_solver = bicgstab ? "bicgstab" : "cg";
  if (!bicgstab && !options_.assemble_matrix) {
    return conjugate_gradient(y, b_,
                              [this](const double* x, double* out) { coupling_.apply(x, out); });
  }
  sy0_current_ = false;
  if (options_.inner_tolerance_ratio < 1.0) {
    // Does the guess already meet the tolerance? One product. (With a ratio of 1 the Krylov
    // solver's own initial residual makes this check.)
    sy_.resize(y.size());
    coupling_.apply(y.data(), sy_.data());
    ++applies_;
    const double res = (b_ - sy_).norm() / b_.norm();
    if (res <= options_.tolerance) {
      a.converged = true;
      a.iterations = 1;
      a.residual = res;
      return a;
    }
  }
  const double target = options_.tolerance * options_.inner_tolerance_ratio;
  auto run = [&](auto& solver, const auto& matrix, bool counted) {
    solver.setTolerance(target);
    solver.setMaxIterations(options_.max_iterations);
    solver.compute(matrix);
    y = solver.solveWithGuess(b_, y).eval();
    a.iterations = static_cast<int>(solver.iterations());
    a.residual = solver.error();
    a.converged = solver.info() == Eigen::Success && a.residual <= target;
    if (counted) return;
    // Assembled matrix: Eigen's iterations() leaves out the final (converging) iteration and
    // the initial residual; BiCGSTAB uses two products per iteration.
    applies_ += (bicgstab ? 2 : 1) * (solver.iterations() + 1) + 1;
  };
  // Eigen's CG or BiCGSTAB on `matrix` (the assembled S, or the matrix-free operator).
  auto solve = [&](const auto& matrix, bool counted) {
    using Matrix = std::decay_t<decltype(matrix)>;
    if (bicgstab) {
      Eigen::BiCGSTAB<Matrix, Eigen::IdentityPreconditioner> solver;
      run(solver, matrix, counted);
    } else {
      Eigen::ConjugateGradient<Matrix, Eigen::Lower | Eigen::Upper, Eigen::IdentityPreconditioner>
          solver;
      run(solver, matrix, counted);
    }
  };
  if (options_.assemble_matrix) {
    solve(coupling_.assemble(), false);
  } else {
    const std::int64_t before = coupling_.applications();
    solve(DipoleOperator(coupling_), true);
    applies_ += coupling_.applications() - before;
  }
  return a;
}

void InducedDipoleModel::fail(const std::string& what, const Attempt& a, std::int64_t step) const {
  std::ostringstream m;
  m << "induced dipoles: " << what << ": relative residual " << number_text(a.residual) << " after "
    << a.iterations << " iterations (tolerance " << number_text(options_.tolerance)
    << "); solve size " << coupling_.size() << " particles, largest coupled cluster "
    << coupling_.largest_cluster() << " particles, " << coupling_.coupled_pairs()
    << " coupled pairs (mu_r " << number_text(options_.relative_permeability) << ", cutoff "
    << number_text(options_.cutoff_diameters) << " diameters)";
  throw Error(Code::kDiverged, m.str(), Where{.step = step, .model = "induced_dipole"});
}

void InducedDipoleModel::add_forces(const ParticleStore& p, const Box& box,
                                    std::vector<Vec3>& force) {
  const std::size_t n = p.size();
  if (options_.method == DipoleMethod::kExternal || !list_) {
    // eq. (9), external part: (m . grad) B = grad B * m (grad_B(a, b) = dB_a / dx_b).
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) force[i] += sample_[i].grad_B_T_per_m * moments_[i];
    return;
  }
  const ForceAdd add{force.data(), sample_.data()};
  if (geometry_current_) {
    // The moments were solved at these positions: reuse the pair geometry of the solve.
    // force += G m + the pair sum, added in the pair forces' sum loop.
    coupling_.pair_forces(moments_, force_sum_, &add);
    return;
  }
  // Frozen moments at the current positions: the mutual part of eq. (9) over the same pair
  // set as the moment solve.
  coupling_.pair_forces_at(p, box, *list_, options_.cutoff_diameters, moments_, force_sum_, &add);
}

double InducedDipoleModel::critical_time_step(const ParticleStore& p) const {
  const std::size_t n = p.size();
  if (n == 0 || beta_ == 0.0) return kInf;
  double r_min = kInf;
  double mass_min = kInf;
  for (std::size_t i = 0; i < n; ++i) {
    r_min = std::min(r_min, p.radius[i]);
    mass_min = std::min(mass_min, p.mass[i]);
  }
  double m_max = 0.0;
  if (moments_.size() == n && moment_ids_ == p.id) {
    for (const Vec3& m : moments_) m_max = std::max(m_max, m.norm());
  } else {
    const double amplification =
        options_.method == DipoleMethod::kMutual ? 1.0 / (1.0 - beta_ * kZeta3 / 2.0) : 1.0;
    const double c = moment_factor(beta_);
    for (std::size_t i = 0; i < n; ++i) {
      const double r = p.radius[i];
      const double m = c * r * r * r * field_->sample(p.position[i]).B_T.norm() * amplification;
      m_max = std::max(m_max, m);
    }
  }
  if (m_max == 0.0) return kInf;
  const double d = 2.0 * r_min;
  const double f = 3.0 * kMu0_H_per_m * m_max * m_max / (2.0 * kPi * std::pow(d, 4));
  const double k = 4.0 * f / d;
  return 2.0 * std::sqrt(0.5 * mass_min / k);
}

void InducedDipoleModel::save_state(StateMap& out) const {
  const std::string k = "induced_dipole.";
  out[k + "moments"] = flatten(moments_);
  out[k + "moment_ids"].assign(moment_ids_.begin(), moment_ids_.end());
  out[k + "y"].assign(y_.data(), y_.data() + y_.size());
  out[k + "y_previous"].assign(y_previous_.data(), y_previous_.data() + y_previous_.size());
  out[k + "flags"] = {static_cast<double>(have_previous_), static_cast<double>(solved_),
                      static_cast<double>(use_krylov_fallback_), damping_now_,
                      static_cast<double>(last_solve_step_)};
  out[k + "stats"] = {static_cast<double>(stats_.solves),
                      static_cast<double>(stats_.iterations),
                      static_cast<double>(stats_.divergences),
                      static_cast<double>(stats_.last_iterations),
                      stats_.last_residual,
                      stats_.last_damping};
  if (options_.force_interval_steps > 1) {
    // The held forces are not saved: invalidate_neighbors(), called by the run that writes the
    // checkpoint at this step as by the one that resumes from it, updates them at the next step.
    out[k + "hold"] = {static_cast<double>(last_force_step_), static_cast<double>(force_updates_)};
  }
  if (far_enabled()) {
    out[k + "far"] = {static_cast<double>(last_far_step_), static_cast<double>(near_solves_),
                      static_cast<double>(far_updates_)};
  }
  if (options_.far_field_interval_steps > 0) {
    out[k + "far_field"] = {static_cast<double>(last_far_field_step_),
                            static_cast<double>(far_field_updates_)};
    out[k + "far_field_map"] = far_field_map_.save();
    if (!carrier_far_ids_.empty()) {
      out[k + "far_field_carriers"] = flatten(carrier_far_);
      std::vector<double>& g = out[k + "far_field_carriers_gradient"];
      g.reserve(9 * carrier_far_grad_.size());
      for (const Mat3& m : carrier_far_grad_) g.insert(g.end(), m.data(), m.data() + 9);
      out[k + "far_field_carriers_at"] = flatten(carrier_far_at_);
      out[k + "far_field_carrier_ids"].assign(carrier_far_ids_.begin(), carrier_far_ids_.end());
    }
  }
}

void InducedDipoleModel::load_state(const StateMap& in) {
  moments_ = unflatten(state_at(in, "induced_dipole.moments"));
  const std::vector<double>& ids = state_at(in, "induced_dipole.moment_ids");
  moment_ids_.assign(ids.begin(), ids.end());
  const std::vector<double>& y = state_at(in, "induced_dipole.y");
  y_ = Eigen::Map<const Eigen::VectorXd>(y.data(), static_cast<Eigen::Index>(y.size()));
  const std::vector<double>& yp = state_at(in, "induced_dipole.y_previous");
  y_previous_ = Eigen::Map<const Eigen::VectorXd>(yp.data(), static_cast<Eigen::Index>(yp.size()));
  const std::vector<double>& f = state_at(in, "induced_dipole.flags");
  const std::vector<double>& st = state_at(in, "induced_dipole.stats");
  if (f.size() != 5 || st.size() != 6) {
    throw Error(Code::kIo, "checkpoint induced_dipole state has the wrong size",
                Where{.model = "induced_dipole"});
  }
  have_previous_ = f[0] != 0.0;
  solved_ = f[1] != 0.0;
  use_krylov_fallback_ = f[2] != 0.0;
  damping_now_ = f[3];
  last_solve_step_ = static_cast<std::int64_t>(f[4]);
  stats_.solves = static_cast<std::int64_t>(st[0]);
  stats_.iterations = static_cast<std::int64_t>(st[1]);
  stats_.divergences = static_cast<std::int64_t>(st[2]);
  stats_.last_iterations = static_cast<int>(st[3]);
  stats_.last_residual = st[4];
  stats_.last_damping = st[5];
  if (auto it = in.find("induced_dipole.far"); it != in.end() && it->second.size() == 3) {
    last_far_step_ = static_cast<std::int64_t>(it->second[0]);
    near_solves_ = static_cast<std::int64_t>(it->second[1]);
    far_updates_ = static_cast<std::int64_t>(it->second[2]);
  }
  if (auto it = in.find("induced_dipole.hold"); it != in.end() && it->second.size() == 2) {
    last_force_step_ = static_cast<std::int64_t>(it->second[0]);
    force_updates_ = static_cast<std::int64_t>(it->second[1]);
  }
  if (auto it = in.find("induced_dipole.far_field"); it != in.end() && it->second.size() == 2) {
    last_far_field_step_ = static_cast<std::int64_t>(it->second[0]);
    far_field_updates_ = static_cast<std::int64_t>(it->second[1]);
    far_field_map_.load(state_at(in, "induced_dipole.far_field_map"));
  }
  carrier_far_.clear();
  carrier_far_grad_.clear();
  carrier_far_at_.clear();
  carrier_far_ids_.clear();
  if (auto it = in.find("induced_dipole.far_field_carrier_ids"); it != in.end()) {
    carrier_far_ = unflatten(state_at(in, "induced_dipole.far_field_carriers"));
    carrier_far_at_ = unflatten(state_at(in, "induced_dipole.far_field_carriers_at"));
    carrier_far_ids_.assign(it->second.begin(), it->second.end());
    const std::vector<double>& g = state_at(in, "induced_dipole.far_field_carriers_gradient");
    carrier_far_grad_.resize(g.size() / 9);
    for (std::size_t i = 0; i < carrier_far_grad_.size(); ++i) {
      carrier_far_grad_[i] = Eigen::Map<const Mat3>(g.data() + 9 * i);
    }
    if (carrier_far_.size() != carrier_far_ids_.size() ||
        carrier_far_grad_.size() != carrier_far_ids_.size() || g.size() % 9 != 0 ||
        carrier_far_at_.size() != carrier_far_ids_.size()) {
      throw Error(Code::kIo, "checkpoint induced_dipole far-field carriers have the wrong size",
                  Where{.model = "induced_dipole"});
    }
  }
  held_force_.clear();
  invalidate_neighbors();
}

}  // namespace magbrush
