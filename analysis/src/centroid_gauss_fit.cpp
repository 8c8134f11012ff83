// Pixel-integrated Gaussian least-squares fit (Levenberg-Marquardt).
//   name            unit  default
//   sigma_mode      -     free
//   sigma_px        px    0 (from peak and flux)
//   fit_background  -     true
//   background_dn   DN    NaN (median of the ROI border)
//   uncertainty     -     noise_model
//   noise           -     NoiseModel{}
//   control.tolerance_px    px  1e-9
//   control.max_iterations  -   50
//   control.reweight        -   true
#include "starsim/analysis/centroid_gauss_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "centroid_moments.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

GaussSigmaMode parse_gauss_sigma_mode(const std::string& s) {
  if (s == "free") return GaussSigmaMode::Free;
  if (s == "fixed") return GaussSigmaMode::Fixed;
  if (s == "elliptical") return GaussSigmaMode::Elliptical;
  throw ParamError("sigma_mode", "'" + s + "' is not one of free, fixed, elliptical");
}
std::string to_string(GaussSigmaMode m) {
  switch (m) {
    case GaussSigmaMode::Free: return "free";
    case GaussSigmaMode::Fixed: return "fixed";
    case GaussSigmaMode::Elliptical: return "elliptical";
  }
  return "free";
}
GaussUncertainty parse_gauss_uncertainty(const std::string& s) {
  if (s == "noise_model") return GaussUncertainty::NoiseModel;
  if (s == "residuals") return GaussUncertainty::Residuals;
  throw ParamError("uncertainty", "'" + s + "' is not one of noise_model, residuals");
}
std::string to_string(GaussUncertainty u) {
  return u == GaussUncertainty::Residuals ? "residuals" : "noise_model";
}

void GaussFitControl::validate() const {
  require(std::isfinite(tolerance_px) && tolerance_px > 0.0, "tolerance_px", "must be > 0");
  require(max_iterations >= 1, "max_iterations", "must be >= 1");
}

void GaussFitParams::validate() const {
  require(std::isfinite(sigma_px) && sigma_px >= 0.0, "sigma_px", "must be >= 0 (0 = automatic)");
  if (sigma_mode == GaussSigmaMode::Fixed)
    require(sigma_px > 0.0, "sigma_px", "must be > 0 when sigma_mode = fixed");
  if (!fit_background)
    require(std::isfinite(background_dn), "background_dn",
            "must be given (finite) when fit_background = false");
  else
    require(!std::isinf(background_dn), "background_dn", "must be finite or NaN (automatic)");
  noise.validate();
  control.validate();
}

GaussFitCentroider::GaussFitCentroider(const GaussFitParams& p) : p_(p) { p_.validate(); }

Centroid GaussFitCentroider::compute(const ImageF& img, const Window& roi) const {
  return fit(img, roi).centroid;
}

namespace {

constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kInvSqrt2Pi = 0.39894228040143267794;
constexpr double kMinSigma = 0.05;  // px; below this the width is not measurable
constexpr int kMaxParams = 6;

// Parameter vector, ROI-local coordinates (pixel (i, j) centred at (i, j)).
enum : int { kX0, kY0, kF, kB, kSx, kSy };
using Params6 = std::array<double, kMaxParams>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxParams, 1>;

// Pixel-integrated 1-D Gaussian on n pixels and its derivatives:
//   P_k = Phi(a_{k+1}) - Phi(a_k),  a_k = (k - 0.5 - c) / s,
//   dP/dc = -(phi(a_{k+1}) - phi(a_k)) / s,  dP/ds = -(a_{k+1} phi(a_{k+1}) - a_k phi(a_k)) / s.
struct AxisProfile {
  std::vector<double> P, dc, ds;
  void eval(int n, double c, double s) {
    P.resize(std::size_t(n));
    dc.resize(std::size_t(n));
    ds.resize(std::size_t(n));
    const double inv_s = 1.0 / s;
    double a0 = (-0.5 - c) * inv_s;
    double Phi0 = 0.5 * std::erfc(-a0 * kInvSqrt2), phi0 = kInvSqrt2Pi * std::exp(-0.5 * a0 * a0);
    for (int k = 0; k < n; ++k) {
      const double a1 = (k + 0.5 - c) * inv_s;
      const double Phi1 = 0.5 * std::erfc(-a1 * kInvSqrt2);
      const double phi1 = kInvSqrt2Pi * std::exp(-0.5 * a1 * a1);
      P[std::size_t(k)] = Phi1 - Phi0;
      dc[std::size_t(k)] = -(phi1 - phi0) * inv_s;
      ds[std::size_t(k)] = -(a1 * phi1 - a0 * phi0) * inv_s;
      a0 = a1;
      Phi0 = Phi1;
      phi0 = phi1;
    }
  }
};

class Problem {
 public:
  Problem(const GaussFitParams& p, int w, int h, std::vector<double> f, std::vector<double> wt)
      : p_(p), w_(w), h_(h), f_(std::move(f)), wt_(std::move(wt)) {
    idx_.push_back(kX0);
    idx_.push_back(kY0);
    idx_.push_back(kF);
    if (p.fit_background) idx_.push_back(kB);
    if (p.sigma_mode == GaussSigmaMode::Free) idx_.push_back(kSx);  // sx = sy
    if (p.sigma_mode == GaussSigmaMode::Elliptical) {
      idx_.push_back(kSx);
      idx_.push_back(kSy);
    }
  }
  int nparams() const { return int(idx_.size()); }
  const std::vector<int>& index() const { return idx_; }
  std::vector<double>& weights() { return wt_; }

  double sy(const Params6& q) const {
    return p_.sigma_mode == GaussSigmaMode::Elliptical ? q[kSy] : q[kSx];
  }
  double model(const Params6& q, int i, int j) const {
    return q[kB] + q[kF] * X_.P[std::size_t(i)] * Y_.P[std::size_t(j)];
  }

  // Chi-square at q; with H and g also H = J^T W J and g = J^T W r.
  //
  // The model is separable, m = B + F X(i) Y(j), so every Jacobian column is a
  // sum of terms coef * u_c(i) * v_r(j) with column functions u = (X, dX/dx0,
  // dX/dsx, 1) and row functions v = (Y, dY/dy0, dY/dsy, 1). Per row j the
  // pixel loop only needs S_pq = sum_i w u_p u_q and R_p = sum_i w r u_p
  // (10 + 4 sums); H and g follow from them with the row functions.
  double eval(const Params6& q, Mat* H, Vec* g) {
    X_.eval(w_, q[kX0], q[kSx]);
    Y_.eval(h_, q[kY0], sy(q));
    const double F = q[kF], B = q[kB];
    // Jacobian columns as term lists (function indices: 0 P, 1 d/dcentre, 2 d/dwidth, 3 one).
    struct Term { int col, row; double coef; };
    struct Column { Term t[2]; int n; };
    Column cols[kMaxParams];
    int np = 0;
    cols[np++] = {{{1, 0, F}, {}}, 1};  // x0
    cols[np++] = {{{0, 1, F}, {}}, 1};  // y0
    cols[np++] = {{{0, 0, 1.0}, {}}, 1};  // F
    if (p_.fit_background) cols[np++] = {{{3, 3, 1.0}, {}}, 1};  // B
    if (p_.sigma_mode == GaussSigmaMode::Free) cols[np++] = {{{2, 0, F}, {0, 2, F}}, 2};
    if (p_.sigma_mode == GaussSigmaMode::Elliptical) {
      cols[np++] = {{{2, 0, F}, {}}, 1};
      cols[np++] = {{{0, 2, F}, {}}, 1};
    }
    double h[kMaxParams][kMaxParams] = {}, gv[kMaxParams] = {};
    double chi2 = 0.0;
    for (int j = 0; j < h_; ++j) {
      const double py = Y_.P[std::size_t(j)];
      const double fy = F * py;
      const double* f = f_.data() + std::size_t(j) * std::size_t(w_);
      const double* wt = wt_.data() + std::size_t(j) * std::size_t(w_);
      const double* X = X_.P.data();
      const double* dX = X_.dc.data();
      const double* sX = X_.ds.data();
      double c2 = 0.0;
      double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0, s03 = 0, s13 = 0, s23 = 0, s33 = 0;
      double r0 = 0, r1 = 0, r2 = 0, r3 = 0;
      for (int i = 0; i < w_; ++i) {
        const double w = wt[i];
        const double r = f[i] - (B + fy * X[i]);
        const double wr = w * r;
        c2 += wr * r;
        if (!H) continue;
        const double w0 = w * X[i], w1 = w * dX[i], w2 = w * sX[i];
        s00 += w0 * X[i];
        s01 += w0 * dX[i];
        s02 += w0 * sX[i];
        s11 += w1 * dX[i];
        s12 += w1 * sX[i];
        s22 += w2 * sX[i];
        s03 += w0;
        s13 += w1;
        s23 += w2;
        s33 += w;
        r0 += wr * X[i];
        r1 += wr * dX[i];
        r2 += wr * sX[i];
        r3 += wr;
      }
      chi2 += c2;
      if (!H) continue;
      const double S[4][4] = {{s00, s01, s02, s03}, {s01, s11, s12, s13}, {s02, s12, s22, s23},
                              {s03, s13, s23, s33}};
      const double R[4] = {r0, r1, r2, r3};
      const double v[4] = {py, Y_.dc[std::size_t(j)], Y_.ds[std::size_t(j)], 1.0};
      for (int a = 0; a < np; ++a) {
        for (int ta = 0; ta < cols[a].n; ++ta) {
          const Term& A = cols[a].t[ta];
          const double ca = A.coef * v[A.row];
          gv[a] += ca * R[A.col];
          for (int b = 0; b <= a; ++b)
            for (int tb = 0; tb < cols[b].n; ++tb) {
              const Term& Bt = cols[b].t[tb];
              h[a][b] += ca * Bt.coef * v[Bt.row] * S[A.col][Bt.col];
            }
        }
      }
    }
    if (H) {
      H->resize(np, np);
      g->resize(np);
      for (int a = 0; a < np; ++a) {
        (*g)(a) = gv[a];
        for (int b = 0; b <= a; ++b) (*H)(a, b) = (*H)(b, a) = h[a][b];
      }
    }
    return chi2;
  }

  const GaussFitParams& p_;
  int w_, h_;
  std::vector<double> f_, wt_;
  std::vector<int> idx_;
  AxisProfile X_, Y_;
};

struct LmResult {
  Params6 q;
  double chi2 = 0.0;
  Mat H;
  int iterations = 0;
  bool converged = false;
  bool failed = false;
};

// Levenberg-Marquardt with Marquardt's diagonal scaling (Marquardt 1963).
LmResult levenberg_marquardt(Problem& pr, Params6 q, const GaussFitControl& ctl,
                             GaussSigmaMode mode) {
  LmResult res;
  const auto& idx = pr.index();
  const int np = pr.nparams();
  Mat H, Hn;
  Vec g, gn;
  double chi2 = pr.eval(q, &H, &g);
  double lambda = 1e-3;
  auto apply = [&](const Params6& from, const Vec& d) {
    Params6 t = from;
    for (int a = 0; a < np; ++a) t[std::size_t(idx[std::size_t(a)])] += d(a);
    t[kSx] = std::max(t[kSx], kMinSigma);
    t[kSy] = std::max(t[kSy], kMinSigma);
    if (mode != GaussSigmaMode::Elliptical) t[kSy] = t[kSx];
    return t;
  };
  auto small = [&](const Params6& a, const Params6& b) {
    const double tol = ctl.tolerance_px;
    return std::abs(a[kX0] - b[kX0]) < tol && std::abs(a[kY0] - b[kY0]) < tol &&
           std::abs(a[kSx] - b[kSx]) < tol && std::abs(a[kSy] - b[kSy]) < tol &&
           std::abs(a[kF] - b[kF]) < tol * std::max(1.0, std::abs(b[kF]));
  };
  for (int it = 1; it <= ctl.max_iterations; ++it) {
    res.iterations = it;
    Mat A = H;
    for (int a = 0; a < np; ++a) A(a, a) += lambda * std::max(H(a, a), 1e-300);
    const Eigen::LDLT<Mat> ldlt(A);
    Vec d = ldlt.solve(g);
    if (ldlt.info() != Eigen::Success || !d.allFinite()) {
      lambda *= 10.0;
      if (lambda > 1e12) {
        res.failed = true;
        break;
      }
      continue;
    }
    const Params6 qn = apply(q, d);
    const double chi2n = pr.eval(qn, &Hn, &gn);
    const bool step_small = small(qn, q);
    if (std::isfinite(chi2n) && chi2n <= chi2) {
      q = qn;
      chi2 = chi2n;
      H = Hn;
      g = gn;
      lambda = std::max(lambda * 0.1, 1e-9);
      if (step_small) {
        res.converged = true;
        break;
      }
    } else {
      // At the minimum rounding can make the last (tiny) Gauss-Newton step
      // look uphill; with small lambda that step is the exact one, so stop.
      if (step_small && lambda <= 1.0) {
        res.converged = true;
        break;
      }
      lambda *= 10.0;
      if (lambda > 1e12) {
        res.failed = true;
        break;
      }
    }
  }
  res.q = q;
  res.chi2 = chi2;
  res.H = H;
  return res;
}

}  // namespace

GaussFit GaussFitCentroider::fit(const ImageF& img, const Window& roi) const {
  GaussFit out;
  Centroid& c = out.centroid;
  if (!detail::prepare_roi(img, roi, c)) return out;
  const Window& r = c.roi;
  const int W = r.width, H = r.height;
  const NoiseModel& noise = p_.noise;

  // Pixels, data-based weights, saturated pixels left out.
  std::vector<double> f(r.pixels()), wt(r.pixels());
  std::vector<double> border;
  int nused = 0, peak_i = 0, peak_j = 0;
  double peak = -std::numeric_limits<double>::infinity();
  for (int j = 0; j < H; ++j) {
    const float* row = detail::roi_row(img, r, r.y0 + j);
    for (int i = 0; i < W; ++i) {
      const std::size_t n = std::size_t(j) * std::size_t(W) + std::size_t(i);
      f[n] = row[i];
      if (noise.saturated(f[n])) {
        c.flags |= kCentroidSaturated;
        wt[n] = 0.0;
      } else {
        wt[n] = 1.0 / noise.variance_dn2(f[n]);
        ++nused;
        if (i == 0 || j == 0 || i == W - 1 || j == H - 1) border.push_back(f[n]);
      }
      if (f[n] > peak) {
        peak = f[n];
        peak_i = i;
        peak_j = j;
      }
    }
  }
  c.npix = nused;

  // Start values.
  Params6 q{};
  if (std::isfinite(p_.background_dn)) {
    q[kB] = p_.background_dn;
  } else if (!border.empty()) {
    auto mid = border.begin() + std::ptrdiff_t(border.size() / 2);
    std::nth_element(border.begin(), mid, border.end());
    q[kB] = *mid;
  } else {
    q[kB] = 0.0;
  }
  double sum = 0.0, s0 = 0.0, sx = 0.0, sy = 0.0;
  for (std::size_t n = 0; n < f.size(); ++n) sum += f[n] - q[kB];
  for (int j = std::max(peak_j - 1, 0); j <= std::min(peak_j + 1, H - 1); ++j)
    for (int i = std::max(peak_i - 1, 0); i <= std::min(peak_i + 1, W - 1); ++i) {
      const double v = std::max(f[std::size_t(j) * std::size_t(W) + std::size_t(i)] - q[kB], 0.0);
      s0 += v;
      sx += v * i;
      sy += v * j;
    }
  if (!(s0 > 0.0) || !(sum > 0.0)) {
    c.flags |= kCentroidNoSignal;
    return out;
  }
  q[kX0] = sx / s0;
  q[kY0] = sy / s0;
  q[kF] = sum;
  // Peak of a Gaussian: F / (2 pi s^2), so s ~ sqrt(F / (2 pi peak)).
  const double s_start = p_.sigma_px > 0.0
                             ? p_.sigma_px
                             : std::clamp(std::sqrt(sum / (6.283185307179586 * (peak - q[kB]))),
                                          0.3, 0.25 * std::max(W, H) + 0.3);
  q[kSx] = q[kSy] = s_start;

  Problem pr(p_, W, H, std::move(f), std::move(wt));
  const int np = pr.nparams();
  if (nused <= np) {
    c.flags |= kCentroidFitFailed;
    return out;
  }
  // With reweighting the first pass only has to get close: its weights are provisional.
  GaussFitControl first = p_.control;
  if (p_.control.reweight) first.tolerance_px = std::max(first.tolerance_px, 1e-3);
  LmResult lm = levenberg_marquardt(pr, q, first, p_.sigma_mode);
  int iterations = lm.iterations;
  if (p_.control.reweight && !lm.failed) {
    // Weights 1 / var(model): closer to the Poisson likelihood than 1 / var(data).
    auto& w = pr.weights();
    pr.eval(lm.q, nullptr, nullptr);  // profiles at the solution
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const std::size_t n = std::size_t(j) * std::size_t(W) + std::size_t(i);
        if (w[n] != 0.0) w[n] = 1.0 / noise.variance_dn2(pr.model(lm.q, i, j));
      }
    lm = levenberg_marquardt(pr, lm.q, p_.control, p_.sigma_mode);
    iterations += lm.iterations;
  }
  c.iterations = iterations;
  const Params6& s = lm.q;
  const bool width_ok = s[kSx] > 1.01 * kMinSigma && s[kSy] > 1.01 * kMinSigma;
  if (lm.failed || !(s[kF] > 0.0) || !width_ok) {
    c.flags |= kCentroidFitFailed;
    return out;
  }
  if (!(s[kX0] >= -0.5 && s[kX0] <= W - 0.5 && s[kY0] >= -0.5 && s[kY0] <= H - 0.5)) {
    c.flags |= kCentroidLeftRoi;
    return out;
  }
  if (!lm.converged) c.flags |= kCentroidNotConverged;

  // Covariance: (J^T W J)^-1, optionally scaled by the reduced chi-square.
  const Eigen::LDLT<Mat> ldlt(lm.H);
  Mat cov = ldlt.solve(Mat::Identity(np, np));
  if (ldlt.info() != Eigen::Success || !cov.allFinite() || cov(0, 0) <= 0.0 || cov(1, 1) <= 0.0) {
    c.flags |= kCentroidFitFailed;
    return out;
  }
  out.dof = nused - np;
  out.chi2 = lm.chi2;
  if (p_.uncertainty == GaussUncertainty::Residuals) cov *= lm.chi2 / out.dof;

  c.x = r.x0 + s[kX0];
  c.y = r.y0 + s[kY0];
  c.flux = s[kF];
  c.sigma_x = std::sqrt(cov(0, 0));
  c.sigma_y = std::sqrt(cov(1, 1));
  out.flux_sigma = std::sqrt(std::max(cov(2, 2), 0.0));
  out.sigma_x_px = s[kSx];
  out.sigma_y_px = s[kSy];
  out.background_dn = s[kB];
  return out;
}

}  // namespace starsim::analysis
