#include "server/http/worker.h"

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "io/checkpoint.h"
#include "jobs/json_input.h"
#include "server/http/client.h"

namespace magbrush {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string default_name() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string(host) + "-" + std::to_string(getpid());
}

bool stopping(const WorkerOptions& o) { return o.stop && o.stop->load(); }

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// Repeats `call` while the server is unreachable (Error kIo), up to give_up_s; the last
// failure is rethrown.
template <class F>
HttpReply with_retry(const WorkerOptions& o, F call) {
  const auto start = Clock::now();
  double wait_s = 0.2;
  for (;;) {
    try {
      return call();
    } catch (const Error& e) {
      if (e.code() != Code::kIo) throw;
      if (std::chrono::duration<double>(Clock::now() - start).count() > o.give_up_s || stopping(o))
        throw;
      sleep_s(wait_s);
      wait_s = std::min(wait_s * 2, 5.0);
    }
  }
}

// Shared between the run (progress callback) and the heartbeat thread.
struct RunState {
  std::mutex mutex;
  std::condition_variable wake;
  JobProgress progress;
  bool done = false;
  std::atomic<bool> cancel{false};
  std::atomic<bool> lost{false};
};

void heartbeat_loop(const WorkerOptions& o, const std::string& token, double interval_s,
                    RunState& st) {
  ApiClient client(o.server_url, o.token);
  std::unique_lock lock(st.mutex);
  while (!st.done) {
    st.wake.wait_for(lock, std::chrono::duration<double>(interval_s), [&] { return st.done; });
    if (st.done) break;
    const JobProgress p = st.progress;
    lock.unlock();
    try {
      const HttpReply r =
          client.post("/leases/" + token + "/heartbeat", {{"fraction", p.fraction},
                                                          {"simulated_time_s", p.simulated_time_s},
                                                          {"steps_per_s", p.steps_per_s},
                                                          {"phase", p.phase}});
      const json reply = r.json();
      if (r.status == 409) {
        st.lost = true;
      } else if (r.status == 200 && reply.is_object() && reply.contains("cancel") &&
                 reply["cancel"].is_boolean() && reply["cancel"].get<bool>()) {
        st.cancel = true;
      }
    } catch (const std::exception&) {
      // Server unreachable (or a reply it cannot have meant): keep running; the lease
      // survives a short outage, and if it expires the completion is refused and the job runs
      // again elsewhere. Nothing may escape this thread.
    }
    lock.lock();
  }
}

}  // namespace

int run_worker(const WorkerOptions& opts) {
  WorkerOptions o = opts;
  if (o.name.empty()) o.name = default_name();
  if (!o.run) throw Error(Code::kInternal, "worker needs a job runner");
  const std::filesystem::path work_dir = o.work_dir.empty() ? std::filesystem::temp_directory_path()
                                                            : std::filesystem::path(o.work_dir);
  std::filesystem::create_directories(work_dir);
  ApiClient client(o.server_url, o.token);
  int done = 0;
  std::optional<Clock::time_point> idle_since;  // since when claims found the queue empty
  while (!stopping(o) && (o.max_jobs == 0 || done < o.max_jobs)) {
    const HttpReply claim = with_retry(o, [&] {
      return client.post("/leases", {{"worker", o.name}});
    });
    if (claim.status == 204) {
      if (!idle_since) idle_since = Clock::now();
      if (o.idle_exit_s > 0 &&
          std::chrono::duration<double>(Clock::now() - *idle_since).count() >= o.idle_exit_s) {
        std::fprintf(stderr, "worker %s: the queue has been empty for %.0f s; stopping\n",
                     o.name.c_str(), o.idle_exit_s);
        break;
      }
      sleep_s(o.poll_s);
      continue;
    }
    idle_since.reset();
    if (claim.status != 200) {
      throw Error(
          claim.status == 401 ? Code::kInvalidInput : Code::kIo,
          "claiming a job: HTTP " + std::to_string(claim.status) + ": " + claim.error_message());
    }
    const json lease = claim.json();
    if (!lease.is_object() || !lease.contains("lease") || !lease["lease"].is_string() ||
        lease["lease"].get<std::string>().empty() ||
        lease["lease"].get<std::string>().size() > 64 ||
        lease["lease"].get<std::string>().find_first_not_of("0123456789abcdef") !=
            std::string::npos ||
        !lease.contains("job_id") || !lease["job_id"].is_number_integer() ||
        !lease.contains("spec")) {
      throw Error(Code::kIo, "the server's lease reply is not {job_id, lease, spec, ...}: " +
                                 printable(claim.body, 200));
    }
    const std::string token = lease["lease"].get<std::string>();
    const std::int64_t job_id = lease["job_id"].get<std::int64_t>();
    const double heartbeat_s = lease.contains("heartbeat_s") && lease["heartbeat_s"].is_number() &&
                                       lease["heartbeat_s"].get<double>() > 0
                                   ? lease["heartbeat_s"].get<double>()
                                   : 2.0;
    const int attempt = lease.contains("attempt") && lease["attempt"].is_number_integer()
                            ? lease["attempt"].get<int>()
                            : 1;
    // Named by the job alone, not the lease: a worker that died (kill -9, a lost machine) left
    // its partial file and last checkpoint under this name, and the next lease of the job in
    // the same work directory resumes from there (run_job -> ResultWriter::resume), to the same
    // result as an undisturbed run. docs/reliability.md: "Resume on re-queue".
    const std::string stem = "magbrush-job-" + std::to_string(job_id);
    const std::string result = (work_dir / (stem + ".h5")).string();
    const std::string sidecar = (work_dir / (stem + ".xdmf")).string();  // the run's XDMF file
    std::fprintf(stderr, "worker %s: job %lld (attempt %d)\n", o.name.c_str(), (long long)job_id,
                 attempt);
    const std::int64_t state_job =
        lease.contains("initial_state_job") && lease["initial_state_job"].is_number_integer()
            ? lease["initial_state_job"].get<std::int64_t>()
            : 0;
    const std::string state_file = (work_dir / (stem + "-initial-state.h5")).string();
    RunState st;
    std::thread beat(heartbeat_loop, std::cref(o), token, heartbeat_s, std::ref(st));
    json summary;
    std::string fail_code, fail_message;
    RunExtras extras;
    extras.shutdown = o.stop;
    extras.shutdown_grace_s = o.stop_grace_s;
    try {
      const ProgressCallback progress = [&](const JobProgress& p) {
        {
          std::lock_guard lock(st.mutex);
          st.progress = p;
        }
        return !(st.cancel || st.lost);
      };
      Checkpoint state;
      if (state_job != 0) {
        // The final state of the job this one starts from: its result, over HTTP.
        const std::string path = "/jobs/" + std::to_string(state_job) + "/result";
        int status = 0;
        with_retry(o, [&] {
          status = client.download(path, state_file);
          return HttpReply{status, ""};
        });
        if (status != 200) {
          throw Error(Code::kIo, "fetching the initial state: GET " + path + ": HTTP " +
                                     std::to_string(status));
        }
        state = load_initial_state(lease.at("spec"), state_file);
        extras.initial_state = &state;
        extras.initial_state_source = "job " + std::to_string(state_job);
      }
      summary = o.run(lease.at("spec"), result, progress, extras);
    } catch (const Error& e) {
      fail_code = code_name(e.code());
      fail_message = e.what();
    } catch (const std::exception& e) {
      fail_code = "internal";
      fail_message = e.what();
    } catch (...) {
      fail_code = "internal";
      fail_message = "unknown exception";
    }
    {
      std::lock_guard lock(st.mutex);
      st.done = true;
    }
    st.wake.notify_all();
    beat.join();
    if (stopping(o) && fail_code == code_name(Code::kCancelled) && !st.cancel && !st.lost) {
      // Stopped by a signal, not by the job: the run kept its partial file (its last
      // checkpoint) in the work directory; give the lease back so the job is queued again now.
      std::fprintf(stderr, "worker %s: job %lld: %s; releasing its lease\n", o.name.c_str(),
                   (long long)job_id, fail_message.c_str());
      try {
        const HttpReply r =
            client.post("/leases/" + token + "/release",
                        {{"reason", "worker " + o.name + " stopped by a signal: " + fail_message}});
        if (r.status != 200) {
          std::fprintf(stderr, "worker %s: release of job %lld refused: HTTP %d: %s\n",
                       o.name.c_str(), (long long)job_id, r.status, r.error_message().c_str());
        }
      } catch (const std::exception& e) {
        // Unreachable: the lease expires and the job is queued again then, still resumable.
        std::fprintf(stderr, "worker %s: release of job %lld failed (%s); its lease will expire\n",
                     o.name.c_str(), (long long)job_id, e.what());
      }
      break;
    }
    if (st.lost) {
      std::fprintf(stderr, "worker %s: lease of job %lld lost; result dropped\n", o.name.c_str(),
                   (long long)job_id);
      std::filesystem::remove(result);
      std::filesystem::remove(sidecar);
      continue;
    }
    if (fail_code.empty()) {
      HttpReply up =
          with_retry(o, [&] { return client.put_file("/leases/" + token + "/result", result); });
      HttpReply fin = up;
      if (up.status == 200) {
        fin = with_retry(o, [&] {
          return client.post("/leases/" + token + "/complete", {{"summary", summary}});
        });
      }
      if (fin.status == 200) {
        std::fprintf(stderr, "worker %s: job %lld succeeded\n", o.name.c_str(), (long long)job_id);
      } else {
        std::fprintf(stderr, "worker %s: job %lld: completion refused: HTTP %d: %s\n",
                     o.name.c_str(), (long long)job_id, fin.status, fin.error_message().c_str());
        // Refused for good (a bad summary; a result the server cannot store, e.g. its disk is
        // full: 507): the job fails with the server's reason instead of its lease expiring and
        // the job running again into the same refusal. 409: the lease is gone, nothing to say.
        if (fin.status != 409) {
          const bool bad_summary = up.status == 200 && fin.status == 422;
          const std::string message = bad_summary ? fin.error_message()
                                                  : "the server did not take the result (HTTP " +
                                                        std::to_string(fin.status) +
                                                        "): " + fin.error_message();
          with_retry(o, [&] {
            return client.post(
                "/leases/" + token + "/fail",
                {{"code", bad_summary ? "invalid_summary" : "io"}, {"message", message}});
          });
        }
      }
    } else {
      with_retry(o, [&] {
        return client.post("/leases/" + token + "/fail",
                           {{"code", fail_code}, {"message", fail_message}});
      });
    }
    std::error_code ec;
    std::filesystem::remove(result, ec);
    std::filesystem::remove(sidecar, ec);
    std::filesystem::remove(state_file, ec);
    ++done;
  }
  return done;
}

}  // namespace magbrush
