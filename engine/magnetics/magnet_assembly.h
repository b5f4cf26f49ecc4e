// MagnetAssembly: the static field of a set of long magnet blocks, by closed form.
//
// B(x) is the sum over blocks of the surface-charge field (magnet_block.h, eqs (1)-(2) there):
// for every charged face one log, one atan2 and two complex products, for B and grad B together.
// The field is two-dimensional: B_z = 0 and nothing depends on z. Exact outside the magnets for
// magnets of relative permeability 1 (no mutual demagnetisation, no soft iron, no carriers:
// the carriers' own fields are the induced-dipole solver's business, eqs (10)-(11)).
// Cost: about 50 ns per charged face (docs/physics.md "Magnetic field"); for many evaluations a
// FieldMap (field_map.h) tabulated from this is faster.
#pragma once

#include <complex>
#include <vector>

#include "magnetics/external_field.h"
#include "magnetics/magnet_block.h"
#include "magnetics/magnet_config.h"
#include "magnetics/roll_geometry.h"

namespace magbrush {

class MagnetAssembly final : public ExternalField {
 public:
  explicit MagnetAssembly(std::vector<MagnetBlock> blocks);

  FieldSample sample(const Vec3& x_m) const override;
  void sample_many(const std::vector<Vec3>& x_m, std::vector<FieldSample>& out) const override;

  // The complex field f(z) = B_x - i B_y (T) at z = x + i y and its derivatives:
  // out[k] = d^k f / dz^k (T/m^k) for k = 0..order. REQUIRES order <= 8, out has order+1 slots.
  void complex_derivatives(double x_m, double y_m, int order, std::complex<double>* out) const;

  // True if (x, y) lies inside or on a magnet (where sample() gives mu_0 H, not B).
  bool inside_magnet(const Vec3& x_m) const;

  const std::vector<MagnetBlock>& blocks() const { return blocks_; }
  std::size_t charged_face_count() const { return cr_.size(); }

 private:
  std::vector<MagnetBlock> blocks_;
  // Charged faces as structure of arrays: end points and coefficient (real, imaginary).
  std::vector<double> p0x_, p0y_, p1x_, p1y_, cr_, ci_;
};

// The blocks of a checked config: the magnet-roll poles in order, then the counter magnet if
// it is installed and include_counter is true. Pole blocks are named after their poles; the
// counter magnet is named "counter".
std::vector<MagnetBlock> make_magnet_blocks(const MagnetConfig& config,
                                            const RollGeometry& geometry,
                                            bool include_counter = true);

// MagnetAssembly(make_magnet_blocks(...)).
MagnetAssembly make_magnet_assembly(const MagnetConfig& config, const RollGeometry& geometry,
                                    bool include_counter = true);

}  // namespace magbrush
