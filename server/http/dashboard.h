// The web dashboard (docs/dashboard.md): read-only HTML pages served by `magbrush serve` at
// the root, beside the API under /api/v1, on the same port:
//   /             the queue: sweeps with job counts by state, workers and their jobs, running
//                 jobs with progress, simulated time, steps per second and ETA
//   /sweeps/{id}  a sweep: state, the summary table (sortable, CSV and JSON links), the
//                 paper's charts (Figs 10, 11, 14, Table I) and any parameter against any metric
//   /studies/{id} a method study's sweep (`magbrush study --submit`): its chart (study.svg),
//                 its table and recommendation, analysed from the finished jobs, with
//                 /studies/{id}/study.svg, study.csv, noise.csv and report.md
//   /jobs/{id}    a job: state, attempts, errors, summary, downloads, canonical spec
//   /static/...   the embedded CSS and JavaScript (web_assets.h)
// Pages are drawn by the server from the Queue (charts as inline SVG, dashboard_chart.h); the
// small script of server/web/ only refreshes the live parts. Nothing is fetched from
// elsewhere. An unknown id is a page that says so with 404; a bad query parameter (a metric
// or axis that does not exist) a page with the message and 400; a server fault a page with
// 500. Every text from a spec, summary or error is escaped (html.h).
//
// Thread safety: as the Api: handlers run on httplib's threads, the Queue is thread-safe and
// the Dashboard keeps no mutable state.
#pragma once

#include <httplib.h>

#include <string>

#include "jobs/queue.h"

namespace magbrush {

class Dashboard {
 public:
  // `data_dir` is the server's data directory (ApiOptions::data_dir: results/ live there).
  Dashboard(Queue& queue, std::string data_dir);
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;
  // Registers the pages on `server`. The Dashboard must outlive the server.
  void attach(httplib::Server& server);

 private:
  Queue& queue_;
  std::string data_dir_;
};

}  // namespace magbrush
