// Local worker processes of `magbrush serve`: N children running `magbrush worker` (this
// same executable, /proc/self/exe), restarted when one dies. Each child is named
// local-<slot>-<generation>, so the server can end the leases of a dead child at once instead
// of waiting for them to expire. Children get SIGTERM when the server dies (PR_SET_PDEATHSIG).
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

namespace magbrush {

class LocalWorkers {
 public:
  // `args` follow "worker" on each child's command line (server URL, work dir, ...); the token
  // goes in the child's environment (MAGBRUSH_TOKEN), not on its command line.
  LocalWorkers(int count, std::vector<std::string> args, std::string token);
  ~LocalWorkers();  // stop_all()
  LocalWorkers(const LocalWorkers&) = delete;
  LocalWorkers& operator=(const LocalWorkers&) = delete;

  void start_all();
  // Reaps children that exited and restarts them (at most once a second per slot); calls
  // on_death with the dead worker's name first. Call every fraction of a second.
  void poll(const std::function<void(const std::string& name)>& on_death);
  // SIGTERM to every child, then SIGKILL to those still alive after grace_s.
  void stop_all(double grace_s = 10.0);
  std::vector<std::string> names() const;
  std::vector<pid_t> pids() const;

 private:
  struct Slot {
    pid_t pid = -1;
    int generation = 0;
    double started_at_s = 0.0;
    std::string name;
  };
  void spawn(std::size_t slot);

  std::vector<Slot> slots_;
  std::vector<std::string> args_;
  std::string token_;
  bool stopped_ = false;
};

}  // namespace magbrush
