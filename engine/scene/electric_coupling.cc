#include "scene/electric_coupling.h"

#include <chrono>

#include "scene/scene_builder.h"

namespace magbrush {
namespace {

double wall_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace

bool ElectricState::operator==(const ElectricState& o) const {
  if (warm_start != o.warm_start || development_potential_V != o.development_potential_V ||
      surface_series.size() != o.surface_series.size()) {
    return false;
  }
  for (std::size_t k = 0; k < surface_series.size(); ++k) {
    const SurfaceFieldSample &a = surface_series[k], &b = o.surface_series[k];
    if (a.time_s != b.time_s || a.electrode_potential_V != b.electrode_potential_V ||
        a.normal_field_V_per_m != b.normal_field_V_per_m) {
      return false;
    }
  }
  return true;
}

ElectricCoupling::ElectricCoupling(const JobSpec& spec, std::int64_t warmup_steps)
    : potential_(nip_electric_options(spec)),
      slab_length_m_(spec.geometry.axial_length_m),
      solve_every_(spec.electric.solve_every),
      warmup_steps_(warmup_steps) {
  if (spec.electric.charge_density_C_m3 != 0.0) {
    rho_C_per_m3_ = Grid2D(potential_.grid(), spec.electric.charge_density_C_m3);
  }
}

void ElectricCoupling::solve(const Simulation& sim) {
  const double t0 = wall_seconds();
  const ParticleStore& p = sim.particles();
  potential_.solve(p.position, p.radius, slab_length_m_, potential_.options().bias.at(sim.time_s()),
                   rho_C_per_m3_);
  seconds_ += wall_seconds() - t0;
  if (sim.step_index() >= warmup_steps_) {
    surface_series_.push_back(potential_.surface_sample(sim.time_s()));
  }
}

std::optional<FieldFluctuation> ElectricCoupling::fluctuation() const {
  if (surface_series_.empty()) return std::nullopt;
  return field_fluctuation(surface_series_, potential_.reference_field_V_per_m_per_V());
}

ElectricState ElectricCoupling::state() const {
  return {potential_.warm_start(), potential_.development_potential_V(), surface_series_};
}

void ElectricCoupling::restore(const ElectricState& s) {
  potential_.restore_warm_start(s.warm_start, s.development_potential_V);
  surface_series_ = s.surface_series;
}

}  // namespace magbrush
