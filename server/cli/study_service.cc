#include "server/cli/study_service.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "io/text_file.h"
#include "jobs/json_input.h"
#include "server/cli/sweep_summary.h"

namespace magbrush {
namespace {

using nlohmann::json;

// Through a temporary file and a rename: a killed study leaves no half-written output.
void write_file(const std::filesystem::path& path, const std::string& text) {
  write_text_atomically(path.string(), text);
}

double number_or_zero(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : 0.0;
}

// The job a cache hit reuses (its "cache" object's source_job), 0 for a job that ran.
std::int64_t cache_source(const json& job) {
  const auto cache = job.find("cache");
  if (cache == job.end() || !cache->is_object() || !cache->value("hit", false)) return 0;
  const auto source = cache->find("source_job");
  return source != cache->end() && source->is_number_integer() ? source->get<std::int64_t>() : 0;
}

}  // namespace

void write_study_outputs(const StudySpec& study, const std::vector<StudyJob>& jobs,
                         const std::vector<StudyJobOutcome>& outcomes, double wall_s,
                         const std::string& dir_text) {
  const std::filesystem::path dir(dir_text);
  std::filesystem::create_directories(dir);
  const StudyOutputs out =
      study_outputs(study, jobs, outcomes, wall_s, (dir / "study.png").string());
  if (!out.analysed) {
    throw Error(Code::kInvalidInput, out.why_not, Where{.pointer = "/reference"});
  }
  write_file(dir / "study.csv", out.study_csv);
  write_file(dir / "noise.csv", out.noise_csv);
  write_file(dir / "study.svg", out.svg);
  write_file(dir / "report.md", out.report_md);
  std::fprintf(stderr, "study done in %.1f s: %s/{study.csv, noise.csv, study.svg, report.md}\n",
               wall_s, dir.string().c_str());
}

void submit_study(const StudyCommand& o) {
  const std::filesystem::path spec_path(o.spec_path);
  const json j = read_json_file(o.spec_path);
  const StudySpec s = parse_study_spec(j, spec_path.parent_path().string());
  json sweep = study_sweep_spec(s, j, o.threads);
  sweep["name"] = "method study " + spec_path.filename().string();
  ApiClient client = o.client.connect();
  const HttpReply r = client.post("/sweeps", sweep);
  if (r.status != 201) {
    throw Error(
        r.status == 422 || r.status == 400 || r.status == 413 ? Code::kInvalidInput : Code::kIo,
        "server refused the study " + o.spec_path + " (HTTP " + std::to_string(r.status) +
            "): " + r.error_message());
  }
  const json created = r.json();
  const std::string id = std::to_string(created["id"].get<std::int64_t>());
  std::printf("study sweep %s: %d jobs (%d cache hits)  %s/studies/%s\n", id.c_str(),
              created["job_count"].get<int>(), created["cache_hits"].get<int>(),
              client.url().c_str(), id.c_str());
  std::fflush(stdout);
}

void collect_study(const StudyCommand& o) {
  ApiClient client = o.client.connect();
  const std::string id = std::to_string(o.collect_sweep);
  const json sweep = get_or_throw(client, "/sweeps/" + id).json();
  if (!sweep.contains("spec") || !sweep["spec"].is_object() || !sweep["spec"].contains("study")) {
    throw Error(Code::kInvalidInput,
                "sweep " + id + " is not a method study (submitted with magbrush study --submit)");
  }
  const std::shared_ptr<const SweepStudy> study = sweep_study(sweep["spec"]["study"]);
  const json list = get_or_throw(client, "/jobs?sweep=" + id + "&limit=10000").json()["jobs"];
  std::vector<json> by_index(study->jobs.size());
  for (const json& job : list) {
    const auto k = job["sweep_index"].get<std::size_t>();
    if (k < by_index.size()) by_index[k] = job;
  }
  const std::filesystem::path dir(o.output_dir);
  std::filesystem::create_directories(dir / "runs");
  std::vector<StudyJobOutcome> outcomes(study->jobs.size());
  bool complete = true;
  double first = 0, last = 0;
  std::size_t cache_hits = 0;
  for (std::size_t k = 0; k < study->jobs.size(); ++k) {
    const json& job = by_index[k];
    if (job.is_null() || job["spec_hash"] != study->jobs[k].spec_hash) {
      throw Error(Code::kInvalidInput, "job " + std::to_string(k) + " of sweep " + id +
                                           " is not the study's job " + std::to_string(k) +
                                           " (another spec hash, or a newer magbrush)");
    }
    StudyJobOutcome& out = outcomes[k];
    out.state = job["state"].get<std::string>();
    const double started = number_or_zero(job, "started_at_s");
    const double finished = number_or_zero(job, "finished_at_s");
    out.wall_s = started > 0 && finished > started ? finished - started : 0.0;
    // The span of the runs this sweep ran; a cache hit ran nothing now (it is created
    // finished), and its run's wall time is that of the job it reuses.
    if (started > 0) {
      first = first == 0 ? started : std::min(first, started);
      last = std::max(last, finished);
    }
    if (cache_source(job) > 0) {
      // The job that ran: a hit names it, but in databases written before that a hit may name
      // another hit.
      json run = job;
      for (int hop = 0; hop < 16 && cache_source(run) > 0; ++hop) {
        run = get_or_throw(client, "/jobs/" + std::to_string(cache_source(run))).json();
      }
      const double s0 = number_or_zero(run, "started_at_s");
      const double s1 = number_or_zero(run, "finished_at_s");
      out.wall_s = s0 > 0 && s1 > s0 ? s1 - s0 : 0.0;
      ++cache_hits;
    }
    if (out.state == "succeeded") {
      out.summary = job["summary"];
      if (study->jobs[k].run) {
        const std::string jid = std::to_string(job["id"].get<std::int64_t>());
        out.result_path = (dir / "runs" / ("job-" + jid + ".h5")).string();
        const int status = client.download("/jobs/" + jid + "/result", out.result_path);
        if (status != 200) {
          throw Error(Code::kIo, "GET /jobs/" + jid + "/result: HTTP " + std::to_string(status));
        }
      }
    } else if (out.state == "failed" || out.state == "cancelled") {
      if (job["error"].is_object()) {
        out.error_code = job["error"].value("code", "");
        out.error_text = job["error"].value("message", "");
      }
    } else {
      complete = false;
    }
  }
  write_study_outputs(study->study, study->jobs, outcomes, last > first ? last - first : 0.0,
                      o.output_dir);
  if (cache_hits > 0) {
    std::fprintf(stderr,
                 "%zu of %zu jobs were cache hits: their wall times are those of the jobs they "
                 "reuse, and the study's time spans the %zu it ran itself\n",
                 cache_hits, study->jobs.size(), study->jobs.size() - cache_hits);
  }
  if (!complete) {
    throw Error(Code::kDiverged, "sweep " + id +
                                     " has unfinished jobs: the outputs hold the finished runs "
                                     "only; collect again when it has finished");
  }
}

}  // namespace magbrush
