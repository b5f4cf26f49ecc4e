// The pages of the dashboard (dashboard.h), one file each: dashboard_home.cc,
// dashboard_sweep.cc, dashboard_study.cc, dashboard_job.cc. Internal to server/http/.
//
// A page function returns the whole document; it throws HttpError for an answer with another
// status (404 for an unknown id), which Dashboard turns into an error page.
#pragma once

#include <httplib.h>

#include <cstdint>
#include <string>

#include "jobs/queue.h"

namespace magbrush::http {

struct PageReply {
  int status = 200;
  std::string html;
};

// Seconds since the epoch, the clock the Queue stamps its records with.
double now_s();
// The id in a page's path; HttpError 404 "no <what> ..." when it is not a decimal id.
std::int64_t id_or_404(const std::string& text, const char* what);
// <span class="state-NAME">NAME</span>
std::string state_html(JobState state);
// The estimated time left of a running job from its progress and elapsed wall time; "" when
// it has not progressed yet.
std::string job_eta_text(const JobRecord& job, double now_s);

PageReply home_page(Queue& queue, const httplib::Request& req);
PageReply sweep_page(Queue& queue, const httplib::Request& req, const std::string& id_text);
// The study page of a sweep submitted by `magbrush study --submit` (dashboard_study.cc), and
// its files ("study.svg", "study.csv", "noise.csv", "report.md"); HttpError 404 for a sweep
// that is not a study, 409 for a file before the reference's seeds have finished.
PageReply study_page(Queue& queue, const std::string& data_dir, const std::string& id_text);
void study_file(Queue& queue, const std::string& data_dir, const std::string& id_text,
                const std::string& name, httplib::Response& res);
PageReply job_page(Queue& queue, const std::string& data_dir, const httplib::Request& req,
                   const std::string& id_text);

// The pictures of a succeeded job ("brush": Fig. 5, "potential": Fig. 15, "field": Fig. 3)
// as PNG, drawn on first request into DATA/pictures/ (result_pictures.h) and kept there;
// the time series of its result as CSV. HttpError 404 / 409 when there is no result.
void job_picture(Queue& queue, const std::string& data_dir, const std::string& id_text,
                 const std::string& kind, httplib::Response& res);
// The XDMF 3 sidecar of the result (io/xdmf.h), naming the HDF5 download job-ID.h5.
void job_xdmf(Queue& queue, const std::string& data_dir, const std::string& id_text,
              httplib::Response& res);
void job_series_csv(Queue& queue, const std::string& data_dir, const std::string& id_text,
                    httplib::Response& res);

}  // namespace magbrush::http
