#include "electric/nip_potential.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace nip_potential_test {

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
  // 1.4e-6 V (1.4e-9 of the bias; 2e-3 V at the default 1e-8); allow 1e-5 V on the potential and
  // 1e-7 relative on the surface field.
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
  const double e_surf = normal_field_on_circle(solver, kDevelopmentRollElectrode, {kPi})[0];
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

// One layer of touching carriers (radius r) on the magnet sleeve along its arc, |angle| <=
// half_angle, stacked along z with period 2r over the slab.
struct Carriers {
  std::vector<Vec3> centres;
  std::vector<double> radii;
};
Carriers sleeve_layer(const NipGeometry& geo, double r, double slab, double half_angle,
                      double shift_rad = 0.0) {
  Carriers c;
  const double rc = geo.magnet_radius_m + r;  // centres one radius off the sleeve
  const double step = 2 * r / rc;
  for (double t = -half_angle; t <= half_angle; t += step) {
    for (double z = r; z < slab; z += 2 * r) {
      c.centres.emplace_back(rc * std::cos(t + shift_rad), rc * std::sin(t + shift_rad), z);
      c.radii.push_back(r);
    }
  }
  return c;
}

TEST(NipPotential, DielectricCarrierLayerRaisesTheAirGapField) {
  // A dielectric layer of thickness t on one electrode of a gap g puts the layer in series with
  // the remaining air gap: V = E_air (g - t) + E_layer t with eps_eff E_layer = E_air (normal D
  // continuous), so E_air = V / (g - t + t/eps_eff): above V/g for any eps_eff > 1 and below
  // V/(g - t) (the conducting-layer limit). At the nip, g = 0.3 mm, t = 50 um, so the
  // development-roll field must rise by a factor in (1, 1.2); with the layer's mean column
  // fraction (~0.5, eps_eff ~ 3 by Maxwell Garnett) the 1D estimate is 1.13. Tolerance: the
  // enhancement at the nip must lie in (1.05, 1.2).
  NipElectricOptions o;
  NipPotential nip(o);
  const double slab = 0.5e-3;
  const Carriers layer = sleeve_layer(o.geometry, 25e-6, slab, 0.25);
  nip.solve(layer.centres, layer.radii, slab, 1000.0);
  const auto e = nip.surface_normal_field_V_per_m();
  const auto& ref = nip.reference_field_V_per_m_per_V();
  const std::size_t mid = nip.arc_angles_rad().size() / 2;
  const double enhancement = e[mid] / (1000.0 * ref[mid]);
  std::printf("carrier layer: nip field enhancement %.4f\n", enhancement);
  EXPECT_GT(enhancement, 1.05);
  EXPECT_LT(enhancement, 1.2);
}

TEST(NipPotential, PotentialWithRandomCarriersObeysTheMaximumPrinciple) {
  // With rho = 0 the discrete operator is an M-matrix (positive face coefficients, harmonic
  // means of eps >= 1), so every free cell's potential is a weighted mean of its neighbours'
  // and of boundary values: 0 <= phi <= V everywhere, whatever the carriers. Checked for 2000
  // overlapping random carriers, up to the solver tolerance (1e-6 V on 1000 V).
  NipElectricOptions o;
  NipPotential nip(o);
  const NipGeometry& g = o.geometry;
  std::vector<Vec3> c;
  std::uint64_t state = 12345;
  const auto uniform = [&state] {  // SplitMix64, so the test does not depend on <random>
    state += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  while (c.size() < 2000) {
    const double r = g.magnet_radius_m + 25e-6 + 0.4e-3 * uniform();
    const double t = -0.25 + 0.5 * uniform();
    const Vec3 x(r * std::cos(t), r * std::sin(t), 0.5e-3 * uniform());
    if (std::hypot(x.x() - g.development_centre_x_m(), x.y()) > g.development_radius_m + 25e-6) {
      c.push_back(x);
    }
  }
  const SolveStats st = nip.solve(c, std::vector<double>(c.size(), 25e-6), 0.5e-3, 1000.0);
  double lo = 1e300, hi = -1e300;
  for (double v : nip.potential().values()) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  std::printf("random carriers: phi in [%.3e, %.6f] V after %d iterations\n", lo, hi,
              st.iterations);
  EXPECT_GE(lo, -1e-6);
  EXPECT_LE(hi, 1000.0 + 1e-6);
  // And the carriers raise the mean surface field (see DielectricCarrierLayerRaises...).
  const auto e = nip.surface_normal_field_V_per_m();
  const auto& ref = nip.reference_field_V_per_m_per_V();
  double mean_g = 0.0;
  for (std::size_t j = 0; j < e.size(); ++j) mean_g += e[j] / (1000.0 * ref[j]) / e.size();
  EXPECT_GT(mean_g, 1.0);
}

TEST(NipPotential, FluctuationIsZeroWithoutCarriers) {
  // Without carriers E_n(t, s) = V(t) e_ref(s) exactly (linearity), so g = 1 and every spread
  // is zero up to the solver tolerance (relative residual 1e-10 -> ~1e-9); the sample at
  // V = 0 cannot be normalised and is skipped. Tolerance 1e-7.
  NipElectricOptions o;
  o.solver.relative_tolerance = 1e-10;
  NipPotential nip(o);
  std::vector<SurfaceFieldSample> series;
  for (double t_s : {0.0, 20e-6, 50e-6, 90e-6, 140e-6}) {
    nip.solve_at(t_s, {}, {}, 0.5e-3);
    series.push_back(nip.surface_sample(t_s));
  }
  nip.solve({}, {}, 0.5e-3, 0.0);
  series.push_back(nip.surface_sample(1.0));
  const FieldFluctuation f = field_fluctuation(series, nip.reference_field_V_per_m_per_V());
  EXPECT_EQ(f.samples_used, 5u);
  EXPECT_EQ(f.samples_skipped, 1u);
  EXPECT_NEAR(f.mean_enhancement, 1.0, 1e-7);
  EXPECT_LT(f.relative_std, 1e-7);
  EXPECT_LT(f.time_std, 1e-7);
  EXPECT_LT(f.surface_std, 1e-7);
}

TEST(FieldFluctuation, SyntheticSeriesGivesHandComputedSpreads) {
  // Reference e = (1, 2) V/m per V. Two samples, at 10 V and -5 V, with
  //   g(t0) = (1.1, 0.9), g(t1) = (1.3, 0.7):
  // mean 1; all values 1 +- (0.1, 0.1, 0.3, 0.3) -> relative_std = sqrt((0.01*2 + 0.09*2)/4)
  // = sqrt(0.05); per point: means (1.2, 0.8), std over time 0.1 each -> time_std = 0.1;
  // surface_std = std of (1.2, 0.8) = 0.2. A third sample at 0 V is skipped.
  // Exact arithmetic up to rounding: 1e-12.
  const std::vector<double> ref = {1.0, 2.0};
  const std::vector<SurfaceFieldSample> series = {{0.0, 10.0, {10.0 * 1.0 * 1.1, 10.0 * 2.0 * 0.9}},
                                                  {1.0, -5.0, {-5.0 * 1.0 * 1.3, -5.0 * 2.0 * 0.7}},
                                                  {2.0, 0.0, {0.0, 0.0}}};
  const FieldFluctuation f = field_fluctuation(series, ref);
  EXPECT_EQ(f.samples_used, 2u);
  EXPECT_EQ(f.samples_skipped, 1u);
  EXPECT_NEAR(f.mean_enhancement, 1.0, 1e-12);
  EXPECT_NEAR(f.relative_std, std::sqrt(0.05), 1e-12);
  EXPECT_NEAR(f.time_std, 0.1, 1e-12);
  EXPECT_NEAR(f.surface_std, 0.2, 1e-12);
  // Mismatched lengths and a zero reference are refused.
  EXPECT_THROW(field_fluctuation(series, {1.0}), Error);
  EXPECT_THROW(field_fluctuation(series, {1.0, 0.0}), Error);
}

TEST(NipPotential, MovingCarriersMakeTheFieldFluctuate) {
  // A carrier layer that moves along the sleeve between samples changes the field along the
  // surface and in time: the spreads must be clearly non-zero (> 1e-3; the enhancement itself
  // is ~0.1, see above) and the mean enhancement above 1.
  NipElectricOptions o;
  NipPotential nip(o);
  const double slab = 0.5e-3;
  std::vector<SurfaceFieldSample> series;
  int iterations_first = 0, iterations_later = 0;
  for (int k = 0; k < 4; ++k) {
    const double t_s = k * 10e-6;
    const Carriers c = sleeve_layer(o.geometry, 25e-6, slab, 0.05, 0.0123 * k);
    const SolveStats st = nip.solve_at(t_s, c.centres, c.radii, slab);
    (k == 0 ? iterations_first : iterations_later) = st.iterations;
    series.push_back(nip.surface_sample(t_s));
  }
  const FieldFluctuation f = field_fluctuation(series, nip.reference_field_V_per_m_per_V());
  std::printf("moving layer: mean %.4f std %.4f time %.4f surface %.4f; iterations %d then %d\n",
              f.mean_enhancement, f.relative_std, f.time_std, f.surface_std, iterations_first,
              iterations_later);
  EXPECT_GT(f.mean_enhancement, 1.0);
  EXPECT_GT(f.relative_std, 1e-3);
  EXPECT_GT(f.time_std, 1e-3);
  EXPECT_GT(f.surface_std, 1e-3);
}

TEST(NipPotential, WarmStartAfterBiasChangeNeedsNoIterations) {
  // Without carriers a new bias only rescales phi, and the warm start is rescaled with it, so
  // the second solve starts at the solution (relative residual ~1e-8 already).
  NipElectricOptions o;
  NipPotential nip(o);
  nip.solve({}, {}, 0.5e-3, 1000.0);
  const SolveStats st = nip.solve({}, {}, 0.5e-3, -700.0);
  EXPECT_LE(st.iterations, 2);
  EXPECT_FALSE(st.refactored);
}

void expect_invalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected an Error mentioning \"" << needle << "\"";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(NipPotential, BadInputThrowsWithClearMessage) {
  expect_invalid(
      [] {
        NipElectricOptions o;
        o.geometry.spacing_m = 0.0;
        NipPotential nip(o);
      },
      "spacing_m");
  expect_invalid(
      [] {
        NipElectricOptions o;
        o.geometry.spacing_m = -1e-6;
        NipPotential nip(o);
      },
      "spacing_m");
  expect_invalid(
      [] {
        NipElectricOptions o;
        o.carrier_eps_r = 0.5;
        NipPotential nip(o);
      },
      "eps_r");
  expect_invalid(
      [] {
        NipElectricOptions o;
        o.geometry.region = Rectangle{10.2e-3, 11e-3, -1e-3, 1e-3};  // starts inside the gap
        NipPotential nip(o);
      },
      "does not contain the nip gap");
  expect_invalid(
      [] {
        NipElectricOptions o;
        o.geometry.spacing_m = 0.1e-3;  // 3 cells across the gap
        NipPotential nip(o);
      },
      "fewer than 4 cells");
  // eps_r < 1 in the permittivity grid handed to the solver.
  NipElectricOptions o;
  PoissonSolver solver(nip_poisson_geometry(o.geometry, 1.0));
  expect_invalid([&] { solver.solve(Grid2D(solver.grid(), 0.9)); }, "eps_r");
  // Wrong layout.
  expect_invalid([&] { solver.solve(Grid2D(GridLayout::covering(0, 1e-3, 0, 1e-3, 1e-5))); },
                 "layout");
  // Free cells no Dirichlet boundary reaches: a rectangle with Neumann sides and no electrode.
  expect_invalid(
      [] {
        PoissonGeometry g;
        g.grid = GridLayout::covering(0, 1e-3, 0, 1e-3, 1e-4);
        PoissonSolver s(g);
      },
      "not connected");
}

TEST(NipPotential, SolverThatCannotConvergeThrowsDiverged) {
  NipElectricOptions o;
  o.solver.max_iterations = 3;
  try {
    NipPotential nip(o);
    FAIL() << "expected kDiverged";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kDiverged);
    EXPECT_NE(std::string(e.what()).find("3 iterations"), std::string::npos) << e.what();
  }
}

}  // namespace nip_potential_test
}  // namespace magbrush
