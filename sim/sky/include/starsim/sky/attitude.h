#pragma once
// Attitude of the camera: the rotation from the celestial frame (ICRS,
// equatorial J2000: x to RA 0 Dec 0, z to the north celestial pole) to the
// camera frame of optics/camera.h (+z the boresight, +x along image columns,
// +y along image rows), v_cam = R v_icrs.
//
// Conventions (stated once, used everywhere):
//  - Boresight and roll: the camera's +z points to (ra, dec). At roll 0 the
//    camera's +y axis points to celestial north (the great circle through the
//    boresight and the pole), so +x = y x z points east: a right-handed camera
//    frame sees the sky mirrored (east to the right of north-up), as any
//    right-handed star-tracker frame does. Roll r rotates the camera by +r
//    about its +z axis (the sky then turns by -r in the image).
//  - Quaternion: Hamilton, scalar first, q = [w, x, y, z], |q| = 1, the
//    rotation ICRS -> camera: v_cam = q v_icrs q*. q and -q are the same
//    attitude; to_quaternion() returns the one with w >= 0.
//  - Rotation vectors (attitude errors): axis x angle (rad), in the camera frame.
//
//   parameter  unit  range
//   ra_deg     deg   [0, 360)
//   dec_deg    deg   [-90, 90]
//   roll_deg   deg   (-180, 180]
#include <array>

namespace starsim::sky {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<std::array<double, 3>, 3>;  // row-major: m[row][col]

struct Quaternion {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;  // scalar first
};

struct Pointing {
  double ra_deg = 0.0, dec_deg = 0.0, roll_deg = 0.0;
};

// Unit vector of (ra, dec) in ICRS.
Vec3 radec_to_vector(double ra_deg, double dec_deg);
// (ra in [0, 360), dec) of a non-zero vector.
void vector_to_radec(const Vec3& v, double& ra_deg, double& dec_deg);

class Attitude {
 public:
  Attitude() = default;  // identity: camera axes along the ICRS axes (boresight at the north pole)
  static Attitude from_pointing(const Pointing& p);
  // Throws ParamError("quaternion") unless |q| is 1 within 1e-6 (then normalised).
  static Attitude from_quaternion(const Quaternion& q);
  static Attitude from_matrix(const Mat3& m);

  const Mat3& matrix() const { return m_; }  // ICRS -> camera
  Quaternion quaternion() const;             // w >= 0
  // Boresight and roll. At a pole (|dec| = 90 within 1e-12 rad) RA is undefined: ra = 0 and
  // "north" is the direction of RA 180 deg (dec 90) or RA 0 (dec -90) (the limit along RA 0).
  Pointing pointing() const;

  Vec3 to_camera(const Vec3& v_icrs) const;
  Vec3 to_icrs(const Vec3& v_cam) const;
  // The camera body turned by the rotation vector w (rad, camera axes): a fixed direction's
  // camera coordinates become Rot(w)^T v_cam (Rodrigues), R' = Rot(w)^T R.
  Attitude rotated(const Vec3& rotation_vector_cam) const;
  // Rotation vector (rad, camera frame) taking this attitude to `other`: other = this turned by it.
  Vec3 error_to(const Attitude& other) const;

 private:
  Mat3 m_{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
};

// Field angles (deg) of a camera-frame direction with z > 0: fx = atan(x / z), fy = atan(y / z)
// (optics/camera.h: direction (tan fx, tan fy, 1)). False when the direction is behind the camera.
bool camera_to_field(const Vec3& v_cam, double& fx_deg, double& fy_deg);

}  // namespace starsim::sky
