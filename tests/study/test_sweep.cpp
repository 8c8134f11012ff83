// Sweeps (study/sweep.h, sweep_run.h): files, plans, seeds, tasks, reduce.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "experiments_test_util.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

using namespace starsim;
using namespace starsim::study;
namespace fs = std::filesystem;

namespace {

// A folder holding base.toml: the tests' small 8-bit scenario, 12 positions x 2 frames.
std::string base_dir() {
  static const std::string dir = [] {
    const fs::path d = experiments::test::scratch_root("study");
    fs::create_directories(d);
    std::ofstream(d / "base.toml") << experiments::test::small_scenario(
        "positions = 12\nframes_per_position = 2\n", "",
        "\n[compensation]\norder = 3\nmethods = [\"polynomial\", \"sine\", \"fourier\", \"position\"]\n");
    return d.string();
  }();
  return dir;
}

SweepSpec sweep(const std::string& body, const std::string& head = "") {
  return parse_sweep("[sweep]\nbase = \"base.toml\"\n" + head + body, "sw.toml", base_dir());
}

const std::string kFill = "[[sweep.axis]]\nkey = \"detector.fill_x\"\nvalues = [0.6, 0.8, 1.0]\n";

}  // namespace

TEST_CASE("linspace and logspace give the requested values, stop included, 12 significant digits", "[sweep]") {
  const auto s = sweep("[[sweep.axis]]\nkey = \"psf.sigma_px\"\nlinspace = [0.2, 0.8, 7]\n"
                       "[[sweep.axis]]\nkey = \"detector.read_noise_e\"\nlogspace = [1.0, 100.0, 3]\n");
  REQUIRE(s.axes.size() == 2);
  CHECK(s.axes[0].values == std::vector<std::string>{"0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8"});
  CHECK(s.axes[1].values == std::vector<std::string>{"1.0", "10.0", "100.0"});
  CHECK(s.axes[1].log);
  const auto i = sweep("[[sweep.axis]]\nkey = \"microstep.frames_per_position\"\nlinspace = [2, 10, 3]\ninteger = true\n");
  CHECK(i.axes[0].values == std::vector<std::string>{"2", "6", "10"});
}

TEST_CASE("a grid plans every combination with the last axis fastest, a zip pairs values", "[sweep]") {
  const std::string two = kFill + "[[sweep.axis]]\nkey = \"psf.sigma_px\"\nvalues = [0.3, 0.5]\n";
  const auto g = plan_sweep(sweep(two));
  REQUIRE(g.points.size() == 6);
  CHECK(g.points[0].label == "fill_x=0.6, sigma_px=0.3");
  CHECK(g.points[1].label == "fill_x=0.6, sigma_px=0.5");
  CHECK(g.points[5].label == "fill_x=1, sigma_px=0.5");
  CHECK(g.points[4].scenario.base.detector.response.fill_x == 1.0);
  CHECK(g.points[4].scenario.base.psf.gaussian.sigma_x_px == 0.3);
  CHECK_THROWS_WITH(sweep(two, "mode = \"zip\"\n"), Catch::Contains("zip axes must have equal lengths"));
  const auto z = plan_sweep(sweep(kFill + "[[sweep.axis]]\nkey = \"psf.sigma_px\"\nvalues = [0.3, 0.4, 0.5]\n",
                                  "mode = \"zip\"\n"));
  REQUIRE(z.points.size() == 3);
  CHECK(z.points[2].label == "fill_x=1, sigma_px=0.5");
}

TEST_CASE("a bad value on an axis is refused at planning, naming the axis line, the key and the value", "[sweep]") {
  const auto s = sweep("[[sweep.axis]]\nkey = \"detector.fill_x\"\nvalues = [0.5, 1.5]\n");
  CHECK_THROWS_WITH(plan_sweep(s), Catch::StartsWith("sw.toml:3:") && Catch::Contains("axis 'detector.fill_x' value 1.5") &&
                                       Catch::Contains("--set detector.fill_x=1.5"));
  const auto u = sweep("[[sweep.axis]]\nkey = \"detector.fil_x\"\nvalues = [0.5]\n");
  CHECK_THROWS_WITH(plan_sweep(u), Catch::Contains("axis 'detector.fil_x'") && Catch::Contains("fill_x"));
}

TEST_CASE("independent seeds derive from the point's values: adding values leaves the other points alone", "[sweep]") {
  const auto a = plan_sweep(sweep(kFill, "seeds = \"independent\"\nreplicates = 2\n"));
  const auto b = plan_sweep(sweep("[[sweep.axis]]\nkey = \"detector.fill_x\"\nvalues = [0.5, 0.6, 0.7, 0.8, 1.0]\n",
                                  "seeds = \"independent\"\nreplicates = 2\n"));
  REQUIRE(a.tasks.size() == 6);
  for (const auto& t : a.tasks)
    for (const auto& u : b.tasks)
      if (a.points[t.point].key == b.points[u.point].key && t.replicate == u.replicate) {
        CHECK(t.seed == u.seed);
        CHECK(t.id == u.id);
      }
  CHECK(a.tasks[0].seed != a.tasks[2].seed);  // two points
  CHECK(a.tasks[0].seed != a.tasks[1].seed);  // two replicates
}

TEST_CASE("common seeds: replicate r has the same seed at every point, replicate 0 the base seed", "[sweep]") {
  const auto a = plan_sweep(sweep(kFill, "replicates = 3\n"));
  REQUIRE(a.tasks.size() == 9);
  CHECK(a.tasks[0].seed == 7);  // scene.seed of base.toml
  for (const auto& t : a.tasks) CHECK(t.seed == a.tasks[std::size_t(t.replicate)].seed);
  CHECK(a.tasks[1].seed != a.tasks[2].seed);
}

TEST_CASE("a task is deterministic and its metrics survive the JSON checkpoint bit for bit", "[sweep]") {
  const auto plan = plan_sweep(sweep(kFill));
  const TaskResult r1 = run_task(plan, plan.tasks[1]), r2 = run_task(plan, plan.tasks[1]);
  CHECK(r1.metrics == r2.metrics);
  REQUIRE(r1.metrics.rows() == 5);  // none + 4 methods on the one run
  const TaskResult back = task_from_json(nlohmann::json::parse(to_json(r1).dump()), "t");
  CHECK(back.metrics == r1.metrics);
  const std::size_t m = r1.metrics.column("method"), sd = r1.metrics.column("std_dx"),
                    crb = r1.metrics.column("crb"), locked = r1.metrics.column("locked_fraction");
  CHECK(r1.metrics.text(0, m) == "none");
  CHECK(r1.metrics.real(0, sd) > 0);
  CHECK(r1.metrics.real(0, crb) > 0);       // a Gaussian PSF: the bound exists
  CHECK(r1.metrics.real(0, locked) >= 0);
  CHECK(std::isnan(r1.metrics.real(1, locked)));  // a property of the measurement, "none" rows only
}

TEST_CASE("a task is the micro-step experiment at that point: std(DX) equals compute_microstep's", "[sweep]") {
  const auto plan = plan_sweep(sweep(kFill));
  auto s = plan.points[0].scenario;
  const auto r = experiments::compute_microstep(s);
  const TaskResult t = run_task(plan, plan.tasks[0]);
  CHECK(t.metrics.real(0, t.metrics.column("std_dx")) == r.result("cal", analysis::Axis::X, "none")->metrics.step.std_before);
  CHECK(t.metrics.real(1, t.metrics.column("std_dx")) ==
        r.result("cal", analysis::Axis::X, "polynomial")->metrics.step.std_after);
}

TEST_CASE("reduce gives the mean and standard error over replicates", "[sweep]") {
  const auto plan = plan_sweep(sweep(kFill, "replicates = 2\n"));
  std::vector<TaskResult> tasks;
  for (const auto& t : plan.tasks) tasks.push_back(run_task(plan, t));
  const SweepResults r = reduce_sweep(plan, tasks);
  CHECK(r.points.rows() == 3);
  CHECK(r.raw.rows() == 6 * 5);
  const double a = tasks[0].metrics.real(0, 3), b = tasks[1].metrics.real(0, 3);  // std_dx of "none", point 0
  bool found = false;
  for (std::size_t i = 0; i < r.results.rows(); ++i)
    if (r.results.integer(i, 0) == 0 && r.results.text(i, r.results.column("method")) == "none" &&
        r.results.text(i, r.results.column("metric")) == "std_dx") {
      found = true;
      CHECK(r.results.real(i, r.results.column("mean")) == Approx((a + b) / 2).epsilon(1e-15));
      CHECK(r.results.real(i, r.results.column("stderr")) == Approx(std::abs(a - b) / 2).epsilon(1e-12));
      CHECK(r.results.integer(i, r.results.column("n")) == 2);
    }
  CHECK(found);
  const std::string md = sweep_markdown(plan, r);
  CHECK(md.find("fill_x=0.8") != std::string::npos);
  CHECK(md.find("+-") != std::string::npos);
}

TEST_CASE("findings: a method that helps at low values and hurts at high ones is one helps-to-hurts finding, "
          "judged by its own metric", "[sweep]") {
  const auto plan = plan_sweep(sweep(kFill));
  // Synthetic task tables: uncorrected 0.04; the polynomial 0.02, 0.0399 (within 1%: no verdict), 0.06.
  std::vector<TaskResult> tasks;
  const double poly[3] = {0.02, 0.0399, 0.06}, sine[3] = {0.03, 0.03, 0.03};
  for (int p = 0; p < 3; ++p) {
    TaskResult t = run_task(plan, plan.tasks[std::size_t(p)]);
    Table m(t.metrics.name(), t.metrics.columns());
    const double nan = std::nan("");
    m.add_row({std::string("cal"), std::string("x"), std::string("none"), 0.04, nan, nan, nan, 0.1, nan, nan, nan});
    m.add_row({std::string("cal"), std::string("x"), std::string("polynomial"), poly[p], nan, nan, nan, nan, nan, nan, nan});
    m.add_row({std::string("cal"), std::string("x"), std::string("sine"), sine[p], nan, nan, nan, nan, nan, nan, nan});
    // A position-domain method whose std(DX) drops: not what judges it (its position error is not given).
    m.add_row({std::string("cal"), std::string("x"), std::string("position"), 0.01, nan, nan, nan, nan, nan, nan, nan});
    tasks.push_back({m, {}});
  }
  const SweepResults r = reduce_sweep(plan, tasks);
  std::vector<std::string> kinds;
  for (std::size_t i = 0; i < r.findings.rows(); ++i)
    if (r.findings.text(i, r.findings.column("method")) == "polynomial")
      kinds.push_back(r.findings.text(i, 0) + " " + r.findings.text(i, r.findings.column("from")) + " " +
                      r.findings.text(i, r.findings.column("to")));
  // One finding for the one change (it stops helping and starts hurting at fill_x=1), not two.
  CHECK(std::count(kinds.begin(), kinds.end(), "helps_to_hurts fill_x=0.6 fill_x=1") == 1);
  CHECK(std::find(kinds.begin(), kinds.end(), "stops_helping fill_x=0.6 fill_x=1") == kinds.end());
  CHECK(std::find(kinds.begin(), kinds.end(), "starts_hurting fill_x=0.8 fill_x=1") == kinds.end());
  bool cross = false, helps = false;
  for (std::size_t i = 0; i < r.findings.rows(); ++i) {
    cross = cross || (r.findings.text(i, 0) == "crossover" && r.findings.text(i, r.findings.column("text")).find("sine overtakes polynomial") != std::string::npos);
    helps = helps || (r.findings.text(i, 0) == "helps_everywhere" && r.findings.text(i, r.findings.column("method")) == "sine");
  }
  CHECK(cross);
  CHECK(helps);
  for (std::size_t i = 0; i < r.findings.rows(); ++i) {
    INFO(r.findings.text(i, r.findings.column("text")));
    CHECK(r.findings.text(i, r.findings.column("method")) != "position");
    CHECK(r.findings.text(i, r.findings.column("other")) != "position");
  }
}

TEST_CASE("sweep.runs keeps the named runs and refuses an unknown one", "[sweep]") {
  const std::string runs = R"([[microstep.run]]
name = "cal"
direction_deg = 0.0
role = "calibration"
[[microstep.run]]
name = "other"
direction_deg = 0.0
start_uy = 0.25
)";
  const fs::path d = fs::path(base_dir()) / "two.toml";
  std::ofstream(d) << experiments::test::small_scenario("positions = 12\nframes_per_position = 2\n", runs,
                                                         "\n[compensation]\norder = 3\n");
  const auto s = parse_sweep("[sweep]\nbase = \"two.toml\"\nruns = [\"cal\"]\n" + kFill, "sw.toml", base_dir());
  const auto plan = plan_sweep(s);
  REQUIRE(plan.points[0].scenario.runs.size() == 1);
  CHECK(plan.points[0].scenario.runs[0].name == "cal");
  const auto bad = parse_sweep("[sweep]\nbase = \"two.toml\"\nruns = [\"other\"]\n" + kFill, "sw.toml", base_dir());
  CHECK_THROWS_WITH(plan_sweep(bad), Catch::Contains("'sweep.runs'") && Catch::Contains("'cal'"));
}

TEST_CASE("peak_full_scale sets the electrons that fill the peak pixel k times", "[sweep]") {
  auto s = experiments::default_microstep_scenario({scene::parse_unset("microstep.electrons"),
                                                    scene::parse_override("microstep.peak_full_scale=2.0")});
  // Paper scenario: FS = (255 - 8) x 40 e-; p_max of the spot (sigma_px) on the fill_x x 1 sensitive area.
  const double sig = s.base.psf.gaussian.sigma_x_px, half = 0.5 * s.base.detector.response.fill_x;
  const double p = std::erf(half / (sig * std::sqrt(2.0))) * std::erf(0.5 / (sig * std::sqrt(2.0)));
  CHECK(s.microstep.electrons == Approx(2.0 * 247 * 40 / p).epsilon(1e-6));
  CHECK(s.microstep.brightness_key == "microstep.peak_full_scale");
  CHECK_THROWS_WITH(experiments::default_microstep_scenario({scene::parse_unset("microstep.magnitude")}),
                    Catch::Contains("--unset microstep.magnitude"));
}
