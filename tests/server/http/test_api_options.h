// The API options of the tests that run an Api or an ApiServer: results under DIR/data, the
// repository's schemas, the real spec validator; each test sets its limits and token on top.
#pragma once

#include <string>

#include "jobs/canonical_spec.h"
#include "jobs/temp_dir.h"
#include "server/http/api.h"

namespace magbrush::testing {

inline ApiOptions test_api_options(const TempDir& dir) {
  ApiOptions o;
  o.data_dir = dir.file("data");
  o.schema_dir = std::string(MAGBRUSH_SOURCE_DIR) + "/schemas";
  o.validate = canonical_job_spec;
  return o;
}

}  // namespace magbrush::testing
