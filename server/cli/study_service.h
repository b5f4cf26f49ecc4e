// `magbrush study` with a server (server/cli/study.cc): --submit sends a study's jobs as one
// sweep (jobs/study_spec.h, study_sweep_spec), --collect writes the study's outputs from that
// sweep's finished jobs, their summaries and their results fetched over HTTP, through the same
// analysis as the local study (server/http/study_outputs.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "jobs/study_spec.h"
#include "server/cli/client_options.h"
#include "server/http/study_outputs.h"

namespace magbrush {

struct StudyCommand {
  std::string spec_path;
  std::string output_dir = "study";
  int threads = 0;  // 0: as the base spec says
  bool submit = false;
  std::int64_t collect_sweep = 0;
  ClientOptions client;
};

// Prints "study sweep ID: N jobs (...) URL" on stdout.
void submit_study(const StudyCommand& command);
// Writes DIR/study.csv, noise.csv, study.svg, study.png, report.md and DIR/runs/job-ID.h5.
// Throws Error(kInvalidInput) when the sweep is not a study, Error(kDiverged) (exit status 3)
// when some jobs have not finished (the outputs of the finished ones are written, marked
// partial in report.md), when the reference cannot be analysed, the reason.
void collect_study(const StudyCommand& command);

// The outputs of a study from its jobs' outcomes into `dir` (the local study and --collect).
// Throws Error(kInvalidInput) with the reason when the reference failed.
void write_study_outputs(const StudySpec& study, const std::vector<StudyJob>& jobs,
                         const std::vector<StudyJobOutcome>& outcomes, double wall_s,
                         const std::string& dir);

}  // namespace magbrush
