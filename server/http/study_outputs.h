// A method study's outputs from the outcomes of its jobs, wherever they ran: the local study
// (`magbrush study`), its collection from the service (`magbrush study --collect`) and the
// dashboard's study page all feed the same analysis (study_report.h) this way, so they give the
// same numbers for the same jobs. JSON and strings only (no engine headers), for the pages.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/study_spec.h"

namespace magbrush {

// One job of the study (study_jobs() order) as it ended.
struct StudyJobOutcome {
  std::string state;        // "succeeded", "failed", "cancelled"; anything else: not finished
  nlohmann::json summary;   // succeeded: the run's summary
  std::string result_path;  // succeeded: its HDF5 result (the statistics/ series are read)
  std::string error_code;   // failed: the code the failure was reported with
  std::string error_text;   // failed: Error::what() of the run ("code[ in check][ at step N]:
                            // message"), as the worker reports it
  double wall_s = 0.0;      // the run's wall time
};

struct StudyOutputs {
  bool complete = false;  // every job finished
  bool analysed = false;  // the reference's seeds have finished: the outputs below exist
  std::string why_not;    // when not analysed: what it waits for (or what failed)
  std::string study_csv, noise_csv, report_md, svg;
  // One object per row of study.csv (name, kind, changes, outcome, failure, dt_s,
  // wall_s_per_simulated_ms, max_abs_deviation_percent, on_front, recommended), for pages.
  nlohmann::json rows = nlohmann::json::array();
  std::string recommendation;
};

// Analyses the finished jobs: `outcomes` parallel to `jobs` (study_jobs(study, threads)).
// Runs whose jobs have not all finished are left out (a partial study while it runs); the
// reference's seeds must all have finished (else analysed = false). A failed run is a failed
// row; a failed reference or settle job leaves the study unanalysed with the reason.
// `png_path` non-empty: the chart is also written there as PNG. Throws Error(kIo) when a
// succeeded job's result cannot be read.
StudyOutputs study_outputs(const StudySpec& study, const std::vector<StudyJob>& jobs,
                           const std::vector<StudyJobOutcome>& outcomes, double study_wall_s,
                           const std::string& png_path = "");

}  // namespace magbrush
