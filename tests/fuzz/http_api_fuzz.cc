// Fuzzes the HTTP API in process (Api::handle: the pre-routing checks, the routes, their
// handlers and the error mapping, without a socket) on a real SQLite queue in memory and the
// real job validator. An input is one request:
//
//   METHOD TARGET\n          e.g. "POST /api/v1/jobs?rerun=true"
//   Header: value\n ...     any number of headers
//   \n
//   body                    the rest, bytes as they are
//
// Findings besides the sanitizers': an escaped exception, a status outside 200..499 (a 500
// means the server blamed itself for a client's request), an error without a JSON body
// {"error": {"code", "message", "pointer"}}.
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "fuzz_request.h"
#include "jobs/canonical_spec.h"
#include "jobs/queue.h"
#include "server/http/api.h"

namespace {

struct Service {
  std::filesystem::path data_dir;
  std::unique_ptr<magbrush::Queue> queue;
  std::unique_ptr<magbrush::Api> api;
};

Service& service() {
  static Service* s = [] {
    auto* out = new Service;
    std::string dir = (std::filesystem::temp_directory_path() / "magbrush-fuzz-XXXXXX").string();
    FUZZ_CHECK(mkdtemp(dir.data()) != nullptr, "temp dir");
    out->data_dir = dir;
    out->queue = std::make_unique<magbrush::Queue>(":memory:");
    magbrush::ApiOptions o;
    o.data_dir = dir;
    o.schema_dir = MAGBRUSH_SOURCE_DIR "/schemas";
    o.max_body_bytes = 1 << 20;
    o.max_upload_bytes = 1 << 16;
    o.max_sweep_jobs = 16;  // keeps one input fast; the limit logic is the same
    o.validate = magbrush::canonical_job_spec;
    out->api = std::make_unique<magbrush::Api>(*out->queue, o);
    return out;
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  httplib::Request req = magbrush::fuzz::parse_fuzz_request(
      std::string_view(reinterpret_cast<const char*>(data), size));
  httplib::Response res;
  service().api->handle(req, res);  // never throws (api.h); an escape aborts the fuzzer
  FUZZ_CHECK(res.status >= 200 && res.status < 500, "a client's request never gets a 5xx");
  if (res.status >= 400) {
    const auto body = nlohmann::json::parse(res.body, nullptr, false);
    FUZZ_CHECK(body.is_object() && body.contains("error") && body["error"].is_object() &&
                   body["error"].contains("code") && body["error"]["code"].is_string() &&
                   body["error"].contains("message") && body["error"]["message"].is_string(),
               "an error answers with a JSON error body");
  }
  return 0;
}
