// ExternalField: a static applied magnetic field B(x) and its gradient, sampled at points.
//
// The field of the magnets is what carriers are polarised by (Mio et al. 2008, eq. (12)) and
// what they are pulled along (eq. (9): F = (m . grad) B). Implementations: UniformField (here),
// MagnetAssembly (magnet_assembly.h, closed form), FieldMap (field_map.h, tabulated grid).
//
// Conventions
//   - SI: positions in m, B in T, grad B in T/m.
//   - grad_B_T_per_m(a, b) = dB_a / dx_b  (row = field component, column = derivative).
//   - In air (outside every magnet, no currents) curl B = 0 and div B = 0, so grad B is
//     symmetric (dB_a/dx_b = dB_b/dx_a) and traceless (dBx/dx + dBy/dy + dBz/dz = 0).
//     Consumers may rely on this at points outside the magnets; then (m . grad) B = grad B * m
//     (= grad B^T m), so the matrix can be applied either way round.
//   - Inside a magnet the sampled value is whatever the model gives (for the surface-charge
//     model: mu_0 H, not B); carriers never sit there.
//
// Thread safety: sample() and sample_many() are const and may be called concurrently from
// several threads on the same object.
#pragma once

#include <vector>

#include "core/vec.h"

namespace magbrush {

struct FieldSample {
  Vec3 B_T = Vec3::Zero();             // flux density
  Mat3 grad_B_T_per_m = Mat3::Zero();  // grad_B(a, b) = dB_a / dx_b
};

class ExternalField {
 public:
  virtual ~ExternalField() = default;

  // B and grad B at one point x_m.
  virtual FieldSample sample(const Vec3& x_m) const = 0;

  // Batched: out.size() becomes x_m.size(), out[i] = sample(x_m[i]). The default loops over
  // sample(); implementations override it when batching is faster. Not parallel by itself:
  // callers split large batches across threads.
  virtual void sample_many(const std::vector<Vec3>& x_m, std::vector<FieldSample>& out) const;
};

// A spatially constant field: B everywhere, gradient zero. For tests and benchmarks.
class UniformField final : public ExternalField {
 public:
  explicit UniformField(const Vec3& B_T) : B_T_(B_T) {}
  FieldSample sample(const Vec3& /*x_m*/) const override { return {B_T_, Mat3::Zero()}; }
  const Vec3& B_T() const { return B_T_; }

 private:
  Vec3 B_T_;
};

}  // namespace magbrush
