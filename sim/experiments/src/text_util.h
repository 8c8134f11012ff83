#pragma once
// Internal: number formatting shared by the CSV, JSON-free text and Markdown writers.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

namespace starsim::experiments::detail {

// Shortest decimal that reads back as the same double ("nan", "inf" for non-finite).
inline std::string round_trip(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Fixed-point with `digits` decimals, "-" for NaN (tables for people).
inline std::string fixed(double v, int digits = 4) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Percentage with one decimal, "-" for NaN.
inline std::string percent(double fraction) {
  if (!std::isfinite(fraction)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100.0 * fraction);
  return buf;
}

}  // namespace starsim::experiments::detail
