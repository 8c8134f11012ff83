// Attitude from matched directions (attitude_solve.h).
#include "starsim/analysis/attitude_solve.h"

#include <cmath>
#include <stdexcept>

namespace starsim::analysis {

AttitudeSolution solve_attitude(const std::vector<Eigen::Vector3d>& b, const std::vector<Eigen::Vector3d>& r,
                                const std::vector<double>& sigma_rad) {
  if (b.size() != r.size() || b.size() != sigma_rad.size())
    throw std::invalid_argument("solve_attitude: b, r and sigma_rad differ in length");
  AttitudeSolution s;
  s.stars = int(b.size());
  Eigen::Matrix3d B = Eigen::Matrix3d::Zero(), F = Eigen::Matrix3d::Zero();
  std::vector<Eigen::Vector3d> bn(b.size()), rn(r.size());
  std::vector<double> w(b.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (!(sigma_rad[i] > 0) || !std::isfinite(sigma_rad[i]))
      throw std::invalid_argument("solve_attitude: sigma_rad must be > 0 and finite");
    bn[i] = b[i].normalized();
    rn[i] = r[i].normalized();
    w[i] = 1.0 / (sigma_rad[i] * sigma_rad[i]);
    B += w[i] * bn[i] * rn[i].transpose();                              // Markley 1988, eq. 4
    F += w[i] * (Eigen::Matrix3d::Identity() - bn[i] * bn[i].transpose());  // Shuster & Oh 1981, eq. 69
  }
  if (b.size() < 2) return s;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Vector3d d(1.0, 1.0, U.determinant() * V.determinant());
  s.rotation = U * d.asDiagonal() * V.transpose();
  for (std::size_t i = 0; i < b.size(); ++i) s.chi2 += w[i] * (bn[i] - s.rotation * rn[i]).squaredNorm();
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(F);
  // Collinear stars leave the rotation about their direction undetermined.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(F);
  if (!(es.eigenvalues().minCoeff() > 1e-9 * es.eigenvalues().maxCoeff())) return s;
  s.covariance = lu.inverse();
  s.ok = true;
  return s;
}

Eigen::Vector3d attitude_error(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth) {
  // Eigen's AngleAxis goes through a quaternion and takes the angle as
  // 2 atan2(|v|, |w|): exact for small angles (no acos).
  const Eigen::AngleAxisd aa(truth * estimate.transpose());
  return aa.axis() * aa.angle();
}

}  // namespace starsim::analysis
