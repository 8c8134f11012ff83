#pragma once
// Internal helpers of the compensation sources (not installed).
#include <cstdio>
#include <string>

namespace starsim::analysis::detail {

// Short number formatting for error messages ("%.6g").
inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace starsim::analysis::detail
