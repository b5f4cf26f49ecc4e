#include "server/http/metrics.h"

#include <sstream>

namespace magbrush {

std::string prometheus_metrics(const QueueStats& stats) {
  std::ostringstream out;
  out << "# HELP magbrush_jobs Jobs in the queue by state.\n# TYPE magbrush_jobs gauge\n";
  for (int i = 0; i < kJobStateCount; ++i) {
    out << "magbrush_jobs{state=\"" << state_name(JobState(i)) << "\"} " << stats.jobs_by_state[i]
        << "\n";
  }
  out << "# HELP magbrush_sweeps Sweeps submitted.\n# TYPE magbrush_sweeps gauge\n"
      << "magbrush_sweeps " << stats.sweeps << "\n";
  out << "# HELP magbrush_workers Workers that claimed or heartbeat recently.\n"
      << "# TYPE magbrush_workers gauge\nmagbrush_workers " << stats.workers_seen << "\n";
  // Buckets from a second to a day: jobs range from test scenes to the paper's runs.
  static const double kBuckets_s[] = {1, 5, 15, 60, 300, 900, 3600, 14400, 86400};
  out << "# HELP magbrush_job_duration_seconds Wall time of jobs that ran and succeeded.\n"
      << "# TYPE magbrush_job_duration_seconds histogram\n";
  double sum = 0.0;
  for (double d : stats.run_durations_s) sum += d;
  for (double le : kBuckets_s) {
    std::size_t n = 0;
    for (double d : stats.run_durations_s) n += d <= le ? 1 : 0;
    out << "magbrush_job_duration_seconds_bucket{le=\"" << le << "\"} " << n << "\n";
  }
  out << "magbrush_job_duration_seconds_bucket{le=\"+Inf\"} " << stats.run_durations_s.size()
      << "\n"
      << "magbrush_job_duration_seconds_sum " << sum << "\n"
      << "magbrush_job_duration_seconds_count " << stats.run_durations_s.size() << "\n";
  return out.str();
}

}  // namespace magbrush
