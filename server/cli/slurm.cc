// `magbrush slurm submit SWEEP_ID [--partition P] [--array N] [--time T] [--max-jobs K]
// [--dry-run] ...`: writes the Slurm array script (deploy/slurm/magbrush-workers.sbatch, filled
// in) whose tasks are the sweep's workers, and submits it with sbatch. The server keeps the
// queue; the array's tasks only claim from it (docs/reliability.md "Slurm").
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/error.h"
#include "server/cli/client_options.h"
#include "server/cli/command_registry.h"
#include "server/cli/slurm_template.h"

namespace magbrush {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SlurmSubmitFlags {
  std::int64_t sweep_id = 0;
  ClientOptions client;
  std::string partition;
  int array = 0;  // 0: the sweep's queued jobs, at most max_array
  int max_array = 64;
  std::string time;
  int max_jobs = 0;
  int cpus_per_task = 1;
  std::string dir;       // script and logs; default magbrush-slurm/sweep-ID
  std::string work_dir;  // the workers' shared results directory; default DIR/work
  double idle_exit_s = 60.0;
  double stop_grace_s = 20.0;
  int signal_s = 90;
  std::string magbrush;  // the executable the tasks run; default this one
  bool dry_run = false;
};

// `s` as one word for bash: single-quoted.
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// 60 -> "60", 0.5 -> "0.5": the shortest form of a number of seconds.
std::string number_text(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

// The sweep's record from the server; clear errors for an unknown sweep and a server that
// cannot be reached or refuses.
json fetch_sweep(const SlurmSubmitFlags& f) {
  ApiClient c = f.client.connect();
  const std::string path = "/sweeps/" + std::to_string(f.sweep_id);
  HttpReply r;
  try {
    r = c.get(path);
  } catch (const Error& e) {
    // The client's message names the URL: add where it came from and why it matters here.
    throw Error(Code::kIo, e.message() +
                               " (--server or $MAGBRUSH_SERVER); the array's workers need that "
                               "server too");
  }
  if (r.status == 404) {
    throw Error(Code::kInvalidInput, "sweep " + std::to_string(f.sweep_id) + " is not on " +
                                         f.client.server_url() + " (magbrush status lists them)");
  }
  if (r.status != 200) {
    throw Error(Code::kIo, "GET " + path + " on " + f.client.server_url() + ": HTTP " +
                               std::to_string(r.status) + ": " + r.error_message());
  }
  const json s = r.json();
  if (!s.is_object() || !s.contains("counts") || !s["counts"].is_object() ||
      !s["counts"].contains("queued") || !s["counts"]["queued"].is_number_integer()) {
    throw Error(Code::kIo, "the server's reply to GET " + path + " has no counts/queued");
  }
  return s;
}

// The directory on PATH holding `name`, or empty.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / name;
    if (end > start && ::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return "";
}

// Runs `argv` (no shell), returns its stdout; throws Error(kIo) with its status otherwise.
std::string run_capture(const std::vector<std::string>& argv) {
  int out[2];
  if (::pipe(out) != 0) throw Error(Code::kIo, std::string("pipe: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(Code::kIo, std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::close(out[1]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    std::perror("magbrush slurm: exec");
    ::_exit(127);
  }
  ::close(out[1]);
  std::string text;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(out[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(out[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw Error(Code::kIo,
                argv[0] + " failed (" +
                    (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                       : "signal " + std::to_string(WTERMSIG(status))) +
                    "); its message is above");
  }
  return text;
}

void check_word(const std::string& value, const std::regex& allowed, const char* option,
                const char* what) {
  if (!std::regex_match(value, allowed)) {
    throw Error(Code::kInvalidInput, std::string(option) + " '" + value + "' is not " + what);
  }
}

void slurm_submit(const SlurmSubmitFlags& f) {
  if (!f.partition.empty()) {
    check_word(f.partition, std::regex("[A-Za-z0-9_.-]+"), "--partition",
               "a partition name (letters, digits, '_', '.', '-')");
  }
  if (!f.time.empty()) {
    check_word(f.time, std::regex("[0-9]+(-[0-9]+)?(:[0-9]+){0,2}"), "--time",
               "a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)");
  }
  if (f.stop_grace_s + 5 > f.signal_s) {
    throw Error(Code::kInvalidInput,
                "--signal-s " + std::to_string(f.signal_s) + " leaves less than 5 s after " +
                    "--stop-grace-s " + number_text(f.stop_grace_s) +
                    ": the worker must have stopped and released its job before the time limit");
  }
  const json sweep = fetch_sweep(f);
  const std::int64_t queued = sweep["counts"]["queued"].get<std::int64_t>();
  int tasks = f.array;
  if (tasks == 0) {
    if (queued == 0) {
      throw Error(Code::kInvalidInput,
                  "sweep " + std::to_string(f.sweep_id) +
                      " has no queued jobs (they are all running or finished): no workers "
                      "needed; --array N starts N anyway");
    }
    tasks = static_cast<int>(std::min<std::int64_t>(queued, f.max_array));
  }

  const fs::path dir = fs::absolute(f.dir.empty() ? fs::path("magbrush-slurm") /
                                                        ("sweep-" + std::to_string(f.sweep_id))
                                                  : fs::path(f.dir));
  const fs::path work = fs::absolute(f.work_dir.empty() ? dir / "work" : fs::path(f.work_dir));
  const fs::path logs = dir / "logs";
  if (logs.string().find_first_of(" \t\n%") != std::string::npos) {
    throw Error(Code::kInvalidInput,
                "the log directory '" + logs.string() +
                    "' holds a blank or '%', which an #SBATCH --output line cannot carry");
  }
  std::string magbrush = f.magbrush;
  if (magbrush.empty()) {
    std::error_code ec;
    magbrush = fs::read_symlink("/proc/self/exe", ec).string();
    if (ec) magbrush = "magbrush";
  }

  std::string script(slurm_workers_template());
  const std::vector<std::pair<std::string, std::string>> fill = {
      {"JOB_NAME", "magbrush-sweep-" + std::to_string(f.sweep_id)},
      {"ARRAY_LAST", std::to_string(tasks - 1)},
      {"CPUS_PER_TASK", std::to_string(f.cpus_per_task)},
      {"TIME_DIRECTIVE", f.time.empty() ? "# (no --time: the partition's default time limit)"
                                        : "#SBATCH --time=" + f.time},
      {"PARTITION_DIRECTIVE", f.partition.empty()
                                  ? "# (no --partition: the cluster's default partition)"
                                  : "#SBATCH --partition=" + f.partition},
      {"SIGNAL_S", std::to_string(f.signal_s)},
      {"LOG_DIR", logs.string()},
      {"MAGBRUSH", shell_quote(magbrush)},
      {"SERVER", shell_quote(f.client.server_url())},
      {"MAX_JOBS", std::to_string(f.max_jobs)},
      {"WORK_DIR", shell_quote(work.string())},
      {"IDLE_EXIT_S", shell_quote(number_text(f.idle_exit_s))},
      {"STOP_GRACE_S", shell_quote(number_text(f.stop_grace_s))},
  };
  for (const auto& [name, value] : fill) script = replace_all(script, "{{" + name + "}}", value);

  fs::create_directories(logs);
  fs::create_directories(work);
  const fs::path script_path = dir / "magbrush-workers.sbatch";
  {
    const fs::path tmp = script_path.string() + ".tmp";
    std::ofstream out(tmp, std::ios::trunc);
    out << script;
    out.close();
    if (!out) throw Error(Code::kIo, "cannot write '" + tmp.string() + "'");
    fs::permissions(tmp, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                             fs::perms::others_read | fs::perms::others_exec);
    fs::rename(tmp, script_path);
  }

  const std::string sbatch = find_on_path("sbatch");
  const std::vector<std::string> argv = {sbatch.empty() ? "sbatch" : sbatch, "--parsable",
                                         script_path.string()};
  std::string line;
  for (const auto& a : argv) line += (line.empty() ? "" : " ") + shell_quote(a);
  std::fprintf(stderr,
               "magbrush slurm: sweep %lld: %lld queued job(s), %d array task(s) of %d CPU(s), "
               "work directory %s (must be on a file system the nodes share)\n",
               (long long)f.sweep_id, (long long)queued, tasks, f.cpus_per_task,
               work.string().c_str());
  const std::string url = f.client.server_url();
  if (url.find("//127.") != std::string::npos || url.find("//localhost") != std::string::npos) {
    std::fprintf(stderr,
                 "magbrush slurm: note: the server URL %s is a loopback address; only tasks on "
                 "this machine can reach it\n",
                 url.c_str());
  }
  if (f.dry_run) {
    std::printf("script: %s\n%s\n", script_path.string().c_str(), line.c_str());
    return;
  }
  if (sbatch.empty()) {
    throw Error(Code::kIo,
                "sbatch is not on PATH: `magbrush slurm submit` runs where Slurm's commands are "
                "(a login node; Debian's package slurm-client); the script is written at " +
                    script_path.string() + " (--dry-run writes it without submitting)");
  }
  std::string job = run_capture(argv);
  while (!job.empty() && (job.back() == '\n' || job.back() == '\r')) job.pop_back();
  std::printf("submitted Slurm array job %s (%d tasks) for sweep %lld: %s\n", job.c_str(), tasks,
              (long long)f.sweep_id, script_path.string().c_str());
}

const CommandRegistrar reg("slurm", [](cli::App& app) {
  cli::App* slurm =
      app.add_subcommand("slurm",
                         "Run a sweep's workers as a Slurm array job (the server keeps "
                         "the queue)");
  slurm->require_subcommand(1);
  auto f = std::make_shared<SlurmSubmitFlags>();
  cli::App* c = slurm->add_subcommand(
      "submit", "Write the array script of a sweep's workers and submit it with sbatch");
  c->add_option("sweep_id", f->sweep_id, "The sweep (magbrush submit printed its id)")
      ->required()
      ->check(cli::PositiveNumber);
  f->client.add_to(*c);
  c->add_option("--partition", f->partition, "Slurm partition (default: the cluster's)");
  c->add_option("--array", f->array,
                "Array tasks, one worker each (default: the sweep's queued jobs, at most "
                "--max-array)")
      ->check(cli::Range(1, 100000));
  c->add_option("--max-array", f->max_array, "Cap of the default array size")
      ->capture_default_str()
      ->check(cli::Range(1, 100000));
  c->add_option("--time", f->time, "Time limit of each task (default: the partition's)");
  c->add_option("--max-jobs", f->max_jobs, "Jobs per task before it ends (0: no limit)")
      ->capture_default_str()
      ->check(cli::NonNegativeNumber);
  c->add_option("--cpus-per-task", f->cpus_per_task, "CPUs of each task: the jobs' /run/threads")
      ->capture_default_str()
      ->check(cli::Range(1, 4096));
  c->add_option("--dir", f->dir,
                "Directory of the script and the tasks' logs (default "
                "magbrush-slurm/sweep-ID; on a shared file system)");
  c->add_option("--work-dir", f->work_dir,
                "The workers' results directory, shared by the nodes (default DIR/work)");
  c->add_option("--idle-exit-s", f->idle_exit_s, "A task ends when the queue is empty this long")
      ->capture_default_str()
      ->check(cli::PositiveNumber);
  c->add_option("--stop-grace-s", f->stop_grace_s,
                "On SIGTERM a worker runs on at most this long to reach a checkpoint")
      ->capture_default_str()
      ->check(cli::Range(0.0, 3600.0));
  c->add_option("--signal-s", f->signal_s, "SIGTERM this long before the time limit (--signal)")
      ->capture_default_str()
      ->check(cli::Range(10, 65535));
  c->add_option("--magbrush", f->magbrush,
                "The executable the tasks run (default this one; on a shared file system)");
  c->add_flag("--dry-run", f->dry_run,
              "Write the script and print its path and the sbatch command line; submit nothing");
  c->callback([f] { slurm_submit(*f); });
});

}  // namespace
}  // namespace magbrush
