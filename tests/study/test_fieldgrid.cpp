// The field-grid study (study/fieldgrid.h): grid geometry, the run plan,
// significance of a cell's change, the heat maps' marks, and a small grid end
// to end (files, FITS field-angle axes, the same bytes whatever the thread count).
#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "../scratch.h"
#include "starsim/core/error.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/study/fieldgrid.h"

using namespace starsim;
using namespace starsim::study;
namespace fs = std::filesystem;

namespace {

std::string grid_text(const std::string& fieldgrid, const std::string& methods = "[\"position\"]") {
  return std::string(R"([scene]
exposure_s = 0.1
seed = 7
[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0
[psf]
model = "gaussian"
sigma_px = 0.45
[psf.field]
curvature_px_per_deg2 = 0.003
astigmatism_px_per_deg2 = 0.005
[detector]
fill_x = 0.75
placement = "insensitive_left"
read_noise_e = 30.0
full_well_e = 20000.0
gain_e_per_dn = 40.0
bias_dn = 8.0
adc_bits = 8
[microstep]
electrons = 40000.0
positions = 24
frames_per_position = 2
window_px = 16
[centroid]
method = "threshold_cog"
threshold_dn = 20.0
[compensation]
order = 3
harmonics = 1
harmonics_u = 1
harmonics_v = 1
methods = )") + methods + "\n[fieldgrid]\n" + fieldgrid;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("the grid's cells tile the field with the centre included, the calibration grid at corners and centre",
          "[fieldgrid]") {
  const auto s = parse_fieldgrid_scenario(grid_text("nx = 5\nny = 3\nwidth_deg = 10.0\nheight_deg = 6.0\n"), "g.toml");
  CHECK(s.x_deg(0) == Approx(-4.0));
  CHECK(s.x_deg(2) == Approx(0.0).margin(1e-15));
  CHECK(s.x_deg(4) == Approx(4.0));
  CHECK(s.y_deg(0) == Approx(-2.0));
  CHECK(s.calibration_x() == std::vector<int>{0, 2, 4});
  CHECK(s.calibration_y() == std::vector<int>{0, 1, 2});
  CHECK(s.is_calibration(2, 1));
  CHECK(!s.is_calibration(1, 1));
  // Without width_deg the grid spans the camera's field of view edge to edge.
  const auto d = parse_fieldgrid_scenario(grid_text("nx = 9\nny = 9\n"), "g.toml");
  CHECK(d.grid.width_deg == Approx(18.0).epsilon(1e-3));
  CHECK(d.x_deg(8) == Approx(8.0).epsilon(1e-3));
  CHECK(d.grid.field_degree == 2);
  CHECK(d.grid.metric == "rms");
}

TEST_CASE("the plan has an x and a y run at every grid point, from the same field point, and cross runs for the 2-D model",
          "[fieldgrid]") {
  const auto s = parse_fieldgrid_scenario(
      grid_text("nx = 3\nny = 3\nreplicates = 2\ncross_offsets = [0.1, 0.4, 0.7]\n", "[\"position\", \"fourier2d\"]"),
      "g.toml");
  const auto runs = plan_fieldgrid_runs(s);
  REQUIRE(runs.size() == 2u * (2u * 9u + 2u * 3u * 9u));
  std::set<std::string> names;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const GridRun& g = runs[i];
    CHECK(g.spec.index == int(i));
    names.insert(g.spec.name);
    REQUIRE(g.spec.field_deg);
    CHECK((*g.spec.field_deg)[0] == s.x_deg(g.ix));
    CHECK((*g.spec.field_deg)[1] == s.y_deg(g.iy));
    CHECK(g.spec.direction_deg == (g.axis == analysis::Axis::X ? 0.0 : 90.0));
    if (g.cross >= 0) {
      CHECK(s.is_calibration(g.ix, g.iy));
      const double across = g.axis == analysis::Axis::X ? *g.spec.start_uy : *g.spec.start_ux;
      CHECK(across == s.grid.cross_offsets[std::size_t(g.cross)]);
    } else {
      CHECK(*g.spec.start_ux == s.grid.start_ux);
      CHECK(*g.spec.start_uy == s.grid.start_uy);
    }
  }
  CHECK(names.size() == runs.size());
}

TEST_CASE("a change within 2 standard errors is not significant, a clear one is, one replicate is unknown",
          "[fieldgrid]") {
  const std::vector<double> before{0.020, 0.021, 0.019, 0.020};
  const MetricCell clear = cell_statistics(before, std::vector<double>{0.010, 0.011, 0.009, 0.010});
  CHECK(clear.significant == 1);
  CHECK(clear.change == Approx(0.010));
  CHECK(clear.improvement == Approx(0.5));
  CHECK(clear.change_se == Approx(0.0).margin(1e-12));
  // Changes of +-0.001 around zero: mean 0, SE 0.0005.
  const MetricCell noise = cell_statistics(before, std::vector<double>{0.021, 0.020, 0.020, 0.019});
  CHECK(noise.significant == 0);
  CHECK(noise.change_se == Approx(std::sqrt((0.000001 + 0.000001 + 0.000001 + 0.000001) / 3.0 / 4.0)));
  const MetricCell one = cell_statistics(std::vector<double>{0.02}, std::vector<double>{0.01});
  CHECK(one.significant == -1);
  CHECK(std::isnan(one.change_se));
}

TEST_CASE("a heat map hatches the non-significant cells and draws the contour between regions", "[fieldgrid]") {
  experiments::HeatmapSpec h;
  h.x_ticks = {"-1", "0", "1"};
  h.y_ticks = {"0"};
  h.z = {10.0, -5.0, 20.0};
  h.faint = {0, 1, 0};
  h.region = {1, 0, 1};
  h.footnote = "marks";
  h.z_min = -1.0;
  const std::string svg = experiments::render_heatmap_svg(h);
  CHECK(svg.find("url(#ns)") != std::string::npos);
  CHECK(svg.find(">(-5)<") != std::string::npos);
  std::size_t lines = 0;
  for (std::size_t p = svg.find("stroke=\"#d62728\""); p != std::string::npos; p = svg.find("stroke=\"#d62728\"", p + 1))
    ++lines;
  CHECK(lines == 2);  // the middle cell differs from both neighbours
  h.faint = {0, 1};
  CHECK_THROWS_AS(experiments::render_heatmap_svg(h), std::invalid_argument);
}

TEST_CASE("a small field grid runs end to end: FITS maps with field-angle axes, every cell, the same bytes on 1 or 2 threads",
          "[fieldgrid]") {
  const auto s = parse_fieldgrid_scenario(
      grid_text("nx = 3\nny = 3\nwidth_deg = 12.0\nheight_deg = 12.0\nreplicates = 2\n"
                "cross_offsets = [0.1, 0.4, 0.7]\n",
                "[\"sine\", \"position\", \"fourier2d\"]"),
      "g.toml");
  const fs::path root = starsim::test::scratch_root("fieldgrid");
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    run_fieldgrid(s, (root / "a").string());
  }
  const std::string summary = run_fieldgrid(s, (root / "b").string());
  CHECK_THAT(summary, Catch::Contains("field grid 3 x 3"));
  for (const char* f : {"cells.csv", "summary.csv", "findings.csv", "report.md", "maps/field_position_rms_x.fits",
                        "plots/field_position_rms_y.png", "plots/before_rms_x.png"}) {
    INFO(f);
    REQUIRE(fs::exists(root / "b" / f));
    CHECK(slurp(root / "a" / f) == slurp(root / "b" / f));
  }
  const std::string fits = slurp(root / "b" / "maps" / "centre_position_rms_x.fits");
  CHECK(fits.find("NAXIS3  =                    4") != std::string::npos);
  CHECK(fits.find("CTYPE1  = 'FIELD-X '") != std::string::npos);
  CHECK(fits.find("CRVAL1  =                 -4.0") != std::string::npos);
  CHECK(fits.find("CDELT2  =                  4.0") != std::string::npos);
  // cells.csv: 9 cells x 2 axes x (none: 3 metrics; sine centre/point/field: std_dx only;
  // position centre/point/field: 3 metrics; fourier2d centre/field: 3 metrics).
  const std::string cells = slurp(root / "b" / "cells.csv");
  const auto rows = std::count(cells.begin(), cells.end(), '\n') - 1;
  CHECK(rows == 9 * 2 * (3 + 3 * 1 + 3 * 3 + 2 * 3));
  // The per-point fit is the best policy in every cell, on average.
  const auto r = compute_fieldgrid(s);
  REQUIRE(!r.summary.empty());
  for (const auto& ps : r.summary)
    if (ps.policy == "point" && ps.metric == GridMetric::Rms) CHECK(ps.mean_after < ps.mean_before);
  CHECK(std::isfinite(r.field_recovery));
}
