// The example specs of schemas/examples/, for the tests.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace magbrush::testing {

// schemas/examples/NAME parsed.
inline nlohmann::json load_example(const std::string& name) {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/" + name);
  return nlohmann::json::parse(in);
}

}  // namespace magbrush::testing
