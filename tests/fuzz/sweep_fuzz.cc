// Fuzzes sweep specs: text -> checked parse -> parse_sweep_spec -> expand_sweep with the real
// job validator. Refusals (Error) are expected; anything else escaping is a finding, and so is
// an expansion whose size or parameters disagree with the parsed axes.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_check.h"
#include "jobs/canonical_spec.h"
#include "jobs/json_input.h"
#include "jobs/sweep.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr std::size_t kMaxJobs = 64;  // keeps one input fast; the limit logic is the same
  nlohmann::json spec;
  try {
    spec = magbrush::parse_json_text(text, {}, "fuzz input");
  } catch (const magbrush::JsonInputError&) {
    return 0;
  }
  magbrush::SweepSpec sweep;
  std::vector<magbrush::SweepJob> jobs;
  try {
    sweep = magbrush::parse_sweep_spec(spec, kMaxJobs);
    FUZZ_CHECK(magbrush::sweep_size(sweep) <= kMaxJobs, "parse_sweep_spec enforces max_jobs");
    jobs = magbrush::expand_sweep(sweep, magbrush::canonical_job_spec);
  } catch (const magbrush::Error& e) {
    FUZZ_CHECK(e.code() == magbrush::Code::kInvalidInput, "a refused sweep is invalid input");
    return 0;
  }
  FUZZ_CHECK(jobs.size() == magbrush::sweep_size(sweep), "one job per grid point");
  for (const auto& job : jobs) {
    FUZZ_CHECK(job.params.size() == sweep.axes.size(), "one parameter per axis");
    for (const auto& axis : sweep.axes) {
      FUZZ_CHECK(job.params.contains(axis.pointer), "every axis pointer is a parameter");
    }
  }
  return 0;
}
