// magbrush::Error: the one exception type the engine throws.
//
// An Error holds a code (what kind of failure), a message (what was wrong, with the offending
// value and the allowed range where there is one) and a Where (step, particle, model, or a JSON
// pointer into the job spec). Callers map codes to exit statuses and HTTP statuses in one place.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace magbrush {

// Persisted in result files and the job database: do not renumber.
enum class Code : int {
  kInvalidInput = 1,      // a parameter or spec value out of range
  kNonFinite = 2,         // NaN or Inf in the state
  kExcessiveOverlap = 3,  // contact overlap / radius above the threshold
  kEnergyJump = 4,        // kinetic energy grew by more than the allowed factor
  kLeftDomain = 5,        // a particle left the simulated domain
  kDiverged = 6,          // an iterative solver diverged or did not converge
  kIo = 7,                // reading or writing a file failed
  kInternal = 8,          // a broken invariant: a bug
  kCancelled = 9,         // the run was cancelled on request
};

const char* code_name(Code code);

struct Where {
  std::int64_t step = -1;      // time step index, -1 when not in a run
  std::int64_t particle = -1;  // particle index, -1 when not about one particle
  std::string model;           // force model or subsystem, e.g. "voigt_contact"
  std::string pointer;         // JSON pointer into the spec, e.g. "/carriers/diameter_m"
};

class Error : public std::runtime_error {
 public:
  Error(Code code, const std::string& message, Where where = {});

  Code code() const { return code_; }
  const Where& where() const { return where_; }
  // The message without the location prefix.
  const std::string& message() const { return message_; }

 private:
  Code code_;
  Where where_;
  std::string message_;
};

// Throws kInvalidInput unless lo <= value <= hi (either bound may be +-infinity), naming
// the parameter, its value and the allowed range.
void require_range(const std::string& name, double value, double lo, double hi,
                   const std::string& pointer = "");
// Throws kInvalidInput unless value > 0 and finite.
void require_positive(const std::string& name, double value, const std::string& pointer = "");

}  // namespace magbrush
