#include "electric/permittivity.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace permittivity_test {

// Reference for the closed form: integrate the closed-form y-integral of the chord length,
//   int_{y0}^{y1} 2 sqrt(s^2 - y^2) dy = [y sqrt(s^2 - y^2) + s^2 asin(y/s)] (clipped to |y| <= s),
// over x by the midpoint rule with n points (error O(n^-1.5) at the disc edge, ~1e-8 here).
double column_volume_by_quadrature(double r, double x0, double x1, double y0, double y1, int n) {
  double v = 0.0;
  for (int k = 0; k < n; ++k) {
    const double x = x0 + (k + 0.5) * (x1 - x0) / n;
    const double s2 = r * r - x * x;
    if (s2 <= 0.0) continue;
    const double s = std::sqrt(s2);
    const auto prim = [s, s2](double y) {
      y = std::clamp(y, -s, s);
      return y * std::sqrt(std::max(s2 - y * y, 0.0)) + s2 * std::asin(y / s);
    };
    v += (prim(y1) - prim(y0)) * (x1 - x0) / n;
  }
  return v;
}

TEST(Permittivity, SphereColumnVolumeMatchesQuadrature) {
  // Squares straddling the projected circle in different ways: corner inside, corner outside,
  // one side outside, the whole disc inside. Relative tolerance 1e-6 (the quadrature's error).
  const double r = 25e-6;
  struct Box {
    double x0, x1, y0, y1;
  } boxes[] = {{0, 10e-6, 0, 10e-6},           {15e-6, 25e-6, 15e-6, 25e-6},
               {-5e-6, 5e-6, 20e-6, 30e-6},    {-30e-6, 30e-6, -30e-6, 30e-6},
               {-12e-6, 3e-6, -24e-6, -14e-6}, {20e-6, 30e-6, -5e-6, 5e-6}};
  for (const Box& b : boxes) {
    const double exact = sphere_column_volume_m3(0.0, 0.0, r, b.x0, b.x1, b.y0, b.y1);
    const double quad = column_volume_by_quadrature(r, b.x0, b.x1, b.y0, b.y1, 200000);
    EXPECT_NEAR(exact, quad, 1e-6 * quad + 1e-30) << b.x0 << " " << b.y0;
  }
  // The whole sphere: 4/3 pi r^3 (closed form, rounding only).
  EXPECT_NEAR(sphere_column_volume_m3(1e-6, -2e-6, r, -1e-3, 1e-3, -1e-3, 1e-3),
              4.0 / 3.0 * kPi * r * r * r, 1e-12 * r * r * r);
}

TEST(Permittivity, CarrierFractionsSumToSphereVolumes) {
  // Summed over all cells, fraction * cell volume = total sphere volume, whatever the cut;
  // closed form per cell, so only rounding (relative 1e-12 allowed).
  GridLayout g = GridLayout::covering(0.0, 1e-3, 0.0, 1e-3, 10e-6);
  const std::vector<Vec3> c = {
      {0.2137e-3, 0.3311e-3, 0.1e-3}, {0.5e-3, 0.5e-3, 0.3e-3}, {0.7003e-3, 0.1999e-3, 0.0}};
  const std::vector<double> r = {25e-6, 17.5e-6, 25e-6};
  const double slab = 0.5e-3;
  const Grid2D f = carrier_volume_fraction(g, c, r, slab);
  double total = 0.0;
  for (double v : f.values()) total += v * g.spacing_m * g.spacing_m * slab;
  double expected = 0.0;
  for (double ri : r) expected += 4.0 / 3.0 * kPi * ri * ri * ri;
  EXPECT_NEAR(total, expected, 1e-12 * expected);
  // The column through the centre of a sphere of diameter d holds at most d / L of it.
  double fmax = 0.0;
  for (double v : f.values()) fmax = std::max(fmax, v);
  EXPECT_LE(fmax, 50e-6 / slab);
  EXPECT_GT(fmax, 0.9 * 50e-6 / slab);
}

TEST(Permittivity, MixingRulesHaveTheRightLimitsAndLieWithinWienerBounds) {
  // All rules give 1 at f = 0 and eps_p at f = 1 (1e-12), and lie between the Wiener bounds
  // (series 1/(f/eps_p + 1 - f) and parallel f eps_p + 1 - f), which hold for any geometry.
  // Maxwell Garnett is the Hashin-Shtrikman lower bound and has the Clausius-Mossotti slope
  // d eps/df = 3 (eps_p - 1)/(eps_p + 2) at f = 0 (central difference, 1e-6).
  const double p = 15.0;
  for (MixingRule rule :
       {MixingRule::kMaxwellGarnett, MixingRule::kLichtenecker, MixingRule::kBruggeman}) {
    EXPECT_NEAR(mix_permittivity(0.0, p, rule), 1.0, 1e-12) << mixing_rule_name(rule);
    EXPECT_NEAR(mix_permittivity(1.0, p, rule), p, 1e-12) << mixing_rule_name(rule);
    for (double f = 0.05; f < 1.0; f += 0.05) {
      const double e = mix_permittivity(f, p, rule);
      EXPECT_GE(e, 1.0 / (f / p + 1.0 - f)) << mixing_rule_name(rule) << " f=" << f;
      EXPECT_LE(e, f * p + 1.0 - f) << mixing_rule_name(rule) << " f=" << f;
      EXPECT_GE(e, mix_permittivity(f, p, MixingRule::kMaxwellGarnett) - 1e-12);
    }
    EXPECT_EQ(parse_mixing_rule(mixing_rule_name(rule)), rule);
  }
  const double df = 1e-6;
  const double slope = (mix_permittivity(df, p, MixingRule::kMaxwellGarnett) -
                        mix_permittivity(-df, p, MixingRule::kMaxwellGarnett)) /
                       (2 * df);
  EXPECT_NEAR(slope, 3.0 * (p - 1.0) / (p + 2.0), 1e-6);
}

TEST(Permittivity, BadCarrierInputThrowsNamingTheProblem) {
  GridLayout g = GridLayout::covering(0.0, 1e-3, 0.0, 1e-3, 10e-6);
  const std::vector<Vec3> c = {{0.5e-3, 0.5e-3, 0.0}};
  try {
    carrier_volume_fraction(g, c, {0.3e-3}, 0.5e-3);  // diameter 0.6 mm > slab 0.5 mm
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("slab"), std::string::npos) << e.what();
  }
  EXPECT_THROW(carrier_volume_fraction(g, c, {}, 0.5e-3), Error);         // size mismatch
  EXPECT_THROW(carrier_volume_fraction(g, c, {-1e-6}, 0.5e-3), Error);    // radius
  EXPECT_THROW(carrier_volume_fraction(g, c, {25e-6}, 0.0), Error);       // slab length
  EXPECT_THROW(carrier_permittivity(g, c, {25e-6}, 0.5e-3, 0.5), Error);  // eps_r < 1
  EXPECT_THROW(parse_mixing_rule("average"), Error);
}

TEST(Permittivity, CarrierFractionIsBitIdenticalForAnyThreadCount) {
  // Contributions are computed per carrier in parallel and added in carrier order, so one and
  // two threads must give the same bits.
  GridLayout g = GridLayout::covering(0.0, 1e-3, 0.0, 1e-3, 10e-6);
  std::vector<Vec3> c;
  std::vector<double> r;
  for (int k = 0; k < 400; ++k) {
    // Deterministic scatter with many overlapping columns.
    c.emplace_back(1e-3 * std::fmod(0.6180339887 * k, 1.0), 1e-3 * std::fmod(0.4142135623 * k, 1.0),
                   0.0);
    r.push_back(k % 2 ? 25e-6 : 17.5e-6);
  }
  omp_set_num_threads(1);
  const Grid2D one = carrier_volume_fraction(g, c, r, 0.5e-3);
  omp_set_num_threads(2);
  const Grid2D two = carrier_volume_fraction(g, c, r, 0.5e-3);
  omp_set_num_threads(omp_get_num_procs());
  EXPECT_EQ(one.values(), two.values());
}

}  // namespace permittivity_test
}  // namespace magbrush
