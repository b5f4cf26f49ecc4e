#include "server/cli/command_registry.h"

#include <map>

namespace magbrush {
namespace {
std::map<std::string, CommandSetup>& registry() {
  static std::map<std::string, CommandSetup> commands;
  return commands;
}
}  // namespace

CommandRegistrar::CommandRegistrar(std::string name, CommandSetup setup) {
  registry().emplace(std::move(name), std::move(setup));
}

void register_all_commands(cli::App& app) {
  for (auto& [name, setup] : registry()) setup(app);
}

}  // namespace magbrush
