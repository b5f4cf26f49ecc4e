// A sweep's summary table and axes from a server, for the commands that read them
// (`magbrush summary`, `magbrush chart`).
#pragma once

#include <string>
#include <vector>

#include "jobs/queue.h"
#include "server/http/client.h"

namespace magbrush {

// GET `path` (under /api/v1); the reply when it is 200. Throws Error(kInvalidInput) for 400 and
// 404 (a bad or unknown id), Error(kIo) with the status for any other answer.
HttpReply get_or_throw(ApiClient& client, const std::string& path);

// The whole summary table of sweep `sweep_id`, following the JSON pages of 10,000 rows.
SummaryTable fetch_summary(ApiClient& client, const std::string& sweep_id);

// The swept pointers of sweep `sweep_id`, in the sweep's order.
std::vector<std::string> fetch_sweep_axes(ApiClient& client, const std::string& sweep_id);

}  // namespace magbrush
