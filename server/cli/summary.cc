// `magbrush summary SWEEP_ID [--csv]`: the sweep's summary table (job id, swept parameters,
// metrics), aligned text or CSV with a header row.
#include <cstdio>

#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/sweep_summary.h"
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
  if (f.csv) {
    std::fputs(get_or_throw(c, "/summary?sweep=" + f.id + "&format=csv").body.c_str(), stdout);
    return;
  }
  const SummaryTable t = fetch_summary(c, f.id);
  std::fputs(text_table(t.columns, t.rows).c_str(), stdout);
}

const CommandRegistrar reg("summary", [](cli::App& app) {
  auto f = std::make_shared<SummaryFlags>();
  cli::App* c = app.add_subcommand("summary", "Print a sweep's summary table");
  c->add_option("sweep", f->id, "Sweep id")->required();
  c->add_flag("--csv", f->csv, "CSV with a header row");
  f->client.add_to(*c);
  c->callback([f] { summary(*f); });
});

}  // namespace
}  // namespace magbrush
