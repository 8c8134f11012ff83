#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/camera.h"

using namespace starsim::optics;

namespace {
constexpr double kArcsecPerRad = 206264.80624709636;
constexpr double kDeg = std::numbers::pi / 180;

// Angle between two field directions (tan fx, tan fy, 1), in arcsec.
double separation_arcsec(FieldAngles a, FieldAngles b) {
  const double ax = std::tan(a.x_deg * kDeg), ay = std::tan(a.y_deg * kDeg);
  const double bx = std::tan(b.x_deg * kDeg), by = std::tan(b.y_deg * kDeg);
  const double dot = ax * bx + ay * by + 1, cx = ay - by, cy = bx - ax, cz = ax * by - ay * bx;
  return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot) * kArcsecPerRad;
}
}  // namespace

TEST_CASE("Seed sensor: f = 1024 / tan 9 deg = 6465.3 px, 31.90 arcsec/px on axis", "[optics][camera]") {
  Camera cam(CameraParams::seed_sensor(), FrameSize{2048, 2048});
  CHECK(cam.focal_length_px() == Approx(1024.0 / std::tan(9 * kDeg)).epsilon(1e-14));
  CHECK(cam.focal_length_px() == Approx(6465.28).margin(0.005));
  const PlateScale s = cam.plate_scale(0, 0);
  CHECK(s.radial_arcsec_per_px == Approx(kArcsecPerRad / cam.focal_length_px()).epsilon(1e-14));
  CHECK(s.radial_arcsec_per_px == Approx(31.90).margin(0.005));
  CHECK(s.tangential_arcsec_per_px == s.radial_arcsec_per_px);
  // 31.64 arcsec/px is the FOV average: 18 deg over 2048 px, edge to edge.
  const double edge_to_edge = separation_arcsec(cam.field_angles(-0.5, 1023.5), cam.field_angles(2047.5, 1023.5));
  CHECK(edge_to_edge / 2048 == Approx(18.0 * 3600 / 2048).epsilon(1e-12));
  // The FOV edge lands on the frame edge; the principal point is the frame centre.
  CHECK(cam.project(9.0, 0.0).x_px == Approx(2047.5).epsilon(1e-14));
  CHECK(cam.project(0.0, 0.0).x_px == 1023.5);
  CHECK(cam.project(0.0, 0.0).y_px == 1023.5);
}

TEST_CASE("Camera project and field_angles round-trip, with radial distortion", "[optics][camera]") {
  CameraParams p;
  const FrameSize frame{2048, 1536};
  p.focal_length_m = 0.035;
  p.pixel_pitch_m = 5.5e-6;
  p.principal_x_px = 1030.2;
  p.principal_y_px = 760.9;
  for (auto [k1, k2] : {std::pair{0.0, 0.0}, std::pair{-0.08, 0.02}, std::pair{0.05, -0.01}}) {
    p.k1 = k1;
    p.k2 = k2;
    Camera cam(p, frame);
    for (double fx = -8; fx <= 8; fx += 1.6)
      for (double fy = -6; fy <= 6; fy += 1.5) {
        const PixelPosition xy = cam.project(fx, fy);
        const FieldAngles back = cam.field_angles(xy.x_px, xy.y_px);
        CHECK(back.x_deg == Approx(fx).margin(1e-11));
        CHECK(back.y_deg == Approx(fy).margin(1e-11));
        const PixelPosition again = cam.project(back.x_deg, back.y_deg);
        CHECK(std::hypot(again.x_px - xy.x_px, again.y_px - xy.y_px) < 1e-8);
      }
  }
}

TEST_CASE("Camera field angle convention: a turntable rotation about y moves the star along x", "[optics][camera]") {
  Camera cam(CameraParams::seed_sensor(), FrameSize{2048, 2048});
  // Direction (tan fx, 0, 1) is the boresight rotated by fx about the y axis.
  const PixelPosition a = cam.project(8.0, 0.0);
  CHECK(a.x_px == Approx(1023.5 + cam.focal_length_px() * std::tan(8 * kDeg)).epsilon(1e-14));
  CHECK(a.y_px == 1023.5);
  CHECK(field_height_deg(8.0, 0.0) == Approx(8.0).epsilon(1e-14));
  CHECK(field_height_deg(5.0, 5.0) == Approx(std::atan(std::sqrt(2.0) * std::tan(5 * kDeg)) / kDeg).epsilon(1e-14));
  CHECK(cam.field_height_deg_at(a.x_px, a.y_px) == Approx(8.0).epsilon(1e-12));
}

TEST_CASE("Camera plate scale equals the numerical derivative of the projection", "[optics][camera]") {
  CameraParams p = CameraParams::seed_sensor();
  p.k1 = -0.06;
  p.k2 = 0.01;
  Camera cam(p, FrameSize{});
  for (auto [fx, fy] : {std::pair{8.0, 0.0}, std::pair{4.0, 5.0}}) {
    const PlateScale s = cam.plate_scale(fx, fy);
    const double az = field_azimuth_rad(fx, fy), ex = std::cos(az), ey = std::sin(az);
    const PixelPosition c = cam.project(fx, fy);
    const double d = 0.01;  // px
    const double rad = separation_arcsec(cam.field_angles(c.x_px - d * ex, c.y_px - d * ey),
                                         cam.field_angles(c.x_px + d * ex, c.y_px + d * ey)) / (2 * d);
    const double tan_ = separation_arcsec(cam.field_angles(c.x_px + d * ey, c.y_px - d * ex),
                                          cam.field_angles(c.x_px - d * ey, c.y_px + d * ex)) / (2 * d);
    CHECK(s.radial_arcsec_per_px == Approx(rad).epsilon(1e-7));
    CHECK(s.tangential_arcsec_per_px == Approx(tan_).epsilon(1e-7));
    CHECK(s.radial_arcsec_per_px != Approx(s.tangential_arcsec_per_px).epsilon(1e-4));
  }
}

TEST_CASE("Camera parameters out of range are ParamErrors naming the key", "[optics][camera][params]") {
  using optics_test::param_error_key;
  auto with = [](auto f) { CameraParams p = CameraParams::seed_sensor(); f(p); return [p] { Camera c(p, FrameSize{}); }; };
  CHECK(param_error_key([] { Camera c(CameraParams::seed_sensor(), FrameSize{0, 10}); }) == "width_px");
  CHECK(param_error_key(with([](CameraParams& p) { p.focal_length_m = 0.035; p.pixel_pitch_m = 5.5e-6; })) == "fov_x_deg");
  CHECK(param_error_key(with([](CameraParams& p) { p.fov_x_deg.reset(); })) == "focal_length_m");
  CHECK(param_error_key(with([](CameraParams& p) { p.fov_x_deg.reset(); p.focal_length_m = 0.035; })) == "pixel_pitch_m");
  CHECK(param_error_key(with([](CameraParams& p) { p.fov_x_deg = 190; })) == "fov_x_deg");
  // Strong barrel distortion folds the image over before the corners: not invertible.
  CHECK(param_error_key(with([](CameraParams& p) { p.k1 = -20; })) == "k1");
  Camera cam(CameraParams::seed_sensor(), FrameSize{2048, 2048});
  CHECK(param_error_key([&] { cam.project(95.0, 0.0); }) == "field_x_deg");
}
