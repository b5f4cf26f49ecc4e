// canonical_job_spec: the job model's validation, for the service. Declared apart from
// jobs/job_spec.h (implemented in job_spec.cc) so that the service's sources see JSON only,
// not the engine's structs and Eigen (which clashes with the resolver macros that the HTTP
// library's headers define).
#pragma once

#include <nlohmann/json.hpp>

namespace magbrush {

// Validates a job spec and returns its canonical form: every default filled in, no unknown
// keys, every number of a real-valued field stored as a double (so 0.1, 1e-1 and 0.10 give the
// same canonical JSON, and so the same hash). Throws Error(kInvalidInput) whose Where::pointer
// is the JSON pointer of the first offending field and whose message gives value and range.
nlohmann::json canonical_job_spec(const nlohmann::json& spec);

}  // namespace magbrush
