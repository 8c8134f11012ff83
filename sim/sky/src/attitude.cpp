// Attitude conventions and conversions (attitude.h).
#include "starsim/sky/attitude.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "starsim/core/error.h"

namespace starsim::sky {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d to_eigen(const Mat3& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m[std::size_t(r)][std::size_t(c)];
  return e;
}
Mat3 from_eigen(const Eigen::Matrix3d& e) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[std::size_t(r)][std::size_t(c)] = e(r, c);
  return m;
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
}  // namespace

Vec3 radec_to_vector(double ra_deg, double dec_deg) {
  const double a = ra_deg * kDeg, d = dec_deg * kDeg;
  return {std::cos(d) * std::cos(a), std::cos(d) * std::sin(a), std::sin(d)};
}

void vector_to_radec(const Vec3& v, double& ra_deg, double& dec_deg) {
  const double n = std::sqrt(dot(v, v));
  dec_deg = std::asin(std::clamp(v[2] / n, -1.0, 1.0)) / kDeg;
  double ra = std::atan2(v[1], v[0]) / kDeg;
  if (ra < 0) ra += 360.0;
  if (ra >= 360.0) ra -= 360.0;
  ra_deg = ra;
}

Attitude Attitude::from_pointing(const Pointing& p) {
  const double a = p.ra_deg * kDeg, d = p.dec_deg * kDeg, r = p.roll_deg * kDeg;
  const Vec3 z = radec_to_vector(p.ra_deg, p.dec_deg);
  // East and north at the boresight (the local tangent directions of increasing RA and Dec).
  const Vec3 east{-std::sin(a), std::cos(a), 0.0};
  const Vec3 north{-std::sin(d) * std::cos(a), -std::sin(d) * std::sin(a), std::cos(d)};
  Attitude att;
  for (int i = 0; i < 3; ++i) {
    const std::size_t k = std::size_t(i);
    att.m_[0][k] = std::cos(r) * east[k] + std::sin(r) * north[k];   // camera +x
    att.m_[1][k] = -std::sin(r) * east[k] + std::cos(r) * north[k];  // camera +y
    att.m_[2][k] = z[k];                                             // boresight
  }
  return att;
}

Attitude Attitude::from_quaternion(const Quaternion& q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  require(std::isfinite(n) && std::abs(n - 1.0) < 1e-6, "quaternion",
          "must have unit norm (|q| = " + std::to_string(n) + ")");
  // v_cam = q v q*: the rotation matrix of the unit quaternion (Hamilton).
  const Eigen::Quaterniond e(q.w / n, q.x / n, q.y / n, q.z / n);
  Attitude att;
  att.m_ = from_eigen(e.toRotationMatrix());
  return att;
}

Attitude Attitude::from_matrix(const Mat3& m) {
  const Eigen::Matrix3d e = to_eigen(m);
  require((e * e.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 && e.determinant() > 0,
          "matrix", "must be a rotation (orthonormal, determinant +1)");
  Attitude att;
  att.m_ = m;
  return att;
}

Quaternion Attitude::quaternion() const {
  Eigen::Quaterniond e(to_eigen(m_));
  e.normalize();
  if (e.w() < 0) e.coeffs() = -e.coeffs();
  return {e.w(), e.x(), e.y(), e.z()};
}

Pointing Attitude::pointing() const {
  Pointing p;
  const Vec3& z = m_[2];
  vector_to_radec(z, p.ra_deg, p.dec_deg);
  const double cosd = std::hypot(z[0], z[1]);
  if (cosd < 1e-12) p.ra_deg = 0.0, p.dec_deg = z[2] > 0 ? 90.0 : -90.0;
  const double a = p.ra_deg * kDeg, d = p.dec_deg * kDeg;
  const Vec3 east{-std::sin(a), std::cos(a), 0.0};
  const Vec3 north{-std::sin(d) * std::cos(a), -std::sin(d) * std::sin(a), std::cos(d)};
  p.roll_deg = std::atan2(dot(m_[0], north), dot(m_[0], east)) / kDeg;
  if (p.roll_deg <= -180.0) p.roll_deg += 360.0;
  return p;
}

Vec3 Attitude::to_camera(const Vec3& v) const {
  return {dot(m_[0], v), dot(m_[1], v), dot(m_[2], v)};
}

Vec3 Attitude::to_icrs(const Vec3& v) const {
  Vec3 out{};
  for (std::size_t c = 0; c < 3; ++c) out[c] = m_[0][c] * v[0] + m_[1][c] * v[1] + m_[2][c] * v[2];
  return out;
}

Attitude Attitude::rotated(const Vec3& w) const {
  const double angle = std::sqrt(dot(w, w));
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  if (angle > 0) rot = Eigen::AngleAxisd(angle, Eigen::Vector3d(w[0], w[1], w[2]) / angle).toRotationMatrix();
  Attitude att;
  att.m_ = from_eigen(rot.transpose() * to_eigen(m_));
  return att;
}

Vec3 Attitude::error_to(const Attitude& other) const {
  // other = Rot(w)^T this  =>  Rot(w) = this other^T.
  const Eigen::AngleAxisd aa(to_eigen(m_) * to_eigen(other.m_).transpose());
  const Eigen::Vector3d w = aa.axis() * aa.angle();
  return {w.x(), w.y(), w.z()};
}

bool camera_to_field(const Vec3& v, double& fx_deg, double& fy_deg) {
  if (!(v[2] > 0)) return false;
  fx_deg = std::atan2(v[0], v[2]) / kDeg;
  fy_deg = std::atan2(v[1], v[2]) / kDeg;
  return true;
}

}  // namespace starsim::sky
