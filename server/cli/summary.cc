// `magbrush summary SWEEP_ID [--csv]`: the sweep's summary table (job id, swept parameters,
// metrics), aligned text or CSV with a header row.
#include <cstdio>

#include "core/error.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/text_table.h"

namespace magbrush {
namespace {

using nlohmann::json;

struct SummaryFlags {
  std::string id;
  ClientOptions client;
  bool csv = false;
};

void summary(const SummaryFlags& f) {
  ApiClient c = f.client.connect();
  const std::string path = "/summary?sweep=" + f.id + (f.csv ? "&format=csv" : "");
  const HttpReply r = c.get(path);
  if (r.status == 404 || r.status == 400) throw Error(Code::kInvalidInput, r.error_message());
  if (r.status != 200)
    throw Error(Code::kIo,
                "GET " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
  if (f.csv) {
    std::fputs(r.body.c_str(), stdout);
    return;
  }
  const json t = r.json();
  std::vector<std::vector<json>> rows;
  for (const auto& row : t["rows"]) rows.push_back(std::vector<json>(row.begin(), row.end()));
  std::fputs(text_table(t["columns"].get<std::vector<std::string>>(), rows).c_str(), stdout);
}

const CommandRegistrar reg("summary", [](CLI::App& app) {
  auto f = std::make_shared<SummaryFlags>();
  CLI::App* c = app.add_subcommand("summary", "Print a sweep's summary table");
  c->add_option("sweep", f->id, "Sweep id")->required();
  c->add_flag("--csv", f->csv, "CSV with a header row");
  f->client.add_to(*c);
  c->callback([f] { summary(*f); });
});

}  // namespace
}  // namespace magbrush
