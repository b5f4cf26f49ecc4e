// Subcommand registry: each file in server/cli/ (and server/cli/bench/) registers its CLI11
// subcommand with a static CommandRegistrar, so adding a command touches no shared file.
//
//   static magbrush::CommandRegistrar reg("run", [](cli::App& app) { ... });
//
// The setup function adds one subcommand to `app` (server/cli/command_line.h: CLI11's calls
// without its header) and sets its callback. Callbacks report failure by throwing
// (magbrush::Error or CLI::Error); main() turns that into an exit status.
#pragma once

#include <functional>
#include <string>

#include "server/cli/command_line.h"

namespace magbrush {

using CommandSetup = std::function<void(cli::App& app)>;

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup);
};

// Calls every registered setup on `app`, in name order (so --help is stable).
void register_all_commands(cli::App& app);

}  // namespace magbrush
