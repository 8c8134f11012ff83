#pragma once
// Linear least squares on one-dimensional bases of the sub-pixel coordinate
// u in [0, 1), shared by all compensation models.
//
// Bases (size = number of coefficients)
// | kind       | order means        | size  | functions                               |
// |------------|--------------------|-------|-----------------------------------------|
// | polynomial | degree d (seed: 7) | d + 1 | t^k, t = 2u - 1 (scaled: |t| <= 1)      |
// | fourier    | harmonics K        | 2K+1  | 1, cos 2 pi k u, sin 2 pi k u, k = 1..K |
//
// The polynomial is not periodic. It is evaluated with u clamped to the
// range [u_lo, u_hi] covered by the data it was fitted to (no extrapolation:
// outside, the end value is held), and u = 0 and u -> 1 are its two distinct
// ends, so a fitted polynomial generally jumps at the pixel wrap 0/1. Fourier
// series are periodic and need no clamping.
//
// Solver: column-pivoting Householder QR (Eigen::ColPivHouseholderQR) on the
// (optionally weighted) design matrix; columns are O(1) on [0, 1), so no
// further scaling is needed. Rank-deficient problems are errors, not fits.
#include <Eigen/Dense>

#include <cstddef>
#include <string>

namespace starsim::analysis {

enum class BasisKind { Polynomial, Fourier };
const char* basis_kind_name(BasisKind k);  // "polynomial" / "fourier"

struct Basis1D {
  BasisKind kind = BasisKind::Polynomial;
  int order = 7;       // polynomial degree, or number of harmonics K
  double u_lo = 0.0;   // polynomial only: clamping range for u (fitted data range)
  double u_hi = 1.0;

  static Basis1D polynomial(int degree, double u_lo = 0.0, double u_hi = 1.0);
  static Basis1D fourier(int harmonics);

  int size() const;                     // number of basis functions
  void validate() const;                // throws ParamError("order"/"u_range", ...)
  // Values of all functions at u (size() entries into out).
  void eval(double u, double* out) const;
  // Sum_k c_k f_k(u).
  double value(const double* coef, double u) const;
  // Scaled polynomial variable t = 2 clamp(u, u_lo, u_hi) - 1.
  double scaled(double u) const;
};

// Result of a linear least-squares solve.
struct LsqSolution {
  Eigen::VectorXd coef;       // the coefficients
  std::size_t points = 0;     // rows used
  int rank = 0;               // numerical rank found by the QR (== coef.size())
  double rms_residual = 0.0;  // sqrt(mean(r_i^2)) of the unweighted residuals
  double condition = 0.0;     // |R_00| / |R_pp| of the QR: a condition-number estimate
};

// Minimise sum w_i (A_i c - b_i)^2 (w empty: all weights 1). Throws
// ParamError(key, ...) when rows <= columns (too few points for the number of
// coefficients asked), when weights are not positive and finite, or when the
// design matrix is numerically rank deficient (relative pivot below 1e-10),
// naming `what` (e.g. "polynomial of order 7") in the message.
LsqSolution solve_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                const Eigen::VectorXd& w, const std::string& key,
                                const std::string& what);

}  // namespace starsim::analysis
