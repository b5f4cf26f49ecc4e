// FieldMap: the magnets' field tabulated on a regular (x, y) grid, for fast evaluation.
//
// Built once from a MagnetAssembly (closed form); afterwards sample() costs a grid look-up and a
// short polynomial instead of one log and one atan2 per charged face (docs/physics.md
// "Magnetic field" has the measured costs: `magbrush bench field`).
//
// Interpolation
//   kTaylor (default): the field in air is f(z) = B_x - i B_y, an analytic function of
//     z = x + i y (magnet_block.h). Each node z_n stores f and its first `order` complex
//     derivatives (exact, from the closed form); a point uses the Taylor polynomial of its
//     nearest node:  f(z) ~ sum_k f^(k)(z_n) w^k / k!,  f'(z) ~ sum_k f^(k+1)(z_n) w^k / k!,
//     w = z - z_n, |w| <= h / sqrt(2). Because the interpolant is itself analytic, the sampled
//     field has div B = curl B = 0 exactly and grad B is exactly the derivative of the sampled
//     B (consistent forces). Error: for a field whose nearest singularity (a magnet corner or
//     face) is at distance d, |f^(k)| ~ k! |f| / d^k, so the relative error of B is about
//     (|w| / d)^(order+1) and of grad B about (order+1) (|w| / d)^order. The field is
//     discontinuous across cell boundaries by that error (1e-6 relative at the default grid).
//   kBilinear: bilinear interpolation of the four independent components B_x, B_y, dB_x/dx,
//     dB_x/dy (dB_y/dx = dB_x/dy and dB_y/dy = -dB_x/dx are imposed, so grad B stays symmetric
//     and traceless). Continuous, but grad B is not the derivative of B; relative error about
//     (h / d)^2 / 8 for B and several times that for grad B. For comparison in the benchmark.
// Points outside the grid, and points whose nearest node (kTaylor) or any cell corner
// (kBilinear) lies within 4 h of a magnet, where the expansion is poor, are evaluated by the
// closed form: never wrong, only slower there (carriers stay far from the magnets).
//
// Thread safety: immutable after construction; sample() may be called concurrently.
#pragma once

#include <complex>
#include <memory>
#include <vector>

#include "magnetics/external_field.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {

struct FieldMapGrid {
  double x_min_m = 0.0, x_max_m = 0.0;
  double y_min_m = 0.0, y_max_m = 0.0;
  double spacing_m = 5.0e-5;  // node spacing h, both directions
};

enum class FieldInterpolation { kTaylor, kBilinear };

class FieldMap final : public ExternalField {
 public:
  // Tabulates `source` on `grid`. taylor_order (1..6) is used for kTaylor. REQUIRES a non-empty
  // box and spacing > 0 (Error kInvalidInput otherwise) and at most 5e7 nodes.
  FieldMap(std::shared_ptr<const MagnetAssembly> source, const FieldMapGrid& grid,
           FieldInterpolation interpolation = FieldInterpolation::kTaylor, int taylor_order = 4);

  FieldSample sample(const Vec3& x_m) const override;
  void sample_many(const std::vector<Vec3>& x_m, std::vector<FieldSample>& out) const override;

  const FieldMapGrid& grid() const { return grid_; }
  FieldInterpolation interpolation() const { return interpolation_; }
  int taylor_order() const { return order_; }
  std::size_t node_count() const { return static_cast<std::size_t>(nx_) * ny_; }
  std::size_t memory_bytes() const;
  const MagnetAssembly& source() const { return *source_; }

 private:
  FieldSample sample_taylor(const Vec3& x_m) const;
  FieldSample sample_bilinear(const Vec3& x_m) const;

  std::shared_ptr<const MagnetAssembly> source_;
  FieldMapGrid grid_;
  FieldInterpolation interpolation_;
  int order_;
  long nx_ = 0, ny_ = 0;
  double inv_h_ = 0.0;
  // kTaylor: (order_ + 1) coefficients f^(k)/k! per node. kBilinear: 4 reals per node.
  std::vector<std::complex<double>> taylor_;
  std::vector<double> bilinear_;
  std::vector<unsigned char> exact_only_;  // 1: node near a magnet, use the closed form
};

// The field a simulation should use (chosen by `magbrush bench field`, docs/physics.md): the
// closed form of `config`, tabulated with kTaylor order 4 at 50 um spacing over the annulus
// r in [R_mag, R_mag + thickness_m] and polar angles [sector_start_deg - 2, sector_end_deg + 2]
// (carriers beyond it are evaluated exactly). About 1 s to build and 8 MB for +-90 deg, 1.2 mm.
std::shared_ptr<const FieldMap> make_sector_field(const MagnetConfig& config,
                                                  const RollGeometry& geometry,
                                                  double sector_start_deg, double sector_end_deg,
                                                  double thickness_m, bool include_counter = true);

// A grid covering the annulus between the magnet sleeve (r = R_mag) and r = R_mag + thickness_m
// around the magnet roll, over polar angles [angle_min_deg, angle_max_deg] (bounding box,
// padded by one spacing).
FieldMapGrid annulus_grid(const RollGeometry& geometry, double thickness_m, double angle_min_deg,
                          double angle_max_deg, double spacing_m);

}  // namespace magbrush
