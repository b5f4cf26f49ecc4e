// Benchmarks: each server/cli/bench/*_bench.cc registers one `magbrush bench NAME` subcommand.
//
//   static magbrush::BenchRegistrar reg("contact", [](cli::App& bench) { ... });
//
// A benchmark prints one JSON line on stdout; bench_environment() gives the fields every result
// carries (machine, compiler, threads, commit) so results from different machines compare.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/cli/command_line.h"

namespace magbrush {

using BenchSetup = std::function<void(cli::App& bench)>;

struct BenchRegistrar {
  BenchRegistrar(std::string name, BenchSetup setup);
};

void register_all_benches(cli::App& bench);

// {"machine": cpu model, "cores": n, "compiler": ..., "threads": threads, "commit": ..., "version":
// ...}
nlohmann::json bench_environment(int threads);

// Median of a sample (copies; the sample may be unsorted). REQUIRES: non-empty.
double median(std::vector<double> values);

}  // namespace magbrush
