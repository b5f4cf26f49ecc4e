#include "magnetics/induced_dipole.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "core/error.h"
#include "core/lanes.h"
#include "core/units.h"
#include "engine/magnetics/dipole_test_support.h"
#include "magnetics/dipole_pair.h"

namespace magbrush {
namespace induced_dipole_test {

constexpr double kRadius_m = 2.5e-5;  // carriers of 50 um diameter
constexpr double kDensity = 5000.0;   // kg/m^3
constexpr double kField_T = 0.1;
constexpr double kZeta3 = 1.2020569031595942;

double beta_of(double mu_r) { return (mu_r - 1.0) / (mu_r + 2.0); }

// eq. (12) in the external field alone: m0 = (4 pi / mu0) beta r^3 B.
double m0_of(double r, double B, double mu_r = 1e4) {
  return 4.0 * kPi / kMu0_H_per_m * beta_of(mu_r) * r * r * r * B;
}

struct Forces {
  std::vector<Vec3> force;
  std::vector<Vec3> torque;
};

Forces run(InducedDipoleModel& model, const ParticleStore& p, const Box& box,
           std::int64_t step = 0) {
  Forces out{std::vector<Vec3>(p.size(), Vec3::Zero()), std::vector<Vec3>(p.size(), Vec3::Zero())};
  ForceContext ctx{box, 1e-8, step, step * 1e-8, out.force, out.torque};
  model.compute(p, ctx);
  return out;
}

std::shared_ptr<const ExternalField> uniform(const Vec3& B_T) {
  return std::make_shared<UniformField>(B_T);
}

InducedDipoleOptions mutual(DipoleSolver solver, double cutoff, double tol = 1e-12) {
  InducedDipoleOptions o;
  o.method = DipoleMethod::kMutual;
  o.solver = solver;
  o.cutoff_diameters = cutoff;
  o.tolerance = tol;
  return o;
}

// A straight chain of n touching spheres along z.
ParticleStore chain(int n, double r = kRadius_m) {
  ParticleStore p;
  for (int i = 0; i < n; ++i) p.add(Vec3(0, 0, 2.0 * r * i), r, kDensity);
  return p;
}

// Random sequential addition of n non-overlapping spheres in a cube at volume fraction phi.
ParticleStore random_cluster(int n, double phi, std::uint64_t seed) {
  const double side = kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / phi);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, side);
  ParticleStore p;
  while (static_cast<int>(p.size()) < n) {
    const Vec3 x(u(rng), u(rng), u(rng));
    bool free = true;
    for (const Vec3& y : p.position) {
      if ((x - y).squaredNorm() < 4.0 * kRadius_m * kRadius_m) {
        free = false;
        break;
      }
    }
    if (free) p.add(x, kRadius_m, kDensity);
  }
  return p;
}

// The cube of random_cluster(n, phi), periodic in x and z (a periodic face crossed by pairs).
Box periodic_box_of_cluster(int n, double phi) {
  Box box;
  box.lo = Vec3(0, 0, 0);
  box.hi = Vec3::Constant(kRadius_m * std::cbrt(n * 4.0 / 3.0 * kPi / phi));
  box.periodic = {true, false, true};
  return box;
}

using dipole_test_support::relative_difference;

const Box kOpenBox{};

// Two touching equal spheres on the field axis: by symmetry m_1 = m_2 = m along B, and each
// sees the other's axial field 2 k m / d^3 (eq. (11)), so eq. (12) gives
//   m = m0 + beta r^3 (2 / d^3) m  =>  m = m0 / (1 - beta/4)    (d = 2r),
// and the pair attracts with F = 3 mu0 m^2 / (2 pi d^4). Solve tolerance 1e-12 relative with a
// condition number (1 + beta/4)/(1 - beta/4) ~ 1.7: the moments are good to ~1e-11.
TEST(InducedDipole, TouchingPairAlongFieldMatchesClosedForm) {
  for (DipoleSolver solver : {DipoleSolver::kFixedPoint, DipoleSolver::kKrylov}) {
    ParticleStore p = chain(2);
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), mutual(solver, 3.0));
    const Forces f = run(model, p, kOpenBox);
    const double beta = beta_of(1e4);
    const double m = m0_of(kRadius_m, kField_T) / (1.0 - beta / 4.0);
    const double d = 2.0 * kRadius_m;
    const double force_N = 3.0 * kMu0_H_per_m * m * m / (2.0 * kPi * std::pow(d, 4));
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(model.moments()[i].z(), m, 1e-10 * m);
      EXPECT_NEAR(model.moments()[i].head<2>().norm(), 0.0, 1e-14 * m);
      EXPECT_EQ(f.torque[i], Vec3::Zero());  // m parallel to B: no magnetic torque
    }
    EXPECT_NEAR(f.force[0].z(), force_N, 1e-9 * force_N);  // sphere 0 is pulled up to 1
    EXPECT_NEAR(f.force[1].z(), -force_N, 1e-9 * force_N);
  }
}

// Unequal touching spheres on the axis (radii r1, r2, d = r1 + r2): eq. (12) is the 2x2 system
//   m1 = m01 + a1 m2,  m2 = m02 + a2 m1,  a_i = 2 beta r_i^3 / d^3,
// so m1 = (m01 + a1 m02) / (1 - a1 a2), m2 = (m02 + a2 m01) / (1 - a1 a2). This checks the
// r^{3/2} symmetrisation of the Krylov solve.
TEST(InducedDipole, UnequalTouchingPairMatchesHandSolvedSystem) {
  const double r1 = 2.5e-5, r2 = 1.5e-5, d = r1 + r2;
  for (DipoleSolver solver : {DipoleSolver::kFixedPoint, DipoleSolver::kKrylov}) {
    ParticleStore p;
    p.add(Vec3(0, 0, 0), r1, kDensity);
    p.add(Vec3(0, 0, d), r2, kDensity);
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), mutual(solver, 3.0));
    const Forces f = run(model, p, kOpenBox);
    const double beta = beta_of(1e4);
    const double a1 = 2.0 * beta * std::pow(r1 / d, 3), a2 = 2.0 * beta * std::pow(r2 / d, 3);
    const double m01 = m0_of(r1, kField_T), m02 = m0_of(r2, kField_T);
    const double m1 = (m01 + a1 * m02) / (1.0 - a1 * a2);
    const double m2 = (m02 + a2 * m01) / (1.0 - a1 * a2);
    EXPECT_NEAR(model.moments()[0].z(), m1, 1e-10 * m1);
    EXPECT_NEAR(model.moments()[1].z(), m2, 1e-10 * m2);
    const double force_N = 6.0 * kMu0Over4Pi * m1 * m2 / std::pow(d, 4);  // coaxial attraction
    EXPECT_NEAR(f.force[0].z(), force_N, 1e-9 * force_N);
    EXPECT_NEAR(f.force[1].z(), -force_N, 1e-9 * force_N);
  }
}

// Side by side across the field: each sees -k m / d^3, so m = m0 / (1 + beta/8), and they
// repel with F = 3 k m^2 / d^4 (dipole_pair.h).
TEST(InducedDipole, TouchingPairAcrossFieldMatchesClosedForm) {
  ParticleStore p;
  p.add(Vec3(0, 0, 0), kRadius_m, kDensity);
  p.add(Vec3(2.0 * kRadius_m, 0, 0), kRadius_m, kDensity);
  InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), mutual(DipoleSolver::kKrylov, 3.0));
  const Forces f = run(model, p, kOpenBox);
  const double m = m0_of(kRadius_m, kField_T) / (1.0 + beta_of(1e4) / 8.0);
  const double force_N = 3.0 * kMu0Over4Pi * m * m / std::pow(2.0 * kRadius_m, 4);
  EXPECT_NEAR(model.moments()[0].z(), m, 1e-10 * m);
  EXPECT_NEAR(f.force[0].x(), -force_N, 1e-9 * force_N);
  EXPECT_NEAR(f.force[1].x(), force_N, 1e-9 * force_N);
}

// A chain of n touching spheres along the field with all pairs coupled. In the infinite chain
// every sphere sees sum_{k != 0} 2 k_m m / (2 r |k|)^3 = beta^-1 (beta zeta(3) / 2) m / r^3...,
// i.e. m = m0 + (beta zeta(3) / 2) m, so the amplification is A = 1 / (1 - beta zeta(3) / 2)
// = 2.5047 at mu_r = 1e4. The central sphere of a finite chain misses the tail beyond n/2
// (sum_{k > K} 1/k^3 < 1/(2 K^2)) and its neighbours are slightly below A; for n = 201 the
// deficit is below 1e-3 relative (tail: A (beta/2)(1/(2 100^2)) / (1 - beta zeta(3)/2) ~ 1e-4,
// plus the end spheres' deficit weighted by 1/k^3 from far away).
TEST(InducedDipole, ChainAmplificationRisesTowardsInfiniteChainLimit) {
  const double beta = beta_of(1e4);
  const double limit = 1.0 / (1.0 - beta * kZeta3 / 2.0);
  EXPECT_NEAR(limit, 2.505, 1e-3);
  double previous = 1.0;
  const int sizes[] = {2, 3, 5, 9, 17, 33, 65, 201};
  for (int n : sizes) {
    ParticleStore p = chain(n);
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)),
                             mutual(DipoleSolver::kKrylov, n + 1.0, 1e-12));
    run(model, p, kOpenBox);
    const double centre = model.moments()[n / 2].z() / m0_of(kRadius_m, kField_T);
    std::printf("chain n=%d centre amplification %.6f (limit %.6f)\n", n, centre, limit);
    EXPECT_GT(centre, previous) << "n = " << n;
    EXPECT_LT(centre, limit) << "n = " << n;
    previous = centre;
  }
  EXPECT_NEAR(previous, limit, 1e-3 * limit);
}

TEST(InducedDipole, MutualForcesObeyNewtonsThirdLaw) {
  // Each pair is computed once and applied as +F and -F, so the total mutual force vanishes up
  // to the round-off of summing ~N forces per component: |sum F| <= 1e-13 sum |F|.
  ParticleStore p = random_cluster(300, 0.25, 3);
  InducedDipoleModel model(uniform(Vec3(0.02, 0.0, kField_T)),
                           mutual(DipoleSolver::kKrylov, 3.0, 1e-8));
  const Forces f = run(model, p, kOpenBox);
  Vec3 total = Vec3::Zero();
  double scale = 0.0;
  for (const Vec3& fi : f.force) {
    total += fi;
    scale += fi.norm();
  }
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(total.norm(), 1e-13 * scale);
}

// The plain fixed-point iteration on a touching hexagonal monolayer perpendicular to the field:
// the uniform mode (the one the uniform field drives) has iteration eigenvalue -beta S_c / 8,
// S_c = sum over lattice vectors within the cutoff of (d/|R|)^3 (8.78 at 3.2 diameters), so
// |factor| = 1.10 > 1: the iteration must diverge and stop with the step and cluster size.
struct HexLayer {
  ParticleStore p;
  Box box;
  double lattice_sum = 0.0;  // S_c within `cutoff` diameters
};

HexLayer hex_layer(double cutoff) {
  HexLayer h;
  const int nx = 8, ny = 8;
  const double a = 2.0 * kRadius_m;
  const double row = a * std::sqrt(3.0) / 2.0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      h.p.add(Vec3(a * (i + 0.5 * (j % 2)), row * j, 0.0), kRadius_m, kDensity);
    }
  }
  h.box.lo = Vec3(0, 0, -1e-3);
  h.box.hi = Vec3(nx * a, ny * row, 1e-3);
  h.box.periodic = {true, true, false};
  for (int j = -10; j <= 10; ++j) {
    for (int i = -10; i <= 10; ++i) {
      const double x = i + 0.5 * j, y = j * std::sqrt(3.0) / 2.0;
      const double dist = std::hypot(x, y);
      if (dist > 0.0 && dist < cutoff) h.lattice_sum += 1.0 / (dist * dist * dist);
    }
  }
  return h;
}

TEST(InducedDipole, HexMonolayerAcrossFieldDivergesUnderPlainIteration) {
  HexLayer h = hex_layer(3.2);
  InducedDipoleOptions o = mutual(DipoleSolver::kFixedPoint, 3.2, 1e-10);
  o.on_divergence = DivergencePolicy::kError;
  InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), o);
  EXPECT_GT(beta_of(1e4) * h.lattice_sum / 8.0, 1.0);
  try {
    run(model, h.p, h.box, 42);
    FAIL() << "plain iteration converged on the monolayer";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kDiverged);
    EXPECT_EQ(e.where().step, 42);
    const std::string what = e.what();
    std::printf("%s\n", what.c_str());
    EXPECT_NE(what.find("largest coupled cluster 64 particles"), std::string::npos) << what;
    EXPECT_NE(what.find("diverged"), std::string::npos) << what;
    EXPECT_NE(what.find("relative residual"), std::string::npos) << what;
  }
}

// Under the fallbacks (under-relaxation, Krylov) and under CG directly, the monolayer converges
// to the uniform solution m = m0 - beta (S_c / 8) m, i.e. m = m0 / (1 + beta S_c / 8) (every
// particle is equivalent in the periodic layer; the minimum image lists each lattice vector
// within the cutoff once since the box is wider than twice the cutoff).
TEST(InducedDipole, HexMonolayerConvergesUnderFallbacksToLatticeSolution) {
  HexLayer h = hex_layer(3.2);
  const double m = m0_of(kRadius_m, kField_T) / (1.0 + beta_of(1e4) * h.lattice_sum / 8.0);
  struct Case {
    DipoleSolver solver;
    DivergencePolicy policy;
    const char* label;
  };
  const Case cases[] = {{DipoleSolver::kFixedPoint, DivergencePolicy::kUnderRelax, "relax"},
                        {DipoleSolver::kFixedPoint, DivergencePolicy::kKrylov, "krylov-fb"},
                        {DipoleSolver::kKrylov, DivergencePolicy::kError, "krylov"}};
  for (const Case& c : cases) {
    InducedDipoleOptions o = mutual(c.solver, 3.2, 1e-10);
    o.on_divergence = c.policy;
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), o);
    run(model, h.p, h.box);
    for (const Vec3& mi : model.moments()) {
      ASSERT_NEAR(mi.z(), m, 1e-8 * m) << c.label;
      ASSERT_NEAR(mi.head<2>().norm(), 0.0, 1e-8 * m) << c.label;
    }
    std::printf("hex monolayer %s: %s, %d iterations, %lld divergences, damping %.3f\n", c.label,
                model.stats().last_solver.c_str(), model.stats().last_iterations,
                static_cast<long long>(model.stats().divergences), model.stats().last_damping);
    EXPECT_EQ(model.stats().divergences, c.solver == DipoleSolver::kFixedPoint ? 1 : 0);
  }
}

// Along the field the chain's iteration matrix has eigenvalues in (-beta zeta(3)/4, beta
// zeta(3)/2) ~ (-0.3, 0.6): plain iteration converges (no fallback) and agrees with CG.
TEST(InducedDipole, ChainAlongFieldConvergesUnderBothSolversAndTheyAgree) {
  ParticleStore p = chain(40);
  InducedDipoleOptions fixed = mutual(DipoleSolver::kFixedPoint, 4.0, 1e-11);
  fixed.on_divergence = DivergencePolicy::kError;
  InducedDipoleModel a(uniform(Vec3(0, 0, kField_T)), fixed);
  InducedDipoleModel b(uniform(Vec3(0, 0, kField_T)), mutual(DipoleSolver::kKrylov, 4.0, 1e-11));
  run(a, p, kOpenBox);
  run(b, p, kOpenBox);
  EXPECT_EQ(a.stats().divergences, 0);
  std::printf("chain of 40: fixed point %d iterations, cg %d iterations\n",
              a.stats().last_iterations, b.stats().last_iterations);
  // Both within 1e-11 of the solution, condition number of S < 1 / (1 - 0.6) = 2.5: 1e-10.
  EXPECT_LT(relative_difference(a.moments(), b.moments()), 1e-10);
}

TEST(InducedDipole, FixedPointAndKrylovAgreeOnRandomCluster) {
  ParticleStore p = random_cluster(200, 0.15, 5);
  InducedDipoleOptions fixed = mutual(DipoleSolver::kFixedPoint, 3.0, 1e-11);
  fixed.on_divergence = DivergencePolicy::kUnderRelax;
  InducedDipoleModel a(uniform(Vec3(0, kField_T, 0)), fixed);
  InducedDipoleModel b(uniform(Vec3(0, kField_T, 0)), mutual(DipoleSolver::kKrylov, 3.0, 1e-11));
  const Forces fa = run(a, p, kOpenBox);
  const Forces fb = run(b, p, kOpenBox);
  EXPECT_LT(relative_difference(a.moments(), b.moments()), 1e-9);
  EXPECT_LT(relative_difference(fa.force, fb.force), 1e-8);
}

TEST(InducedDipole, MatrixFreeAndAssembledKrylovAgree) {
  ParticleStore p = random_cluster(200, 0.3, 9);
  InducedDipoleOptions o = mutual(DipoleSolver::kKrylov, 3.0, 1e-11);
  InducedDipoleModel a(uniform(Vec3(0, 0, kField_T)), o);
  o.assemble_matrix = true;
  InducedDipoleModel b(uniform(Vec3(0, 0, kField_T)), o);
  run(a, p, kOpenBox);
  run(b, p, kOpenBox);
  EXPECT_LT(relative_difference(a.moments(), b.moments()), 1e-10);
}

// Mutual force on a dense random cluster (phi = 0.35) against all pairs (reference cutoff 50
// diameters > the cluster): the error falls with the cutoff. Numbers go to docs/physics.md.
TEST(InducedDipole, MutualForceConvergesWithCutoff) {
  ParticleStore p = random_cluster(400, 0.35, 21);
  auto forces = [&](double cutoff, std::vector<Vec3>* moments) {
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)),
                             mutual(DipoleSolver::kKrylov, cutoff, 1e-10));
    Forces f = run(model, p, kOpenBox);
    if (moments) *moments = model.moments();
    return f.force;
  };
  std::vector<Vec3> m_ref;
  const std::vector<Vec3> f_ref = forces(50.0, &m_ref);
  double previous = 1.0;
  for (double cutoff : {1.5, 2.0, 3.0, 4.0, 6.0}) {
    std::vector<Vec3> m;
    const std::vector<Vec3> f = forces(cutoff, &m);
    const double err_f = relative_difference(f, f_ref);
    const double err_m = relative_difference(m, m_ref);
    std::printf("cutoff %.1f diameters: force error %.4f, moment error %.4f\n", cutoff, err_f,
                err_m);
    EXPECT_LT(err_f, previous) << "cutoff " << cutoff;
    previous = err_f;
  }
  EXPECT_LT(previous, 0.1);
}

// A linear field B(x) = B0 + G x (G symmetric, traceless: curl- and divergence-free).
class LinearField final : public ExternalField {
 public:
  LinearField(const Vec3& B0, const Mat3& G) : B0_(B0), G_(G) {}
  FieldSample sample(const Vec3& x) const override { return {B0_ + G_ * x, G_}; }

 private:
  Vec3 B0_;
  Mat3 G_;
};

TEST(InducedDipole, ExternalMethodFollowsFieldAndForceIsGradientTimesMoment) {
  Mat3 G;
  G << 2.0, 0.5, 0.0, 0.5, -1.0, 0.3, 0.0, 0.3, -1.0;  // T/m
  const auto field = std::make_shared<LinearField>(Vec3(0.0, 0.05, 0.08), G);
  ParticleStore p = random_cluster(50, 0.3, 4);
  InducedDipoleOptions o;
  o.method = DipoleMethod::kExternal;
  InducedDipoleModel model(field, o);
  const Forces f = run(model, p, kOpenBox);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 B = field->sample(p.position[i]).B_T;
    const Vec3 m = 4.0 * kPi / kMu0_H_per_m * beta_of(1e4) * std::pow(kRadius_m, 3) * B;
    EXPECT_LT((model.moments()[i] - m).norm(), 1e-14 * m.norm());
    // eq. (9): F = (m . grad) B = G m for a linear field.
    EXPECT_LT((f.force[i] - G * m).norm(), 1e-14 * (G * m).norm());
  }
}

TEST(InducedDipole, UpdateIntervalFreezesMomentsBetweenSolves) {
  ParticleStore p = chain(3);
  InducedDipoleOptions o = mutual(DipoleSolver::kKrylov, 3.0, 1e-12);
  o.update_interval_steps = 4;
  InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), o);
  run(model, p, kOpenBox, 0);
  const std::vector<Vec3> first = model.moments();
  p.position[2].z() += 0.2 * kRadius_m;  // the third sphere moves away
  const Forces f1 = run(model, p, kOpenBox, 1);
  EXPECT_EQ(model.moments(), first);  // not re-solved at step 1
  EXPECT_EQ(model.stats().solves, 1);
  // ... but the force already uses the new position with the frozen moments.
  const Vec3 expected = dipole_pair_force_N(first[0], first[1], p.position[0] - p.position[1]) +
                        dipole_pair_force_N(first[0], first[2], p.position[0] - p.position[2]);
  EXPECT_LT((f1.force[0] - expected).norm(), 1e-13 * expected.norm());
  run(model, p, kOpenBox, 4);
  EXPECT_EQ(model.stats().solves, 2);
  EXPECT_NE(model.moments(), first);
}

TEST(InducedDipole, RerunIsBitIdentical) {
  ParticleStore p = random_cluster(300, 0.3, 8);
  auto once = [&] {
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)),
                             mutual(DipoleSolver::kKrylov, 3.0, 1e-8));
    return run(model, p, kOpenBox).force;
  };
  EXPECT_EQ(once(), once());
}

// The pair loops (the solve's geometry, products and forces, and the forces between solves)
// are compiled for the x86-64 baseline and for AVX2, picked at run time (core/lanes.h): every
// lane does the baseline's operations in its order, so the moments and forces are the same
// bits, here over steps that solve and steps between solves, across a periodic face.
TEST(InducedDipole, BaselineAndAvx2KernelsGiveTheSameBits) {
  ParticleStore bed = random_cluster(400, 0.35, 21);
  Box box = periodic_box_of_cluster(400, 0.35);
  auto run_steps = [&](bool baseline) {
    g_baseline_kernels_only = baseline;
    ParticleStore p = bed;
    InducedDipoleOptions o = mutual(DipoleSolver::kKrylov, 2.5, 1e-6);
    o.update_interval_steps = 3;
    InducedDipoleModel model(uniform(Vec3(0.02, 0.01, kField_T)), o);
    std::vector<std::vector<Vec3>> out;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.01 * kRadius_m, 0.01 * kRadius_m);
    for (int step = 0; step < 7; ++step) {
      out.push_back(run(model, p, box, step).force);
      out.push_back(model.moments());
      for (Vec3& x : p.position) {
        x += Vec3(u(rng), u(rng), u(rng));
        box.wrap(x);
      }
    }
    g_baseline_kernels_only = false;
    return out;
  };
  EXPECT_EQ(run_steps(true), run_steps(false));
}

// Right after a solve the forces come from the solve's stored pair geometry
// (DipoleCoupling::pair_forces_at_build) instead of recomputing it (pair_forces_at): the same
// pairs, n and 1 / r from the same operations, summed in the same order and partitions, so the
// same bits on both kernels, across a periodic face and with overlapping pairs taken at their
// true distance (pair_forces(), the solve's clamped 1 / (r_i + r_j), differs there).
TEST(InducedDipole, ForcesFromTheSolvesGeometryAreThoseAtItsPositionsBitForBit) {
  ParticleStore p = random_cluster(400, 0.35, 21);
  Box box = periodic_box_of_cluster(400, 0.35);
  // Press some pairs into overlap: particle k moved to 0.98 of contact with its nearest.
  for (std::size_t k = 0; k < 40; ++k) {
    std::size_t best = k == 0 ? 1 : 0;
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (j != k && (p.position[j] - p.position[k]).squaredNorm() <
                        (p.position[best] - p.position[k]).squaredNorm())
        best = j;
    }
    const Vec3 d = p.position[k] - p.position[best];
    p.position[k] = p.position[best] + d.normalized() * (0.98 * 2.0 * kRadius_m);
    box.wrap(p.position[k]);
  }
  NeighborList list(NeighborSettings{.radius_scale = 2.5, .skin_m = 0.4 * kRadius_m});
  list.build(p, box);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1e-12);
  std::vector<Vec3> m(p.size());
  for (Vec3& v : m) v = Vec3(g(rng), g(rng), g(rng) + 3e-12);
  for (const bool baseline : {true, false}) {
    g_baseline_kernels_only = baseline;
    DipoleCoupling c;
    c.build(p, box, list, beta_of(1e4), 2.5);
    std::vector<Vec3> at, built, clamped;
    c.pair_forces_at(p, box, list, 2.5, m, at);
    c.pair_forces_at_build(m, built);
    c.pair_forces(m, clamped);
    EXPECT_EQ(built, at) << "baseline " << baseline;
    EXPECT_NE(clamped, at) << "baseline " << baseline;
    g_baseline_kernels_only = false;
  }
}

TEST(InducedDipole, NonConvergenceWithinMaxIterationsIsAnError) {
  ParticleStore p = random_cluster(200, 0.3, 2);
  InducedDipoleOptions o = mutual(DipoleSolver::kKrylov, 3.0, 1e-12);
  o.max_iterations = 2;
  InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), o);
  try {
    run(model, p, kOpenBox, 5);
    FAIL() << "expected kDiverged";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kDiverged);
    EXPECT_EQ(e.where().step, 5);
    EXPECT_NE(std::string(e.what()).find("max_iterations = 2"), std::string::npos) << e.what();
  }
}

// The stiffness estimate: touching pair along the field, k = 4 F / d with the solved moments.
TEST(InducedDipole, CriticalTimeStepFromTouchingPairStiffness) {
  ParticleStore p = chain(2);
  InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), mutual(DipoleSolver::kKrylov, 3.0));
  run(model, p, kOpenBox);
  const double m = model.moments()[0].norm();
  const double d = 2.0 * kRadius_m;
  const double k = 4.0 * 3.0 * kMu0_H_per_m * m * m / (2.0 * kPi * std::pow(d, 4)) / d;
  EXPECT_NEAR(model.critical_time_step(p), 2.0 * std::sqrt(0.5 * p.mass[0] / k), 1e-12);
}

void expect_invalid(const InducedDipoleOptions& o, const std::string& name) {
  try {
    InducedDipoleModel model(uniform(Vec3(0, 0, kField_T)), o);
    FAIL() << "accepted bad " << name;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    const std::string what = e.what();
    EXPECT_NE(what.find(name), std::string::npos) << what;
  }
}

TEST(InducedDipole, RejectsOptionsOutOfRange) {
  InducedDipoleOptions o;
  o.relative_permeability = 0.5;
  expect_invalid(o, "relative_permeability = 0.5 is outside the allowed range [1,");
  o = {};
  o.cutoff_diameters = 0.9;
  expect_invalid(o, "cutoff_diameters = 0.9 is outside the allowed range [1,");
  o = {};
  o.tolerance = 0.0;
  expect_invalid(o, "tolerance");
  o = {};
  o.tolerance = -1e-6;
  expect_invalid(o, "tolerance");
  o = {};
  o.damping = 1.5;
  expect_invalid(o, "damping = 1.5");
  o = {};
  o.update_interval_steps = 0;
  expect_invalid(o, "update_interval_steps = 0");
}

}  // namespace induced_dipole_test
}  // namespace magbrush
