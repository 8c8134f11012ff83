#pragma once
// Attitude from matched star directions (Wahba's problem, Wahba 1965), by the
// SVD method (Markley 1988, J. Astronaut. Sci. 36, 245): with
//   B = sum_i w_i b_i r_i^T = U S V^T,   A = U diag(1, 1, det U det V) V^T
// A minimises sum_i w_i |b_i - A r_i|^2: b_i the observed unit vectors (camera
// frame), r_i the reference ones (e.g. ICRS), w_i = 1 / sigma_i^2 with sigma_i
// the 1-sigma angular error of star i (rad). The covariance of the attitude
// error, as a rotation vector in the camera frame (rad^2), is Shuster's QUEST
// measurement model (Shuster & Oh 1981, J. Guid. Control 4, 70, eq. 69):
//   P = ( sum_i w_i (I - b_i b_i^T) )^-1.
// Errors between attitudes are rotation vectors (axis x angle, attitude_error),
// never 2 acos(w), which loses precision below an arcsecond.
#include <vector>

#include <Eigen/Dense>

namespace starsim::analysis {

struct AttitudeSolution {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // reference -> camera: b = A r
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();    // of the camera-frame rotation vector error, rad^2
  double chi2 = 0;             // sum_i w_i |b_i - A r_i|^2
  int stars = 0;
  bool ok = false;             // false: fewer than 2 stars, or all collinear (the covariance is singular)
};

// b[i] and r[i] unit vectors (normalised here), sigma_rad[i] > 0. Throws
// std::invalid_argument on different lengths or a sigma that is not > 0.
AttitudeSolution solve_attitude(const std::vector<Eigen::Vector3d>& b, const std::vector<Eigen::Vector3d>& r,
                                const std::vector<double>& sigma_rad);

// The rotation vector w (rad, camera axes) by which the estimated camera is
// turned from the true one: estimate = Rot(w)^T truth (sky/attitude.h's
// Attitude::rotated), i.e. w = log(truth estimate^T); w_x, w_y are the
// cross-boresight errors, w_z the roll error (about the boresight, +z).
Eigen::Vector3d attitude_error(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth);

}  // namespace starsim::analysis
