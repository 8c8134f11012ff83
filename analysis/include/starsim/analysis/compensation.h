#pragma once
// CompensationModel: a pixel-frequency (S-curve) error model fitted on one
// micro-step run (or several) and applied, unchanged, to any other run or to
// single centroids. Immutable once fitted; shared as ModelPtr.
//
// Two domains (docs/physics.md section 3):
//  - Step:     the model predicts the pixel-frequency error of a step that
//              starts at sub-pixel coordinate u, DX ~ P(u) (Eq. 10 of Hu 2017).
//              Judged by the seed's figure of merit, dx_c = P(UX_i) - DX_i
//              (Eq. 11). It cannot correct a single centroid by itself; turn
//              it into a position model with integrate_step_model().
//  - Position: the model predicts the bias e of a centroid whose MEASURED
//              sub-pixel coordinates are (u along the axis, v across it);
//              the corrected centroid is x - e(u, v). 1-D models ignore v.
//
// Models (one header each):
//  compensation_series.h     polynomial (seed), sine (Wei 2013), fourier (K harmonics)
//  compensation_integrated.h position bias from integrating a step-domain model
//  compensation_fourier2d.h  tensor Fourier series in (UX, UY) (ours)
// Metrics: compensation_metrics.h; JSON files: compensation_json.h.
#include "starsim/analysis/microstep_data.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace starsim::analysis {

enum class Domain { Step, Position };
const char* domain_name(Domain d);  // "step" / "position"

// Statistics of a fit, stored with the model (and in its JSON file).
struct FitStats {
  std::size_t points = 0;        // data points used
  std::size_t coefficients = 0;  // free coefficients
  std::size_t runs = 0;          // calibration runs pooled
  int rank = 0;                  // numerical rank of the design matrix
  double rms_residual = std::numeric_limits<double>::quiet_NaN();  // px
  double condition = std::numeric_limits<double>::quiet_NaN();     // QR estimate
  double u_min = std::numeric_limits<double>::quiet_NaN();         // data range in u
  double u_max = std::numeric_limits<double>::quiet_NaN();
  double step_px = std::numeric_limits<double>::quiet_NaN();       // mean(dx) of the calibration
};

class CompensationModel {
 public:
  virtual ~CompensationModel() = default;

  // Method name as written in JSON files ("polynomial", "sine", ...).
  virtual std::string method() const = 0;
  virtual Domain domain() const = 0;
  // Step domain: predicted DX (px) of a step starting at sub-pixel u.
  // Position domain: bias (px) of a centroid at measured sub-pixel (u, v).
  // u and v are reduced to [0, 1) first, so raw coordinates may be passed.
  virtual double evaluate(double u, double v = 0.0) const = 0;
  // Method-specific JSON fields (coefficients, basis, ...), see compensation_json.h.
  virtual nlohmann::json parameters_json() const = 0;
  // True when evaluate() depends on v (2-D models need the across coordinate).
  virtual bool uses_across() const { return false; }

  Axis axis() const { return axis_; }
  const FitStats& stats() const { return stats_; }

 protected:
  CompensationModel(Axis axis, FitStats stats) : axis_(axis), stats_(stats) {}
  Axis axis_;
  FitStats stats_;
};

using ModelPtr = std::shared_ptr<const CompensationModel>;

// Position-domain correction of one coordinate: x - e(frac(x), frac(other)).
// Throws ParamError("domain", ...) for a step-domain model.
double correct(const CompensationModel& m, double along, double across);

// Corrected positions of a run along the model's axis (uses the run's
// `across` for 2-D models; throws if a 2-D model meets a run without it).
std::vector<double> corrected_positions(const CompensationModel& m, const AxisSeries& run);

// A correction for both axes; either model may be null (that axis is left
// unchanged). x must be an x-axis position model, y a y-axis one.
struct CorrectionSet {
  ModelPtr x, y;
  void validate() const;  // throws ParamError("x"/"y", ...)
};

// Correct a table of centroids (x, y) -> (x', y') with
// x' = x - e_x(frac x, frac y), y' = y - e_y(frac y, frac x); both use the
// measured (uncorrected) coordinates. A single model corrects its own axis.
std::vector<Point2> compensate(const CorrectionSet& set, std::span<const Point2> centroids);
std::vector<Point2> compensate(const CompensationModel& m, std::span<const Point2> centroids);

}  // namespace starsim::analysis
