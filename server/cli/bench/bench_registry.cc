#include "server/cli/bench/bench_registry.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <thread>

#include "core/build_info.h"
#include "server/cli/command_registry.h"

namespace magbrush {
namespace {
std::map<std::string, BenchSetup>& benches() {
  static std::map<std::string, BenchSetup> b;
  return b;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown";
}

const CommandRegistrar kBench("bench", [](cli::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks: print one JSON line of measurements");
  bench->require_subcommand(1);
  register_all_benches(*bench);
});
}  // namespace

BenchRegistrar::BenchRegistrar(std::string name, BenchSetup setup) {
  benches().emplace(std::move(name), std::move(setup));
}

void register_all_benches(cli::App& bench) {
  for (auto& [name, setup] : benches()) setup(bench);
}

nlohmann::json bench_environment(int threads) {
  return {{"machine", cpu_model()},
          {"cores", std::thread::hardware_concurrency()},
          {"compiler", std::string("g++ ") + __VERSION__},
          {"threads", threads},
          {"commit", git_revision()},
          {"version", version()}};
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace magbrush
