#include "magnetics/external_field.h"

namespace magbrush {

void ExternalField::sample_many(const std::vector<Vec3>& x_m, std::vector<FieldSample>& out) const {
  out.resize(x_m.size());
  for (std::size_t i = 0; i < x_m.size(); ++i) out[i] = sample(x_m[i]);
}

}  // namespace magbrush
