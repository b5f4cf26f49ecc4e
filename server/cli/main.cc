// magbrush: the one executable. Subcommands register themselves (command_registry.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "core/build_info.h"
#include "core/error.h"
#include "jobs/json_input.h"
#include "server/cli/command_registry.h"

int main(int argc, char** argv) {
  CLI::App app{"magbrush: DEM of the magnetic brush in touchdown developing systems"};
  app.require_subcommand(0, 1);
  app.footer(
      "Exit status: 0 success; 2 bad input (a spec, sweep or option refused; the message names "
      "the field); 3 a run or request that failed (unstable, diverged, I/O, server unreachable, "
      "failed jobs with --wait); 4 an internal error (a bug); 100-127 the command line itself "
      "(CLI11's codes). docs/reliability.md lists them.");
  app.set_version_flag("--version", std::string("magbrush ") + magbrush::version() + " (git " +
                                        magbrush::git_revision() + ")");
  magbrush::register_all_commands(app);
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
