// The Table 1 reproduction on the embedded paper scenario, the report files,
// and fitted models applied from their JSON files (starsim compensate).
#include <catch2/catch.hpp>

#include <cmath>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "experiments_test_util.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"
#include "starsim/experiments/compensate.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/csv.h"
#include "starsim/io/table.h"

using namespace starsim;
using namespace starsim::experiments;
using analysis::Axis;
using starsim::experiments::test::fresh_dir;
using starsim::experiments::test::small_scenario;

namespace {

// Three calibration runs at UY = 0.1, 0.4, 0.7 (enough for the 2-D model's K_v = 1).
const std::string kThreeCalibrationRuns = R"(
[[microstep.run]]
name = "a"
start_uy = 0.1
role = "calibration"
[[microstep.run]]
name = "b"
start_uy = 0.4
role = "calibration"
[[microstep.run]]
name = "c"
start_uy = 0.7
role = "calibration"
)";

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("the calibrated paper scenario reproduces all 8 figures of the seed's Table 1 within 10%, RMS within 6%",
          "[table1][regression]") {
  const MicrostepScenario s = default_microstep_scenario();
  const MicrostepResults r = compute_microstep(s);
  struct Figure {
    const char* run;
    const char* method;
    double seed;
  };
  const Figure figures[] = {{"centre_x", "none", 0.0419},    {"centre_x", "polynomial", 0.0146},
                            {"centre_x", "sine", 0.0198},    {"edge_x", "none", 0.0484},
                            {"edge_x", "polynomial", 0.0200}, {"edge_x", "sine", 0.0281},
                            {"diagonal_45", "none", 0.0359}, {"diagonal_45", "polynomial", 0.0215}};
  double ss = 0;
  for (const auto& f : figures) {
    const MethodResult* m = r.result(f.run, Axis::X, f.method);
    REQUIRE(m);
    const double v = std::string(f.method) == "none" ? m->metrics.step.std_before : m->metrics.step.std_after;
    const double d = v / f.seed - 1;
    INFO(f.run << " " << f.method << ": " << v << " px against the seed's " << f.seed);
    CHECK(std::abs(d) < 0.10);
    ss += d * d;
  }
  CHECK(std::sqrt(ss / 8) < 0.06);
  // Every row of the table is there, with the seed's figures beside.
  for (const char* run : {"centre_x", "edge_x", "diagonal_45"})
    for (const char* method : {"none", "polynomial", "sine"}) CHECK(r.result(run, Axis::X, method));
  CHECK(r.result("diagonal_45", Axis::Y, "polynomial"));
  const std::string md = microstep_markdown(r);
  for (const char* seed : {"(0.0419)", "(0.0146)", "(65.2%)", "(0.0198)", "(52.7%)", "(0.0484)", "(0.0200)", "(58.7%)",
                           "(0.0281)", "(41.9%)", "(0.0359)", "(0.0215)", "(40.1%)"})
    CHECK(md.find(seed) != std::string::npos);
  // The seed's method, fitted and applied at the centre, lowers its own metric.
  CHECK(r.result("centre_x", Axis::X, "polynomial")->metrics.step.improvement > 0.3);
  // Ours: at another sub-pixel row (UY 0.25) than the reference's, the 2-D
  // (UX, UY) model corrects the true position better than the 1-D direct fit.
  const MethodResult* two = r.result("transfer_uy025", Axis::X, "fourier2d");
  const MethodResult* one = r.result("transfer_uy025", Axis::X, "position");
  REQUIRE(two);
  REQUIRE(one);
  CHECK(two->metrics.position.rms_after < one->metrics.position.rms_after);
  CHECK(two->err_std_after < one->err_std_after);
}

TEST_CASE("the terminal summary fits on one screen and points to the full report", "[report]") {
  const MicrostepResults r = compute_microstep(default_microstep_scenario());
  const std::string sum = microstep_summary(r), full = microstep_markdown(r);
  CHECK(std::count(sum.begin(), sum.end(), '\n') <= 40);
  CHECK(sum.find("Table 1 of Hu 2017") != std::string::npos);
  CHECK(sum.find("report.md") != std::string::npos);
  CHECK(full.find("## Both metrics") != std::string::npos);
  CHECK(sum.find("## Both metrics") == std::string::npos);
}

TEST_CASE("the 0 and 8 deg runs are plotted together before and after the centre's formula, std in the legend",
          "[report]") {
  const auto dir = fresh_dir("pair");
  const MicrostepResults r = compute_microstep(default_microstep_scenario());
  write_microstep_report(r, dir.string());
  const auto svg = slurp(dir / "plots/table1_centre_edge.svg");
  const double before = analysis::sample_std(r.find("edge_x")->x->DX);
  char want[64];
  std::snprintf(want, sizeof want, "edge_x before (std %.4f px)", before);
  CHECK(svg.find(want) != std::string::npos);
  CHECK(svg.find("centre_x after (std ") != std::string::npos);
  CHECK(std::filesystem::exists(dir / "plots/table1_centre_edge.png"));
}

TEST_CASE("a scenario's [report.reference] figures are printed beside its Table 1 rows, under its name", "[report]") {
  const std::string ref = "\n[report]\ntable1_centre = \"a\"\n[report.reference]\nname = \"lab\"\n"
                          "note = \"Measured on the bench, 2026.\"\n"
                          "centre = { before = 0.0321, polynomial_improvement = 0.5 }\n";
  const MicrostepScenario s =
      parse_microstep_scenario(small_scenario("positions = 24\nframes_per_position = 2\n", kThreeCalibrationRuns, ref),
                               "r.toml");
  REQUIRE(s.report.reference[0]);
  CHECK(s.report.reference[0]->before == 0.0321);
  CHECK(std::isnan(s.report.reference[0]->sine_after));
  const auto dir = fresh_dir("report_reference");
  const std::string md = write_microstep_report(compute_microstep(s), dir.string());
  CHECK(md.find("simulated (lab in brackets)") != std::string::npos);
  CHECK(md.find("(0.0321)") != std::string::npos);
  CHECK(md.find("vs the lab's 0.0321") != std::string::npos);
  CHECK(md.find("Measured on the bench, 2026.") != std::string::npos);
  const io::CsvTable t1 = io::read_csv(dir / "table1.csv");
  CHECK(t1.number(0, t1.column("before_seed")) == 0.0321);
  CHECK(t1.number(0, t1.column("poly_improvement_seed")) == 0.5);
  // A reference for a row without its run, and a figure out of range, are refused by key.
  CHECK_THROWS_WITH(parse_microstep_scenario(small_scenario("", kThreeCalibrationRuns,
                                                            "\n[report.reference]\nedge = { before = 0.03 }\n"),
                                             "r.toml"),
                    Catch::Contains("report.reference") && Catch::Contains("table1_edge"));
  CHECK_THROWS_WITH(parse_microstep_scenario(small_scenario("", kThreeCalibrationRuns,
                                                            "\n[report]\ntable1_centre = \"a\"\n"
                                                            "[report.reference]\ncentre = { before = -1.0 }\n"),
                                             "r.toml"),
                    Catch::Contains("before"));
  CHECK_THROWS_WITH(parse_microstep_scenario(small_scenario("", kThreeCalibrationRuns,
                                                            "\n[report]\ntable1_centre = \"a\"\n"
                                                            "[report.reference]\ncentre = { befor = 0.03 }\n"),
                                             "r.toml"),
                    Catch::Contains("befor"));
}

TEST_CASE("the report writes Markdown CSV JSON SVG and model files atomically", "[report]") {
  const std::string runs = kThreeCalibrationRuns + R"([[microstep.run]]
name = "d"
start_uy = 0.25
start_ux = 0.3
)";
  const MicrostepScenario s = parse_microstep_scenario(
      small_scenario("positions = 40\nframes_per_position = 3\n", runs, "\n[report]\ntable1_centre = \"a\"\n"), "r.toml");
  const auto dir = fresh_dir("report");
  const MicrostepResults r = compute_microstep(s);
  const std::string md = write_microstep_report(r, dir.string());
  CHECK(slurp(dir / "report.md") == md);
  CHECK(md.find("| 0° (centre, fitted and applied) (a) | x |") != std::string::npos);
  for (const char* f : {"report.json", "table1.csv", "metrics.csv", "transfer.csv", "scenario.toml", "runs/a.csv",
                        "runs/d.csv", "models/x_polynomial.json", "models/x_fourier2d.json",
                        "models/correction_integrated.json", "plots/d_x_dx_vs_ux.svg", "plots/d_x_residuals.svg",
                        "plots/d_x_position_error.svg", "plots/d_x_steps.svg", "plots/a_x_steps.png",
                        "plots/a_x_dx_vs_ux.png"})
    CHECK(std::filesystem::exists(dir / f));
  CHECK(!std::filesystem::exists(dir / "plots/d_x_steps.png"));  // PNG copies for the Table 1 runs only
  const auto steps = slurp(dir / "plots/a_x_steps.svg");
  CHECK(steps.find("locked steps (") != std::string::npos);
  CHECK(steps.find("DX (std ") != std::string::npos);
  const io::CsvTable t1 = io::read_csv(dir / "table1.csv");
  CHECK(t1.rows() == 1);
  // No [report.reference]: the rows stand alone.
  CHECK(t1.empty(0, t1.column("before_seed")));
  CHECK(md.find(" in brackets)") == std::string::npos);
  const io::CsvTable run = io::read_csv(dir / "runs/d.csv");
  CHECK(run.rows() == 40);
  CHECK(run.number(5, run.column("mean_x")) == r.find("d")->measured.positions[5].mean_x);
  const auto svg = slurp(dir / "plots/d_x_dx_vs_ux.svg");
  CHECK(svg.rfind("<svg", 0) == 0);
  CHECK(svg.find("polynomial (seed, order 7)") != std::string::npos);
  const auto model = analysis::model_from_json(analysis::load_json_file((dir / "models/x_polynomial.json").string()));
  CHECK(model.provenance.centroider["method"] == "threshold_cog");
  CHECK(model.provenance.scenario["text"] == s.base.text);
  // A failing run leaves nothing behind in a new folder.
  const auto bad = fresh_dir("report_bad");
  CHECK_THROWS_AS(run_microstep(parse_microstep_scenario(
                                    small_scenario("positions = 10\n", "", "\n[compensation]\norder = 30\n"), "b.toml"),
                                bad.string()),
                  InputError);
  CHECK(!std::filesystem::exists(bad / "report.md"));
}

TEST_CASE("a model saved to JSON and applied by run_compensate gives the in-memory numbers", "[compensate]") {
  const std::string runs = kThreeCalibrationRuns;
  const MicrostepScenario s =
      parse_microstep_scenario(small_scenario("positions = 40\nframes_per_position = 2\n", runs), "c.toml");
  const auto dir = fresh_dir("compensate");
  const MicrostepResults r = compute_microstep(s);
  write_microstep_report(r, dir.string());
  // Centroids to correct: run b's mean centroids, with an id column and a comment kept.
  const auto& P = r.find("b")->measured.positions;
  std::ostringstream csv;
  csv << "# my stars\nid,x,y,note\n";
  std::vector<analysis::Point2> pts;
  for (std::size_t i = 0; i < P.size(); ++i) {
    char x[64], y[64];
    std::snprintf(x, sizeof x, "%.17g", P[i].mean_x);
    std::snprintf(y, sizeof y, "%.17g", P[i].mean_y);
    csv << i << ',' << x << ',' << y << ",\"a, b\"\n";
    pts.push_back({std::strtod(x, nullptr), std::strtod(y, nullptr)});
  }
  const auto in = dir / "centroids.csv";
  std::ofstream(in) << csv.str();
  for (const char* method : {"fourier2d", "integrated", "position"}) {
    INFO(method);
    const auto file = dir / ("models/correction_" + std::string(method) + ".json");
    const std::string out = run_compensate(file.string(), in.string(), "");
    const io::CsvTable t = io::CsvTable::parse(out, "out");
    REQUIRE(t.rows() == P.size());
    CHECK(t.comments().size() == 1);
    CHECK(t.text(3, t.column("note")) == "a, b");
    const analysis::CorrectionSet set{r.models(Axis::X)->models.at(method), nullptr};
    const auto expect = analysis::compensate(set, pts);
    for (std::size_t i = 0; i < P.size(); ++i) {
      CHECK(t.number(i, t.column("x_corrected")) == expect[i].x);
      CHECK(t.number(i, t.column("y_corrected")) == expect[i].y);
      CHECK(t.number(i, t.column("y_corrected")) == pts[i].y);  // no y model: y unchanged
    }
    // The same written to a file.
    const std::string summary = run_compensate(file.string(), in.string(), (dir / "out.csv").string());
    CHECK(summary.find("corrected 40 centroids") != std::string::npos);
    CHECK(slurp(dir / "out.csv") == out);
  }
  // Bad input.
  auto msg = [](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const std::string step_model = (dir / "models/x_polynomial.json").string();
  CHECK(msg([&] { run_compensate(step_model, in.string(), ""); }).find("step") != std::string::npos);
  std::ofstream(dir / "noy.csv") << "x,z\n1,2\n";
  CHECK(msg([&] { run_compensate((dir / "models/correction_position.json").string(), (dir / "noy.csv").string(), ""); })
            .find("no column 'y'") != std::string::npos);
  std::ofstream(dir / "broken.json") << "{\"format\": ";
  const std::string broken = msg([&] { run_compensate((dir / "broken.json").string(), in.string(), ""); });
  INFO(broken);
  CHECK(broken.find("broken.json") != std::string::npos);
  CHECK(broken.find('\n') == std::string::npos);
}

TEST_CASE("plot ticks are 1 2 5 steps covering the range and the SVG has its labels", "[svg]") {
  const auto unit = nice_ticks(0.0, 1.0, 5);
  REQUIRE(unit.size() == 6);
  for (std::size_t i = 0; i < unit.size(); ++i) CHECK(unit[i] == Approx(0.2 * double(i)).margin(1e-12));
  const auto t = nice_ticks(-0.043, 0.09, 6);
  REQUIRE(t.size() >= 4);
  CHECK(t.front() >= -0.043);
  CHECK(t.back() <= 0.09);
  CHECK((t[1] - t[0]) == Approx(0.02));
  PlotSpec p;
  p.title = "DX <vs> UX";
  p.x_label = "UX";
  p.y_label = "DX (px)";
  p.series.push_back({"data", {0.0, 0.5, 1.0}, {0.0, 1.0, std::nan("")}, PlotSeries::Style::Markers, "red", {}, {}});
  const std::string svg = render_svg(p);
  CHECK(svg.find("DX &lt;vs&gt; UX") != std::string::npos);
  CHECK(svg.find(">DX (px)</text>") != std::string::npos);
  CHECK(svg.find(">data</text>") != std::string::npos);
  std::size_t circles = 0;
  for (std::size_t k = svg.find("<circle"); k != std::string::npos; k = svg.find("<circle", k + 1)) ++circles;
  CHECK(circles == 2 + 1);  // two finite points and the legend marker
  p.series[0].y.pop_back();
  CHECK_THROWS_AS(render_svg(p), std::invalid_argument);
}

TEST_CASE("findings and helps/hurts verdicts come with the results, and the report only prints them", "[report]") {
  const MicrostepResults r = compute_microstep(default_microstep_scenario());
  const MethodResult* p = r.result("centre_x", analysis::Axis::X, "polynomial");
  REQUIRE(p);
  CHECK(p->verdict_step == verdict(p->metrics.step.std_before, p->metrics.step.std_after));
  CHECK(p->verdict_step == "helps");
  CHECK(p->verdict_rms == "-");  // a step-domain model does not correct positions
  const MethodResult* i = r.result("centre_x", analysis::Axis::X, "integrated");
  REQUIRE(i);
  CHECK(i->verdict_rms == "helps");
  bool locking = false;
  const std::string md = microstep_markdown(r);
  for (const auto& f : r.findings) {
    locking = locking || (f.kind == "locking" && f.run == "centre_x" && f.axis == "x");
    CHECK(md.find("- " + f.text + "\n") != std::string::npos);
  }
  CHECK(locking);
  CHECK(verdict(1.0, 0.97) == "helps");
  CHECK(verdict(1.0, 1.01) == "no change");
  CHECK(verdict(1.0, 1.03) == "hurts");
  CHECK(verdict(1.0, std::nan("")) == "-");
}

TEST_CASE("the micro-step result tables read back from tables.json and from their CSVs, bit for bit", "[report]") {
  const auto dir = fresh_dir("tables");
  const MicrostepResults r = compute_microstep(default_microstep_scenario());
  write_microstep_report(r, dir.string());
  const auto j = nlohmann::json::parse(slurp(dir / "tables.json"));
  for (const char* name : {"table1", "metrics", "transfer", "findings"}) {
    INFO(name);
    const io::Table t = io::Table::from_json(j.at(name), "tables.json");
    const io::Table c = io::Table::from_csv(slurp(dir / (std::string(name) + ".csv")), name, t.columns(), name);
    CHECK(c == t);
    CHECK(t.rows() > 0);
  }
  const io::Table pos = io::Table::from_json(j.at("positions").at("centre_x"), "tables.json");
  CHECK(pos.columns()[pos.column("mean_x")].unit == "px");
  CHECK(pos.real(5, pos.column("mean_x")) == r.find("centre_x")->measured.positions[5].mean_x);
  const io::Table m = io::Table::from_json(j.at("metrics"), "tables.json");
  bool verdicts = false;
  for (std::size_t i = 0; i < m.rows(); ++i)
    verdicts = verdicts || (m.text(i, m.column("method")) == "polynomial" && m.text(i, m.column("run")) == "centre_x" &&
                            m.text(i, m.column("verdict_std_dx")) == "helps");
  CHECK(verdicts);
}
