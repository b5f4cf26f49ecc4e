// `magbrush submit SPEC.json [--server URL] [--wait] [--rerun]`: submits a sweep spec (a
// file with "axes") or a job spec to a running server and prints the ids; --wait shows a
// progress bar until every job has finished (exit status 3 if any failed).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/text_table.h"

namespace magbrush {
namespace {

using nlohmann::json;

struct SubmitFlags {
  std::string file;
  ClientOptions client;
  bool wait = false, rerun = false;
  double poll_s = 1.0;
};

// Polls a sweep (or a job) until it has finished; returns true when nothing failed.
bool wait_for(ApiClient& client, const std::string& path, bool is_sweep, double poll_s) {
  const bool tty = isatty(2);
  auto last_line = std::chrono::steady_clock::now() - std::chrono::hours(1);
  for (;;) {
    const HttpReply r = client.get(path);
    if (r.status != 200)
      throw Error(Code::kIo,
                  "GET " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
    const json s = r.json();
    double fraction = 0.0;
    std::string detail;
    bool finished = false, ok = true;
    if (is_sweep) {
      fraction = s["progress"].get<double>();
      const json& c = s["counts"];
      detail = std::to_string(c["succeeded"].get<int>()) + " done, " +
               std::to_string(c["running"].get<int>()) + " running, " +
               std::to_string(c["queued"].get<int>()) + " queued, " +
               std::to_string(c["failed"].get<int>()) + " failed";
      if (!s["eta_s"].is_null() && !s["finished"].get<bool>()) {
        detail += ", ETA " + std::to_string(int(s["eta_s"].get<double>())) + " s";
      }
      finished = s["finished"].get<bool>();
      ok = c["failed"].get<int>() == 0 && c["cancelled"].get<int>() == 0;
    } else {
      fraction = s["progress"].get<double>();
      detail = s["state"].get<std::string>();
      const std::string st = s["state"];
      finished = st == "succeeded" || st == "failed" || st == "cancelled";
      ok = st == "succeeded";
    }
    const auto now = std::chrono::steady_clock::now();
    if (tty) {
      std::fprintf(stderr, "\r%s %s   ", progress_bar(fraction).c_str(), detail.c_str());
    } else if (finished || now - last_line > std::chrono::seconds(10)) {
      std::fprintf(stderr, "%s %s\n", progress_bar(fraction).c_str(), detail.c_str());
      last_line = now;
    }
    if (finished) {
      if (tty) std::fprintf(stderr, "\n");
      return ok;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
}

void submit(const SubmitFlags& f) {
  const json spec = read_json_file(f.file);
  const bool is_sweep = spec.is_object() && spec.contains("axes");
  ApiClient client = f.client.connect();
  const std::string path =
      std::string(is_sweep ? "/sweeps" : "/jobs") + (f.rerun ? "?rerun=true" : "");
  const HttpReply r = client.post(path, spec);
  if (r.status != 201) {
    throw Error(r.status == 422 || r.status == 400 || r.status == 413 || r.status == 415
                    ? Code::kInvalidInput
                    : Code::kIo,
                "server refused " + f.file + " (HTTP " + std::to_string(r.status) +
                    "): " + r.error_message());
  }
  const json created = r.json();
  const std::string id = std::to_string(created["id"].get<std::int64_t>());
  if (is_sweep) {
    std::printf("sweep %s: %d jobs (%d cache hits)  %s/api/v1/sweeps/%s\n", id.c_str(),
                created["job_count"].get<int>(), created["cache_hits"].get<int>(),
                client.url().c_str(), id.c_str());
  } else {
    std::printf("job %s: %s (%s)  %s/api/v1/jobs/%s\n", id.c_str(),
                created["state"].get<std::string>().c_str(),
                created["cache"]["note"].get<std::string>().c_str(), client.url().c_str(),
                id.c_str());
  }
  std::fflush(stdout);
  if (f.wait && !wait_for(client, (is_sweep ? "/sweeps/" : "/jobs/") + id, is_sweep, f.poll_s)) {
    throw Error(Code::kDiverged, std::string(is_sweep ? "sweep " : "job ") + id +
                                     ": some jobs failed or were cancelled (magbrush status " + id +
                                     ")");
  }
}

const CommandRegistrar reg("submit", [](cli::App& app) {
  auto f = std::make_shared<SubmitFlags>();
  cli::App* c =
      app.add_subcommand("submit", "Submit a sweep spec (with axes) or a job spec to a server");
  c->add_option("spec", f->file, "Sweep or job spec (JSON)")->required();
  f->client.add_to(*c);
  c->add_flag("--wait", f->wait, "Show progress until every job has finished");
  c->add_flag("--rerun", f->rerun, "Run even when the same spec already succeeded");
  c->add_option("--poll-s", f->poll_s, "Seconds between progress polls with --wait")
      ->capture_default_str();
  c->callback([f] { submit(*f); });
});

}  // namespace
}  // namespace magbrush
