// `magbrush cancel ID [--job]`: cancels a sweep's unfinished jobs (or one job). Queued jobs
// stop at once, running ones at their next heartbeat.
#include <cstdio>

#include "core/error.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"

namespace magbrush {
namespace {

struct CancelFlags {
  std::string id;
  ClientOptions client;
  bool job = false;
};

void cancel(const CancelFlags& f) {
  ApiClient c = f.client.connect();
  const std::string path = std::string(f.job ? "/jobs/" : "/sweeps/") + f.id + "/cancel";
  const HttpReply r = c.post(path, nlohmann::json::object());
  if (r.status == 404 || r.status == 409) throw Error(Code::kInvalidInput, r.error_message());
  if (r.status != 200)
    throw Error(Code::kIo,
                "POST " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
  const auto j = r.json();
  if (f.job) {
    std::printf("job %s: %s\n", f.id.c_str(),
                j["cancel_requested"].get<bool>() ? "cancel requested (stops at its next heartbeat)"
                                                  : j["state"].get<std::string>().c_str());
  } else {
    std::printf("sweep %s: %lld jobs cancelled or asked to stop\n", f.id.c_str(),
                (long long)j["jobs_cancelled"].get<std::int64_t>());
  }
}

const CommandRegistrar reg("cancel", [](cli::App& app) {
  auto f = std::make_shared<CancelFlags>();
  cli::App* c = app.add_subcommand("cancel", "Cancel a sweep (or a job with --job)");
  c->add_option("id", f->id, "Sweep id (or job id with --job)")->required();
  c->add_flag("--job", f->job, "ID is a job id");
  f->client.add_to(*c);
  c->callback([f] { cancel(*f); });
});

}  // namespace
}  // namespace magbrush
