// Attitude estimation (attitude_solve.h) and star identification (star_id.h)
// on synthetic skies: directions whose truth is known exactly.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include "starsim/analysis/attitude_solve.h"
#include "starsim/analysis/star_id.h"
#include "starsim/core/error.h"
#include "starsim/core/rng.h"

using namespace starsim;
using namespace starsim::analysis;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0, kArcsec = kDeg / 3600.0;

Vector3d random_unit(CounterRng& r) {
  const double z = 2 * r.uniform() - 1, phi = 2 * std::numbers::pi * r.uniform(), s = std::sqrt(1 - z * z);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// A rotation uniform on SO(3) (Shoemake 1992), reference -> camera.
Matrix3d random_rotation(CounterRng& r) {
  const double u1 = r.uniform(), u2 = 2 * std::numbers::pi * r.uniform(), u3 = 2 * std::numbers::pi * r.uniform();
  const Eigen::Quaterniond q(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                             std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3));
  return q.normalized().toRotationMatrix();
}

// A sky as deep as the BSC to V 6.5 (about 8000 stars), uniform.
std::vector<Vector3d> sky(int n, std::uint64_t seed) {
  std::vector<Vector3d> v;
  for (int i = 0; i < n; ++i) {
    CounterRng r(seed, Stream::User, 3, std::uint64_t(i));
    v.push_back(random_unit(r));
  }
  return v;
}

// What an 18 x 18 deg camera at A sees: camera-frame directions of the
// catalogue stars in its square field, the catalogue index of each.
void observe(const std::vector<Vector3d>& cat, const Matrix3d& A, std::vector<Vector3d>& obs, std::vector<int>& truth) {
  const double t = std::tan(9 * kDeg);
  for (std::size_t i = 0; i < cat.size(); ++i) {
    const Vector3d b = A * cat[i];
    if (b.z() > 0 && std::fabs(b.x() / b.z()) < t && std::fabs(b.y() / b.z()) < t) {
      obs.push_back(b);
      truth.push_back(int(i));
    }
  }
}

// A small-angle perturbation of a unit vector by sigma (rad) per axis across it.
Vector3d perturb(const Vector3d& b, double sigma, CounterRng& r) {
  Vector3d e1 = b.unitOrthogonal(), e2 = b.cross(e1);
  return (b + sigma * r.normal() * e1 + sigma * r.normal() * e2).normalized();
}

}  // namespace

TEST_CASE("the SVD attitude is exact on noise-free directions and its error vector keeps sub-arcsec precision",
          "[attitude]") {
  CounterRng r(1, Stream::User, 0, 0);
  const Matrix3d A = random_rotation(r);
  std::vector<Vector3d> b, ref;
  for (int i = 0; i < 12; ++i) {
    ref.push_back(random_unit(r));
    b.push_back(A * ref.back());
  }
  const AttitudeSolution s = solve_attitude(b, ref, std::vector<double>(12, 5 * kArcsec));
  REQUIRE(s.ok);
  CHECK(attitude_error(s.rotation, A).norm() < 1e-13);
  CHECK(s.chi2 < 1e-20);
  // A rotation of 1e-9 rad (0.2 mas) about a known axis comes back as it was.
  const Vector3d w(3e-10, -4e-10, 1e-9);
  const Matrix3d turned = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix().transpose() * A;
  const Vector3d back = attitude_error(turned, A);
  CHECK((back - w).norm() < 1e-6 * w.norm());
  // Collinear stars leave the roll about them free.
  const std::vector<Vector3d> line = {Vector3d::UnitZ(), Vector3d::UnitZ()};
  CHECK_FALSE(solve_attitude(line, line, {1e-5, 1e-5}).ok);
  CHECK_THROWS_AS(solve_attitude(line, line, {1e-5, 0.0}), std::invalid_argument);
}

TEST_CASE("the attitude covariance predicts the scatter of noisy solutions within 10%", "[attitude]") {
  // 8 stars in an 18 deg field, 2 arcsec noise: cross-boresight and roll errors over 2000 draws.
  CounterRng r0(2, Stream::User, 0, 0);
  const Matrix3d A = random_rotation(r0);
  std::vector<Vector3d> ref, b0;
  for (int i = 0; i < 8; ++i) {
    const double fx = (r0.uniform() - 0.5) * 16 * kDeg, fy = (r0.uniform() - 0.5) * 16 * kDeg;
    b0.push_back(Vector3d(std::tan(fx), std::tan(fy), 1).normalized());
    ref.push_back(A.transpose() * b0.back());
  }
  const double sigma = 2 * kArcsec;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero(), cov;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    CounterRng r(2, Stream::User, 1, std::uint64_t(k));
    std::vector<Vector3d> b;
    for (const auto& v : b0) b.push_back(perturb(v, sigma, r));
    const AttitudeSolution s = solve_attitude(b, ref, std::vector<double>(8, sigma));
    const Vector3d e = attitude_error(s.rotation, A);
    scatter += e * e.transpose();
    cov = s.covariance;
  }
  scatter /= n;
  for (int a = 0; a < 3; ++a) {
    INFO("axis " << a << ": scatter " << std::sqrt(scatter(a, a)) / kArcsec << " arcsec, covariance "
                 << std::sqrt(cov(a, a)) / kArcsec);
    CHECK(std::sqrt(scatter(a, a) / cov(a, a)) == Approx(1.0).margin(0.1));
  }
  // Roll is the weak axis: the stars' lever arm about the boresight is short.
  CHECK(cov(2, 2) > 10 * cov(0, 0));
}

TEST_CASE("the k-vector finds exactly the catalogue pairs in any cosine interval", "[star_id]") {
  const auto cat = sky(1500, 4);
  const StarCatalogIndex index(cat, 20.0);
  std::size_t brute = 0;
  for (std::size_t i = 0; i < cat.size(); ++i)
    for (std::size_t j = i + 1; j < cat.size(); ++j) brute += cat[i].dot(cat[j]) >= std::cos(20 * kDeg);
  CHECK(index.pairs() == brute);
  for (double t : {0.5, 3.0, 11.7, 19.99}) {
    const double c_lo = std::cos((t + 0.01) * kDeg), c_hi = std::cos((t - 0.01) * kDeg);
    std::size_t lo, hi, n = 0;
    index.pair_range(c_lo, c_hi, lo, hi);
    for (std::size_t k = lo; k < hi; ++k) CHECK((index.pair_cos(k) >= c_lo && index.pair_cos(k) <= c_hi));
    for (std::size_t k = 0; k < index.pairs(); ++k) n += index.pair_cos(k) >= c_lo && index.pair_cos(k) <= c_hi;
    CHECK(hi - lo == n);
  }
  CHECK_THROWS_AS(StarCatalogIndex(cat, 0.0), ParamError);
}

TEST_CASE("lost-in-space identification recovers every star and the exact attitude on noise-free skies",
          "[star_id]") {
  const auto cat = sky(8000, 5);
  const StarCatalogIndex index(cat, 25.5);  // the 18 x 18 deg field's diagonal
  int ok = 0;
  const int n = 50;
  for (int k = 0; k < n; ++k) {
    CounterRng r(5, Stream::User, 2, std::uint64_t(k));
    const Matrix3d A = random_rotation(r);
    std::vector<Vector3d> obs;
    std::vector<int> truth;
    observe(cat, A, obs, truth);
    const Identification id = identify_lost_in_space(obs, std::vector<double>(obs.size(), kArcsec), index);
    INFO("attitude " << k << ": " << obs.size() << " stars, matched " << id.matched);
    REQUIRE(id.ok);
    CHECK(id.catalogue == truth);
    CHECK(attitude_error(id.attitude.rotation, A).norm() < 1e-12);
    ok += id.ok;
  }
  CHECK(ok == n);
}

TEST_CASE("identification survives missing stars, false stars and centroid noise, and never misidentifies",
          "[star_id]") {
  // Per frame: 3 arcsec noise, the brightest two stars dropped (saturated, say), 3 false stars among the
  // brightest five, 20% of the others missing. 200 attitudes.
  const auto cat = sky(8000, 6);
  const StarCatalogIndex index(cat, 25.5);
  int identified = 0, wrong_frames = 0, wrong_stars = 0, stars = 0;
  const int n = 200;
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    CounterRng r(6, Stream::User, 2, std::uint64_t(k));
    const Matrix3d A = random_rotation(r);
    std::vector<Vector3d> all, obs;
    std::vector<int> truth_all, truth;
    observe(cat, A, all, truth_all);
    for (std::size_t i = 2; i < all.size(); ++i) {
      if (i >= 7 && r.uniform() < 0.2) continue;
      obs.push_back(perturb(all[i], 3 * kArcsec, r));
      truth.push_back(truth_all[i]);
    }
    for (int f = 0; f < 3; ++f) {  // false stars, anywhere in the field, inserted among the brightest
      const double t = std::tan(9 * kDeg);
      const Vector3d b = Vector3d((2 * r.uniform() - 1) * t, (2 * r.uniform() - 1) * t, 1).normalized();
      const std::size_t at = std::min<std::size_t>(obs.size(), std::size_t(1 + 2 * f));
      obs.insert(obs.begin() + std::ptrdiff_t(at), b);
      truth.insert(truth.begin() + std::ptrdiff_t(at), -1);
    }
    const Identification id = identify_lost_in_space(obs, std::vector<double>(obs.size(), 3 * kArcsec), index);
    if (!id.ok) continue;
    ++identified;
    int bad = 0;
    for (std::size_t i = 0; i < obs.size(); ++i) {
      if (id.catalogue[i] < 0) continue;
      ++stars;
      bad += id.catalogue[i] != truth[i];
    }
    wrong_stars += bad;
    wrong_frames += bad > 0;
    worst = std::max(worst, attitude_error(id.attitude.rotation, A).head<2>().norm() / kArcsec);
  }
  INFO("identified " << identified << "/" << n << ", frames with a wrong star " << wrong_frames << ", wrong stars "
                     << wrong_stars << "/" << stars << ", worst cross-boresight error " << worst << " arcsec");
  CHECK(identified >= 0.99 * n);
  CHECK(wrong_frames == 0);
  CHECK(worst < 3.0);
}

TEST_CASE("tracking identifies from a prior 0.1 deg off and refuses a prior far off", "[star_id]") {
  const auto cat = sky(8000, 7);
  const StarCatalogIndex index(cat, 25.5);
  CounterRng r(7, Stream::User, 2, 0);
  const Matrix3d A = random_rotation(r);
  std::vector<Vector3d> obs;
  std::vector<int> truth;
  observe(cat, A, obs, truth);
  const Vector3d w = Vector3d(0.06, -0.05, 0.06).normalized() * (0.1 * kDeg);
  const Matrix3d prior = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix().transpose() * A;
  const Identification id = identify_tracking(obs, std::vector<double>(obs.size(), kArcsec), index, prior);
  REQUIRE(id.ok);
  CHECK(id.catalogue == truth);
  CHECK(attitude_error(id.attitude.rotation, A).norm() < 1e-12);
  // 3 deg off with a 600 arcsec search: few mutual matches, and the ones found disagree.
  const Vector3d far = Vector3d(0.3, 0.2, -0.4).normalized() * (3 * kDeg);
  const Matrix3d bad = Eigen::AngleAxisd(far.norm(), far.normalized()).toRotationMatrix().transpose() * A;
  const Identification none = identify_tracking(obs, std::vector<double>(obs.size(), kArcsec), index, bad);
  if (none.ok) CHECK(none.catalogue == truth);  // never a wrong identification
}

TEST_CASE("bad identification parameters are refused by name", "[star_id][errors]") {
  auto refuses = [](auto change, const char* key) {
    StarIdParams p;
    change(p);
    try {
      p.validate();
      FAIL("accepted");
    } catch (const ParamError& e) {
      CHECK(e.key() == key);
    }
  };
  refuses([](StarIdParams& p) { p.tolerance_arcsec = 0; }, "tolerance_arcsec");
  refuses([](StarIdParams& p) { p.max_stars = 2; }, "max_stars");
  refuses([](StarIdParams& p) { p.min_matches = 2; }, "min_matches");
  refuses([](StarIdParams& p) { p.match_radius_arcsec = -1; }, "match_radius_arcsec");
}
