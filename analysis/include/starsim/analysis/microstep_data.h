#pragma once
// Micro-step series analysis (the seed's section 2.2, docs/physics.md section 2.3):
// plain per-position data in, plain per-step data out. No optics, detector or
// image types: the same code runs on a lab's measured centroids.
//
// For positions x_0 .. x_n along one axis (the mean centroid of the frames
// taken at each turntable position):
//   dx_i = x_{i+1} - x_i            i = 0..n-1   Eq. 6 of Hu 2017
//   DX_i = dx_i - mean(dx)                       Eq. 7 of Hu 2017
//   UX_i = x_i - floor(x_i)         i = 0..n     Eq. 8 of Hu 2017
//   e_i  = x_i - true_i             (when the true positions are known)
// Convention (as the seed): step i runs from x_i to x_{i+1} and is paired with
// the sub-pixel coordinate of its START, UX_i = frac(x_i). The per-step
// abscissa is therefore ux[0..n-1]; ux[n] belongs to the last position only.
//
// A diagonal trajectory is decomposed into its x and y components
// (decompose_trajectory), and each is analysed on its own axis.
//
// Inputs / outputs
// | name      | unit | meaning                                                  |
// |-----------|------|----------------------------------------------------------|
// | position  | px   | per-position mean centroid along the axis, n+1 >= 3      |
// | truth     | px   | optional: true position along the axis (same length)     |
// | std_error | px   | optional: standard error of each mean centroid (> 0)     |
// | across    | px   | optional: centroid across the motion (y for an x run)    |
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

namespace starsim::analysis {

// Sub-pixel coordinate convention used by every compensation model and file.
inline constexpr const char* kSubpixelConvention =
    "UX = x - floor(x), 0-based, pixel centre at integer";

enum class Axis { X, Y };
const char* axis_name(Axis a);  // "x" / "y"
Axis axis_from_name(const char* name);  // throws ParamError("axis", ...) for anything else

// Sub-pixel coordinate of a position, Eq. 8 of Hu 2017: u = x - floor(x), in [0, 1).
double subpixel(double x);

// One micro-step run along one axis (inputs, plain data).
struct AxisRun {
  Axis axis = Axis::X;
  std::vector<double> position;   // x_0..x_n (px), mean centroid at each position
  std::vector<double> truth;      // optional (px), empty when unknown
  std::vector<double> std_error;  // optional (px), empty when unknown
  std::vector<double> across;     // optional (px): the other coordinate of the centroid
};

// The analysed run (outputs). Built only by analyse(); immutable afterwards.
struct AxisSeries {
  Axis axis = Axis::X;
  std::vector<double> x;          // n+1 positions (copy of AxisRun::position)
  std::vector<double> ux;         // n+1 sub-pixel coordinates, Eq. 8
  std::vector<double> dx;         // n steps, Eq. 6
  std::vector<double> DX;         // n pixel-frequency errors, Eq. 7
  double mean_dx = 0.0;           // mean(dx) (px), the measured step
  std::vector<double> truth;      // n+1 or empty
  std::vector<double> error;      // n+1 position errors x - truth, or empty
  std::vector<double> std_error;  // n+1 or empty
  std::vector<double> across;     // n+1 or empty
  std::vector<double> uv;         // n+1 sub-pixel coordinates of `across`, or empty

  std::size_t positions() const { return x.size(); }
  std::size_t steps() const { return dx.size(); }
  bool has_truth() const { return !truth.empty(); }
  bool has_std_error() const { return !std_error.empty(); }
  bool has_across() const { return !across.empty(); }
  // UX of the step's start, the seed's abscissa for DX (first n entries of ux).
  std::span<const double> step_ux() const { return {ux.data(), dx.size()}; }
};

// Eq. 6-8 of Hu 2017. Throws starsim::ParamError when there are fewer than 3
// positions, optional vectors have the wrong length, any value is not finite,
// a standard error is not positive, or the step is zero (|mean(dx)| < 1e-9 px).
AxisSeries analyse(const AxisRun& run);

// Sample standard deviation (n-1 in the denominator), as MATLAB's std.
double sample_std(std::span<const double> v);

// Decompose a 2-D trajectory (e.g. the seed's 45 deg run) into an x run and a
// y run; each carries the other coordinate as `across`. truth and std_error
// are optional (empty, or one entry per centroid). Points are (x, y) in px.
struct Point2 {
  double x = 0.0, y = 0.0;
};
std::pair<AxisRun, AxisRun> decompose_trajectory(std::span<const Point2> centroids,
                                                 std::span<const Point2> truth = {},
                                                 std::span<const Point2> std_error = {});

}  // namespace starsim::analysis
