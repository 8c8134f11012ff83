// Cramer-Rao lower bound for a pixel-integrated Gaussian star (docs/physics.md section 8.3).
//   name            unit   default
//   flux_e          e-     (required)
//   sigma_px        px     (required)
//   background_e    e-/px  0
//   read_noise_e    e-     0
//   x_px, y_px      px     0
//   aperture_*      px     -0.5 / +0.5
//   half_width_px   px     0 (ceil(6 sigma) + 1)
#include "starsim/analysis/crb.h"

#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "starsim/core/error.h"

namespace starsim::analysis {

void CrbParams::validate() const {
  require(std::isfinite(flux_e) && flux_e > 0.0, "flux_e", "must be > 0");
  require(std::isfinite(sigma_px) && sigma_px > 0.0, "sigma_px", "must be > 0");
  require(std::isfinite(background_e) && background_e >= 0.0, "background_e", "must be >= 0");
  require(std::isfinite(read_noise_e) && read_noise_e >= 0.0, "read_noise_e", "must be >= 0");
  require(std::isfinite(x_px) && std::isfinite(y_px), "x_px", "position must be finite");
  require(aperture_x_lo >= -0.5 && aperture_x_hi <= 0.5 && aperture_x_lo < aperture_x_hi,
          "aperture_x_lo", "need -0.5 <= aperture_x_lo < aperture_x_hi <= 0.5");
  require(aperture_y_lo >= -0.5 && aperture_y_hi <= 0.5 && aperture_y_lo < aperture_y_hi,
          "aperture_y_lo", "need -0.5 <= aperture_y_lo < aperture_y_hi <= 0.5");
  require(half_width_px >= 0, "half_width_px", "must be >= 0 (0 = automatic)");
}

namespace {

// Pixel-integrated 1-D Gaussian over [k + lo, k + hi] for the pixels k of a window,
// with derivatives with respect to the centre c and the width s.
struct Axis {
  std::vector<double> P, dc, ds;
  Axis(int k0, int n, double c, double s, double lo, double hi) {
    auto Phi = [](double a) { return 0.5 * std::erfc(-a * 0.70710678118654752440); };
    auto phi = [](double a) { return 0.39894228040143267794 * std::exp(-0.5 * a * a); };
    for (int k = k0; k < k0 + n; ++k) {
      const double a = (k + lo - c) / s, b = (k + hi - c) / s;
      P.push_back(Phi(b) - Phi(a));
      dc.push_back(-(phi(b) - phi(a)) / s);
      ds.push_back(-(b * phi(b) - a * phi(a)) / s);
    }
  }
};

}  // namespace

CrbResult cramer_rao_bound(const CrbParams& p) {
  p.validate();
  const int hw = p.half_width_px > 0 ? p.half_width_px : int(std::ceil(6.0 * p.sigma_px)) + 1;
  const int cx = int(std::lround(p.x_px)), cy = int(std::lround(p.y_px));
  const int n = 2 * hw + 1;
  const Axis X(cx - hw, n, p.x_px, p.sigma_px, p.aperture_x_lo, p.aperture_x_hi);
  const Axis Y(cy - hw, n, p.y_px, p.sigma_px, p.aperture_y_lo, p.aperture_y_hi);
  const double N = p.flux_e, r2 = p.read_noise_e * p.read_noise_e;

  // theta = (x0, y0, N, b, sigma); d mu_i / d theta, mu_i = N p_i + b.
  Eigen::Matrix<double, 5, 5> I = Eigen::Matrix<double, 5, 5>::Zero();
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double pi = X.P[std::size_t(i)] * Y.P[std::size_t(j)];
      const double var = N * pi + p.background_e + r2;  // Poisson + read noise
      if (!(var > 0.0)) continue;  // no light, no noise: the pixel carries no information
      Eigen::Matrix<double, 5, 1> d;
      d << N * X.dc[std::size_t(i)] * Y.P[std::size_t(j)], N * X.P[std::size_t(i)] * Y.dc[std::size_t(j)],
          pi, 1.0, N * (X.ds[std::size_t(i)] * Y.P[std::size_t(j)] + X.P[std::size_t(i)] * Y.ds[std::size_t(j)]);
      I.noalias() += d * d.transpose() / var;
    }
  }
  CrbResult r;
  r.fisher_xx = I(0, 0);
  r.fisher_yy = I(1, 1);
  r.fisher_xy = I(0, 1);
  r.sigma_x_px = 1.0 / std::sqrt(I(0, 0));
  r.sigma_y_px = 1.0 / std::sqrt(I(1, 1));
  // Joint bound (I^-1)_xx. Without background and read noise, dark pixels pin
  // b down so well that I_bb is huge; invert the Jacobi-scaled matrix
  // D^-1/2 I D^-1/2 (unit diagonal) to keep the inverse accurate.
  const Eigen::Matrix<double, 5, 1> dinv = I.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::Matrix<double, 5, 5> S = dinv.asDiagonal() * I * dinv.asDiagonal();
  const Eigen::Matrix<double, 5, 5> C = dinv.asDiagonal() * S.inverse() * dinv.asDiagonal();
  r.sigma_x_joint_px = std::sqrt(C(0, 0));
  r.sigma_y_joint_px = std::sqrt(C(1, 1));
  return r;
}

}  // namespace starsim::analysis
