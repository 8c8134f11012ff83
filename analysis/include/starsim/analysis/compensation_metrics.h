#pragma once
// Figures of merit of a compensation model on a micro-step run.
//
// Step domain (the seed's metric, Hu 2017 section 3):
//   before = std(DX_i);  after = std(dx_c),  dx_c = P(UX_i) - DX_i (Eq. 11)
//   for a step-domain model P; for a position-domain model the DX series is
//   recomputed (Eq. 6-7) from the corrected centroids x_i - e(UX_i, UY_i).
//   improvement = 1 - after / before.
// Position domain (needs the run's truth, position-domain model only):
//   error e_i = x_i - true_i before, x_i - e(UX_i, UY_i) - true_i after;
//   RMS (mean not removed), mean and max |e|.
// std is the sample standard deviation (n - 1), as MATLAB's std.
#include "starsim/analysis/compensation.h"

#include <limits>
#include <span>

namespace starsim::analysis {

struct StepMetrics {
  double std_before = std::numeric_limits<double>::quiet_NaN();  // px
  double std_after = std::numeric_limits<double>::quiet_NaN();   // px
  double improvement = std::numeric_limits<double>::quiet_NaN(); // 1 - after/before
};

struct PositionMetrics {
  bool available = false;  // false: no truth, or a step-domain model
  double rms_before = std::numeric_limits<double>::quiet_NaN();     // px
  double rms_after = std::numeric_limits<double>::quiet_NaN();      // px
  double mean_before = std::numeric_limits<double>::quiet_NaN();    // px
  double mean_after = std::numeric_limits<double>::quiet_NaN();     // px
  double max_abs_before = std::numeric_limits<double>::quiet_NaN(); // px
  double max_abs_after = std::numeric_limits<double>::quiet_NaN();  // px
  double improvement = std::numeric_limits<double>::quiet_NaN();    // 1 - rms_after/rms_before
};

struct RunMetrics {
  StepMetrics step;
  PositionMetrics position;
};

// The model must be for the run's axis (ParamError("axis", ...) otherwise).
RunMetrics evaluate(const CompensationModel& m, const AxisSeries& run);

// Uncorrected figures only (std(DX), and the position errors if truth is known).
RunMetrics uncorrected_metrics(const AxisSeries& run);

nlohmann::json to_json(const RunMetrics& m);

// Amplitude of the S-curve: the least-squares fit
//   e_i = a0 + a1 sin(2 pi u_i) + b1 cos(2 pi u_i)
// of position errors e against sub-pixel coordinates u (docs/physics.md
// section 2.1: the fundamental of the pixel-frequency error), sqrt(a1^2 + b1^2)
// in the unit of e. NaN with fewer than 4 points or when the u do not span
// the pixel (singular fit).
double s_curve_amplitude(std::span<const double> u, std::span<const double> e);

}  // namespace starsim::analysis
