// Named arrays of doubles: the further state a checkpoint carries (io/checkpoint.h, `extra`)
// beside the particles, filled by the models and the run that own it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/error.h"

namespace magbrush {

using StateMap = std::map<std::string, std::vector<double>>;

// The array stored under `key`. Throws Error(kIo) naming it when the checkpoint has none.
inline const std::vector<double>& state_at(const StateMap& state, const std::string& key) {
  const auto it = state.find(key);
  if (it == state.end()) {
    throw Error(Code::kIo, "checkpoint has no extra/" + key, Where{.model = "checkpoint"});
  }
  return it->second;
}

}  // namespace magbrush
