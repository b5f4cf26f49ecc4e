// Prometheus text exposition (format 0.0.4) of the queue's state, for GET /api/v1/metrics.
#pragma once

#include <string>

#include "jobs/queue.h"

namespace magbrush {

// magbrush_jobs{state=...} (gauge), magbrush_sweeps (gauge), magbrush_workers (gauge: workers
// seen in the last two lease lengths), magbrush_job_duration_seconds (histogram of the wall
// time of jobs that ran and succeeded).
std::string prometheus_metrics(const QueueStats& stats);

}  // namespace magbrush
