// Development bias V(t) = offset + amplitude sin(2 pi f t) (Mio et al. 2008: offset 300 V,
// 2000 V peak to peak, i.e. amplitude 1000 V, f = 3 or 5 kHz). The magnet sleeve is at 0 V.
#pragma once

namespace magbrush {

struct BiasVoltage {
  double offset_V = 300.0;
  double amplitude_V = 1000.0;  // half the peak-to-peak voltage
  double frequency_Hz = 3000.0;

  // V(t) in volts at time t_s.
  double at(double t_s) const;
  // Throws Error(kInvalidInput) unless all are finite, amplitude_V >= 0, frequency_Hz >= 0.
  void validate() const;
};

}  // namespace magbrush
