#include "server/cli/command_line.h"

#include <CLI/CLI.hpp>
#include <deque>

namespace magbrush::cli {
namespace {

// The wrappers handed out, kept for the life of the process (deque: no element moves).
std::deque<App>& apps() {
  static std::deque<App> a;
  return a;
}
std::deque<Option>& options() {
  static std::deque<Option> o;
  return o;
}

Option* wrap(CLI::Option* option) { return &options().emplace_back(option); }

}  // namespace

Option* Option::required() {
  option_->required();
  return this;
}

Option* Option::check(const Check& check) {
  switch (check.kind) {
    case Check::Kind::kRangeInt:
      option_->check(CLI::Range(static_cast<int>(check.lo_int), static_cast<int>(check.hi_int)));
      break;
    case Check::Kind::kRangeInt64:
      option_->check(CLI::Range(check.lo_int, check.hi_int));
      break;
    case Check::Kind::kRangeDouble:
      option_->check(CLI::Range(check.lo, check.hi));
      break;
    case Check::Kind::kPositive:
      option_->check(CLI::PositiveNumber);
      break;
    case Check::Kind::kNonNegative:
      option_->check(CLI::NonNegativeNumber);
      break;
    case Check::Kind::kMember:
      option_->check(CLI::IsMember(check.members));
      break;
  }
  return this;
}

Option* Option::capture_default_str() {
  option_->capture_default_str();
  return this;
}

Option* Option::delimiter(char separator) {
  option_->delimiter(separator);
  return this;
}

App* App::add_subcommand(const std::string& name, const std::string& description) {
  return &apps().emplace_back(app_->add_subcommand(name, description));
}

template <typename T>
Option* App::add_option(const std::string& name, T& value, const std::string& description) {
  return wrap(app_->add_option(name, value, description));
}

Option* App::add_flag(const std::string& name, bool& value, const std::string& description) {
  return wrap(app_->add_flag(name, value, description));
}

void App::callback(std::function<void()> callback) { app_->callback(std::move(callback)); }

void App::require_subcommand(int count) { app_->require_subcommand(count); }

// The value types of the commands' options.
template Option* App::add_option(const std::string&, std::string&, const std::string&);
template Option* App::add_option(const std::string&, int&, const std::string&);
template Option* App::add_option(const std::string&, unsigned&, const std::string&);
template Option* App::add_option(const std::string&, long&, const std::string&);
template Option* App::add_option(const std::string&, unsigned long&, const std::string&);
template Option* App::add_option(const std::string&, double&, const std::string&);
template Option* App::add_option(const std::string&, std::vector<double>&, const std::string&);
template Option* App::add_option(const std::string&, std::vector<std::string>&, const std::string&);

}  // namespace magbrush::cli
