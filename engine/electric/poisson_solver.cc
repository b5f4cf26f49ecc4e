#include "electric/poisson_solver.h"

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/number_text.h"
#include "core/units.h"

namespace magbrush {

namespace {

// A cell centre closer to a circle than kMinTheta h (along the grid line) is treated as being
// kMinTheta h away: this bounds the diagonal at eps/kMinTheta and moves the boundary by at
// most 1e-3 h, far below the O(h^2) discretisation error.
constexpr double kMinTheta = 1e-3;

enum class LinkKind : unsigned char { kFree, kElectrode, kNeumann, kDirichletSide };

// What lies across one face of a free cell.
struct Link {
  LinkKind kind = LinkKind::kNeumann;
  int target = -1;       // kFree: unknown index; kElectrode: electrode index
  double theta = 1.0;    // distance to the neighbour value in units of h
  double value_V = 0.0;  // kDirichletSide: potential on the side
};

// Directions: 0 = -x, 1 = +x, 2 = -y, 3 = +y.
constexpr int kDi[4] = {-1, 1, 0, 0};
constexpr int kDj[4] = {0, 0, -1, 1};

Where here() { return Where{.model = "electric"}; }

std::string num(double v) { return number_text(v, 6); }

bool inside_conductor(const CircleElectrode& e, double x, double y) {
  const double d2 =
      (x - e.centre_x_m) * (x - e.centre_x_m) + (y - e.centre_y_m) * (y - e.centre_y_m);
  return e.conductor_inside ? d2 < e.radius_m * e.radius_m : d2 > e.radius_m * e.radius_m;
}

// Distance (in units of h) from (px, py) along direction dir to the circle, searched in (0, 1].
double boundary_theta(const CircleElectrode& e, double px, double py, int dir, double h) {
  const bool along_x = dir < 2;
  const double sigma = (dir == 0 || dir == 2) ? -1.0 : 1.0;
  const double along = along_x ? e.centre_x_m - px : e.centre_y_m - py;
  const double across = along_x ? py - e.centre_y_m : px - e.centre_x_m;
  const double w2 = e.radius_m * e.radius_m - across * across;
  double best = 1.0;
  if (w2 >= 0.0) {
    const double w = std::sqrt(w2);
    // Points p + s sigma e_axis on the circle: s = sigma along -+ w.
    for (double s : {sigma * along - w, sigma * along + w}) {
      if (s > 0.0 && s <= h * (1.0 + 1e-12)) best = std::min(best, s / h);
    }
  }
  return std::clamp(best, kMinTheta, 1.0);
}

}  // namespace

struct PoissonSolver::Impl {
  // Column-major: Eigen runs a row-major sparse product on OpenMP threads, which for a grid of
  // this size costs more in fork/join (and far more on a loaded machine) than it saves; the
  // matrix is symmetric, so either storage order holds the same operator.
  using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  std::vector<int> unknown_of;  // per cell, -1 for conductor cells
  std::vector<int> cell_of;     // per unknown
  std::vector<std::array<Link, 4>> links;
  Matrix a;
  Eigen::VectorXd x;
  Eigen::VectorXd b;
  std::vector<double> face_eps;  // per unknown and direction: eps_f, or eps_P/theta to a boundary
  std::vector<double> last_eps;  // eps_r of the last assembly
  // Preconditioner: per unknown its lower (smaller index) and upper free neighbours with -a_uk
  // (index -1 and weight 0 where absent) and the inverse pivots (Jacobi: 1/a_uu).
  struct Coupling {
    int index = -1;
    double minus_a = 0.0;
  };
  std::vector<std::array<Coupling, 2>> lower, upper;
  Eigen::VectorXd inv_pivot;
  bool factored = false;

  void factorize(Preconditioner kind);
  void apply_preconditioner(Preconditioner kind, const Eigen::VectorXd& r,
                            Eigen::VectorXd& z) const;
};

// Incomplete Cholesky without fill, A ~ M = (D + L) D^-1 (D + L^T), with L the strictly lower
// part of A in the natural (cell) ordering, whose lower neighbours of u are its -x and -y
// neighbours. IC(0): d_u = a_uu - sum_k a_uk^2 / d_k over lower neighbours k, so that M and A
// agree on the pattern. Modified IC (Gustafsson 1978) also subtracts the dropped fill-in
// a_uk a_kl / d_k (l > k, l != u) so that M and A have equal row sums, which reduces the
// condition number from O(h^-2) to O(h^-1); the relaxation 0.97 keeps the pivots clear of zero.
void PoissonSolver::Impl::factorize(Preconditioner kind) {
  const int n = static_cast<int>(cell_of.size());
  inv_pivot.resize(n);
  lower.assign(n, {});
  upper.assign(n, {});
  for (int u = 0; u < n; ++u) {
    int nl = 0, nu = 0;
    for (int d = 0; d < 4; ++d) {
      const Link& l = links[u][d];
      if (l.kind != LinkKind::kFree) continue;
      const double minus_a = face_eps[4 * static_cast<std::size_t>(u) + d];
      if (l.target < u) {
        lower[u][nl++] = {l.target, minus_a};
      } else {
        upper[u][nu++] = {l.target, minus_a};
      }
    }
  }
  if (kind == Preconditioner::kJacobi) {
    for (int u = 0; u < n; ++u) {
      double diag = 0.0;
      for (int d = 0; d < 4; ++d) diag += face_eps[4 * static_cast<std::size_t>(u) + d];
      inv_pivot[u] = 1.0 / diag;
    }
    return;
  }
  const double omega = kind == Preconditioner::kModifiedIncompleteCholesky ? 0.97 : 0.0;
  for (int u = 0; u < n; ++u) {
    double d_u = 0.0;
    for (int d = 0; d < 4; ++d) d_u += face_eps[4 * static_cast<std::size_t>(u) + d];
    for (const Coupling& lk : lower[u]) {
      if (lk.index < 0) continue;
      const int k = lk.index;
      const double a_uk = -lk.minus_a;
      double fill = 0.0;  // sum of a_kl over upper neighbours l != u of k
      for (const Coupling& ul : upper[k]) {
        if (ul.index >= 0 && ul.index != u) fill -= ul.minus_a;
      }
      d_u -= a_uk * (a_uk + omega * fill) * inv_pivot[k];
    }
    if (!(d_u > 0.0)) {
      throw Error(Code::kDiverged, "incomplete Cholesky pivot " + num(d_u) + " is not positive",
                  here());
    }
    inv_pivot[u] = 1.0 / d_u;
  }
}

void PoissonSolver::Impl::apply_preconditioner(Preconditioner kind, const Eigen::VectorXd& r,
                                               Eigen::VectorXd& z) const {
  const int n = static_cast<int>(cell_of.size());
  if (kind == Preconditioner::kJacobi) {
    z = r.cwiseProduct(inv_pivot);
    return;
  }
  // (D + L) w = r, forward; then (D + L^T) z = D w, backward. Missing couplings have index -1
  // and weight 0, so they read z[0] times 0 and need no branch.
  for (int u = 0; u < n; ++u) {
    const auto& c = lower[u];
    z[u] = (r[u] + c[0].minus_a * z[std::max(c[0].index, 0)] +
            c[1].minus_a * z[std::max(c[1].index, 0)]) *
           inv_pivot[u];
  }
  for (int u = n - 1; u >= 0; --u) {
    const auto& c = upper[u];
    z[u] +=
        (c[0].minus_a * z[std::max(c[0].index, 0)] + c[1].minus_a * z[std::max(c[1].index, 0)]) *
        inv_pivot[u];
  }
}

PoissonSolver::~PoissonSolver() = default;
PoissonSolver::PoissonSolver(PoissonSolver&&) noexcept = default;
PoissonSolver& PoissonSolver::operator=(PoissonSolver&&) noexcept = default;

PoissonSolver::PoissonSolver(PoissonGeometry geometry, SolverOptions options)
    : geometry_(std::move(geometry)), options_(options), impl_(std::make_unique<Impl>()) {
  const GridLayout& g = geometry_.grid;
  g.validate();
  require_positive("solver relative_tolerance", options_.relative_tolerance);
  require_range("solver max_iterations", options_.max_iterations, 1, 1e9);
  for (std::size_t k = 0; k < geometry_.electrodes.size(); ++k) {
    const CircleElectrode& e = geometry_.electrodes[k];
    const std::string name = "electrode " + std::to_string(k);
    require_positive(name + " radius_m", e.radius_m);
    require_range(name + " potential_V", e.potential_V, -1e12, 1e12);
    require_range(name + " centre_x_m", e.centre_x_m, -1e6, 1e6);
    require_range(name + " centre_y_m", e.centre_y_m, -1e6, 1e6);
  }
  static const char* kSideNames[4] = {"x_min", "x_max", "y_min", "y_max"};
  for (int s = 0; s < 4; ++s) {
    if (geometry_.sides[s].kind == SideKind::kDirichlet && !geometry_.sides[s].potential_V) {
      throw Error(Code::kInvalidInput,
                  std::string("Dirichlet side ") + kSideNames[s] + " has no potential function",
                  here());
    }
  }

  // Classify the cells.
  Impl& m = *impl_;
  conductor_.assign(g.cell_count(), -1);
  m.unknown_of.assign(g.cell_count(), -1);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.index(i, j);
      for (std::size_t k = 0; k < geometry_.electrodes.size(); ++k) {
        if (inside_conductor(geometry_.electrodes[k], g.x_m(i), g.y_m(j))) {
          conductor_[c] = static_cast<int>(k);
          break;
        }
      }
      if (conductor_[c] < 0) {
        m.unknown_of[c] = static_cast<int>(m.cell_of.size());
        m.cell_of.push_back(static_cast<int>(c));
      }
    }
  }
  const int n = static_cast<int>(m.cell_of.size());
  if (n == 0) {
    throw Error(Code::kInvalidInput, "the region has no cell outside the electrodes", here());
  }

  // What lies across each face of each free cell.
  const double h = g.spacing_m;
  m.links.resize(n);
  for (int u = 0; u < n; ++u) {
    const int c = m.cell_of[u];
    const int i = c % g.nx, j = c / g.nx;
    for (int d = 0; d < 4; ++d) {
      Link& l = m.links[u][d];
      const int qi = i + kDi[d], qj = j + kDj[d];
      if (qi < 0 || qi >= g.nx || qj < 0 || qj >= g.ny) {
        const SideCondition& side = geometry_.sides[d];
        if (side.kind == SideKind::kNeumann) {
          l.kind = LinkKind::kNeumann;
        } else {
          l.kind = LinkKind::kDirichletSide;
          l.theta = 0.5;
          l.value_V = side.potential_V(g.x_m(i) + 0.5 * kDi[d] * h, g.y_m(j) + 0.5 * kDj[d] * h);
          require_range(std::string("potential on side ") + kSideNames[d], l.value_V, -1e12, 1e12);
        }
        continue;
      }
      const std::size_t q = g.index(qi, qj);
      if (conductor_[q] >= 0) {
        l.kind = LinkKind::kElectrode;
        l.target = conductor_[q];
        l.theta = boundary_theta(geometry_.electrodes[l.target], g.x_m(i), g.y_m(j), d, h);
      } else {
        l.kind = LinkKind::kFree;
        l.target = m.unknown_of[q];
      }
    }
  }

  // Every free cell must be reached from a Dirichlet boundary, or A is singular there.
  {
    std::vector<char> seen(n, 0);
    std::vector<int> stack;
    for (int u = 0; u < n; ++u) {
      for (const Link& l : m.links[u]) {
        if (l.kind == LinkKind::kElectrode || l.kind == LinkKind::kDirichletSide) {
          seen[u] = 1;
          stack.push_back(u);
          break;
        }
      }
    }
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (const Link& l : m.links[u]) {
        if (l.kind == LinkKind::kFree && !seen[l.target]) {
          seen[l.target] = 1;
          stack.push_back(l.target);
        }
      }
    }
    const auto it = std::find(seen.begin(), seen.end(), 0);
    if (it != seen.end()) {
      const int c = m.cell_of[it - seen.begin()];
      const auto missing = std::count(seen.begin(), seen.end(), 0);
      throw Error(Code::kInvalidInput,
                  std::to_string(missing) +
                      " free cells are not connected to any electrode or Dirichlet side (e.g. "
                      "the cell at x = " +
                      num(g.x_m(c % g.nx)) + " m, y = " + num(g.y_m(c / g.nx)) +
                      " m); their potential is undefined: enlarge the region or add a boundary",
                  here());
    }
  }

  // Matrix pattern: the diagonal and one entry per free neighbour.
  std::vector<Eigen::Triplet<double, int>> t;
  t.reserve(5 * static_cast<std::size_t>(n));
  for (int u = 0; u < n; ++u) {
    t.emplace_back(u, u, 1.0);
    for (const Link& l : m.links[u]) {
      if (l.kind == LinkKind::kFree) t.emplace_back(u, l.target, 0.0);
    }
  }
  m.a.resize(n, n);
  m.a.setFromTriplets(t.begin(), t.end());
  m.a.makeCompressed();
  m.x = Eigen::VectorXd::Zero(n);
  m.b = Eigen::VectorXd::Zero(n);
  m.face_eps.assign(4 * static_cast<std::size_t>(n), 0.0);
  potential_ = Grid2D(g, 0.0);
}

std::size_t PoissonSolver::unknown_count() const { return impl_->cell_of.size(); }

void PoissonSolver::set_electrode_potential(std::size_t k, double potential_V) {
  if (k >= geometry_.electrodes.size()) {
    throw Error(Code::kInvalidInput,
                "electrode index " + std::to_string(k) + " is out of range [0, " +
                    std::to_string(geometry_.electrodes.size()) + ")",
                here());
  }
  require_range("electrode " + std::to_string(k) + " potential_V", potential_V, -1e12, 1e12);
  geometry_.electrodes[k].potential_V = potential_V;
}

void PoissonSolver::scale_warm_start(double factor) {
  require_range("warm start factor", factor, -1e12, 1e12);
  impl_->x *= factor;
}

std::vector<double> PoissonSolver::warm_start() const {
  return std::vector<double>(impl_->x.data(), impl_->x.data() + impl_->x.size());
}

void PoissonSolver::set_warm_start(const std::vector<double>& unknowns) {
  if (static_cast<Eigen::Index>(unknowns.size()) != impl_->x.size()) {
    throw Error(Code::kInvalidInput, "warm start has " + std::to_string(unknowns.size()) +
                                         " values, the grid has " +
                                         std::to_string(impl_->x.size()) + " free cells");
  }
  impl_->x = Eigen::Map<const Eigen::VectorXd>(unknowns.data(), impl_->x.size());
}

void PoissonSolver::assemble(const Grid2D& eps_r) {
  Impl& m = *impl_;
  const int n = static_cast<int>(m.cell_of.size());
  const std::vector<double>& e = eps_r.values();
  for (int u = 0; u < n; ++u) {
    const double ep = e[m.cell_of[u]];
    double diag = 0.0;
    for (int d = 0; d < 4; ++d) {
      const Link& l = m.links[u][d];
      double c = 0.0;
      switch (l.kind) {
        case LinkKind::kFree: {
          const double eq = e[m.cell_of[l.target]];
          c = 2.0 * ep * eq / (ep + eq);  // harmonic mean: series across the face
          break;
        }
        case LinkKind::kElectrode:
        case LinkKind::kDirichletSide:
          c = ep / l.theta;
          break;
        case LinkKind::kNeumann:
          c = 0.0;
          break;
      }
      m.face_eps[4 * static_cast<std::size_t>(u) + d] = c;
      diag += c;
    }
    for (Impl::Matrix::InnerIterator it(m.a, u); it; ++it) {
      if (it.index() == u) {  // symmetric: column u holds the same values as row u
        it.valueRef() = diag;
      } else {
        for (int d = 0; d < 4; ++d) {
          const Link& l = m.links[u][d];
          if (l.kind == LinkKind::kFree && l.target == it.index()) {
            it.valueRef() = -m.face_eps[4 * static_cast<std::size_t>(u) + d];
          }
        }
      }
    }
  }
  m.last_eps = e;
}

SolveStats PoissonSolver::solve(const Grid2D& eps_r, const Grid2D& rho) {
  const GridLayout& g = geometry_.grid;
  if (!(eps_r.layout() == g)) {
    throw Error(Code::kInvalidInput, "permittivity grid layout differs from the solver grid",
                here());
  }
  if (!rho.empty() && !(rho.layout() == g)) {
    throw Error(Code::kInvalidInput, "charge-density grid layout differs from the solver grid",
                here());
  }
  Impl& m = *impl_;
  const int n = static_cast<int>(m.cell_of.size());
  for (int u = 0; u < n; ++u) {
    const double ep = eps_r.values()[m.cell_of[u]];
    if (!(ep >= 1.0) || !std::isfinite(ep)) {
      const int c = m.cell_of[u];
      throw Error(Code::kInvalidInput,
                  "relative permittivity eps_r = " + num(ep) + " at x = " + num(g.x_m(c % g.nx)) +
                      " m, y = " + num(g.y_m(c / g.nx)) + " m is outside [1, inf)",
                  here());
    }
    if (!rho.empty() && !std::isfinite(rho.values()[m.cell_of[u]])) {
      throw Error(Code::kNonFinite, "charge density rho_C_per_m3", here());
    }
  }

  SolveStats stats;
  if (!m.factored || m.last_eps != eps_r.values()) {
    assemble(eps_r);
    m.factorize(options_.preconditioner);
    m.factored = true;
    stats.refactored = true;
  }

  // Right-hand side: boundary values times their coefficients, plus the charge.
  const double h = g.spacing_m;
  for (int u = 0; u < n; ++u) {
    double r = 0.0;
    for (int d = 0; d < 4; ++d) {
      const Link& l = m.links[u][d];
      const double c = m.face_eps[4 * static_cast<std::size_t>(u) + d];
      if (l.kind == LinkKind::kElectrode) r += c * geometry_.electrodes[l.target].potential_V;
      if (l.kind == LinkKind::kDirichletSide) r += c * l.value_V;
    }
    if (!rho.empty()) r += rho.values()[m.cell_of[u]] * h * h / kEps0_F_per_m;
    m.b[u] = r;
  }

  // Preconditioned conjugate gradients (Saad 2003, "Iterative methods for sparse linear
  // systems", algorithm 9.1) from the previous solution.
  const double b_norm = m.b.norm();
  Eigen::VectorXd& x = m.x;
  if (b_norm == 0.0) {
    x.setZero();
  } else {
    Eigen::VectorXd r = m.b - m.a * x;
    Eigen::VectorXd z(n), p(n), ap(n);
    double r_norm = r.norm();
    int it = 0;
    if (r_norm > options_.relative_tolerance * b_norm) {
      m.apply_preconditioner(options_.preconditioner, r, z);
      p = z;
      double rz = r.dot(z);
      while (it < options_.max_iterations) {
        ap.noalias() = m.a * p;
        const double alpha = rz / p.dot(ap);
        x += alpha * p;
        r -= alpha * ap;
        ++it;
        r_norm = r.norm();
        if (!(r_norm > options_.relative_tolerance * b_norm)) break;  // also stops on NaN
        m.apply_preconditioner(options_.preconditioner, r, z);
        const double rz_next = r.dot(z);
        p = z + (rz_next / rz) * p;
        rz = rz_next;
      }
    }
    stats.iterations = it;
    stats.relative_residual = r_norm / b_norm;
    if (!(stats.relative_residual <= options_.relative_tolerance) || !x.allFinite()) {
      x.setZero();  // do not warm-start the next solve from garbage
      throw Error(Code::kDiverged,
                  "conjugate gradients stopped after " + std::to_string(it) +
                      " iterations at relative residual " + num(stats.relative_residual) +
                      " (tolerance " + num(options_.relative_tolerance) + ", max_iterations " +
                      std::to_string(options_.max_iterations) + ")",
                  here());
    }
  }

  for (std::size_t c = 0; c < g.cell_count(); ++c) {
    potential_.values()[c] =
        conductor_[c] >= 0 ? geometry_.electrodes[conductor_[c]].potential_V : m.x[m.unknown_of[c]];
  }
  return stats;
}

Grid2D PoissonSolver::gradient(int axis) const {
  const GridLayout& g = geometry_.grid;
  const Impl& m = *impl_;
  const double h = g.spacing_m;
  Grid2D out(g, 0.0);
  const int n = static_cast<int>(m.cell_of.size());
  for (int u = 0; u < n; ++u) {
    const double p = m.x[u];
    double value[2] = {p, p}, dist[2] = {h, h};
    for (int s = 0; s < 2; ++s) {
      const Link& l = m.links[u][2 * axis + s];
      switch (l.kind) {
        case LinkKind::kFree:
          value[s] = m.x[l.target];
          dist[s] = h;
          break;
        case LinkKind::kElectrode:
          value[s] = geometry_.electrodes[l.target].potential_V;
          dist[s] = l.theta * h;
          break;
        case LinkKind::kDirichletSide:
          value[s] = l.value_V;
          dist[s] = 0.5 * h;
          break;
        case LinkKind::kNeumann:
          value[s] = p;
          dist[s] = h;
          break;  // mirror ghost
      }
    }
    // Three-point derivative on an uneven stencil (exact for quadratics):
    //   f'(0) = [hm^2 (f+ - f0) + hp^2 (f0 - f-)] / (hm hp (hm + hp)).
    const double hm = dist[0], hp = dist[1];
    const double dphi =
        (hm * hm * (value[1] - p) + hp * hp * (p - value[0])) / (hm * hp * (hm + hp));
    out.values()[m.cell_of[u]] = -dphi;
  }
  return out;
}

Grid2D PoissonSolver::field_x_V_per_m() const { return gradient(0); }
Grid2D PoissonSolver::field_y_V_per_m() const { return gradient(1); }

}  // namespace magbrush
