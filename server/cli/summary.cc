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

HttpReply get_or_throw(ApiClient& c, const std::string& path) {
  HttpReply r = c.get(path);
  if (r.status == 404 || r.status == 400) throw Error(Code::kInvalidInput, r.error_message());
  if (r.status != 200)
    throw Error(Code::kIo,
                "GET " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
  return r;
}

void summary(const SummaryFlags& f) {
  ApiClient c = f.client.connect();
  if (f.csv) {
    std::fputs(get_or_throw(c, "/summary?sweep=" + f.id + "&format=csv").body.c_str(), stdout);
    return;
  }
  // JSON comes in pages of 10,000 rows; follow next_after to the end.
  std::vector<std::string> columns;
  std::vector<std::vector<json>> rows;
  json after = 0;
  while (!after.is_null()) {
    const json t = get_or_throw(c, "/summary?sweep=" + f.id + "&limit=10000&after=" +
                                       std::to_string(after.get<std::int64_t>()))
                       .json();
    columns = t["columns"].get<std::vector<std::string>>();
    for (const auto& row : t["rows"]) rows.push_back(std::vector<json>(row.begin(), row.end()));
    after = t.value("next_after", json());
  }
  std::fputs(text_table(columns, rows).c_str(), stdout);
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
