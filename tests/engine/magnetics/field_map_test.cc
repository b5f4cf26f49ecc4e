// The tabulated field (FieldMap) against the closed form it is built from.
#include "magnetics/field_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace field_map_test {

struct NipScene {
  RollGeometry g;
  std::shared_ptr<const MagnetAssembly> src;
  std::vector<Vec3> carriers;  // random points where carriers live
  NipScene() {
    MagnetConfig c = default_magnet_config();
    c.counter_magnet.angle_deg = 5.0;
    src = std::make_shared<MagnetAssembly>(make_magnet_assembly(c, g, true));
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const Vec3 cd = g.development_roll_centre_m();
    while (carriers.size() < 4000) {
      const double r = g.magnet_roll_radius_m + 1e-3 * u(rng);
      const double t = (-25.0 + 50.0 * u(rng)) * kPi / 180.0;
      const Vec3 x(r * std::cos(t), r * std::sin(t), 0);
      if ((x - cd).norm() >= g.development_roll_radius_m) carriers.push_back(x);
    }
  }
  FieldMapGrid grid(double h) const { return annulus_grid(g, 1.2e-3, -30, 30, h); }
};

struct Errors {
  double B = 0, grad = 0;            // maximum relative errors
  double mean_B = 0, mean_grad = 0;  // mean relative errors
};
Errors max_relative_errors(const ExternalField& exact, const ExternalField& map,
                           const std::vector<Vec3>& pts) {
  Errors e;
  for (const Vec3& x : pts) {
    const FieldSample a = exact.sample(x), b = map.sample(x);
    const double eb = (a.B_T - b.B_T).norm() / a.B_T.norm();
    const double eg = (a.grad_B_T_per_m - b.grad_B_T_per_m).norm() / a.grad_B_T_per_m.norm();
    e.B = std::max(e.B, eb);
    e.grad = std::max(e.grad, eg);
    e.mean_B += eb / pts.size();
    e.mean_grad += eg / pts.size();
  }
  return e;
}

TEST(FieldMap, TaylorTableMatchesClosedFormWithinStatedError) {
  // Stated error (field_map.h): nearest singularity d >= 0.6 mm (counter magnet 0.6 mm below
  // the development-roll surface), |w| <= h / sqrt(2) = 35 um at h = 50 um, order n = 4:
  //   B:      (|w| / d)^(n+1)       = (0.059)^5     = 7e-7
  //   grad B: (n+1) (|w| / d)^n     = 5 (0.059)^4   = 6e-5
  // estimates from |f^(k)| ~ k! |f| / d^k; a factor 3 above them as the tolerance.
  const NipScene s;
  const FieldMap map(s.src, s.grid(5e-5), FieldInterpolation::kTaylor, 4);
  const Errors e = max_relative_errors(*s.src, map, s.carriers);
  EXPECT_LT(e.B, 2e-6);
  EXPECT_LT(e.grad, 2e-4);
  EXPECT_GT(e.grad, 1e-9);  // the table really interpolates (not the closed form everywhere)
}

TEST(FieldMap, TaylorErrorFallsWithSpacingAsPredictedPower) {
  // Halving h cuts the error by 2^(n+1) = 32 for B and 2^n = 16 for grad B at order n = 4 in
  // the asymptotic regime h << d. Measured on the mean over 4000 random points (the maximum
  // depends on where the worst points fall in their cells); allow down to 60 % of the ideal.
  const NipScene s;
  const Errors coarse = max_relative_errors(*s.src, FieldMap(s.src, s.grid(1e-4)), s.carriers);
  const Errors fine = max_relative_errors(*s.src, FieldMap(s.src, s.grid(5e-5)), s.carriers);
  EXPECT_GT(coarse.mean_B / fine.mean_B, 0.6 * 32);
  EXPECT_LT(coarse.mean_B / fine.mean_B, 1.4 * 32);
  EXPECT_GT(coarse.mean_grad / fine.mean_grad, 0.6 * 16);
  EXPECT_LT(coarse.mean_grad / fine.mean_grad, 1.4 * 16);
}

TEST(FieldMap, TaylorTableIsMaxwellExactAndSelfConsistent) {
  // The interpolant is analytic, so its grad B is symmetric and traceless exactly and equals
  // the derivative of its own B: a central difference of the map's B inside one cell (step
  // 1 um, away from cell boundaries) matches the map's grad B to the truncation error
  // (h_fd / d)^2 ~ 3e-6 of the gradient scale.
  const NipScene s;
  const FieldMap map(s.src, s.grid(5e-5));
  const double h = map.grid().spacing_m, step = 1e-6;
  for (std::size_t k = 0; k < s.carriers.size(); k += 40) {
    // move the point to a node so that +-step stays in the node's cell
    const Vec3& x0 = s.carriers[k];
    const Vec3 x(map.grid().x_min_m + std::round((x0.x() - map.grid().x_min_m) / h) * h + 3e-6,
                 map.grid().y_min_m + std::round((x0.y() - map.grid().y_min_m) / h) * h - 2e-6, 0);
    const FieldSample m = map.sample(x);
    EXPECT_EQ(m.grad_B_T_per_m(0, 1), m.grad_B_T_per_m(1, 0));
    EXPECT_EQ(m.grad_B_T_per_m.trace(), 0.0);
    Mat3 j = Mat3::Zero();
    for (int b = 0; b < 2; ++b) {
      Vec3 e = Vec3::Zero();
      e[b] = step;
      j.col(b) = (map.sample(x + e).B_T - map.sample(x - e).B_T) / (2 * step);
    }
    EXPECT_LT((j - m.grad_B_T_per_m).norm(),
              1e-5 * (m.grad_B_T_per_m.norm() + m.B_T.norm() / 1e-3));
  }
}

TEST(FieldMap, BilinearTableMatchesClosedFormWithinStatedError) {
  // Bilinear error <= h^2 / 8 (|f_xx| + |f_yy|) with |f''| ~ 2 |f| / d^2: relative
  // h^2 / (2 d^2) = 3.5e-3 for B at h = 50 um, d = 0.6 mm; for grad B (|f'''| ~ 6 |f| / d^3
  // against |f'| ~ |f| / d) 1.5 (h / d)^2 = 1e-2.
  const NipScene s;
  const FieldMap map(s.src, s.grid(5e-5), FieldInterpolation::kBilinear);
  const Errors e = max_relative_errors(*s.src, map, s.carriers);
  EXPECT_LT(e.B, 3.5e-3);
  EXPECT_LT(e.grad, 1e-2);
  const FieldSample m = map.sample(s.carriers[0]);
  EXPECT_EQ(m.grad_B_T_per_m.trace(), 0.0);
}

TEST(FieldMap, OutsideGridAndNearMagnetsUsesClosedForm) {
  const NipScene s;
  const FieldMap map(s.src, s.grid(5e-5));
  for (const Vec3& x : {Vec3(0, 0.0105, 0),           // 90 deg: off the grid
                        Vec3(8.9e-3, 0.0, 0),         // 0.1 mm from N2
                        Vec3(std::nan(""), 0, 0)}) {  // NaN: no crash
    const FieldSample a = s.src->sample(x), b = map.sample(x);
    if (std::isnan(x.x())) continue;
    EXPECT_EQ(a.B_T, b.B_T);
    EXPECT_EQ(a.grad_B_T_per_m, b.grad_B_T_per_m);
  }
  std::vector<FieldSample> out;
  map.sample_many(s.carriers, out);
  ASSERT_EQ(out.size(), s.carriers.size());
  EXPECT_EQ(out[5].B_T, map.sample(s.carriers[5]).B_T);
}

TEST(FieldMap, SectorFieldIsTheMeasuredChoice) {
  // Taylor order 4 at 50 um over the sector: same error bound as TaylorTableMatches... above.
  const NipScene s;
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.angle_deg = 5.0;
  const auto field = make_sector_field(c, s.g, -30, 30, 1.2e-3);
  EXPECT_EQ(field->interpolation(), FieldInterpolation::kTaylor);
  EXPECT_EQ(field->taylor_order(), 4);
  const Errors e = max_relative_errors(*s.src, *field, s.carriers);
  EXPECT_LT(e.B, 2e-6);
  EXPECT_LT(e.grad, 2e-4);
}

TEST(FieldMap, EmptyBoxOrBadSpacingIsRejected) {
  const NipScene s;
  FieldMapGrid g = s.grid(5e-5);
  g.spacing_m = 0;
  EXPECT_THROW(FieldMap(s.src, g), Error);
  g = s.grid(5e-5);
  g.x_max_m = g.x_min_m;
  EXPECT_THROW(FieldMap(s.src, g), Error);
  EXPECT_THROW(FieldMap(s.src, s.grid(5e-5), FieldInterpolation::kTaylor, 9), Error);
}

}  // namespace field_map_test
}  // namespace magbrush
