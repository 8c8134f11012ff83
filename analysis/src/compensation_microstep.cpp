// Micro-step series analysis, Eq. 6-8 of Hu 2017 (see microstep_data.h).
#include "starsim/analysis/microstep_data.h"

#include "compensation_detail.h"
#include "starsim/core/error.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace starsim::analysis {

const char* axis_name(Axis a) { return a == Axis::X ? "x" : "y"; }

Axis axis_from_name(const char* name) {
  if (std::strcmp(name, "x") == 0) return Axis::X;
  if (std::strcmp(name, "y") == 0) return Axis::Y;
  throw ParamError("axis", std::string("unknown axis '") + name + "' (expected \"x\" or \"y\")");
}

double subpixel(double x) {
  const double u = x - std::floor(x);  // Eq. 8 of Hu 2017
  return u < 1.0 ? u : 0.0;            // guards x = -tiny, where x - floor(x) rounds to 1
}

double sample_std(std::span<const double> v) {
  if (v.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  double mean = 0.0;
  for (double a : v) mean += a;
  mean /= double(v.size());
  double ss = 0.0;
  for (double a : v) ss += (a - mean) * (a - mean);
  return std::sqrt(ss / double(v.size() - 1));
}

namespace {

void check_optional(const std::vector<double>& v, std::size_t n, const char* key) {
  if (!v.empty() && v.size() != n)
    throw ParamError(key, "has " + std::to_string(v.size()) + " entries, expected " +
                              std::to_string(n) + " (one per position) or none");
}

void check_finite(const std::vector<double>& v, const char* key) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw ParamError(key, "entry " + std::to_string(i) + " is not finite");
}

}  // namespace

AxisSeries analyse(const AxisRun& run) {
  const std::size_t n1 = run.position.size();
  if (n1 < 3)
    throw ParamError("position", "a micro-step run needs at least 3 positions, got " +
                                     std::to_string(n1));
  check_optional(run.truth, n1, "truth");
  check_optional(run.std_error, n1, "std_error");
  check_optional(run.across, n1, "across");
  check_finite(run.position, "position");
  check_finite(run.truth, "truth");
  check_finite(run.std_error, "std_error");
  check_finite(run.across, "across");
  for (std::size_t i = 0; i < run.std_error.size(); ++i)
    if (!(run.std_error[i] > 0.0))
      throw ParamError("std_error", "entry " + std::to_string(i) + " is not positive");

  AxisSeries s;
  s.axis = run.axis;
  s.x = run.position;
  s.ux.resize(n1);
  for (std::size_t i = 0; i < n1; ++i) s.ux[i] = subpixel(s.x[i]);  // Eq. 8
  const std::size_t n = n1 - 1;
  s.dx.resize(n);
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    s.dx[i] = s.x[i + 1] - s.x[i];  // Eq. 6
    sum += s.dx[i];
  }
  s.mean_dx = sum / double(n);
  if (!(std::abs(s.mean_dx) >= 1e-9))
    throw ParamError("position", "zero step: mean(dx) = " + detail::num(s.mean_dx) +
                                     " px, the star did not move along " +
                                     axis_name(run.axis));
  s.DX.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.DX[i] = s.dx[i] - s.mean_dx;  // Eq. 7
  s.truth = run.truth;
  if (!s.truth.empty()) {
    s.error.resize(n1);
    for (std::size_t i = 0; i < n1; ++i) s.error[i] = s.x[i] - s.truth[i];
  }
  s.std_error = run.std_error;
  s.across = run.across;
  if (!s.across.empty()) {
    s.uv.resize(n1);
    for (std::size_t i = 0; i < n1; ++i) s.uv[i] = subpixel(s.across[i]);
  }
  return s;
}

std::pair<AxisRun, AxisRun> decompose_trajectory(std::span<const Point2> c,
                                                 std::span<const Point2> truth,
                                                 std::span<const Point2> se) {
  const std::size_t n = c.size();
  if (!truth.empty() && truth.size() != n)
    throw ParamError("truth", "has " + std::to_string(truth.size()) + " entries, expected " +
                                  std::to_string(n));
  if (!se.empty() && se.size() != n)
    throw ParamError("std_error", "has " + std::to_string(se.size()) + " entries, expected " +
                                      std::to_string(n));
  AxisRun rx, ry;
  rx.axis = Axis::X;
  ry.axis = Axis::Y;
  for (std::size_t i = 0; i < n; ++i) {
    rx.position.push_back(c[i].x);
    rx.across.push_back(c[i].y);
    ry.position.push_back(c[i].y);
    ry.across.push_back(c[i].x);
    if (!truth.empty()) {
      rx.truth.push_back(truth[i].x);
      ry.truth.push_back(truth[i].y);
    }
    if (!se.empty()) {
      rx.std_error.push_back(se[i].x);
      ry.std_error.push_back(se[i].y);
    }
  }
  return {std::move(rx), std::move(ry)};
}

}  // namespace starsim::analysis
