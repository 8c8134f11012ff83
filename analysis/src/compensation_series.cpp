// Polynomial (Hu 2017 Eq. 10), sine (Wei et al. 2013) and Fourier series
// models of the sub-pixel coordinate (compensation_series.h).
#include "starsim/analysis/compensation_series.h"

#include "compensation_detail.h"
#include "starsim/core/error.h"

#include <algorithm>
#include <cmath>

namespace starsim::analysis {

void SeriesFitParams::validate() const {
  if (method != "polynomial" && method != "sine" && method != "fourier")
    throw ParamError("method", "unknown series method '" + method +
                                   "' (expected polynomial, sine or fourier)");
  if (method == "polynomial")
    require(order >= 0 && order <= 20, "order",
            "polynomial order must be in 0..20, got " + std::to_string(order));
  if (method == "fourier")
    require(harmonics >= 1 && harmonics <= 64, "harmonics",
            "number of harmonics must be in 1..64, got " + std::to_string(harmonics));
}

Basis1D SeriesFitParams::basis() const {
  validate();
  if (method == "polynomial") return Basis1D::polynomial(order);
  return Basis1D::fourier(method == "sine" ? 1 : harmonics);
}

SeriesModel::SeriesModel(Axis axis, Domain domain, Basis1D basis, std::vector<double> coef,
                         FitStats stats)
    : CompensationModel(axis, stats), domain_(domain), basis_(basis), coef_(std::move(coef)) {
  basis_.validate();
  if (int(coef_.size()) != basis_.size())
    throw ParamError("coefficients", "expected " + std::to_string(basis_.size()) +
                                         " coefficients for a " +
                                         basis_kind_name(basis_.kind) + " of order " +
                                         std::to_string(basis_.order) + ", got " +
                                         std::to_string(coef_.size()));
  for (std::size_t i = 0; i < coef_.size(); ++i)
    if (!std::isfinite(coef_[i]))
      throw ParamError("coefficients", "coefficient " + std::to_string(i) + " is not finite");
}

std::string SeriesModel::method() const {
  if (basis_.kind == BasisKind::Polynomial) return "polynomial";
  return basis_.order == 1 ? "sine" : "fourier";
}

double SeriesModel::evaluate(double u, double /*v*/) const {
  return basis_.value(coef_.data(), subpixel(u));
}

SeriesModel::Sine SeriesModel::sine() const {
  if (basis_.kind != BasisKind::Fourier || basis_.order != 1)
    throw ParamError("method", "sine parameters exist only for the sine method, not '" +
                                   method() + "'");
  // a sin + b cos = A sin(2 pi u + phi), A = hypot(a, b), phi = atan2(b, a).
  const double c = coef_[0], b = coef_[1], a = coef_[2];
  return {std::hypot(a, b), std::atan2(b, a), c};
}

std::vector<double> SeriesModel::power_coefficients_in_ux() const {
  if (basis_.kind != BasisKind::Polynomial)
    throw ParamError("method", "power coefficients exist only for the polynomial method");
  // t = 2u - 1: t^k = sum_j C(k, j) 2^j u^j (-1)^(k-j).
  const int d = basis_.order;
  std::vector<double> m(std::size_t(d) + 1, 0.0);
  for (int k = 0; k <= d; ++k) {
    double binom = 1.0;  // C(k, j)
    for (int j = 0; j <= k; ++j) {
      const double sign = ((k - j) % 2 == 0) ? 1.0 : -1.0;
      m[std::size_t(j)] += coef_[std::size_t(k)] * binom * std::ldexp(1.0, j) * sign;
      binom = binom * double(k - j) / double(j + 1);
    }
  }
  return m;
}

nlohmann::json SeriesModel::parameters_json() const {
  nlohmann::json j;
  j["basis"] = basis_kind_name(basis_.kind);
  if (basis_.kind == BasisKind::Polynomial) {
    j["order"] = basis_.order;
    j["variable"] = "t = 2 UX - 1, UX clamped to u_range";
    j["u_range"] = {basis_.u_lo, basis_.u_hi};
    j["functions"] = "t^k, k = 0..order";
  } else {
    j["harmonics"] = basis_.order;
    j["variable"] = "UX";
    j["functions"] = "1, cos(2 pi k UX), sin(2 pi k UX), k = 1..harmonics";
    if (basis_.order == 1) {
      const Sine s = sine();
      j["sine"] = {{"amplitude_px", s.amplitude}, {"phase_rad", s.phase}, {"offset_px", s.offset},
                   {"form", "A sin(2 pi UX + phase) + offset"}};
    }
  }
  j["coefficients"] = coef_;
  return j;
}

namespace {

const char* size_key(const SeriesFitParams& p) {
  if (p.method == "polynomial") return "order";
  if (p.method == "fourier") return "harmonics";
  return "method";
}

std::shared_ptr<const SeriesModel> fit_series(std::span<const AxisSeries> runs,
                                              const SeriesFitParams& p, Domain domain) {
  p.validate();
  if (runs.empty()) throw ParamError("runs", "no calibration run given");
  const Axis axis = runs[0].axis;
  double step_sum = 0.0;
  std::size_t n = 0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const AxisSeries& s = runs[r];
    if (s.axis != axis)
      throw ParamError("axis", "calibration runs mix x and y (run " + std::to_string(r) + ")");
    if (domain == Domain::Step &&
        std::abs(s.mean_dx - runs[0].mean_dx) > 0.05 * std::abs(runs[0].mean_dx))
      throw ParamError("runs", "step-domain fits pool runs of the same step only; run " +
                                   std::to_string(r) + " has mean(dx) " +
                                   detail::num(s.mean_dx) + " px, run 0 " +
                                   detail::num(runs[0].mean_dx) + " px");
    if (domain == Domain::Position && !s.has_truth())
      throw ParamError("truth", "a position-domain fit needs true positions; run " +
                                    std::to_string(r) + " has none");
    if (p.weighted && !s.has_std_error())
      throw ParamError("weighted", "weighted fit asked, but run " + std::to_string(r) +
                                       " has no standard errors");
    step_sum += s.mean_dx;
    n += domain == Domain::Step ? s.steps() : s.positions();
  }
  // Abscissa, data and weights (step: Eq. 10 DX_i vs UX_i; position: e_i vs UX_i).
  const Eigen::Index N = Eigen::Index(n);
  Eigen::VectorXd u(N), b(N), w(p.weighted ? N : Eigen::Index(0));
  Eigen::Index k = 0;
  for (const AxisSeries& s : runs) {
    const std::size_t m = domain == Domain::Step ? s.steps() : s.positions();
    for (std::size_t i = 0; i < m; ++i, ++k) {
      u[k] = s.ux[i];
      b[k] = domain == Domain::Step ? s.DX[i] : s.error[i];
      if (p.weighted) {
        const double var = domain == Domain::Step
                               ? s.std_error[i] * s.std_error[i] +
                                     s.std_error[i + 1] * s.std_error[i + 1]
                               : s.std_error[i] * s.std_error[i];
        w[k] = 1.0 / var;
      }
    }
  }
  Basis1D basis = p.basis();
  const double umin = u.minCoeff(), umax = u.maxCoeff();
  if (basis.kind == BasisKind::Polynomial) {
    basis.u_lo = umin;
    basis.u_hi = umax;
  }
  Eigen::MatrixXd A(N, basis.size());
  std::vector<double> row(std::size_t(basis.size()));
  for (Eigen::Index i = 0; i < N; ++i) {
    basis.eval(u[i], row.data());
    for (int c = 0; c < basis.size(); ++c) A(i, c) = row[std::size_t(c)];
  }
  std::string what = p.method == "polynomial" ? "a polynomial of order " + std::to_string(p.order)
                     : p.method == "sine"     ? std::string("the sine method")
                                              : "a Fourier series of " +
                                                    std::to_string(p.harmonics) + " harmonics";
  const LsqSolution sol = solve_least_squares(A, b, w, size_key(p), what);
  FitStats st;
  st.points = n;
  st.coefficients = std::size_t(basis.size());
  st.runs = runs.size();
  st.rank = sol.rank;
  st.rms_residual = sol.rms_residual;
  st.condition = sol.condition;
  st.u_min = umin;
  st.u_max = umax;
  st.step_px = step_sum / double(runs.size());
  return std::make_shared<const SeriesModel>(
      axis, domain, basis, std::vector<double>(sol.coef.data(), sol.coef.data() + sol.coef.size()),
      st);
}

}  // namespace

std::shared_ptr<const SeriesModel> fit_step_model(std::span<const AxisSeries> runs,
                                                  const SeriesFitParams& p) {
  return fit_series(runs, p, Domain::Step);
}
std::shared_ptr<const SeriesModel> fit_step_model(const AxisSeries& run,
                                                  const SeriesFitParams& p) {
  return fit_series(std::span<const AxisSeries>(&run, 1), p, Domain::Step);
}
std::shared_ptr<const SeriesModel> fit_position_model(std::span<const AxisSeries> runs,
                                                      const SeriesFitParams& p) {
  return fit_series(runs, p, Domain::Position);
}
std::shared_ptr<const SeriesModel> fit_position_model(const AxisSeries& run,
                                                      const SeriesFitParams& p) {
  return fit_series(std::span<const AxisSeries>(&run, 1), p, Domain::Position);
}

}  // namespace starsim::analysis
