// Field-dependent compensation models (compensation_field.h).
#include "starsim/analysis/compensation_field.h"

#include "compensation_detail.h"
#include "starsim/core/error.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>
#include <vector>

namespace starsim::analysis {

void FieldBasis::validate() const {
  require(degree >= 0 && degree <= 6, "field_degree", "must be in 0..6, got " + std::to_string(degree));
  require(std::isfinite(scale_x_deg) && scale_x_deg > 0 && std::isfinite(scale_y_deg) && scale_y_deg > 0, "scale",
          "field scales must be positive");
}

void FieldBasis::eval(double fx, double fy, double* out) const {
  const double p = fx / scale_x_deg, q = fy / scale_y_deg;
  int k = 0;
  if (tensor) {
    for (int j = 0; j <= degree; ++j)
      for (int i = 0; i <= degree; ++i) out[k++] = std::pow(p, i) * std::pow(q, j);
    return;
  }
  for (int d = 0; d <= degree; ++d)
    for (int j = 0; j <= d; ++j) out[k++] = std::pow(p, d - j) * std::pow(q, j);
}

void FieldFitParams::validate() const {
  if (method == "polynomial" || method == "sine" || method == "fourier") {
    SeriesFitParams s = series;
    s.method = method;
    s.validate();
  } else if (method == "position") {
    SeriesFitParams s = series;
    s.method = "fourier";
    s.validate();
  } else if (method == "fourier2d") {
    fourier2d.validate();
  } else {
    throw ParamError("method", "'" + method + "' has no field-dependent form (expected polynomial, sine, fourier, "
                                              "position or fourier2d)");
  }
  require(!series.weighted && !fourier2d.weighted, "weighted", "field models are fitted unweighted");
  FieldBasis{field_degree, scale_x_deg, scale_y_deg, field_tensor}.validate();
}

FieldModel::FieldModel(Axis axis, std::string method, Domain domain, Basis1D basis_u, int harmonics_v,
                       FieldBasis field, Eigen::MatrixXd coef, FitStats stats)
    : axis_(axis), method_(std::move(method)), domain_(domain), basis_u_(basis_u), harmonics_v_(harmonics_v),
      field_(field), coef_(std::move(coef)), stats_(stats) {
  field_.validate();
  if (coef_.cols() != field_.size()) throw ParamError("coefficients", "one column per field basis term expected");
  if (!coef_.allFinite()) throw ParamError("coefficients", "a coefficient is not finite");
}

ModelPtr FieldModel::at(double fx, double fy) const {
  std::vector<double> f(std::size_t(field_.size()));
  field_.eval(fx, fy, f.data());
  const Eigen::VectorXd c = coef_ * Eigen::Map<const Eigen::VectorXd>(f.data(), Eigen::Index(f.size()));
  std::vector<double> cv(c.data(), c.data() + c.size());
  if (method_ == "fourier2d")
    return std::make_shared<const Fourier2dModel>(axis_, basis_u_.order, harmonics_v_, std::move(cv), stats_);
  return std::make_shared<const SeriesModel>(axis_, domain_, basis_u_, std::move(cv), stats_);
}

std::shared_ptr<const FieldModel> fit_field_model(std::span<const FieldRun> runs, const FieldFitParams& p) {
  p.validate();
  if (runs.empty()) throw ParamError("runs", "no calibration run given");
  const bool step = p.method == "polynomial" || p.method == "sine" || p.method == "fourier";
  const bool f2d = p.method == "fourier2d";
  const Domain domain = step ? Domain::Step : Domain::Position;
  const Axis axis = runs[0].series->axis;
  std::set<std::pair<long long, long long>> points;  // distinct field points, to 1e-9 deg
  std::size_t n = 0;
  double step_sum = 0.0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const AxisSeries& s = *runs[r].series;
    if (s.axis != axis) throw ParamError("axis", "calibration runs mix x and y (run " + std::to_string(r) + ")");
    if (!step && !s.has_truth())
      throw ParamError("truth", "a position-domain fit needs true positions; run " + std::to_string(r) + " has none");
    if (f2d && !s.has_across())
      throw ParamError("across", "fourier2d needs the centroid across the motion; run " + std::to_string(r) +
                                     " has none");
    points.insert({std::llround(runs[r].field_x_deg * 1e9), std::llround(runs[r].field_y_deg * 1e9)});
    n += step ? s.steps() : s.positions();
    step_sum += s.mean_dx;
  }
  const FieldBasis fb{p.field_degree, p.scale_x_deg, p.scale_y_deg, p.field_tensor};
  const int nf = fb.size();
  if (points.size() < std::size_t(nf))
    throw ParamError("field_degree", std::string(p.field_tensor ? "a tensor" : "a") + " field polynomial of degree " +
                                         std::to_string(p.field_degree) + " has " +
                                         std::to_string(nf) + " terms, but the calibration holds only " +
                                         std::to_string(points.size()) + " distinct field points");
  // Model basis along u (and v for fourier2d).
  Basis1D bu, bv{BasisKind::Fourier, 0, 0.0, 1.0};
  if (f2d) {
    bu = Basis1D::fourier(p.fourier2d.harmonics_u);
    if (p.fourier2d.harmonics_v > 0) bv = Basis1D::fourier(p.fourier2d.harmonics_v);
  } else {
    SeriesFitParams sp = p.series;
    sp.method = p.method == "position" ? "fourier" : p.method;
    bu = sp.basis();
  }
  double umin = 1.0, umax = 0.0;
  for (const FieldRun& fr : runs) {
    const AxisSeries& s = *fr.series;
    const std::size_t m = step ? s.steps() : s.positions();
    for (std::size_t i = 0; i < m; ++i) umin = std::min(umin, s.ux[i]), umax = std::max(umax, s.ux[i]);
  }
  if (bu.kind == BasisKind::Polynomial) bu.u_lo = umin, bu.u_hi = umax;
  const int nu = bu.size(), nv = bv.size(), nm = nu * nv;
  const Eigen::Index N = Eigen::Index(n);
  Eigen::MatrixXd A(N, Eigen::Index(nm) * nf);
  Eigen::VectorXd b(N);
  std::vector<double> fu(static_cast<std::size_t>(nu)), gv(static_cast<std::size_t>(nv)), ff(static_cast<std::size_t>(nf));
  Eigen::Index row = 0;
  for (const FieldRun& fr : runs) {
    const AxisSeries& s = *fr.series;
    fb.eval(fr.field_x_deg, fr.field_y_deg, ff.data());
    const std::size_t m = step ? s.steps() : s.positions();
    for (std::size_t i = 0; i < m; ++i, ++row) {
      bu.eval(s.ux[i], fu.data());
      if (f2d) bv.eval(s.uv[i], gv.data());
      else gv[0] = 1.0;
      // Column (model coefficient k, field term m) = k * nf + m; k = a * nv + c as Fourier2dModel.
      for (int a = 0; a < nu; ++a)
        for (int c = 0; c < nv; ++c)
          for (int q = 0; q < nf; ++q)
            A(row, (Eigen::Index(a) * nv + c) * nf + q) = fu[std::size_t(a)] * gv[std::size_t(c)] * ff[std::size_t(q)];
      b[row] = step ? s.DX[i] : s.error[i];
    }
  }
  const std::string what = "a field-dependent " + p.method + " model of field degree " + std::to_string(p.field_degree);
  const LsqSolution sol = solve_least_squares(A, b, Eigen::VectorXd(), "field_degree", what);
  Eigen::MatrixXd C(nm, nf);
  for (int k = 0; k < nm; ++k)
    for (int q = 0; q < nf; ++q) C(k, q) = sol.coef[Eigen::Index(k) * nf + q];
  FitStats st;
  st.points = n;
  st.coefficients = std::size_t(nm) * std::size_t(nf);
  st.runs = runs.size();
  st.rank = sol.rank;
  st.rms_residual = sol.rms_residual;
  st.condition = sol.condition;
  st.u_min = umin;
  st.u_max = umax;
  st.step_px = step_sum / double(runs.size());
  return std::make_shared<const FieldModel>(axis, p.method, domain, bu, f2d ? p.fourier2d.harmonics_v : 0, fb,
                                            std::move(C), st);
}

}  // namespace starsim::analysis
