// Frames of a star map (starmap/starmap.h) from a small CSV catalogue: where
// the stars land, what the truth says, and the B-V colour temperature.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numbers>

#include "../scratch.h"
#include "starsim/starmap/starmap.h"

using namespace starsim;
using namespace starsim::starmap;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Three stars near (ra 100, dec 20): on the boresight, 1 deg north, 0.5 deg east (along the RA circle).
std::string catalogue_file() {
  const std::filesystem::path dir = starsim::test::scratch_root("starmap_frames");
  const std::filesystem::path p = dir / "cat.csv";
  std::ofstream(p) << "id,ra_deg,dec_deg,vmag,bv\n"
                      "1,100.0,20.0,3.0,-0.3\n"
                      "2,100.0,21.0,3.0,1.6\n"
                   << "3," << std::setprecision(17) << 100.0 + 0.5 / std::cos(20 * kDeg) << ",20.0,5.0,0.6\n";
  return p.string();
}

std::string scenario(const std::string& psf, const std::string& sky = "") {
  return "[scene]\nexposure_s = 0.1\n[camera]\nwidth_px = 512\nheight_px = 512\nfov_x_deg = 6.0\npixel_pitch_um = 5.5\n" + psf +
         "[sky]\ncatalogue = \"csv\"\nfile = \"" + catalogue_file() +
         "\"\n" + sky + "[attitude]\nra_deg = 100.0\ndec_deg = 20.0\nroll_deg = 0.0\n";
}

}  // namespace

TEST_CASE("a star map puts the boresight star on the principal point, north along +y and east along +x",
          "[starmap][frames]") {
  const StarmapScenario s = parse_starmap_scenario(scenario("[psf]\nsigma_px = 1.0\n"), "t.toml");
  const Starmap map(s);
  const StarmapFrame f = map.frame(0, 1);
  REQUIRE(f.truth.size() == 3);
  const auto& cam = map.scene().camera();
  const double fpx = cam.focal_length_px();
  CHECK(f.truth[0].x_px == Approx(cam.principal_x_px()).margin(1e-9));
  CHECK(f.truth[0].y_px == Approx(cam.principal_y_px()).margin(1e-9));
  CHECK(f.truth[1].y_px - cam.principal_y_px() == Approx(fpx * std::tan(1.0 * kDeg)).epsilon(1e-9));
  CHECK(std::fabs(f.truth[1].x_px - cam.principal_x_px()) < 1e-9);
  // Gnomonic standard coordinates of star 3 (Calabretta & Greisen 2002, Eq. 5 for TAN).
  const double da = 0.5 / std::cos(20 * kDeg) * kDeg, d = 20 * kDeg;
  const double cosc = std::sin(d) * std::sin(d) + std::cos(d) * std::cos(d) * std::cos(da);
  const double xi = std::cos(d) * std::sin(da) / cosc;
  const double eta = (std::cos(d) * std::sin(d) - std::sin(d) * std::cos(d) * std::cos(da)) / cosc;
  CHECK(f.truth[2].x_px - cam.principal_x_px() == Approx(fpx * xi).epsilon(1e-12));
  CHECK(f.truth[2].y_px - cam.principal_y_px() == Approx(fpx * eta).epsilon(1e-9));
  for (const auto& t : f.truth) {
    CHECK(t.in_frame);
    CHECK(t.x_start_px == t.x_px);  // no motion: start = mid = end
    CHECK(t.x_end_px == t.x_px);
    CHECK(t.flux_in_frame_e == Approx(t.flux_e).epsilon(1e-6));
  }
  // V 3 is 2 mag brighter than V 5: 10^0.8 the electrons.
  CHECK(f.truth[0].flux_e / f.truth[2].flux_e == Approx(std::pow(10.0, 0.8)).epsilon(1e-12));
  CHECK(f.date_obs == "2000-01-01T11:59:59.950");  // J2000.0 minus half the exposure
}

TEST_CASE("colour_temperature gives a blue star a tighter polychromatic PSF than a red one", "[starmap][frames]") {
  const std::string poly = "[psf]\nmodel = \"polychromatic\"\naperture_mm = 2.0\nsamples = 8\n";
  const StarmapScenario s = parse_starmap_scenario(scenario(poly, "colour_temperature = true\n"), "t.toml");
  const StarmapFrame f = Starmap(s).frame(0, 1);
  REQUIRE(f.stars.size() == 3);
  const optics::Rect core{-0.5, 0.5, -0.5, 0.5};
  const double blue = f.stars[0].psf->integrate(core), red = f.stars[1].psf->integrate(core);
  INFO("central-pixel flux: B-V -0.3 " << blue << ", B-V 1.6 " << red);
  CHECK(blue > red * 1.02);
  // Without it every star has the [psf] temperature: the same profile.
  const StarmapFrame g = Starmap(parse_starmap_scenario(scenario(poly), "t.toml")).frame(0, 1);
  CHECK(g.stars[0].psf->integrate(core) == Approx(g.stars[1].psf->integrate(core)).epsilon(1e-9));
}

TEST_CASE("every star-map scenario shipped in scenarios/starmap loads, the embedded default too", "[starmap][frames]") {
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(STARSIM_SOURCE_DIR) / "scenarios" / "starmap")) {
    if (e.path().extension() != ".toml") continue;
    INFO(e.path());
    CHECK_NOTHROW(load_starmap_scenario(e.path().string()));
    ++n;
  }
  CHECK(n >= 1);
  const StarmapScenario d = default_starmap_scenario();
  CHECK(d.sky.source == SkySpec::Source::Bsc);
  CHECK(d.motion.moving());
}
