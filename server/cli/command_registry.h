// Subcommand registry: each file in server/cli/ (and server/cli/bench/) registers its CLI11
// subcommand with a static CommandRegistrar, so adding a command touches no shared file.
//
//   static magbrush::CommandRegistrar reg("run", [](CLI::App& app) { ... });
//
// The setup function adds one subcommand to `app` and sets its callback. Callbacks report
// failure by throwing (magbrush::Error or CLI::Error); main() turns that into an exit status.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace magbrush {

using CommandSetup = std::function<void(CLI::App& app)>;

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup);
};

// Calls every registered setup on `app`, in name order (so --help is stable).
void register_all_commands(CLI::App& app);

}  // namespace magbrush
