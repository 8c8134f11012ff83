// Cramer-Rao lower bound: docs/physics.md section 8.3 example and analytic limits.
#include <catch2/catch.hpp>

#include <cmath>

#include "starsim/analysis/crb.h"
#include "starsim/core/error.h"

using namespace starsim;
using namespace starsim::analysis;

TEST_CASE("CRB reproduces the physics notes' example: 1000 e-, sigma 0.5 px, b 10, read 10 -> 0.030 px",
          "[crb]") {
  CrbParams p;
  p.flux_e = 1000;
  p.sigma_px = 0.5;
  p.background_e = 10;
  p.read_noise_e = 10;
  const CrbResult r = cramer_rao_bound(p);
  CHECK(std::abs(r.sigma_x_px - 0.030) < 0.001);
  CHECK(r.sigma_y_px == Approx(r.sigma_x_px).epsilon(1e-12));
}

TEST_CASE("shot-noise-only CRB equals sqrt(sigma^2 + 1/12) / sqrt(N) for a sampled Gaussian",
          "[crb]") {
  // Independent numerical evaluation: the relation holds to 4e-6 (sigma 1)
  // and 3e-3 (sigma 0.5, where pixelation starts to matter).
  for (double sigma : {0.5, 1.0, 2.0}) {
    for (double x : {0.0, 0.25, 0.5}) {
      CrbParams p;
      p.flux_e = 1e6;
      p.sigma_px = sigma;
      p.x_px = 10.0 + x;
      p.y_px = -3.0;
      const double expect = std::sqrt(sigma * sigma + 1.0 / 12.0) / std::sqrt(p.flux_e);
      INFO("sigma " << sigma << " x " << p.x_px);
      CHECK(cramer_rao_bound(p).sigma_x_px == Approx(expect).epsilon(sigma < 1.0 ? 5e-3 : 1e-4));
    }
  }
}

TEST_CASE("CRB without background scales exactly as 1/sqrt(N)", "[crb]") {
  CrbParams p;
  p.flux_e = 2500;
  p.sigma_px = 0.8;
  p.x_px = 0.3;
  const double a = cramer_rao_bound(p).sigma_x_px;
  p.flux_e *= 4;
  CHECK(cramer_rao_bound(p).sigma_x_px == Approx(a / 2).epsilon(1e-12));
}

TEST_CASE("CRB with a fill-factor aperture follows sqrt(sigma^2 + ff^2/12) / sqrt(ff N)",
          "[crb]") {
  // Well sampled, shot noise only: a sensitive strip of width ff collects ff N
  // electrons and blurs by a box of width ff (variance ff^2 / 12).
  for (double ff : {0.5, 0.8}) {
    CrbParams p;
    p.flux_e = 1e6;
    p.sigma_px = 1.5;
    p.aperture_x_lo = -ff / 2;
    p.aperture_x_hi = ff / 2;
    const double expect = std::sqrt(p.sigma_px * p.sigma_px + ff * ff / 12.0) / std::sqrt(ff * p.flux_e);
    CHECK(cramer_rao_bound(p).sigma_x_px == Approx(expect).epsilon(1e-4));
  }
  // An off-centre strip (the seed's insensitive strip on the left) loses the same information.
  CrbParams a, b;
  a.flux_e = b.flux_e = 1e6;
  a.sigma_px = b.sigma_px = 1.5;
  a.aperture_x_lo = -0.3;
  a.aperture_x_hi = 0.5;
  b.aperture_x_lo = -0.4;
  b.aperture_x_hi = 0.4;
  CHECK(cramer_rao_bound(a).sigma_x_px == Approx(cramer_rao_bound(b).sigma_x_px).epsilon(1e-6));
}

TEST_CASE("joint CRB is never below the position-only bound and equals it at a pixel centre",
          "[crb]") {
  CrbParams p;
  p.flux_e = 2e4;
  p.sigma_px = 1.0;
  p.background_e = 20;
  p.read_noise_e = 5;
  p.half_width_px = 10;
  const CrbResult c = cramer_rao_bound(p);
  // By symmetry x0 decouples from N, b and sigma at a pixel centre.
  CHECK(c.sigma_x_joint_px == Approx(c.sigma_x_px).epsilon(1e-9));
  CHECK(c.fisher_xy == Approx(0.0).margin(1e-9 * c.fisher_xx));
  p.x_px = 0.3;
  p.y_px = -0.2;
  const CrbResult o = cramer_rao_bound(p);
  CHECK(o.sigma_x_joint_px >= o.sigma_x_px);
  CHECK(o.sigma_y_joint_px >= o.sigma_y_px);
  // The joint bound stays finite with no background and no read noise.
  p.background_e = 0;
  p.read_noise_e = 0;
  const CrbResult z = cramer_rao_bound(p);
  CHECK(std::isfinite(z.sigma_x_joint_px));
  CHECK(z.sigma_x_joint_px >= z.sigma_x_px * (1 - 1e-9));
}

TEST_CASE("CRB grows with background and read noise", "[crb]") {
  CrbParams p;
  p.flux_e = 1e4;
  p.sigma_px = 1.0;
  const double s0 = cramer_rao_bound(p).sigma_x_px;
  p.background_e = 50;
  const double s1 = cramer_rao_bound(p).sigma_x_px;
  p.read_noise_e = 10;
  const double s2 = cramer_rao_bound(p).sigma_x_px;
  CHECK(s0 < s1);
  CHECK(s1 < s2);
}

TEST_CASE("CRB rejects invalid parameters with the key name", "[crb][errors]") {
  auto key_of = [](CrbParams p) -> std::string {
    try {
      cramer_rao_bound(p);
    } catch (const ParamError& e) {
      return e.key();
    }
    return "(no error)";
  };
  CrbParams ok;
  ok.flux_e = 100;
  ok.sigma_px = 1;
  CHECK(key_of(ok) == "(no error)");
  CrbParams p = ok;
  p.flux_e = 0;
  CHECK(key_of(p) == "flux_e");
  p = ok;
  p.sigma_px = -1;
  CHECK(key_of(p) == "sigma_px");
  p = ok;
  p.read_noise_e = -1;
  CHECK(key_of(p) == "read_noise_e");
  p = ok;
  p.aperture_x_lo = 0.6;
  CHECK(key_of(p) == "aperture_x_lo");
}
