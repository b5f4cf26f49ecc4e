// The error a spec is refused with, for the job-model tests.
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "jobs/job_spec.h"

namespace magbrush::testing {

// The error parse_job_spec throws for `spec` (kInvalidInput), failing the test if there is none.
inline Error spec_error_of(const nlohmann::json& spec) {
  try {
    parse_job_spec(spec);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput) << e.what();
    return e;
  }
  ADD_FAILURE() << "accepted " << spec.dump();
  return Error(Code::kInternal, "none");
}

}  // namespace magbrush::testing
