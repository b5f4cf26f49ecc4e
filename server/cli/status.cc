// `magbrush status [ID] [--job]`: the sweeps on a server, one sweep with its jobs, or one job.
#include <cstdio>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/text_table.h"

namespace magbrush {
namespace {

using nlohmann::json;

struct StatusFlags {
  std::string id;
  ClientOptions client;
  bool job = false;
};

json fetch(ApiClient& c, const std::string& path) {
  const HttpReply r = c.get(path);
  if (r.status == 404) throw Error(Code::kInvalidInput, r.error_message());
  if (r.status != 200)
    throw Error(Code::kIo,
                "GET " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
  return r.json();
}

void status(const StatusFlags& f) {
  ApiClient c = f.client.connect();
  if (f.id.empty()) {
    std::vector<std::vector<json>> rows;
    const json list = fetch(c, "/sweeps");
    for (const auto& s : list["sweeps"]) {
      const json& n = s["counts"];
      rows.push_back({s["id"], s["name"], s["job_count"], n["queued"], n["running"], n["succeeded"],
                      n["failed"], n["cancelled"], progress_bar(s["progress"].get<double>(), 20)});
    }
    std::fputs(text_table({"sweep", "name", "jobs", "queued", "running", "succeeded", "failed",
                           "cancelled", "progress"},
                          rows)
                   .c_str(),
               stdout);
    return;
  }
  if (f.job) {
    std::printf("%s\n", dump_json(fetch(c, "/jobs/" + f.id), 2).c_str());
    return;
  }
  const json s = fetch(c, "/sweeps/" + f.id);
  std::printf("sweep %s \"%s\" (%s over %s): %s", f.id.c_str(),
              s["name"].get<std::string>().c_str(), s["mode"].get<std::string>().c_str(),
              dump_json(s["axes"]).c_str(), progress_bar(s["progress"].get<double>()).c_str());
  if (!s["eta_s"].is_null()) std::printf(", ETA %.0f s", s["eta_s"].get<double>());
  std::printf("\n\n");
  std::vector<std::vector<json>> rows;
  const json jobs = fetch(c, "/jobs?sweep=" + f.id + "&limit=10000");
  for (const auto& j : jobs["jobs"]) {
    rows.push_back({j["id"], j["state"], j["progress"], j["attempts"], j["cache"]["hit"],
                    j["error"].is_null()
                        ? json()
                        : json(j["error"]["code"].get<std::string>() + ": " +
                               j["error"]["message"].get<std::string>().substr(0, 60))});
  }
  std::fputs(
      text_table({"job", "state", "progress", "attempts", "cache hit", "error"}, rows).c_str(),
      stdout);
}

const CommandRegistrar reg("status", [](cli::App& app) {
  auto f = std::make_shared<StatusFlags>();
  cli::App* c = app.add_subcommand(
      "status", "Show the sweeps on a server, one sweep and its jobs, or one job (--job)");
  c->add_option("id", f->id, "Sweep id (or job id with --job)");
  c->add_flag("--job", f->job, "ID is a job id");
  f->client.add_to(*c);
  c->callback([f] { status(*f); });
});

}  // namespace
}  // namespace magbrush
