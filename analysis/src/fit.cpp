// Bases of the sub-pixel coordinate and the QR least-squares solver (fit.h).
#include "starsim/analysis/fit.h"

#include "compensation_detail.h"
#include "starsim/core/error.h"

#include <algorithm>
#include <cmath>

namespace starsim::analysis {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
}

const char* basis_kind_name(BasisKind k) {
  return k == BasisKind::Polynomial ? "polynomial" : "fourier";
}

Basis1D Basis1D::polynomial(int degree, double u_lo, double u_hi) {
  Basis1D b{BasisKind::Polynomial, degree, u_lo, u_hi};
  b.validate();
  return b;
}

Basis1D Basis1D::fourier(int harmonics) {
  Basis1D b{BasisKind::Fourier, harmonics, 0.0, 1.0};
  b.validate();
  return b;
}

int Basis1D::size() const { return kind == BasisKind::Polynomial ? order + 1 : 2 * order + 1; }

void Basis1D::validate() const {
  if (kind == BasisKind::Polynomial) {
    require(order >= 0 && order <= 20, "order",
            "polynomial order must be in 0..20, got " + std::to_string(order));
    require(std::isfinite(u_lo) && std::isfinite(u_hi) && 0.0 <= u_lo && u_lo <= u_hi &&
                u_hi <= 1.0,
            "u_range", "must satisfy 0 <= u_lo <= u_hi <= 1, got [" + detail::num(u_lo) +
                           ", " + detail::num(u_hi) + "]");
  } else {
    require(order >= 1 && order <= 64, "harmonics",
            "number of harmonics must be in 1..64, got " + std::to_string(order));
  }
}

double Basis1D::scaled(double u) const { return 2.0 * std::clamp(u, u_lo, u_hi) - 1.0; }

void Basis1D::eval(double u, double* out) const {
  if (kind == BasisKind::Polynomial) {
    const double t = scaled(u);
    double p = 1.0;
    for (int k = 0; k <= order; ++k, p *= t) out[k] = p;
    return;
  }
  // 1, cos(2 pi k u), sin(2 pi k u) by the angle-addition recurrence from k = 1.
  const double c1 = std::cos(kTwoPi * u), s1 = std::sin(kTwoPi * u);
  out[0] = 1.0;
  double c = c1, s = s1;
  for (int k = 1; k <= order; ++k) {
    out[2 * k - 1] = c;
    out[2 * k] = s;
    const double cn = c * c1 - s * s1;
    s = s * c1 + c * s1;
    c = cn;
  }
}

double Basis1D::value(const double* coef, double u) const {
  if (kind == BasisKind::Polynomial) {  // Horner in the scaled variable
    const double t = scaled(u);
    double acc = coef[order];
    for (int k = order - 1; k >= 0; --k) acc = acc * t + coef[k];
    return acc;
  }
  const double c1 = std::cos(kTwoPi * u), s1 = std::sin(kTwoPi * u);
  double acc = coef[0], c = c1, s = s1;
  for (int k = 1; k <= order; ++k) {
    acc += coef[2 * k - 1] * c + coef[2 * k] * s;
    const double cn = c * c1 - s * s1;
    s = s * c1 + c * s1;
    c = cn;
  }
  return acc;
}

LsqSolution solve_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                const Eigen::VectorXd& w, const std::string& key,
                                const std::string& what) {
  const Eigen::Index n = A.rows(), p = A.cols();
  if (b.size() != n || (w.size() != 0 && w.size() != n))
    throw ParamError(key, "internal: design matrix and data sizes differ");
  if (n <= p)
    throw ParamError(key, "too few points for " + what + ": " + std::to_string(n) +
                              " points, " + std::to_string(p) +
                              " coefficients (need more points than coefficients)");
  for (Eigen::Index i = 0; i < n; ++i)
    if (!std::isfinite(b[i])) throw ParamError(key, "data value " + std::to_string(i) + " is not finite");
  Eigen::MatrixXd Aw = A;
  Eigen::VectorXd bw = b;
  if (w.size() != 0) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!(std::isfinite(w[i]) && w[i] > 0.0))
        throw ParamError(key, "weight " + std::to_string(i) + " is not positive and finite");
      const double sw = std::sqrt(w[i]);
      Aw.row(i) *= sw;
      bw[i] *= sw;
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Aw);
  qr.setThreshold(1e-10);
  LsqSolution sol;
  sol.points = std::size_t(n);
  sol.rank = int(qr.rank());
  if (sol.rank < p)
    throw ParamError(key, "the data do not determine " + what + ": design matrix rank " +
                              std::to_string(sol.rank) + " < " + std::to_string(p) +
                              " coefficients (sub-pixel coordinates too few or too clustered)");
  sol.coef = qr.solve(bw);
  const Eigen::VectorXd r = A * sol.coef - b;
  sol.rms_residual = std::sqrt(r.squaredNorm() / double(n));
  const auto& R = qr.matrixR();
  sol.condition = std::abs(R(0, 0)) / std::abs(R(p - 1, p - 1));
  return sol;
}

}  // namespace starsim::analysis
