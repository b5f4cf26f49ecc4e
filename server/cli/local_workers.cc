#include "server/cli/local_workers.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "core/error.h"

namespace magbrush {
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

LocalWorkers::LocalWorkers(int count, std::vector<std::string> args, std::string token)
    : slots_(std::size_t(std::max(count, 0))), args_(std::move(args)), token_(std::move(token)) {}

LocalWorkers::~LocalWorkers() { stop_all(); }

void LocalWorkers::start_all() {
  for (std::size_t i = 0; i < slots_.size(); ++i) spawn(i);
}

void LocalWorkers::spawn(std::size_t slot) {
  Slot& s = slots_[slot];
  ++s.generation;
  s.name = "local-" + std::to_string(slot + 1) + "-" + std::to_string(s.generation) + "-" +
           std::to_string(getpid());
  std::vector<std::string> argv = {"magbrush", "worker", "--name", s.name};
  argv.insert(argv.end(), args_.begin(), args_.end());
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error(Code::kIo, "fork failed for a local worker");
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(1);  // the server died between fork and prctl
    if (!token_.empty()) setenv("MAGBRUSH_TOKEN", token_.c_str(), 1);
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    execv("/proc/self/exe", cargv.data());
    std::perror("magbrush serve: exec of the worker failed");
    _exit(127);
  }
  s.pid = pid;
  s.started_at_s = now_s();
}

void LocalWorkers::poll(const std::function<void(const std::string&)>& on_death) {
  if (stopped_) return;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    if (s.pid > 0) {
      int status = 0;
      const pid_t r = waitpid(s.pid, &status, WNOHANG);
      if (r != s.pid) continue;
      std::fprintf(stderr, "magbrush serve: worker %s (pid %d) %s %d; restarting\n", s.name.c_str(),
                   int(s.pid), WIFSIGNALED(status) ? "killed by signal" : "exited with status",
                   WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
      s.pid = -1;
      if (on_death) on_death(s.name);
    }
    // At most one start per second per slot, so a worker that cannot start does not spin.
    if (s.pid < 0 && now_s() - s.started_at_s >= 1.0) spawn(i);
  }
}

void LocalWorkers::stop_all(double grace_s) {
  if (stopped_) return;
  stopped_ = true;
  for (auto& s : slots_) {
    if (s.pid > 0) kill(s.pid, SIGTERM);
  }
  const double deadline = now_s() + grace_s;
  for (auto& s : slots_) {
    while (s.pid > 0) {
      int status = 0;
      const pid_t r = waitpid(s.pid, &status, WNOHANG);
      if (r == s.pid || r < 0) {
        s.pid = -1;
        break;
      }
      if (now_s() > deadline) {
        kill(s.pid, SIGKILL);
        waitpid(s.pid, &status, 0);
        s.pid = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

std::vector<std::string> LocalWorkers::names() const {
  std::vector<std::string> out;
  for (const auto& s : slots_) out.push_back(s.name);
  return out;
}

std::vector<pid_t> LocalWorkers::pids() const {
  std::vector<pid_t> out;
  for (const auto& s : slots_) out.push_back(s.pid);
  return out;
}

}  // namespace magbrush
