#include "electric/bias_voltage.h"

#include <cmath>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {

double BiasVoltage::at(double t_s) const {
  return offset_V + amplitude_V * std::sin(2.0 * kPi * frequency_Hz * t_s);
}

void BiasVoltage::validate() const {
  require_range("bias offset_V", offset_V, -1e6, 1e6);
  require_range("bias amplitude_V", amplitude_V, 0.0, 1e6);
  require_range("bias frequency_Hz", frequency_Hz, 0.0, 1e12);
}

}  // namespace magbrush
