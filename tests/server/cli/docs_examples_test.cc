// The curl and Python examples of docs/api.md, run as written against a live server (a real
// `magbrush serve` process with a token), from the repository root. A ```sh block runs in
// bash -euo pipefail, a ```python block in python3; each must exit 0.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <sstream>

#include "jobs/temp_dir.h"
#include "server/serve_process.h"

namespace magbrush {
namespace docs_examples_test {

using testing::Process;

struct Block {
  std::string language, code;
};

std::vector<Block> code_blocks(const std::string& markdown) {
  std::vector<Block> out;
  std::istringstream in(markdown);
  std::string line;
  Block* open = nullptr;
  Block current;
  while (std::getline(in, line)) {
    if (!open && line.rfind("```", 0) == 0 && line.size() > 3) {
      current = Block{line.substr(3), ""};
      open = &current;
    } else if (open && line == "```") {
      out.push_back(current);
      open = nullptr;
    } else if (open) {
      current.code += line + "\n";
    } else if (line == "```") {
      // an untagged block (plain text): skip to its end
      while (std::getline(in, line) && line != "```") {
      }
    }
  }
  return out;
}

int run_block(const Block& b, const std::string& dir, const std::string& url, std::string* output) {
  const std::string file = dir + "/example" + (b.language == "python" ? ".py" : ".sh");
  std::ofstream(file) << b.code;
  const std::string runner = b.language == "python" ? "python3 " : "bash -euo pipefail ";
  Process p({"/bin/bash", "-c",
             "cd '" + std::string(MAGBRUSH_SOURCE_DIR) + "' && " + runner + file + " 2>&1"},
            {"MAGBRUSH_URL=" + url, "MAGBRUSH_TOKEN=d0cs"});
  while (auto line = p.read_line(60.0)) *output += *line + "\n";
  const int status = p.wait(60.0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

TEST(DocsExamples, ApiMdCurlAndPythonExamplesRunAgainstALiveServer) {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/docs/api.md");
  std::stringstream text;
  text << in.rdbuf();
  const auto blocks = code_blocks(text.str());
  testing::TempDir dir;
  testing::ServeProcess serve(dir.path().string(), {"--workers", "0", "--token", "d0cs"});
  int sh = 0, py = 0;
  for (const auto& b : blocks) {
    if (b.language != "sh" && b.language != "python") continue;
    std::string output;
    EXPECT_EQ(run_block(b, dir.path().string(), serve.url(), &output), 0)
        << b.language << " example failed:\n"
        << b.code << "\noutput:\n"
        << output;
    (b.language == "sh" ? sh : py) += 1;
  }
  EXPECT_GE(sh, 1);
  EXPECT_GE(py, 1);
}

}  // namespace docs_examples_test
}  // namespace magbrush
