// Tensor Fourier model of the bias in (UX, UY) (compensation_fourier2d.h).
#include "starsim/analysis/compensation_fourier2d.h"

#include "starsim/core/error.h"

#include <cmath>
#include <set>

namespace starsim::analysis {

void Fourier2dParams::validate() const {
  require(harmonics_u >= 1 && harmonics_u <= 32, "harmonics_u",
          "must be in 1..32, got " + std::to_string(harmonics_u));
  require(harmonics_v >= 0 && harmonics_v <= 32, "harmonics_v",
          "must be in 0..32, got " + std::to_string(harmonics_v));
}

namespace {
// Basis across the axis; Kv = 0 is the constant alone (a 1-D model).
Basis1D across_basis(int kv) {
  return kv == 0 ? Basis1D{BasisKind::Fourier, 0, 0.0, 1.0} : Basis1D::fourier(kv);
}
}  // namespace

Fourier2dModel::Fourier2dModel(Axis axis, int harmonics_u, int harmonics_v,
                               std::vector<double> coef, FitStats stats)
    : CompensationModel(axis, stats), coef_(std::move(coef)) {
  Fourier2dParams p;
  p.harmonics_u = harmonics_u;
  p.harmonics_v = harmonics_v;
  p.validate();
  bu_ = Basis1D::fourier(harmonics_u);
  bv_ = across_basis(harmonics_v);
  const std::size_t need = std::size_t(bu_.size()) * std::size_t(bv_.size());
  if (coef_.size() != need)
    throw ParamError("coefficients", "expected " + std::to_string(need) +
                                         " coefficients for harmonics (" +
                                         std::to_string(harmonics_u) + ", " +
                                         std::to_string(harmonics_v) + "), got " +
                                         std::to_string(coef_.size()));
  for (std::size_t i = 0; i < coef_.size(); ++i)
    if (!std::isfinite(coef_[i]))
      throw ParamError("coefficients", "coefficient " + std::to_string(i) + " is not finite");
}

double Fourier2dModel::evaluate(double u, double v) const {
  // e(u, v) = sum_a f_a(u) [sum_b C_ab g_b(v)]
  double fu[65], gv[65];
  bu_.eval(subpixel(u), fu);
  bv_.eval(subpixel(v), gv);
  const int nu = bu_.size(), nv = bv_.size();
  double acc = 0.0;
  for (int a = 0; a < nu; ++a) {
    const double* row = coef_.data() + std::size_t(a) * std::size_t(nv);
    double inner = 0.0;
    for (int b = 0; b < nv; ++b) inner += row[b] * gv[b];
    acc += fu[a] * inner;
  }
  return acc;
}

nlohmann::json Fourier2dModel::parameters_json() const {
  nlohmann::json j;
  j["harmonics_u"] = bu_.order;
  j["harmonics_v"] = bv_.order;
  j["variables"] = "u = frac(coordinate along the axis), v = frac(coordinate across it)";
  j["functions"] =
      "f_a(u) g_b(v); f, g = 1, cos(2 pi k .), sin(2 pi k .), k = 1..K; "
      "coefficients row-major in (a, b)";
  j["coefficients"] = coef_;
  return j;
}

std::shared_ptr<const Fourier2dModel> fit_fourier2d(std::span<const AxisSeries> runs,
                                                    const Fourier2dParams& p) {
  p.validate();
  if (runs.empty()) throw ParamError("runs", "no calibration run given");
  const Axis axis = runs[0].axis;
  std::size_t n = 0;
  std::set<long> distinct_v;  // UY values to 1e-6 px, for the error message
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const AxisSeries& s = runs[r];
    if (s.axis != axis)
      throw ParamError("axis", "calibration runs mix x and y (run " + std::to_string(r) + ")");
    if (!s.has_truth())
      throw ParamError("truth", "fourier2d needs true positions; run " + std::to_string(r) +
                                    " has none");
    if (!s.has_across())
      throw ParamError("across", "fourier2d needs the centroid across the motion; run " +
                                     std::to_string(r) + " has none");
    if (p.weighted && !s.has_std_error())
      throw ParamError("weighted", "weighted fit asked, but run " + std::to_string(r) +
                                       " has no standard errors");
    for (double v : s.uv) distinct_v.insert(std::lround(v * 1e6));
    n += s.positions();
  }
  const Basis1D bu = Basis1D::fourier(p.harmonics_u), bv = across_basis(p.harmonics_v);
  const int nu = bu.size(), nv = bv.size();
  if (distinct_v.size() < std::size_t(nv))
    throw ParamError("harmonics_v", std::to_string(p.harmonics_v) +
                                        " harmonics in UY need calibration at >= " +
                                        std::to_string(nv) + " distinct UY, got " +
                                        std::to_string(distinct_v.size()));
  const Eigen::Index N = Eigen::Index(n);
  Eigen::MatrixXd A(N, nu * nv);
  Eigen::VectorXd b(N), w(p.weighted ? N : Eigen::Index(0));
  double fu[65], gv[65];
  double umin = 1.0, umax = 0.0;
  Eigen::Index k = 0;
  for (const AxisSeries& s : runs) {
    for (std::size_t i = 0; i < s.positions(); ++i, ++k) {
      bu.eval(s.ux[i], fu);
      bv.eval(s.uv[i], gv);
      for (int a = 0; a < nu; ++a)
        for (int c = 0; c < nv; ++c) A(k, a * nv + c) = fu[a] * gv[c];
      b[k] = s.error[i];
      if (p.weighted) w[k] = 1.0 / (s.std_error[i] * s.std_error[i]);
      umin = std::min(umin, s.ux[i]);
      umax = std::max(umax, s.ux[i]);
    }
  }
  const LsqSolution sol =
      solve_least_squares(A, b, w, "harmonics_u",
                          "a 2-D Fourier series of (" + std::to_string(p.harmonics_u) + ", " +
                              std::to_string(p.harmonics_v) + ") harmonics");
  FitStats st;
  st.points = n;
  st.coefficients = std::size_t(nu * nv);
  st.runs = runs.size();
  st.rank = sol.rank;
  st.rms_residual = sol.rms_residual;
  st.condition = sol.condition;
  st.u_min = umin;
  st.u_max = umax;
  double step = 0.0;
  for (const AxisSeries& s : runs) step += s.mean_dx;
  st.step_px = step / double(runs.size());
  return std::make_shared<const Fourier2dModel>(
      axis, p.harmonics_u, p.harmonics_v,
      std::vector<double>(sol.coef.data(), sol.coef.data() + sol.coef.size()), st);
}

}  // namespace starsim::analysis
