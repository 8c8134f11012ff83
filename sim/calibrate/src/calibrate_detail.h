#pragma once
// Internal helpers of the calibration (calibrate.h).
#include <cmath>
#include <string>
#include <vector>

#include "starsim/analysis/microstep_data.h"
#include "starsim/io/table.h"

namespace starsim::calibrate::detail {

// A number as an override value that TOML reads back as the same double.
inline std::string literal(double v) {
  std::string s = io::round_trip(v);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

// A TOML basic string.
inline std::string quoted(const std::string& text) {
  std::string o = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

// Mean DX per bin of UX in [0, 1) over a series' steps, its standard error
// (NaN with fewer than 2 steps) and the step count; NaN mean for an empty bin.
void bin_curve(const analysis::AxisSeries& a, int bins, std::vector<double>& mean, std::vector<double>& se,
               std::vector<double>& count);

analysis::Axis axis_of(const std::string& a);

}  // namespace starsim::calibrate::detail
