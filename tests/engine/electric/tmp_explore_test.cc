#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include "electric/permittivity.h"
#include "electric/poisson_solver.h"
namespace magbrush {
TEST(Explore, Cyl) {
  for (MixingRule rule : {MixingRule::kMaxwellGarnett, MixingRule::kLichtenecker, MixingRule::kBruggeman})
  for (double h : {50e-6, 25e-6, 12.5e-6}) {
  const double a = 1e-3, e0 = 1e5, eps_r = 15.0, half = 3e-3;
  const double amp = (eps_r - 1) / (eps_r + 1);
  const auto outside = [=](double x, double y) { return -e0 * x * (1.0 - amp * a * a / (x*x+y*y)); };
  PoissonGeometry geo;
  geo.grid = GridLayout::covering(-half, half, -half, half, h);
  for (auto& s : geo.sides) s = SideCondition{SideKind::kDirichlet, outside};
  PoissonSolver solver(geo, SolverOptions{.relative_tolerance = 1e-11});
  auto st = solver.solve(disc_permittivity(geo.grid, 0.0, 0.0, a, eps_r, rule));
  const Grid2D ex = solver.field_x_V_per_m();
  std::printf("%s h=%g it=%d E(0)=%.6g rel %.3e\n", mixing_rule_name(rule), h, st.iterations, ex.interpolate(0,0), ex.interpolate(0,0)/(2*e0/(eps_r+1))-1);
  }
}
}
