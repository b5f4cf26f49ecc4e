// `magbrush demo`: the service end to end for a newcomer. Starts `magbrush serve` with the
// embedded defaults (./magbrush.db, ./magbrush-data/, a worker per core), submits
// schemas/examples/small-sweep.json (the small scene without and with the counter magnet, at
// two angles), shows progress, prints the summary table, the server's URL and the sweep's dashboard
// page. A second run answers from the cache. --keep-serving leaves the server up until Ctrl-C.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/cli/command_registry.h"
#include "server/cli/text_table.h"
#include "server/http/client.h"
#include "server/http/schema_dir.h"

namespace magbrush {
namespace {

using nlohmann::json;

struct DemoFlags {
  int port = 0;
  int workers = -1;
  bool keep_serving = false;
  std::string schemas;
};

// Starts serve with stdout on a pipe; returns its pid and the URL from its first line.
std::pair<pid_t, std::string> start_server(const DemoFlags& f) {
  int fds[2];
  if (pipe(fds) != 0) throw Error(Code::kIo, "pipe failed");
  std::vector<std::string> argv = {"magbrush", "serve", "--port", std::to_string(f.port)};
  if (f.workers >= 0) argv.insert(argv.end(), {"--workers", std::to_string(f.workers)});
  if (!f.schemas.empty()) argv.insert(argv.end(), {"--schemas", f.schemas});
  const pid_t pid = fork();
  if (pid < 0) throw Error(Code::kIo, "fork failed");
  if (pid == 0) {
    dup2(fds[1], 1);
    close(fds[0]);
    close(fds[1]);
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv("/proc/self/exe", a.data());
    _exit(127);
  }
  close(fds[1]);
  std::string line;
  pollfd p{fds[0], POLLIN, 0};
  while (line.find('\n') == std::string::npos && poll(&p, 1, 30000) > 0) {
    char buf[512];
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;
    line.append(buf, std::size_t(n));
  }
  close(fds[0]);
  const auto at = line.find("listening on ");
  if (at == std::string::npos) {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
    throw Error(Code::kIo, "magbrush serve did not start (port in use? try --port 0)");
  }
  std::fputs(line.c_str(), stdout);
  std::string url = line.substr(at + 13);
  return {pid, url.substr(0, url.find(' '))};
}

void demo(const DemoFlags& f) {
  const std::string schemas = find_schema_dir(f.schemas);
  const std::string sweep_path = schemas + "/examples/small-sweep.json";
  if (!std::ifstream(sweep_path))
    throw Error(Code::kIo, "cannot find " + sweep_path + " (use --schemas DIR)");
  const json sweep = read_json_file(sweep_path);
  DemoFlags g = f;
  g.schemas = schemas;
  const auto [pid, url] = start_server(g);
  ApiClient client(url, "");
  const HttpReply r = client.post("/sweeps", sweep);
  if (r.status != 201) {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
    throw Error(Code::kIo, "submitting the demo sweep: HTTP " + std::to_string(r.status) + ": " +
                               r.error_message());
  }
  const json created = r.json();
  const std::string id = std::to_string(created["id"].get<int>());
  std::printf("submitted sweep %s: %d jobs, %d answered from the cache\n", id.c_str(),
              created["job_count"].get<int>(), created["cache_hits"].get<int>());
  for (;;) {
    const json s = client.get("/sweeps/" + id).json();
    std::fprintf(stderr, "\r%s %d of %d finished   ",
                 progress_bar(s["progress"].get<double>()).c_str(),
                 s["counts"]["succeeded"].get<int>() + s["counts"]["failed"].get<int>() +
                     s["counts"]["cancelled"].get<int>(),
                 s["job_count"].get<int>());
    if (s["finished"].get<bool>()) break;
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  std::fprintf(stderr, "\n");
  const json t = client.get("/summary?sweep=" + id).json();
  // The swept parameters and the paper's Table I metrics; the full table has every metric.
  const std::vector<std::string> all = t["columns"].get<std::vector<std::string>>();
  const std::vector<std::string> key = {
      "carriers_in_nip_mean",        "carriers_in_nip_stderr",         "shear_per_contact_uN_mean",
      "shear_per_contact_uN_stderr", "development_roll_contacts_mean", "wall_time_s"};
  std::vector<std::size_t> shown;
  for (std::size_t c = 0; c < all.size(); ++c) {
    if (all[c] == "job_id" || all[c].rfind("/", 0) == 0 ||
        std::find(key.begin(), key.end(), all[c]) != key.end()) {
      shown.push_back(c);
    }
  }
  std::vector<std::string> columns;
  for (std::size_t c : shown) columns.push_back(all[c]);
  std::vector<std::vector<json>> rows;
  for (const auto& row : t["rows"]) {
    rows.emplace_back();
    for (std::size_t c : shown) rows.back().push_back(row[c]);
  }
  std::printf(
      "\nsummary of sweep %s, main columns (all %zu: magbrush summary %s --csv --server %s, or SQL "
      "on "
      "the summaries table):\n\n%s\n",
      id.c_str(), all.size(), id.c_str(), url.c_str(), text_table(columns, rows).c_str());
  for (const auto& j : client.get("/jobs?sweep=" + id + "&state=failed").json()["jobs"]) {
    std::printf("job %lld failed: %s\n", (long long)j["id"].get<std::int64_t>(),
                dump_json(j["error"]).c_str());
  }
  std::printf("server: %s/api/v1/sweeps/%s  (API: docs/api.md)\n", url.c_str(), id.c_str());
  std::printf("dashboard: %s/sweeps/%s  (charts, the brush, the queue: docs/dashboard.md)\n",
              url.c_str(), id.c_str());
  if (!f.keep_serving) {
    std::printf(
        "the server stops now; to browse the sweep, run `magbrush demo --keep-serving`, or "
        "`magbrush serve` here and open http://127.0.0.1:8080/sweeps/%s\n",
        id.c_str());
  }
  std::fflush(stdout);
  if (f.keep_serving) {
    std::printf("serving until Ctrl-C\n");
    std::fflush(stdout);
    waitpid(pid, nullptr, 0);
    return;
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

const CommandRegistrar reg("demo", [](cli::App& app) {
  auto f = std::make_shared<DemoFlags>();
  cli::App* c =
      app.add_subcommand("demo", "Serve, run the small demo sweep, print its summary table");
  c->add_option("--port", f->port, "Port of the server (0: any free port)")->capture_default_str();
  c->add_option("--workers", f->workers, "Local workers (default: one per core)");
  c->add_flag("--keep-serving", f->keep_serving, "Leave the server running after the sweep");
  c->add_option("--schemas", f->schemas,
                "schemas/ directory (default: found next to the executable)");
  c->callback([f] { demo(*f); });
});

}  // namespace
}  // namespace magbrush
