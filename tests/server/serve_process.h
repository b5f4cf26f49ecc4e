// `magbrush serve` as a real child process on a free loopback port, with its database and
// data in a temp dir, for the integration tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "process.h"

namespace magbrush::testing {

class ServeProcess {
 public:
  // Starts `magbrush serve --port 0 ...extra` and waits for its "listening on URL" line. The
  // database and data directory are in `dir` unless `extra` names them (--db, --data).
  ServeProcess(const std::string& dir, std::vector<std::string> extra,
               std::vector<std::string> env = {}) {
    std::vector<std::string> argv = {
        MAGBRUSH_BINARY, "serve",
        "--port",        "0",
        "--schemas",     std::string(MAGBRUSH_SOURCE_DIR) + "/schemas"};
    const auto given = [&extra](const char* flag) {
      return std::find(extra.begin(), extra.end(), flag) != extra.end();
    };
    if (!given("--db")) argv.insert(argv.end(), {"--db", dir + "/magbrush.db"});
    if (!given("--data")) argv.insert(argv.end(), {"--data", dir + "/data"});
    argv.insert(argv.end(), extra.begin(), extra.end());
    process_ = std::make_unique<Process>(argv, env, dir + "/serve.log");
    const auto line = process_->read_line(30.0);
    if (!line) throw std::runtime_error("magbrush serve did not start; see " + dir + "/serve.log");
    const std::string marker = "listening on ";
    const auto at = line->find(marker);
    if (at == std::string::npos) throw std::runtime_error("unexpected first line: " + *line);
    url_ = line->substr(at + marker.size());
    url_ = url_.substr(0, url_.find(' '));
  }
  const std::string& url() const { return url_; }
  Process& process() { return *process_; }

 private:
  std::unique_ptr<Process> process_;
  std::string url_;
};

}  // namespace magbrush::testing
