#pragma once
// FieldModel (ours): a compensation model whose coefficients are smooth
// functions of the star's field position, for a lens whose PSF (and so its
// S-curve) changes across the field of view. The seed fits one formula at the
// centre and applies it at 8 deg (Hu 2017 Table 1); a field model is fitted on
// a sparse calibration grid of field points and evaluated anywhere:
//   c_k(p, q) = sum_{i + j <= D} C_{k,ij} p^i q^j,  p = fx / scale_x, q = fy / scale_y,
// c_k the coefficients of the underlying 1-D or 2-D model (compensation_series.h,
// compensation_fourier2d.h). The fit is joint, one linear least-squares problem
// over all calibration runs (design row = model basis (x) field basis), so every
// field point shares one basis (the polynomial's clamping range is the union of
// the runs' UX ranges) and a coefficient field inside the span is recovered exactly.
//
// Parameters (FieldFitParams)
// | name            | unit | default    | meaning                                          |
// |-----------------|------|------------|--------------------------------------------------|
// | method          | -    | "position" | polynomial, sine, fourier (step domain, DX ~ f(UX)); |
// |                 |      |            | position (x - true ~ Fourier K of UX); fourier2d |
// | series          | -    | -          | order / harmonics of the 1-D methods             |
// | fourier2d       | -    | -          | harmonics_u / harmonics_v of fourier2d           |
// | field_degree    | -    | 2          | D, degree in field position (0..6)               |
// | field_tensor    | -    | false      | tensor basis (degree D in each of p, q) instead of total degree D |
// | scale_x_deg/_y  | deg  | 1          | field normalisation (half the grid's extent)     |
// The field position is whatever the caller pairs with each run (the field
// angles of the run's start for the simulator; a lab would use the star's
// pixel position converted to field angles).
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_series.h"

#include <Eigen/Dense>

#include <memory>
#include <span>
#include <string>

namespace starsim::analysis {

// Monomials p^i q^j with i + j <= degree (total), ordered by total degree, then
// by j; or with i, j <= degree (tensor: (D + 1)^2 terms, on a (D + 1) x (D + 1)
// calibration grid an interpolation), ordered by j, then i.
struct FieldBasis {
  int degree = 2;
  double scale_x_deg = 1.0, scale_y_deg = 1.0;
  bool tensor = false;
  int size() const { return tensor ? (degree + 1) * (degree + 1) : (degree + 1) * (degree + 2) / 2; }
  void validate() const;  // throws ParamError("field_degree"/"scale")
  void eval(double fx_deg, double fy_deg, double* out) const;
};

struct FieldFitParams {
  std::string method = "position";
  SeriesFitParams series;
  Fourier2dParams fourier2d;
  int field_degree = 2;
  bool field_tensor = false;
  double scale_x_deg = 1.0, scale_y_deg = 1.0;
  void validate() const;  // throws ParamError("method"/"field_degree"/... )
};

// One calibration run and the field point it was taken at.
struct FieldRun {
  const AxisSeries* series = nullptr;
  double field_x_deg = 0.0, field_y_deg = 0.0;
};

class FieldModel {
 public:
  // coef is (model coefficients) x (field basis size): row k holds C_{k,.}.
  FieldModel(Axis axis, std::string method, Domain domain, Basis1D basis_u, int harmonics_v,
             FieldBasis field, Eigen::MatrixXd coef, FitStats stats);

  Axis axis() const { return axis_; }
  const std::string& method() const { return method_; }
  Domain domain() const { return domain_; }
  const FieldBasis& field_basis() const { return field_; }
  const Eigen::MatrixXd& coefficients() const { return coef_; }
  const FitStats& stats() const { return stats_; }
  // The ordinary model (SeriesModel or Fourier2dModel) of this field point.
  ModelPtr at(double field_x_deg, double field_y_deg) const;

 private:
  Axis axis_;
  std::string method_;
  Domain domain_;
  Basis1D basis_u_;
  int harmonics_v_;  // fourier2d only
  FieldBasis field_;
  Eigen::MatrixXd coef_;
  FitStats stats_;
};

// Joint fit over the runs (one axis; each with truth for the position-domain
// methods, with `across` for fourier2d). ParamError("field_degree") when the
// runs hold fewer distinct field points than the field basis has terms, and the
// usual errors of the underlying fit (too few points, rank deficient, ...).
std::shared_ptr<const FieldModel> fit_field_model(std::span<const FieldRun> runs, const FieldFitParams& p);

}  // namespace starsim::analysis
