// Sweep specs: a base job spec plus axes, expanded into job specs.
//
//   {"name": "angle series", "base": {...job spec...}, "mode": "grid",
//    "axes": [{"pointer": "/magnets/counter_magnet/angle_deg", "range": {"start": -10,
//              "stop": 10, "step": 5}},
//             {"pointer": "/carriers/diameter_m", "values": [35e-6, 50e-6]}]}
//
// Each axis is a JSON pointer into the job spec with a list of values or a range. "grid" (the
// default) runs the cartesian product of the axes, the last axis varying fastest; "zip" runs
// the i-th value of every axis together (all axes of equal length). The format is
// schemas/sweep.schema.json; docs/api.md describes it for users.
//
// Ranges {start, stop, step}: values start + k*step for k = 0, 1, ..., while they do not pass
// stop; stop is included when it lies within 1e-9 of a step of the last value (floating error:
// 0.15 to 0.78 by 0.07 has 10 values), and that last value is then exactly stop. Values are
// rounded to 15 significant digits, so that a range gives the same numbers (and the same spec
// hashes) as the list a user would write (0.1 + 2 * 0.1 gives 0.3). When start, stop and step
// are all integers the values are integers.
#pragma once

#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"

namespace magbrush {

inline constexpr std::size_t kDefaultMaxSweepJobs = 10000;

enum class SweepMode { kGrid, kZip };

struct SweepAxis {
  std::string pointer;                 // JSON pointer into the job spec
  std::vector<nlohmann::json> values;  // the list, or the range expanded
  bool from_range = false;             // values came from {start, stop, step}
};

struct SweepSpec {
  std::string name;
  std::string description;
  nlohmann::json base = nlohmann::json::object();
  SweepMode mode = SweepMode::kGrid;
  std::vector<SweepAxis> axes;
  // A method study's sweep (jobs/study_spec.h, study_sweep_spec): its "study" field, or null.
  nlohmann::json study;
};

// A sweep with more jobs than allowed. An Error (kInvalidInput) of its own type so the server
// can answer 413 instead of 422.
class SweepTooLarge : public Error {
 public:
  SweepTooLarge(const std::string& message, const std::string& pointer)
      : Error(Code::kInvalidInput, message, Where{-1, -1, "", pointer}) {}
};

// Checks the structure of a sweep spec (not the base job spec: expand_sweep does that) and
// expands the ranges. Throws Error(kInvalidInput) naming the JSON pointer of the offending
// field, SweepTooLarge when one axis alone or the whole sweep has more than max_jobs jobs.
SweepSpec parse_sweep_spec(const nlohmann::json& spec, std::size_t max_jobs = kDefaultMaxSweepJobs);

// Number of jobs the sweep expands to (saturates at SIZE_MAX).
std::size_t sweep_size(const SweepSpec& sweep);

// One job of an expanded sweep.
struct SweepJob {
  nlohmann::json spec;    // the canonical job spec (what the validator returned)
  nlohmann::json params;  // {axis pointer: value} for this job, in axis order
};

// Turns a job spec into its canonical form or throws Error naming a pointer into the job spec;
// the service passes canonical_job_spec (job_spec.h).
using JobValidator = std::function<nlohmann::json(const nlohmann::json&)>;

// Expands the sweep into canonical job specs, in order (grid: last axis fastest). The base is
// validated first, then every job. An Error from the validator is rethrown with its pointer
// rewritten into the sweep spec: "/axes/I/values/K" (or "/axes/I/range") when it points at or
// below axis I's pointer, "/base" + pointer otherwise; the message says which job and values.
std::vector<SweepJob> expand_sweep(const SweepSpec& sweep, const JobValidator& validate);

}  // namespace magbrush
