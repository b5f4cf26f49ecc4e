// Fuzzes the job-spec path of every submission: text -> checked parse (jobs/json_input.h) ->
// parse_job_spec -> canonical form. Refusals (Error) are expected; any other exception escapes
// and is a finding, and so is a canonical form that is not a fixed point or whose text does not
// parse back under the same limits.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_check.h"
#include "jobs/canonical_spec.h"
#include "jobs/json_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using magbrush::Error;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  nlohmann::json spec;
  try {
    spec = magbrush::parse_json_text(text, {}, "fuzz input");
  } catch (const magbrush::JsonInputError&) {
    return 0;
  }
  nlohmann::json canonical;
  try {
    canonical = magbrush::canonical_job_spec(spec);
  } catch (const Error& e) {
    FUZZ_CHECK(e.code() == magbrush::Code::kInvalidInput, "a refused spec is invalid input");
    return 0;
  }
  const std::string dumped = magbrush::dump_json(canonical);
  const nlohmann::json reread = magbrush::parse_json_text(dumped, {}, "canonical form");
  FUZZ_CHECK(magbrush::canonical_job_spec(reread) == canonical,
             "the canonical form is a fixed point");
  return 0;
}
