// Numbers as text for messages and tables.
#pragma once

#include <cstdio>
#include <string>

namespace magbrush {

// `v` with `significant_digits` (printf's %g: "1e-06", "0.1", "inf", "nan").
inline std::string format_number(double v, int significant_digits = 10) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", significant_digits, v);
  return buf;
}

}  // namespace magbrush
