#include "core/error.h"

#include <cmath>
#include <sstream>

#include "core/number_text.h"

namespace magbrush {

const char* code_name(Code code) {
  switch (code) {
    case Code::kInvalidInput:
      return "invalid_input";
    case Code::kNonFinite:
      return "non_finite";
    case Code::kExcessiveOverlap:
      return "excessive_overlap";
    case Code::kEnergyJump:
      return "energy_jump";
    case Code::kLeftDomain:
      return "left_domain";
    case Code::kDiverged:
      return "diverged";
    case Code::kIo:
      return "io";
    case Code::kInternal:
      return "internal";
    case Code::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

namespace {
std::string format(Code code, const std::string& message, const Where& where) {
  std::ostringstream s;
  s << code_name(code);
  if (!where.pointer.empty()) s << " at " << where.pointer;
  if (!where.model.empty()) s << " in " << where.model;
  if (where.step >= 0) s << " at step " << where.step;
  if (where.particle >= 0) s << " (particle " << where.particle << ")";
  s << ": " << message;
  return s.str();
}
}  // namespace

Error::Error(Code code, const std::string& message, Where where)
    : std::runtime_error(format(code, message, where)),
      code_(code),
      where_(std::move(where)),
      message_(message) {}

void require_range(const std::string& name, double value, double lo, double hi,
                   const std::string& pointer) {
  if (!(value >= lo && value <= hi)) {  // also rejects NaN
    throw Error(Code::kInvalidInput,
                name + " = " + number_text(value, 10) + " is outside the allowed range [" +
                    number_text(lo, 10) + ", " + number_text(hi, 10) + "]",
                Where{.pointer = pointer});
  }
}

void require_positive(const std::string& name, double value, const std::string& pointer) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw Error(Code::kInvalidInput,
                name + " = " + number_text(value, 10) + " must be a finite number > 0",
                Where{.pointer = pointer});
  }
}

}  // namespace magbrush
