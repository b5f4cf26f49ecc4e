// The part of CLI11 the subcommands use to declare their options, behind a header that does not
// include <CLI/CLI.hpp>. CLI11 (2.1, header-only) defines its validators (ExistingFile,
// PositiveNumber, ...) as objects in the header, so every file that includes it compiles and
// constructs them: about 6 s of CPU per file at -O3 before the file's own code, in the ~25
// files of server/cli/ that add options. Here only command_line.cc and main.cc include CLI11.
//
//   const CommandRegistrar reg("run", [](cli::App& app) {
//     auto* c = app.add_subcommand("run", "Run one job spec locally");
//     c->add_option("--threads", threads, "OpenMP threads")->check(cli::Range(1, 256));
//     c->callback([] { ... });
//   });
//
// The names and their meaning are CLI11's (App::add_option, Option::check, CLI::Range, ...): a
// cli::App or cli::Option stands for the CLI11 object it was made from, and its calls go to that
// object, so the help text, the parsing and the error messages are CLI11's own. The wrappers
// live as long as the process (the command line is set up once, in main).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace magbrush::cli {

// A check of an option's value: CLI::Range(lo, hi) on an int, std::int64_t or double (the type
// selects CLI11's conversion and its message), CLI::PositiveNumber, CLI::NonNegativeNumber or
// CLI::IsMember({...}).
struct Check {
  enum class Kind { kRangeInt, kRangeInt64, kRangeDouble, kPositive, kNonNegative, kMember };
  Kind kind;
  std::int64_t lo_int = 0, hi_int = 0;
  double lo = 0.0, hi = 0.0;
  std::vector<std::string> members;
};

inline Check Range(int lo, int hi) {
  return Check{.kind = Check::Kind::kRangeInt, .lo_int = lo, .hi_int = hi};
}
inline Check Range(std::int64_t lo, std::int64_t hi) {
  return Check{.kind = Check::Kind::kRangeInt64, .lo_int = lo, .hi_int = hi};
}
inline Check Range(double lo, double hi) {
  return Check{.kind = Check::Kind::kRangeDouble, .lo = lo, .hi = hi};
}
inline Check IsMember(std::vector<std::string> members) {
  return Check{.kind = Check::Kind::kMember, .members = std::move(members)};
}
inline const Check PositiveNumber{.kind = Check::Kind::kPositive};
inline const Check NonNegativeNumber{.kind = Check::Kind::kNonNegative};

// CLI::Option: the calls return this option, to chain them.
class Option {
 public:
  explicit Option(CLI::Option* option) : option_(option) {}
  Option* required();
  Option* check(const Check& check);
  Option* capture_default_str();
  Option* delimiter(char separator);

 private:
  CLI::Option* option_;
};

// CLI::App: a command (the executable's or a subcommand).
class App {
 public:
  explicit App(CLI::App* app) : app_(app) {}
  App* add_subcommand(const std::string& name, const std::string& description);
  // Defined in command_line.cc for the value types the commands use (std::string, int,
  // long, unsigned, unsigned long, double, std::vector<double>, std::vector<std::string>); another
  // type is a link error until it is added there.
  template <typename T>
  Option* add_option(const std::string& name, T& value, const std::string& description = "");
  Option* add_flag(const std::string& name, bool& value, const std::string& description = "");
  void callback(std::function<void()> callback);
  void require_subcommand(int count);
  CLI::App& cli_app() { return *app_; }

 private:
  CLI::App* app_;
};

}  // namespace magbrush::cli
