// Motion smear (starmap/smear.h) and the frames of a star map: the smeared
// image against a fine time-sampled sum, flux conservation, the track's ends,
// and random attitudes that are uniform.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "starsim/optics/gaussian.h"
#include "starsim/starmap/smear.h"
#include "starsim/starmap/starmap.h"

using namespace starsim;
using namespace starsim::starmap;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A 96 x 96 camera of 6 deg: about 917 px/rad.
optics::Camera small_camera() {
  optics::CameraParams p;
  p.fov_x_deg = 6.0;
  return optics::Camera(p, {96, 96});
}

}  // namespace

TEST_CASE("a smeared star matches a fine time-sampled sum within 1e-4 of its flux, flux conserved",
          "[starmap][smear]") {
  const optics::Camera cam = small_camera();
  const sky::Attitude a0 = sky::Attitude::from_pointing({40.0, 20.0, 0.0});
  // A star 1 deg off the boresight; the camera turns about x, y and (roll) z: a curved ~25 px track.
  const sky::Vec3 v = a0.to_icrs({std::tan(1.0 * kDeg), std::tan(-0.5 * kDeg), 1.0});
  const sky::Vec3 w{1.0 * kDeg, 0.8 * kDeg, 6.0 * kDeg};
  const double T = 1.0, electrons = 1e5;
  for (double sigma : {0.5, 1.0}) {
    optics::GaussianParams gp;
    gp.sigma_x_px = gp.sigma_y_px = sigma;
    const auto psf = std::make_shared<const optics::GaussianPsf>(gp);
    render::StarInstance in;
    in.psf = psf;
    in.electrons = electrons;
    in.window_radius_px = 8 * sigma;
    in.track = smear_track(v, a0, w, -0.5 * T, 0.5 * T, cam, 0.5);
    REQUIRE(in.track.size() >= 30);
    ImageD img(96, 96, 0.0);
    render::add_instance(img, in, optics::PixelAperture{});
    // Reference: 20000 equal-time samples (midpoint rule).
    constexpr int kFine = 20000;
    ImageD fine(96, 96, 0.0);
    double length = 0;
    optics::PixelPosition prev;
    REQUIRE(position_at(v, a0, w, -0.5 * T, cam, prev));
    for (int i = 0; i < kFine; ++i) {
      optics::PixelPosition p;
      if (!position_at(v, a0, w, -0.5 * T + T * (i + 0.5) / kFine, cam, p)) FAIL("the track left the camera");
      render::add_star(fine, *psf, p.x_px, p.y_px, electrons / kFine, optics::PixelAperture{}, 8 * sigma);
      length += std::hypot(p.x_px - prev.x_px, p.y_px - prev.y_px);
      prev = p;
    }
    CHECK(length > 15.0);
    double worst = 0, sum = 0;
    for (std::size_t i = 0; i < img.size(); ++i) {
      worst = std::max(worst, std::fabs(img.data()[i] - fine.data()[i]));
      sum += img.data()[i];
    }
    INFO("sigma " << sigma << " px, " << in.track.size() << " samples, track " << length << " px");
    INFO("sigma " << sigma << " px: largest pixel difference " << worst / electrons << " of the flux");
    CHECK(worst < 1e-4 * electrons);
    CHECK(sum == Approx(electrons).epsilon(1e-9));  // the windows lie on the frame: nothing lost
    double wsum = 0;
    for (const auto& s : in.track) wsum += s.weight;
    CHECK(wsum == Approx(1.0).epsilon(1e-14));
  }
}

TEST_CASE("a camera at rest gives no track, and a track starts and ends where the attitude says",
          "[starmap][smear]") {
  const optics::Camera cam = small_camera();
  const sky::Attitude a0 = sky::Attitude::from_pointing({300.0, -60.0, 45.0});
  const sky::Vec3 v = a0.to_icrs({0.01, 0.02, 1.0});
  CHECK(smear_track(v, a0, {0, 0, 0}, -0.5, 0.5, cam, 0.5).empty());
  const sky::Vec3 w{0.0, 2.0 * kDeg, 0.0};  // about +y: a star moves along -x by f tan(w t)
  optics::PixelPosition start, mid, end;
  REQUIRE(position_at(v, a0, w, -0.5, cam, start));
  REQUIRE(position_at(v, a0, w, 0.0, cam, mid));
  REQUIRE(position_at(v, a0, w, 0.5, cam, end));
  CHECK(start.x_px - end.x_px == Approx(2 * cam.focal_length_px() * std::tan(1.0 * kDeg)).epsilon(0.01));
  CHECK(std::fabs(start.y_px - end.y_px) < 0.05);
  // Attitude at +0.5 s seen from the attitude at -0.5 s: the rotation vector is w * 1 s.
  const sky::Vec3 e = attitude_at(a0, w, -0.5).error_to(attitude_at(a0, w, 0.5));
  CHECK(e[1] == Approx(2.0 * kDeg).epsilon(1e-12));
  CHECK(std::fabs(e[0]) < 1e-15);
}

TEST_CASE("random attitudes are uniform: boresights average to zero, rolls spread evenly", "[starmap][attitude]") {
  constexpr int kN = 4000;
  double sz[3] = {0, 0, 0}, roll_pos = 0;
  for (int k = 0; k < kN; ++k) {
    const sky::Attitude a = Starmap::random_attitude(99, k);
    for (int i = 0; i < 3; ++i) sz[i] += a.matrix()[2][i];
    roll_pos += a.pointing().roll_deg > 0;
  }
  // Each component of a uniform unit vector has variance 1/3: 4 sigma = 4 / sqrt(3 N).
  for (double s : sz) CHECK(std::fabs(s / kN) < 4.0 / std::sqrt(3.0 * kN));
  CHECK(std::fabs(roll_pos / kN - 0.5) < 4 * 0.5 / std::sqrt(kN));
  // The same seed and frame give the same attitude; another frame another.
  CHECK(Starmap::random_attitude(99, 3).matrix() == Starmap::random_attitude(99, 3).matrix());
  CHECK(Starmap::random_attitude(99, 3).matrix() != Starmap::random_attitude(99, 4).matrix());
}
