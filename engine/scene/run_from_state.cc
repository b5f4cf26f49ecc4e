// load_initial_state and run_job_from_state: a job that starts from another job's final checkpoint,
// read from that job's result file (scene/job_runner.h).
#include "core/error.h"
#include "io/checkpoint.h"
#include "io/hdf5_file.h"
#include "jobs/job_spec.h"
#include "jobs/spec_hash.h"
#include "scene/job_runner.h"

namespace magbrush {

Checkpoint load_initial_state(const nlohmann::json& canonical_spec,
                              const std::string& state_result) {
  const std::string pointer = "/run/initial_state/settle_spec_hash";
  const JobSpec spec = parse_job_spec(canonical_spec);
  const std::string& want = spec.run.initial_state.settle_spec_hash;
  if (want.empty()) {
    throw Error(Code::kInvalidInput,
                "an initial state (" + state_result +
                    ") was given, but the spec starts from the initial fill "
                    "(/run/initial_state/settle_spec_hash is \"\")",
                Where{.pointer = pointer});
  }
  Checkpoint state;
  {
    const H5File f = H5File::open_read_only(state_result);
    std::string have;
    bool final_checkpoint = false;
    try {
      const nlohmann::json settle = nlohmann::json::parse(f.read_string("parameters/job_spec"));
      have = spec_hash(canonical_job_spec(settle));
      final_checkpoint = parse_job_spec(settle).outputs.final_checkpoint;
    } catch (const std::exception& e) {
      throw Error(
          Code::kInvalidInput,
          state_result + " is not a magbrush result with a readable job spec (" + e.what() + ")",
          Where{.pointer = pointer});
    }
    if (have != want) {
      throw Error(Code::kInvalidInput,
                  state_result + " is the result of the job with spec hash " + have + ", not of " +
                      want + " that the spec names",
                  Where{.pointer = pointer});
    }
    if (!final_checkpoint || !has_checkpoint(f)) {
      throw Error(Code::kInvalidInput,
                  "the job with spec hash " + want +
                      " did not write its final state (/outputs/final_checkpoint is false), so "
                      "no job can start from it",
                  Where{.pointer = pointer});
    }
    state = read_checkpoint(f);
  }
  return state;
}

nlohmann::json run_job_from_state(const nlohmann::json& canonical_spec,
                                  const std::string& result_path, const ProgressCallback& progress,
                                  const std::string& state_result, const std::string& source,
                                  RunExtras extras) {
  const Checkpoint state = load_initial_state(canonical_spec, state_result);
  const std::string want = parse_job_spec(canonical_spec).run.initial_state.settle_spec_hash;
  extras.initial_state = &state;
  extras.initial_state_source =
      (source.empty() ? state_result : source) + " (spec hash " + want + ")";
  return run_job_with_extras(canonical_spec, result_path, progress, extras);
}

}  // namespace magbrush
