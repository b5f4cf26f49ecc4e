// Canonical JSON and the spec hash: the key of the job cache.
//
// Two specs that mean the same job must give the same key, and a new engine version must not
// reuse results of an older one. canonical_job_spec() (job_spec.h) already fills defaults and
// stores every real-valued field as a double; canonical_dump() then fixes the text:
//   - objects with their keys in byte order (nlohmann::json keeps them sorted), no spaces;
//   - doubles in the shortest form that reads back to the same double (0.1, 1e-1 and 0.10 all
//     print as 0.1), -0.0 printed as 0.0; integers as integers;
//   - strings as UTF-8 with only the escapes JSON requires.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace magbrush {

// The canonical compact text of `value` (see above).
std::string canonical_dump(const nlohmann::json& value);

// SHA-256 (hex) of canonical_dump(spec_hash_form(canonical_spec)) + "\n" + "magbrush " +
// engine_version. spec_hash_form (jobs/job_spec.h) drops the fields added after results were
// first cached while they hold their default, so a new defaulted field keeps the old keys.
// REQUIRES: canonical_spec came from canonical_job_spec().
std::string spec_hash(const nlohmann::json& canonical_spec, const std::string& engine_version);

// spec_hash with this build's magbrush::version().
std::string spec_hash(const nlohmann::json& canonical_spec);

}  // namespace magbrush
