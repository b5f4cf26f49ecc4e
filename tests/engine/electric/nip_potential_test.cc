#include "electric/nip_potential.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace {

// Two parallel cylinders outside each other (radii R1, R2, centre distance D), at 0 V and V.
// In bipolar coordinates with foci at xi = +-a on the line of centres (xi measured from the
// foci's midpoint), u = ln(|P - F-| / |P - F+|) is harmonic (a difference of two line-charge
// potentials) and constant on every circle with centre xi_c = a coth(u), radius a / |sinh u|.
// Fitting the two rolls: xi_1 = -x1, xi_2 = x2 with x1 + x2 = D and x1^2 - R1^2 = x2^2 - R2^2 =
// a^2, so x1 = (D^2 + R1^2 - R2^2) / (2D); on roll k, |u| = tau_k = acosh(x_k / R_k). Hence
//   phi = V (u + tau1) / (tau1 + tau2),
// and on the axis between the foci u = ln((a + xi)/(a - xi)), du/dxi = 2a / (a^2 - xi^2):
//   E_x(xi) = -V/(tau1 + tau2) * 2a / (a^2 - xi^2).
struct Bipolar {
  double r1, r2, d, v;
  double x1, x2, a, tau1, tau2;
  Bipolar(double r1_m, double r2_m, double gap_m, double v_V)
      : r1(r1_m), r2(r2_m), d(r1_m + r2_m + gap_m), v(v_V) {
    x1 = (d * d + r1 * r1 - r2 * r2) / (2 * d);
    x2 = d - x1;
    a = std::sqrt(x1 * x1 - r1 * r1);
    tau1 = std::acosh(x1 / r1);
    tau2 = std::acosh(x2 / r2);
  }
  // Lab frame: magnet-roll centre at the origin, so xi = x - x1.
  double potential(double x, double y) const {
    const double xi = x - x1;
    const double u = 0.5 * std::log(((xi + a) * (xi + a) + y * y) / ((xi - a) * (xi - a) + y * y));
    return v * (u + tau1) / (tau1 + tau2);
  }
  double field_x_on_axis(double x) const {
    const double xi = x - x1;
    return -v / (tau1 + tau2) * 2 * a / (a * a - xi * xi);
  }
};

TEST(NipPotential, BipolarHelperPutsRollsOnTheirPotentials) {
  // Guards the analytic reference itself: phi = 0 on the magnet roll, V on the development
  // roll, at several points of each circle (rounding only: 1e-9 V).
  const Bipolar b(10e-3, 8e-3, 0.3e-3, 1000.0);
  for (double t : {0.0, 0.3, 1.0, 2.0, 3.0}) {
    EXPECT_NEAR(b.potential(b.r1 * std::cos(t), b.r1 * std::sin(t)), 0.0, 1e-9);
    EXPECT_NEAR(b.potential(b.d - b.r2 * std::cos(t), b.r2 * std::sin(t)), b.v, 1e-9);
  }
}

TEST(NipPotential, NoCarrierPotentialIsSymmetricAboutTheLineOfCentres) {
  // The nip and the default region are symmetric under y -> -y, and the grid has cell
  // centres at +-y (600 cells over 6 mm); so must be phi, up to the solver's error: the MIC(0)
  // ordering is not symmetric. With a relative residual of 1e-11 the measured asymmetry is
  // 1.4e-6 V (1.4e-9 of the bias; 2e-3 V at the default 1e-8); allow 1e-5 V on the potential and 1e-7 relative on the
  // surface field.
  NipElectricOptions o;
  o.solver.relative_tolerance = 1e-11;
  NipPotential nip(o);
  nip.solve({}, {}, 0.5e-3, 1000.0);
  const GridLayout& g = nip.grid();
  ASSERT_EQ(g.ny % 2, 0);
  double worst = 0.0;
  for (int j = 0; j < g.ny / 2; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      worst = std::max(worst, std::abs(nip.potential()(i, j) - nip.potential()(i, g.ny - 1 - j)));
    }
  }
  std::printf("max asymmetry %.3e V\n", worst);
  EXPECT_LT(worst, 1e-5);
  const auto& ref = nip.reference_field_V_per_m_per_V();
  const auto& theta = nip.arc_angles_rad();
  ASSERT_EQ(theta.size() % 2, 1u);
  const std::size_t mid = theta.size() / 2;
  EXPECT_EQ(theta[mid], 0.0);
  for (std::size_t k = 1; k <= mid; ++k) {
    EXPECT_NEAR(ref[mid + k], ref[mid - k], 1e-7 * ref[mid]);
  }
}

TEST(NipPotential, NipFieldMatchesBipolarSolutionWithExactSides) {
  // Same nip, but the rectangle's sides carry the exact two-cylinder potential, so that the
  // discrete solution approximates the unbounded bipolar solution; only the discretisation
  // error remains (second order; small here because the potential across the nip is nearly
  // linear, which the scheme and the interpolation reproduce exactly). Measured relative
  // errors: 3.6e-6 for the field at the gap centre, 2.2e-6 for the surface field at the nip
  // (one-sided derivative); tolerance 1e-4 for both.
  NipGeometry geo;
  const Bipolar b(geo.magnet_radius_m, geo.development_radius_m, geo.gap_m, 1000.0);
  PoissonGeometry pg = nip_poisson_geometry(geo, b.v);
  for (auto& s : pg.sides) {
    s = SideCondition{SideKind::kDirichlet, [&b](double x, double y) { return b.potential(x, y); }};
  }
  PoissonSolver solver(pg, SolverOptions{.relative_tolerance = 1e-10});
  solver.solve(Grid2D(pg.grid, 1.0));
  const double x_mid = geo.magnet_radius_m + 0.5 * geo.gap_m;
  const double e_mid = solver.field_x_V_per_m().interpolate(x_mid, 0.0);
  const double e_mid_exact = b.field_x_on_axis(x_mid);
  const double e_surf =
      normal_field_on_circle(solver, kDevelopmentRollElectrode, {kPi})[0];
  const double e_surf_exact = -b.field_x_on_axis(b.d - b.r2);  // n = -x on the development roll
  std::printf("gap centre E_x %.6e exact %.6e (rel %.2e); surface E_n %.6e exact %.6e (rel %.2e)\n",
              e_mid, e_mid_exact, e_mid / e_mid_exact - 1, e_surf, e_surf_exact,
              e_surf / e_surf_exact - 1);
  EXPECT_NEAR(e_mid, e_mid_exact, 1e-4 * std::abs(e_mid_exact));
  EXPECT_NEAR(e_surf, e_surf_exact, 1e-4 * std::abs(e_surf_exact));
}

TEST(NipPotential, NipFieldCloseToBipolarSolutionInDefaultRegion) {
  // The default region cuts the plane at y = +-3 mm with zero normal field. Field lines that
  // leave the nip region in the unbounded problem are bent back, but the nip field is set by
  // the local gap, 4.5x narrower than the gap at the cut, and the field at the cut is 4.5x
  // weaker: the measured deviation at the gap centre, 3.5e-6, is the same as with exact sides,
  // so the truncation is negligible there; tolerance 1e-4.
  NipElectricOptions o;
  NipPotential nip(o);
  nip.solve({}, {}, 0.5e-3, 1000.0);
  const NipGeometry& geo = o.geometry;
  const Bipolar b(geo.magnet_radius_m, geo.development_radius_m, geo.gap_m, 1000.0);
  const double x_mid = geo.magnet_radius_m + 0.5 * geo.gap_m;
  const double e_mid = nip.solver().field_x_V_per_m().interpolate(x_mid, 0.0);
  const double e_mid_exact = b.field_x_on_axis(x_mid);
  std::printf("default region: gap centre E_x %.6e exact %.6e (rel %.2e), %zu unknowns\n", e_mid,
              e_mid_exact, e_mid / e_mid_exact - 1, nip.solver().unknown_count());
  EXPECT_NEAR(e_mid, e_mid_exact, 1e-4 * std::abs(e_mid_exact));
}

}  // namespace
}  // namespace magbrush
