// `magbrush study --submit` and `--collect` against a real server: `magbrush serve` on a free
// loopback port with two real local workers (separate processes, fetching the settled state
// over HTTP), the tiny study (schemas/examples/study-tiny.json), and the same study run
// locally: the same jobs, seeds, threads and initial state give the same study.csv (every
// metric bit for bit; only the wall-time columns differ). The dashboard's study page analyses
// the same finished jobs and serves the same table.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/serve_process.h"

namespace magbrush {
namespace study_service_test {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::eventually;
using testing::file_text;
using testing::ServeProcess;
using testing::TempDir;

const std::string kTiny = std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/study-tiny.json";

// Runs the CLI to completion (stderr to `log`); returns exit status and stdout.
std::pair<int, std::string> run_cli(std::vector<std::string> args, const std::string& log,
                                    double timeout_s = 560.0) {
  args.insert(args.begin(), MAGBRUSH_BINARY);
  return testing::run_to_end(args, {}, log, timeout_s);
}

// CSV lines split into cells (quoted cells kept with their quotes: compared as text).
std::vector<std::vector<std::string>> cells_of(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(csv);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells(1);
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) {
        cells.emplace_back();
      } else {
        cells.back() += c;
      }
    }
    rows.push_back(cells);
  }
  return rows;
}

// Whether the sweep has finished (no job queued or running) within timeout_s.
bool sweep_finishes(ApiClient& client, const std::string& id, double timeout_s) {
  return eventually(
      [&] {
        const HttpReply r = client.get("/sweeps/" + id);
        return r.status == 200 && r.json()["finished"].get<bool>();
      },
      timeout_s);
}

// Without the columns that depend on wall time (the cost, and the front and recommendation
// that order runs by it).
std::vector<std::vector<std::string>> without_wall_columns(
    std::vector<std::vector<std::string>> rows) {
  const std::vector<std::string> header = rows.at(0);
  for (auto& r : rows) {
    std::vector<std::string> kept;
    for (std::size_t c = 0; c < r.size() && c < header.size(); ++c) {
      const std::string& h = header[c];
      if (h == "wall_s" || h == "wall_s_per_simulated_ms" || h == "particle_steps_per_s" ||
          h == "on_front" || h == "recommended") {
        continue;
      }
      kept.push_back(r[c]);
    }
    r = kept;
  }
  return rows;
}

TEST(StudyService, TinyStudyViaTheServiceGivesTheLocalStudysNumbers) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "build the magbrush executable first";
  TempDir dir;
  const std::string d = dir.path().string();
  ServeProcess serve(d, {"--workers", "2", "--heartbeat-s", "0.5"});

  // Submitted first, so that the workers run it while the local study runs here.
  const auto [submit_status, submit_out] =
      run_cli({"study", kTiny, "--submit", "--threads", "1", "--server", serve.url()},
              d + "/submit.err", 60.0);
  ASSERT_EQ(submit_status, 0) << file_text(d + "/submit.err");
  ASSERT_EQ(submit_out.rfind("study sweep ", 0), 0u) << submit_out;
  const std::string id = submit_out.substr(12, submit_out.find(':') - 12);

  const auto [local_status, local_out] =
      run_cli({"study", kTiny, "-o", d + "/local", "--threads", "1"}, d + "/local.err");
  ASSERT_EQ(local_status, 0) << file_text(d + "/local.err");

  ApiClient client(serve.url(), "");
  ASSERT_TRUE(sweep_finishes(client, id, 560.0)) << file_text(d + "/serve.log");

  // The dependency: every run started after the settle job (index 0) had succeeded, from its
  // final state (named by its spec hash).
  const json jobs = client.get("/jobs?sweep=" + id).json()["jobs"];
  ASSERT_EQ(jobs.size(), 1u + 2u + 1u + 5u);
  const json& settle = jobs[0];
  ASSERT_EQ(settle["state"], "succeeded");
  for (std::size_t k = 1; k < jobs.size(); ++k) {
    const json spec =
        client.get("/jobs/" + std::to_string(jobs[k]["id"].get<int>())).json()["spec"];
    EXPECT_EQ(spec["run"]["initial_state"]["settle_spec_hash"], settle["spec_hash"]);
    EXPECT_GE(jobs[k]["started_at_s"].get<double>(), settle["finished_at_s"].get<double>());
  }

  const auto [collect_status, collect_out] =
      run_cli({"study", "--collect", id, "-o", d + "/service", "--server", serve.url()},
              d + "/collect.err", 120.0);
  ASSERT_EQ(collect_status, 0) << file_text(d + "/collect.err");
  for (const char* f : {"study.csv", "noise.csv", "study.svg", "study.png", "report.md"}) {
    EXPECT_TRUE(fs::exists(fs::path(d) / "service" / f)) << f;
  }

  // Same specs, seeds, threads and initial state: the same numbers, the failed variant as a
  // failed row with the same check, step and message.
  const std::string local_csv = file_text(d + "/local/study.csv");
  const std::string service_csv = file_text(d + "/service/study.csv");
  const auto local_rows = cells_of(local_csv), service_rows = cells_of(service_csv);
  ASSERT_EQ(local_rows.size(), 1u + 1u + 1u + 5u) << local_csv;
  EXPECT_EQ(without_wall_columns(service_rows), without_wall_columns(local_rows))
      << "local:\n"
      << local_csv << "\nservice:\n"
      << service_csv;
  EXPECT_EQ(file_text(d + "/service/noise.csv"), file_text(d + "/local/noise.csv"));
  EXPECT_NE(service_csv.find(",failed,"), std::string::npos) << service_csv;

  // The dashboard analyses the same jobs: the same study.csv as --collect, wall columns too
  // (both take the jobs' run times from the queue), and a page with the chart and the table.
  httplib::Client web(serve.url());
  const auto page = web.Get("/studies/" + id);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<table class=\"study\""), std::string::npos);
  EXPECT_NE(page->body.find("dt_s=1e-06"), std::string::npos);
  EXPECT_NE(page->body.find("/studies/" + id + "/study.svg"), std::string::npos);
  const auto table = web.Get("/studies/" + id + "/study.csv");
  ASSERT_TRUE(table);
  EXPECT_EQ(table->status, 200);
  EXPECT_EQ(table->body, service_csv);
  const auto svg = web.Get("/studies/" + id + "/study.svg");
  ASSERT_TRUE(svg);
  EXPECT_EQ(svg->status, 200);
  EXPECT_NE(svg->body.find("<svg"), std::string::npos);
  const auto home = web.Get("/");
  ASSERT_TRUE(home);
  EXPECT_NE(home->body.find("href=\"/studies/" + id + "\""), std::string::npos);
  // A sweep that is not a study has no study page.
  EXPECT_EQ(web.Get("/studies/999")->status, 404);

  // The same study again: every job that succeeded is a cache hit, created finished; the
  // failed variant runs again. The hits' wall times are those of the jobs they reuse (not 0),
  // and the study's time spans the run it ran itself (not the seconds since 1970).
  const auto [again_status, again_out] =
      run_cli({"study", kTiny, "--submit", "--threads", "1", "--server", serve.url()},
              d + "/again.err", 60.0);
  ASSERT_EQ(again_status, 0) << file_text(d + "/again.err");
  EXPECT_NE(again_out.find("(8 cache hits)"), std::string::npos) << again_out;
  const std::string again_id = again_out.substr(12, again_out.find(':') - 12);
  ASSERT_TRUE(sweep_finishes(client, again_id, 300.0)) << file_text(d + "/serve.log");
  const auto [recollect_status, recollect_out] =
      run_cli({"study", "--collect", again_id, "-o", d + "/again", "--server", serve.url()},
              d + "/recollect.err", 120.0);
  ASSERT_EQ(recollect_status, 0) << file_text(d + "/recollect.err");
  const auto again_rows = cells_of(file_text(d + "/again/study.csv"));
  EXPECT_EQ(without_wall_columns(again_rows), without_wall_columns(service_rows));
  const std::vector<std::string>& header = service_rows.at(0);
  const auto column = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t wall = column("wall_s"), outcome = column("outcome");
  ASSERT_LT(wall, header.size());
  ASSERT_EQ(again_rows.size(), service_rows.size());
  for (std::size_t r = 1; r < service_rows.size(); ++r) {
    if (service_rows[r][outcome] != "ok") continue;
    EXPECT_EQ(again_rows[r][wall], service_rows[r][wall]) << "row " << r;
    EXPECT_GT(std::stod(again_rows[r][wall]), 0.0) << "row " << r;
  }
  const std::string recollect_log = file_text(d + "/recollect.err");
  EXPECT_NE(recollect_log.find("8 of 9 jobs were cache hits"), std::string::npos) << recollect_log;
  const std::size_t done = recollect_log.find("study done in ");
  ASSERT_NE(done, std::string::npos) << recollect_log;
  EXPECT_LT(std::stod(recollect_log.substr(done + 14)), 300.0) << recollect_log;
  // The dashboard takes the same wall times.
  const auto again_table = web.Get("/studies/" + again_id + "/study.csv");
  ASSERT_TRUE(again_table);
  EXPECT_EQ(again_table->body, file_text(d + "/again/study.csv"));

  // `magbrush run` of a run's spec: refused without the state it names, and with the settle
  // job's result (here the local study's settle file) the service job's numbers.
  const json ref = client.get("/jobs/" + std::to_string(jobs[1]["id"].get<int>())).json();
  std::ofstream(d + "/ref.json") << ref["spec"].dump();
  const auto [refused, refused_out] =
      run_cli({"run", d + "/ref.json", "-o", d + "/ref.h5"}, d + "/refused.err", 60.0);
  EXPECT_NE(refused, 0);
  EXPECT_NE(file_text(d + "/refused.err").find("--initial-state"), std::string::npos)
      << file_text(d + "/refused.err");
  const auto [ran, ran_out] = run_cli(
      {"run", d + "/ref.json", "-o", d + "/ref.h5", "--initial-state", d + "/local/settle.h5"},
      d + "/ran.err", 120.0);
  ASSERT_EQ(ran, 0) << file_text(d + "/ran.err");
  const json summary = json::parse(ran_out);
  for (const char* key : {"carriers_in_nip_mean", "shear_per_contact_uN_mean",
                          "development_roll_contacts_mean", "brush_speed_ratio_nip_mean"}) {
    EXPECT_EQ(summary[key], ref["summary"][key]) << key;
  }
  // A state file that is not the named job's result is refused.
  const auto [wrong, wrong_out] =
      run_cli({"run", d + "/ref.json", "-o", d + "/wrong.h5", "--initial-state", d + "/ref.h5"},
              d + "/wrong.err", 60.0);
  EXPECT_NE(wrong, 0);
  EXPECT_NE(file_text(d + "/wrong.err").find("not of"), std::string::npos)
      << file_text(d + "/wrong.err");
}

}  // namespace study_service_test
}  // namespace magbrush
