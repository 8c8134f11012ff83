// Star catalogues (sky/catalogue.h): xplanet's Bright Star Catalogue, CSV
// catalogues and the synthetic sky, with bad input refused naming file and line.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "../scratch.h"
#include "starsim/core/error.h"
#include "starsim/sky/catalogue.h"
#include "starsim/sky/projection.h"

using namespace starsim;
using namespace starsim::sky;
namespace fs = std::filesystem;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = starsim::test::scratch_root("sky") / name;
  std::ofstream(p) << text;
  return p;
}
}  // namespace

TEST_CASE("xplanet's Bright Star Catalogue reads as 9096 stars with Sirius where it is", "[sky][catalogue]") {
  if (!fs::exists(kXplanetBsc)) FAIL("no " << kXplanetBsc << ": install Debian's xplanet (scripts/dev.sh does)");
  const Catalogue c = read_bsc(kXplanetBsc);
  CHECK(c.stars.size() == 9096);
  const CatalogueStar& sirius = c.stars[0];  // the file is sorted by brightness
  CHECK(sirius.id == 2491);
  CHECK(sirius.ra_deg == Approx(6.7525 * 15.0));
  CHECK(sirius.dec_deg == Approx(-16.7161));
  CHECK(sirius.vmag == Approx(-1.46));
  // Complete to V 6: the counts the synthetic sky's law is fitted to.
  CHECK(c.brighter_than(5.999).stars.size() == 5023);
  double vmax = -10;
  for (const auto& s : c.stars) vmax = std::max(vmax, s.vmag);
  CHECK(vmax == Approx(7.96));
}

TEST_CASE("a BSC line that is not Dec RA V \"Name\" HR is refused naming the file and line", "[sky][catalogue]") {
  const auto p = write("bad.bsc", "# header\n 10.0  1.0  2.0 \"  Alp X\" 1 2 3\n 10.0 25.0 2.0 \"Bet X\" 2 3 4\n");
  CHECK_THAT(error_of([&] { read_bsc(p); }), Catch::Contains("bad.bsc:3") && Catch::Contains("RA must be in"));
  const auto q = write("bad2.bsc", " 10.0 1.0 \"no mag\" 1 2 3\n");
  CHECK_THAT(error_of([&] { read_bsc(q); }), Catch::Contains("bad2.bsc:1"));
  const auto h = write("huge.bsc", " 10.0 1.0 2.0 \"A\" 66666666666666666666 2 3\n");  // fuzz_bsc/hr-beyond-int64.txt
  CHECK_THAT(error_of([&] { read_bsc(h); }), Catch::Contains("huge.bsc:1") && Catch::Contains("2^53"));
  const auto d = write("dup.bsc", " 10.0 1.0 2.0 \"A\" 7 2 3\n 11.0 1.0 2.0 \"B\" 7 2 3\n");
  CHECK_THAT(error_of([&] { read_bsc(d); }), Catch::Contains("dup.bsc:2") && Catch::Contains("twice"));
}

TEST_CASE("a CSV catalogue gives ids, B-V and proper motion when present and checks every value",
          "[sky][catalogue]") {
  const auto p = write("cat.csv", "ra_deg,dec_deg,vmag,bv,pmra_mas_yr\n10.5,-20.25,3.5,0.6,100\n200.0,45.0,7.0,,0\n");
  const Catalogue c = read_csv_catalogue(p);
  REQUIRE(c.stars.size() == 2);
  CHECK(c.stars[0].id == 1);
  CHECK(c.stars[1].id == 2);
  CHECK(*c.stars[0].bv == 0.6);
  CHECK(!c.stars[1].bv);
  CHECK(c.stars[0].pmra_mas_yr == 100.0);
  CHECK(c.brighter_than(5.0).stars.size() == 1);
  const auto b = write("bad.csv", "ra_deg,dec_deg,vmag\n10.5,-95.0,3.5\n");
  CHECK_THAT(error_of([&] { read_csv_catalogue(b); }), Catch::Contains("bad.csv:2") && Catch::Contains("Dec"));
  const auto m = write("missing.csv", "ra,dec_deg,vmag\n10.5,-5.0,3.5\n");
  CHECK_THAT(error_of([&] { read_csv_catalogue(m); }), Catch::Contains("ra_deg"));
}

TEST_CASE("the synthetic sky has the count law's number of stars, uniform on the sphere, the same for one seed",
          "[sky][catalogue]") {
  SyntheticSkyParams p;
  p.seed = 42;
  p.mag_min = -1.5;
  p.mag_max = 8.0;
  const Catalogue a = synthetic_sky(p), b = synthetic_sky(p);
  CHECK(double(a.stars.size()) == Approx(p.expected_count()).margin(0.5));
  CHECK(a.stars.size() > 40000);
  CHECK(a.stars[123].ra_deg == b.stars[123].ra_deg);
  // Counts per magnitude follow 10^(0.495 V): N(< 6) against N(< 8) within 3 sigma of Poisson.
  const double n6 = double(a.brighter_than(6.0).stars.size()), n8 = double(a.stars.size());
  const double expect6 = n8 * (std::pow(10.0, 0.495 * 6.0) - std::pow(10.0, 0.495 * -1.5)) /
                         (std::pow(10.0, 0.495 * 8.0) - std::pow(10.0, 0.495 * -1.5));
  CHECK(std::abs(n6 - expect6) < 3.0 * std::sqrt(expect6));
  // Uniform on the sphere: the northern hemisphere holds half the stars, |z| uniform.
  double north = 0, z2 = 0;
  for (const auto& s : a.stars) {
    const double z = std::sin(s.dec_deg * 3.141592653589793 / 180.0);
    north += z > 0;
    z2 += z * z;
  }
  const double n = double(a.stars.size());
  CHECK(std::abs(north - n / 2) < 3.0 * std::sqrt(n / 4));
  CHECK(z2 / n == Approx(1.0 / 3.0).margin(3.0 * std::sqrt(4.0 / 45.0 / n)));
  p.mag_max = 25.0;
  CHECK_THROWS_AS(synthetic_sky(p), ParamError);
}

TEST_CASE("a catalogue projected at an attitude: the boresight star on the principal point, the others where the "
          "camera model puts them, only the frame's neighbourhood kept",
          "[sky][projection]") {
  optics::CameraParams cp;
  cp.fov_x_deg = 18.0;
  cp.k1 = 0.05;
  const optics::Camera cam(cp, {2048, 2048});
  Catalogue c;
  c.stars = {{1, 100.0, 20.0, 3.0, {}, 0, 0},  // the boresight
             {2, 100.0, 24.0, 4.0, {}, 0, 0},  // 4 deg north: +y
             {3, 280.0, -20.0, 2.0, {}, 0, 0},  // the antipode: behind
             {4, 100.0, 29.5, 5.0, {}, 0, 0}};  // 9.5 deg north: off the frame (9 deg half-field)
  const Attitude a = Attitude::from_pointing({100.0, 20.0, 0.0});
  const auto p = project_catalogue(c, a, cam, 16.0);
  REQUIRE(p.size() == 2);
  CHECK(p[0].star.id == 1);
  CHECK(p[0].x_px == Approx(cam.principal_x_px()).margin(1e-9));
  CHECK(p[0].y_px == Approx(cam.principal_y_px()).margin(1e-9));
  CHECK(p[0].in_frame);
  CHECK(p[1].star.id == 2);
  CHECK(p[1].field_x_deg == Approx(0.0).margin(1e-9));
  CHECK(p[1].field_y_deg == Approx(4.0).epsilon(1e-9));
  const auto px = cam.project(0.0, 4.0);
  CHECK(p[1].y_px == Approx(px.y_px).epsilon(1e-12));
  // The BSC at this attitude: the stars on an 18 x 18 deg frame are about the sky's
  // share of the catalogue (324 / 41253 deg^2 of 9096 stars, ~71; the Milky Way varies it).
  if (fs::exists(kXplanetBsc)) {
    const auto bsc = project_catalogue(read_bsc(kXplanetBsc), a, cam, 0.0);
    std::size_t in = 0;
    for (const auto& s : bsc) in += s.in_frame;
    CHECK(in > 20);
    CHECK(in < 300);
  }
}
