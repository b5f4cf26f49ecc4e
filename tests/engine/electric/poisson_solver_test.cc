#include "electric/poisson_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.h"
#include "electric/permittivity.h"

namespace magbrush {
namespace poisson_solver_test {

// Concentric cylinders: inner conductor r < a at 0 V, outer conductor r > b at V. With rho = 0
// and uniform eps, Laplace's equation in polar coordinates with no angular dependence gives
// (1/r) d/dr (r dphi/dr) = 0, so phi = A + B ln r; phi(a) = 0, phi(b) = V fix
//   phi(r) = V ln(r/a) / ln(b/a).
struct Annulus {
  double a_m = 1e-3, b_m = 2e-3, v_V = 100.0;
  double exact(double r) const { return v_V * std::log(r / a_m) / std::log(b_m / a_m); }
};

PoissonGeometry concentric_geometry(const Annulus& c, double h) {
  PoissonGeometry g;
  // Off-centre by a fraction of a cell so the circles cut the grid lines irregularly.
  const double cx = 0.37 * h, cy = 0.21 * h;
  g.grid = GridLayout::covering(-c.b_m - 2 * h, c.b_m + 2 * h, -c.b_m - 2 * h, c.b_m + 2 * h, h);
  g.electrodes.push_back({cx, cy, c.a_m, 0.0, true});
  g.electrodes.push_back({cx, cy, c.b_m, c.v_V, false});
  return g;
}

// Max and RMS error of the potential over free cells.
struct Errors {
  double max_V = 0.0, rms_V = 0.0;
};

Errors concentric_errors(const Annulus& c, double h, int* iterations = nullptr) {
  PoissonGeometry geo = concentric_geometry(c, h);
  const double cx = geo.electrodes[0].centre_x_m, cy = geo.electrodes[0].centre_y_m;
  PoissonSolver solver(geo, SolverOptions{.relative_tolerance = 1e-12});
  const SolveStats st = solver.solve(Grid2D(geo.grid, 1.0));
  if (iterations) *iterations = st.iterations;
  Errors e;
  double sum2 = 0.0;
  int n = 0;
  const GridLayout& g = geo.grid;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      if (solver.conductor_of(i, j) >= 0) continue;
      const double r = std::hypot(g.x_m(i) - cx, g.y_m(j) - cy);
      const double err = std::abs(solver.potential()(i, j) - c.exact(r));
      e.max_V = std::max(e.max_V, err);
      sum2 += err * err;
      ++n;
    }
  }
  e.rms_V = std::sqrt(sum2 / n);
  return e;
}

TEST(PoissonSolver, ConcentricCylindersMatchLogarithm) {
  // b - a = 1 mm resolved by 50 cells. The truncation error of the ghost-fluid scheme is
  // O(h^2) with a constant set by phi'' ~ V/(ln 2 a^2) = 1.4e8 V/m^2; h^2 phi'' / 8 ~ 7e-3 V.
  // Measured max error 6.5e-3 V (6.5e-5 of V), rms 1.4e-3 V; allow 1e-4 and 3e-5 of V.
  const Annulus c;
  const Errors e = concentric_errors(c, 20e-6);
  std::printf("concentric, h = 20 um: max error %.3e V, rms %.3e V\n", e.max_V, e.rms_V);
  EXPECT_LT(e.max_V, 1e-4 * c.v_V);
  EXPECT_LT(e.rms_V, 3e-5 * c.v_V);
}

TEST(PoissonSolver, ConcentricCylindersConvergeAtSecondOrder) {
  // Errors on h, h/2, h/4: the observed order log2(e(h)/e(h/2)) of both the max and RMS error
  // must exceed 1.8 (second order; a staircase boundary would give ~1).
  const Annulus c;
  const double h0 = 80e-6;
  Errors e[3];
  for (int k = 0; k < 3; ++k) e[k] = concentric_errors(c, h0 / (1 << k));
  for (int k = 0; k < 2; ++k) {
    const double order_max = std::log2(e[k].max_V / e[k + 1].max_V);
    const double order_rms = std::log2(e[k].rms_V / e[k + 1].rms_V);
    std::printf("h = %g m: max error %.3e V, rms %.3e V; order max %.2f rms %.2f\n", h0 / (1 << k),
                e[k].max_V, e[k].rms_V, order_max, order_rms);
    EXPECT_GT(order_max, 1.8);
    EXPECT_GT(order_rms, 1.8);
  }
}

// Dielectric cylinder (radius a, eps_r) in a uniform applied field E0 along x. Solutions of
// Laplace's equation regular at 0 and tending to -E0 x at infinity:
//   inside:  phi = -B E0 r cos t,      outside: phi = -E0 (r - A a^2 / r) cos t.
// Continuity of phi at r = a: B = 1 - A; continuity of eps dphi/dr: eps_r B = 1 + A. Hence
//   A = (eps_r - 1)/(eps_r + 1),  B = 2/(eps_r + 1):
// the interior field is uniform, E_in = 2 E0 / (eps_r + 1). The outer square's sides carry the
// exact exterior potential, so the only errors are the discretisation and the grid-averaged
// permittivity of the interface cells (area fraction, Maxwell Garnett mixing).
// Largest deviation of E_x from E_in, relative to E_in, over cells with r < 0.6 a; and the
// largest |E_y| relative to E_in.
struct InteriorError {
  double ex_rel = 0.0, ey_rel = 0.0;
};

InteriorError dielectric_cylinder_error(double h) {
  const double a = 1e-3, e0 = 1e5, eps_r = 15.0, half = 3e-3;
  const double amp = (eps_r - 1) / (eps_r + 1);
  const auto outside = [=](double x, double y) {
    return -e0 * x * (1.0 - amp * a * a / (x * x + y * y));
  };
  PoissonGeometry geo;
  geo.grid = GridLayout::covering(-half, half, -half, half, h);
  for (auto& s : geo.sides) s = SideCondition{SideKind::kDirichlet, outside};
  PoissonSolver solver(geo, SolverOptions{.relative_tolerance = 1e-11});
  solver.solve(disc_permittivity(geo.grid, 0.0, 0.0, a, eps_r));
  const Grid2D ex = solver.field_x_V_per_m();
  const Grid2D ey = solver.field_y_V_per_m();
  const GridLayout& g = geo.grid;
  const double expected = 2.0 * e0 / (eps_r + 1.0);
  InteriorError e;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      if (std::hypot(g.x_m(i), g.y_m(j)) > 0.6 * a) continue;
      e.ex_rel = std::max(e.ex_rel, std::abs(ex(i, j) - expected) / expected);
      e.ey_rel = std::max(e.ey_rel, std::abs(ey(i, j)) / expected);
    }
  }
  return e;
}

TEST(PoissonSolver, DielectricCylinderInteriorFieldIsTwoOverEpsPlusOne) {
  // The interface is smeared over one cell (area fraction, Maxwell Garnett mixing), which
  // perturbs the interior field at O(h/a): measured 2.7% at a/h = 20 and 1.4% at a/h = 40 (max
  // over r < 0.6 a; 1.2% at the centre). Tolerance: 2% at a/h = 40, and the error must fall at
  // least 1.6x when h halves (first order).
  const InteriorError coarse = dielectric_cylinder_error(50e-6);
  const InteriorError fine = dielectric_cylinder_error(25e-6);
  std::printf(
      "dielectric cylinder: max |Ex - E_in|/E_in %.3e (a/h = 20), %.3e (a/h = 40); "
      "max |Ey|/E_in %.3e\n",
      coarse.ex_rel, fine.ex_rel, fine.ey_rel);
  EXPECT_LT(fine.ex_rel, 0.02);
  EXPECT_LT(fine.ey_rel, 0.02);
  EXPECT_GT(coarse.ex_rel / fine.ex_rel, 1.6);
}

}  // namespace poisson_solver_test
}  // namespace magbrush
