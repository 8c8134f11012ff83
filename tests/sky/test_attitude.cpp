// Attitude conventions (sky/attitude.h): boresight and roll, quaternions
// (scalar first, ICRS -> camera), matrices and rotation vectors round-trip,
// and the camera's axes point where the conventions say.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "starsim/core/error.h"
#include "starsim/sky/attitude.h"

using namespace starsim;
using namespace starsim::sky;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
double angle_between(const Vec3& a, const Vec3& b) {
  const Vec3 c{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  return std::atan2(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}
}  // namespace

TEST_CASE("at roll 0 the boresight is +z, north is +y and east is +x of the camera", "[sky][attitude]") {
  const Attitude a = Attitude::from_pointing({83.8, -5.4, 0.0});
  const Vec3 bore = a.to_camera(radec_to_vector(83.8, -5.4));
  CHECK(bore[2] == Approx(1.0).epsilon(1e-15));
  // A star 0.1 deg north of the boresight is at +y, one 0.1 deg east (larger RA) at +x.
  double fx = 0, fy = 0;
  REQUIRE(camera_to_field(a.to_camera(radec_to_vector(83.8, -5.3)), fx, fy));
  CHECK(fx == Approx(0.0).margin(1e-12));
  CHECK(fy == Approx(0.1).epsilon(1e-9));
  REQUIRE(camera_to_field(a.to_camera(radec_to_vector(83.8 + 0.1 / std::cos(-5.4 * kDeg), -5.4)), fx, fy));
  CHECK(fx == Approx(0.1).epsilon(1e-4));
  CHECK(std::abs(fy) < 1e-3);
  // Roll +90: the camera's axes turned by +90 deg about +z, so north now lies along +x
  // (the sky turned by -90 deg in the image).
  const Attitude r = Attitude::from_pointing({83.8, -5.4, 90.0});
  REQUIRE(camera_to_field(r.to_camera(radec_to_vector(83.8, -5.3)), fx, fy));
  CHECK(fx == Approx(0.1).epsilon(1e-9));
  CHECK(fy == Approx(0.0).margin(1e-12));
  // Behind the camera.
  CHECK(!camera_to_field(a.to_camera(radec_to_vector(263.8, 5.4)), fx, fy));
}

TEST_CASE("pointing, quaternion and matrix round-trip, q and -q are one attitude", "[sky][attitude]") {
  for (const Pointing p : {Pointing{0.0, 0.0, 0.0}, Pointing{359.9, 89.0, 179.0}, Pointing{123.4, -56.7, -45.6},
                           Pointing{10.0, -89.999, 12.0}, Pointing{271.3, 12.5, 179.99}}) {
    const Attitude a = Attitude::from_pointing(p);
    const Pointing back = a.pointing();
    CHECK(back.ra_deg == Approx(p.ra_deg).margin(1e-9));
    CHECK(back.dec_deg == Approx(p.dec_deg).margin(1e-9));
    CHECK(back.roll_deg == Approx(p.roll_deg).margin(1e-8));
    const Quaternion q = a.quaternion();
    CHECK(q.w >= 0.0);
    const Attitude b = Attitude::from_quaternion(q);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) CHECK(b.matrix()[r][c] == Approx(a.matrix()[r][c]).margin(1e-14));
    const Attitude m = Attitude::from_quaternion({-q.w, -q.x, -q.y, -q.z});
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) CHECK(m.matrix()[r][c] == Approx(a.matrix()[r][c]).margin(1e-14));
    const Attitude mm = Attitude::from_matrix(a.matrix());
    CHECK(mm.quaternion().w == Approx(q.w).margin(1e-15));
  }
  // At the pole RA is undefined: the attitude still round-trips through its pointing.
  const Attitude pole = Attitude::from_pointing({40.0, 90.0, 10.0});
  const Attitude again = Attitude::from_pointing(pole.pointing());
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) CHECK(again.matrix()[r][c] == Approx(pole.matrix()[r][c]).margin(1e-12));
  CHECK_THROWS_AS(Attitude::from_quaternion({1.0, 0.1, 0.0, 0.0}), ParamError);
}

TEST_CASE("a quaternion rotates ICRS vectors into the camera frame as v_cam = q v q*", "[sky][attitude]") {
  // 90 deg about ICRS +z: q = [cos 45, 0, 0, sin 45] maps x_icrs to +y_cam (active rotation of the vector).
  const double h = std::sqrt(0.5);
  const Attitude a = Attitude::from_quaternion({h, 0.0, 0.0, h});
  const Vec3 v = a.to_camera({1.0, 0.0, 0.0});
  CHECK(v[0] == Approx(0.0).margin(1e-15));
  CHECK(v[1] == Approx(1.0));
  const Vec3 back = a.to_icrs(v);
  CHECK(back[0] == Approx(1.0));
}

TEST_CASE("a rotation vector of sub-arcsec size survives rotated() and error_to() in double", "[sky][attitude]") {
  const Attitude a = Attitude::from_pointing({200.0, 33.0, 17.0});
  for (const Vec3 w : {Vec3{1e-7, -2e-7, 3e-7}, Vec3{0.0, 0.0, 4.8e-6}, Vec3{0.01, 0.02, -0.03}}) {
    const Attitude b = a.rotated(w);
    const Vec3 e = a.error_to(b);
    for (int i = 0; i < 3; ++i) CHECK(e[i] == Approx(w[i]).epsilon(1e-7).margin(1e-15));
    // A fixed star moves by -w x v in camera coordinates (the body turned by +w).
    const Vec3 s = a.to_camera(radec_to_vector(200.1, 33.05)), t = b.to_camera(radec_to_vector(200.1, 33.05));
    const double norm = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    CHECK(angle_between(s, t) <= norm * (1 + 1e-9));
  }
}
