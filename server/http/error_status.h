// The one map from what a handler throws to the HTTP answer: HttpError -> its status;
// SweepTooLarge -> 413; JsonInputError -> 400 (malformed) or 422 (over a limit, refused);
// Error(kInvalidInput) -> 422 invalid_spec; any other exception -> 500, logged on stderr with a
// request id that the body repeats. Internal to server/http/ (used by api.cc).
#pragma once

#include <httplib.h>

#include <atomic>
#include <cstdint>
#include <exception>
#include <string>

namespace magbrush::http {

// Numbers the server's own faults so a logged 500 and its answer share an id.
struct FaultLog {
  std::string id_prefix;  // start time of the server, so request ids differ across restarts
  std::atomic<std::uint64_t> count{0};
};

// Answers the exception `ep` of a handler or of the pre-routing checks. Never throws (a fixed
// 500 body when even that fails, e.g. out of memory).
void answer_exception(const httplib::Request& req, httplib::Response& res, std::exception_ptr ep,
                      FaultLog& faults) noexcept;

// The body of an error status that has none yet (no route, httplib's own 400 and 413).
// Never throws.
void answer_error_status(const httplib::Request& req, httplib::Response& res) noexcept;

}  // namespace magbrush::http
