// magbrush: the one executable. Subcommands register themselves (command_registry.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "core/build_info.h"
#include "core/error.h"
#include "jobs/json_input.h"
#include "server/cli/command_registry.h"

namespace {

// The OpenMP wait policy the engine runs with unless the user chose one. GNU libgomp reads
// OMP_WAIT_POLICY and GOMP_SPINCOUNT once, when it loads (before main, and before anything
// main could set: even a setenv in the executable's .preinit_array is undone by the C
// library's start-up), and has no call to change them later. Its default spins up to 300,000
// times at every barrier and at the end of every parallel region: on a machine shared with
// other work a waiting thread then holds a core while the partner it waits for is descheduled
// (two threads of the full scene 5-30 times slower than passive waiting at load 8-17). Passive
// waiting (no spin) costs a futex wake-up at each of the ~20 synchronisations of a step: about
// 1.2 times the time per step of a short spin when the machine is otherwise idle. No single
// setting is best for both (docs/performance.md "Full scene", the wait policy), so when neither
// variable is set the process picks one from the load at its start: a spin of 1,000
// iterations when the 1-minute load average is below half the online processors, passive
// waiting otherwise; it sets the variable and replaces itself once with the same executable
// and arguments (the variable, now set, ends the recursion and is inherited by local workers).
// MAGBRUSH_KEEP_OMP_WAIT=1 keeps libgomp's own default (and the process as started: debuggers,
// valgrind).
void default_omp_wait_policy(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") || std::getenv("GOMP_SPINCOUNT") ||
      std::getenv("MAGBRUSH_KEEP_OMP_WAIT")) {
    return;
  }
  double load = 0.0;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  const bool idle = getloadavg(&load, 1) == 1 && cpus > 0 && load < 0.5 * static_cast<double>(cpus);
  const int set =
      idle ? setenv("GOMP_SPINCOUNT", "1000", 0) : setenv("OMP_WAIT_POLICY", "passive", 0);
  if (set != 0) return;
  execv("/proc/self/exe", argv);
  // The exec failed (no /proc): run on under libgomp's default, which has read its variables.
}

}  // namespace

int main(int argc, char** argv) {
  default_omp_wait_policy(argv);
  CLI::App app{"magbrush: DEM of the magnetic brush in touchdown developing systems"};
  app.require_subcommand(0, 1);
  app.footer(
      "Exit status: 0 success; 2 bad input (a spec, sweep or option refused; the message names "
      "the field); 3 a run or request that failed (unstable, diverged, I/O, server unreachable, "
      "failed jobs with --wait); 4 an internal error (a bug); 100-127 the command line itself "
      "(CLI11's codes). docs/reliability.md lists them.");
  app.set_version_flag("--version", std::string("magbrush ") + magbrush::version() + " (git " +
                                        magbrush::git_revision() + ")");
  magbrush::cli::App commands(&app);
  magbrush::register_all_commands(commands);
  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) {
      std::cout << app.help();
      return 0;
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const magbrush::Error& e) {
    std::fprintf(stderr, "magbrush: error: %s\n", e.what());
    // Exit status 2 for bad input, 3 for a run that failed (unstable, diverged, I/O), 4 internal.
    switch (e.code()) {
      case magbrush::Code::kInvalidInput:
        return 2;
      case magbrush::Code::kInternal:
        return 4;
      default:
        return 3;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "magbrush: error: %s\n", magbrush::printable(e.what(), 2000).c_str());
    return 4;
  } catch (...) {
    std::fprintf(stderr, "magbrush: error: unknown exception\n");
    return 4;
  }
  return 0;
}
