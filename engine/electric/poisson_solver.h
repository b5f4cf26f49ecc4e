// PoissonSolver: finite-volume solution of div(eps0 eps_r grad phi) = -rho (Mio et al. 2008,
// eqs (15)-(16), with eps varying in space) on a rectangle of a uniform cell-centred grid, with
//   - Dirichlet conductors bounded by circles (rolls, or an enclosing tube), treated by the
//     symmetric Shortley-Weller / ghost-fluid discretisation (Gibou, Fedkiw, Cheng & Kang 2002,
//     J. Comput. Phys. 176:205): the flux to a conductor uses the exact distance theta*h from
//     the cell centre to the circle along the grid line, so the potential is second-order
//     accurate while the matrix stays symmetric;
//   - on each rectangle side either zero normal field (Neumann) or a given potential (Dirichlet,
//     imposed on the side, half a cell from the centres).
//
// Discretisation: integrate over cell P of side h; the flux through the face to neighbour Q is
// eps_f (phi_P - phi_Q) (the face length h cancels the distance h), where eps_f is the harmonic
// mean 2 eps_P eps_Q / (eps_P + eps_Q) (series resistance across the face; conservative, exact
// for a layered medium). To a conductor at distance theta h the flux is eps_P (phi_P - V)/theta.
// Summed over the four faces this equals rho_P h^2 / eps0. The matrix is symmetric positive
// definite (diagonally dominant, strictly so in rows touching a Dirichlet boundary), so it is
// solved with preconditioned conjugate gradients, warm-started from the previous solution.
//
// Thread safety: none; one solver per thread. Deterministic for a fixed thread count (the only
// parallel part is Eigen's row-wise sparse matrix-vector product).
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "electric/grid2d.h"

namespace magbrush {

struct CircleElectrode {
  double centre_x_m = 0.0;
  double centre_y_m = 0.0;
  double radius_m = 0.0;
  double potential_V = 0.0;
  // true: the conductor fills the disc (a roll); false: it fills the plane outside the circle
  // (an enclosing tube, used for the concentric-cylinder case).
  bool conductor_inside = true;
};

enum class SideKind { kNeumann, kDirichlet };

struct SideCondition {
  SideKind kind = SideKind::kNeumann;
  // For kDirichlet: potential (V) at a point of the side; evaluated once, at face centres,
  // when the solver is built.
  std::function<double(double x_m, double y_m)> potential_V;
};

// Index into PoissonGeometry::sides.
enum SideIndex : int { kSideXMin = 0, kSideXMax = 1, kSideYMin = 2, kSideYMax = 3 };

struct PoissonGeometry {
  GridLayout grid;
  std::vector<CircleElectrode> electrodes;  // a cell belongs to the first one containing it
  std::array<SideCondition, 4> sides;       // default: all Neumann
};

enum class Preconditioner {
  kJacobi,                     // diagonal
  kIncompleteCholesky,         // IC(0), no fill
  kModifiedIncompleteCholesky  // MIC(0): IC(0) with row sums kept; fewest iterations
};

struct SolverOptions {
  double relative_tolerance = 1e-8;  // stop at ||b - A x|| <= tol ||b||
  int max_iterations = 20000;        // kDiverged beyond this
  Preconditioner preconditioner = Preconditioner::kModifiedIncompleteCholesky;
};

struct SolveStats {
  int iterations = 0;
  double relative_residual = 0.0;  // ||b - A x|| / ||b|| at exit
  bool refactored = false;         // eps changed, so the matrix was refilled and refactored
};

class PoissonSolver {
 public:
  // Classifies the cells, measures the distances to the circles and builds the matrix pattern.
  // Throws Error(kInvalidInput) on a bad grid, a bad electrode (radius <= 0, non-finite
  // potential), a Dirichlet side without a potential, no free cell, or free cells that no
  // Dirichlet boundary reaches (their potential would be undefined).
  explicit PoissonSolver(PoissonGeometry geometry, SolverOptions options = {});
  ~PoissonSolver();
  PoissonSolver(PoissonSolver&&) noexcept;
  PoissonSolver& operator=(PoissonSolver&&) noexcept;
  PoissonSolver(const PoissonSolver&) = delete;
  PoissonSolver& operator=(const PoissonSolver&) = delete;

  // Changes electrode k's potential (e.g. the bias V(t)) for the following solves.
  void set_electrode_potential(std::size_t k, double potential_V);
  // Multiplies the warm start (the last solution) by factor: with rho = 0 the potential is
  // linear in the boundary values, so scaling them all by s makes s phi the right guess.
  void scale_warm_start(double factor);
  // The warm start (the unknowns of the last solve, one per free cell), for checkpoints: a
  // run restored with set_warm_start() continues exactly as the run that saved it.
  std::vector<double> warm_start() const;
  // Throws Error(kInvalidInput) when the size differs from the number of free cells.
  void set_warm_start(const std::vector<double>& unknowns);

  // Solves with relative permittivity eps_r (>= 1 in every free cell; same layout as the grid)
  // and charge density rho_C_per_m3 (empty grid = no charge), starting from the previous
  // solution. The matrix is refilled and refactored only when eps_r differs from the last
  // solve. Throws Error(kInvalidInput) on a layout mismatch or eps_r < 1 or non-finite input,
  // Error(kDiverged) when CG has not reached the tolerance after max_iterations.
  SolveStats solve(const Grid2D& eps_r, const Grid2D& rho_C_per_m3 = Grid2D());

  // Potential (V) of the last solve; conductor cells hold their electrode's potential.
  const Grid2D& potential() const { return potential_; }
  // E = -grad phi (V/m) at cell centres from the last solve: central differences, using the
  // boundary distance next to a conductor (three-point, second order) and the boundary
  // condition next to a side; zero inside conductors.
  Grid2D field_x_V_per_m() const;
  Grid2D field_y_V_per_m() const;

  // Electrode index of a cell, or -1 for a free cell.
  int conductor_of(int i, int j) const { return conductor_[grid().index(i, j)]; }
  const GridLayout& grid() const { return geometry_.grid; }
  const PoissonGeometry& geometry() const { return geometry_; }
  std::size_t unknown_count() const;

 private:
  struct Impl;
  Grid2D gradient(int axis) const;
  void assemble(const Grid2D& eps_r);

  PoissonGeometry geometry_;
  SolverOptions options_;
  std::vector<int> conductor_;  // per cell
  Grid2D potential_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magbrush
