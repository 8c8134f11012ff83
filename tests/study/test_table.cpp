// Result tables (study/table.h), plots and the PNG rasteriser.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "starsim/analysis/compensation_metrics.h"
#include "starsim/core/rng.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/svg_raster.h"
#include "starsim/io/table.h"

using namespace starsim;
using namespace starsim::io;

namespace {

Table sample() {
  Table t("metrics", {{"run", "", ColumnType::Text}, {"n", "", ColumnType::Integer}, {"std_dx", "px", ColumnType::Real}});
  t.add_row({std::string("centre_x"), std::int64_t(3), 0.1 + 0.2});
  t.add_row({std::string("a,b \"quoted\"\nline"), std::int64_t(-7), std::numeric_limits<double>::quiet_NaN()});
  t.add_row({std::string(""), std::int64_t(9007199254740993), 1e-300});
  t.add_row({std::string("x"), std::int64_t(0), -0.0});
  return t;
}

}  // namespace

TEST_CASE("a result table reads back from JSON with every value bit for bit", "[table]") {
  const Table t = sample();
  const Table back = Table::from_json(nlohmann::json::parse(t.to_json().dump()), "t.json");
  CHECK(back == t);
  CHECK(back.columns()[2].unit == "px");
  CHECK(back.real(0, 2) == 0.1 + 0.2);
  CHECK(std::isnan(back.real(1, 2)));
}

TEST_CASE("a result table reads back from CSV with every value bit for bit", "[table]") {
  const Table t = sample();
  const Table back = Table::from_csv(t.to_csv(), "metrics", t.columns(), "t.csv");
  CHECK(back == t);
  CHECK(back.text(1, 0) == "a,b \"quoted\"\nline");
  CHECK(back.integer(2, 1) == 9007199254740993);
  CHECK(std::signbit(back.real(3, 2)));
}

TEST_CASE("a CSV whose header does not match the schema is refused naming the column", "[table]") {
  const Table t = sample();
  std::string csv = t.to_csv();
  csv.replace(0, 3, "RUN");
  CHECK_THROWS_WITH(Table::from_csv(csv, "metrics", t.columns(), "t.csv"), Catch::Contains("t.csv") && Catch::Contains("'RUN'"));
  CHECK_THROWS_WITH(Table::from_csv("run,n,std_dx\nx,1.5,2\n", "metrics", t.columns(), "t.csv"),
                    Catch::Contains("t.csv:2") && Catch::Contains("not an integer"));
}

TEST_CASE("a row of the wrong shape or type is refused", "[table]") {
  Table t = sample();
  CHECK_THROWS_AS(t.add_row({std::string("x")}), std::invalid_argument);
  CHECK_THROWS_AS(t.add_row({std::string("x"), 1.0, 1.0}), std::invalid_argument);
}

TEST_CASE("the S-curve amplitude recovers a known fundamental and ignores the offset", "[table]") {
  std::vector<double> u, e;
  for (int i = 0; i < 95; ++i) {
    u.push_back(std::fmod(0.5 + 0.031 * i, 1.0));
    e.push_back(0.02 + 0.1 * std::sin(2 * M_PI * u.back() + 0.3) + 0.01 * std::sin(4 * M_PI * u.back()));
  }
  CHECK(analysis::s_curve_amplitude(u, e) == Approx(0.1).margin(2e-3));
  CHECK(std::isnan(analysis::s_curve_amplitude(std::vector<double>{0.1, 0.1, 0.1, 0.1}, std::vector<double>{1, 2, 3, 4})));
}

TEST_CASE("derived seeds depend only on base and label and stay in 0..2^63-1", "[table]") {
  CHECK(derive_seed(7, "a=1") == derive_seed(7, "a=1"));
  CHECK(derive_seed(7, "a=1") != derive_seed(7, "a=2"));
  CHECK(derive_seed(7, "a=1") != derive_seed(8, "a=1"));
  for (int i = 0; i < 1000; ++i) CHECK(derive_seed(std::uint64_t(i), "x") < (1ULL << 63));
}

TEST_CASE("a line plot draws one shaded band per series with a band, under the lines", "[plot]") {
  experiments::PlotSpec p;
  experiments::PlotSeries s;
  s.x = {1, 2, 3};
  s.y = {1, 2, 1};
  s.y_lo = {0.9, 1.8, 0.9};
  s.y_hi = {1.1, 2.2, 1.1};
  s.style = experiments::PlotSeries::Style::Line;
  p.series = {s};
  const std::string svg = experiments::render_svg(p);
  CHECK(svg.find("<polygon") != std::string::npos);
  CHECK(svg.find("<polygon") < svg.find("<polyline"));
  s.y_lo.pop_back();
  p.series = {s};
  CHECK_THROWS_AS(experiments::render_svg(p), std::invalid_argument);
}

TEST_CASE("a log x axis labels decades", "[plot]") {
  experiments::PlotSpec p;
  experiments::PlotSeries s;
  s.x = {1, 10, 100, 1000};
  s.y = {1, 2, 3, 4};
  p.series = {s};
  p.x_log = true;
  const std::string svg = experiments::render_svg(p);
  for (const char* t : {">1<", ">10<", ">100<", ">1000<"}) CHECK(svg.find(t) != std::string::npos);
}

TEST_CASE("a heat map has one cell per point and refuses a z of the wrong size", "[plot]") {
  experiments::HeatmapSpec h;
  h.x_ticks = {"a", "b", "c"};
  h.y_ticks = {"1", "2"};
  h.z = {1, 2, 3, 4, 5, std::nan("")};
  const std::string svg = experiments::render_heatmap_svg(h);
  std::size_t cells = 0;
  for (std::size_t p = svg.find("stroke=\"white\""); p != std::string::npos; p = svg.find("stroke=\"white\"", p + 1)) ++cells;
  CHECK(cells == 6);
  h.z.pop_back();
  CHECK_THROWS_AS(experiments::render_heatmap_svg(h), std::invalid_argument);
}

TEST_CASE("an SVG plot rasterises to a PNG of its size, the same bytes every time", "[plot]") {
  experiments::PlotSpec p;
  experiments::PlotSeries s;
  s.x = {0, 1};
  s.y = {0, 1};
  p.series = {s};
  p.width_px = 200;
  p.height_px = 120;
  const std::string svg = experiments::render_svg(p);
  const auto png = io::svg_to_png(svg);
  REQUIRE(png.size() > 33);
  CHECK(png[1] == 'P');
  CHECK(png[2] == 'N');
  auto be32 = [&](std::size_t o) { return (png[o] << 24) | (png[o + 1] << 16) | (png[o + 2] << 8) | png[o + 3]; };
  CHECK(be32(16) == 200);
  CHECK(be32(20) == 120);
  CHECK(io::svg_to_png(svg) == png);
  CHECK_THROWS(io::svg_to_png("<svg"));
}
