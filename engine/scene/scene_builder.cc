#include "scene/scene_builder.h"

namespace magbrush {

MagnetAssembly spec_magnets(const JobSpec& spec, bool include_counter) {
  return make_magnet_assembly(spec.magnets, spec.geometry.roll_geometry(), include_counter);
}

std::shared_ptr<const FieldMap> spec_sector_field(const JobSpec& spec, double thickness_m) {
  const GeometrySpec& g = spec.geometry;
  return make_sector_field(spec.magnets, g.roll_geometry(), g.sector_start_deg, g.sector_end_deg,
                           thickness_m, spec.magnets.counter_magnet.installed);
}

FieldMapGrid field_map_grid(const JobSpec& spec) {
  const FieldMapSpec& f = spec.outputs.field_map;
  FieldMapGrid g;
  g.x_min_m = f.x_min_m;
  g.x_max_m = f.x_max_m;
  g.y_min_m = f.y_min_m;
  g.y_max_m = f.y_max_m;
  g.spacing_m = f.spacing_m;
  return g;
}

SpecFieldMap spec_field_map(const JobSpec& spec, bool include_counter) {
  MagnetAssembly magnets = spec_magnets(spec, include_counter);
  SampledField field = sample_field_on_grid(magnets, field_map_grid(spec));
  return {std::move(magnets), std::move(field)};
}

NipElectricOptions nip_electric_options(const JobSpec& spec) {
  const RollGeometry roll = spec.geometry.roll_geometry();
  const ElectricSpec& e = spec.electric;
  NipElectricOptions o;
  o.geometry.magnet_radius_m = roll.magnet_roll_radius_m;
  o.geometry.development_radius_m = roll.development_roll_radius_m;
  o.geometry.gap_m = roll.gap_m;
  o.geometry.spacing_m = e.grid_spacing_m;
  o.geometry.half_height_m = e.region_half_height_m;
  o.geometry.x_margin_m = e.region_margin_m;
  o.bias.offset_V = e.offset_V;
  o.bias.amplitude_V = e.amplitude_V;
  o.bias.frequency_Hz = e.frequency_Hz;
  o.carrier_eps_r = spec.carriers.relative_permittivity;
  o.mixing_rule = e.mixing_rule;
  o.solver.relative_tolerance = e.tolerance;
  o.solver.max_iterations = static_cast<int>(e.max_iterations);
  return o;
}

double contact_skin_m(const CarrierSpec& carriers) { return 0.04 * carriers.max_diameter_m(); }

}  // namespace magbrush
