// number_text(): a double as text for messages, one formatter for the engine's errors.
#pragma once

#include <cstdio>
#include <string>

namespace magbrush {

// v with `digits` significant digits, as printf's %g (1e-07, 0.25, inf).
inline std::string number_text(double v, int digits = 6) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace magbrush
