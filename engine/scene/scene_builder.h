// What is built from a job spec (jobs/job_spec.h), in one place: the magnets and their field
// (the tabulated sector field of the run, the field-map grid of the outputs), the nip potential's
// options and the contact skin. NipScene, run_job and `magbrush field` all build through here.
#pragma once

#include <memory>

#include "electric/nip_potential.h"
#include "jobs/job_spec.h"
#include "magnetics/field_grid.h"
#include "magnetics/field_map.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {

// The magnets of /magnets on the rolls of /geometry (magnetics/magnet_assembly.h); the counter
// magnet is included when it is installed and include_counter is true.
MagnetAssembly spec_magnets(const JobSpec& spec, bool include_counter = true);

// The run's field: the magnets' field tabulated over the simulated sector, from the sleeve up
// to thickness_m above it (magnetics/field_map.h, make_sector_field).
std::shared_ptr<const FieldMap> spec_sector_field(const JobSpec& spec, double thickness_m);

// The field-map rectangle of /outputs/field_map.
FieldMapGrid field_map_grid(const JobSpec& spec);

// A field map of the outputs: the magnets (with or without the counter magnet) and their field
// sampled on field_map_grid(spec), for io/field_grid_writer.h and render/field_picture.h.
struct SpecFieldMap {
  MagnetAssembly magnets;
  SampledField field;
};
SpecFieldMap spec_field_map(const JobSpec& spec, bool include_counter = true);

// The options of the nip potential solver (electric/nip_potential.h) that `spec` asks for:
// roll geometry, grid, region, bias, carrier permittivity, mixing rule and solver settings.
NipElectricOptions nip_electric_options(const JobSpec& spec);

// The Verlet skin of the carrier contacts: 4 % of the largest carrier diameter.
double contact_skin_m(const CarrierSpec& carriers);

}  // namespace magbrush
