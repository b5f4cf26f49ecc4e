// The start of a run's result file, shared by run_job and `magbrush bench full` (which times a
// run's output): the header a spec gives and the field map of /outputs/field_map.
#pragma once

#include <nlohmann/json.hpp>

#include "io/result_writer.h"
#include "jobs/job_spec.h"
#include "sim/simulation.h"

namespace magbrush {

// The result header of a run of `spec` (its canonical JSON `canonical_spec`) on `sim`: creator,
// box, the snapshot arrays of /outputs/snapshot_fields, deflate level, XDMF sidecar.
ResultHeader result_header(const JobSpec& spec, const nlohmann::json& canonical_spec,
                           const Simulation& sim);

// Writes fields/magnetic (the magnets' field on the /outputs/field_map grid, docs/results.md)
// into `writer`; the caller checks /outputs/field_map/enabled.
void write_field_map(const JobSpec& spec, ResultWriter& writer);

}  // namespace magbrush
