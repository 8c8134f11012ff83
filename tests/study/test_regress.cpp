// Regression baselines (study/regress.h): quantiles, the comparison, the
// baseline file, study loading, requirements, and the false-alarm rate.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "experiments_test_util.h"
#include "starsim/core/error.h"
#include "starsim/study/regress.h"

using namespace starsim;
using namespace starsim::study;
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A study folder with the tests' small scenario (12 positions x 2 frames).
std::string study_dir() {
  static const std::string dir = [] {
    const fs::path d = experiments::test::scratch_root("regress");
    fs::create_directories(d);
    std::ofstream(d / "base.toml") << experiments::test::small_scenario(
        "positions = 12\nframes_per_position = 2\n", "",
        "\n[compensation]\norder = 3\nmethods = [\"polynomial\", \"position\"]\n");
    return d.string();
  }();
  return dir;
}

std::string write_study(const std::string& name, const std::string& text) {
  const fs::path p = fs::path(study_dir()) / name;
  std::ofstream(p) << text;
  return p.string();
}

BaselineRow row(const std::string& metric, double mean, double se, std::int64_t n, const std::string& method = "none") {
  return BaselineRow{std::string("base"), std::string("centre_x"), std::string("x"), method, metric, std::string("px"),
                     mean, se, n};
}

// "m7" (built in two steps: GCC 12 warns falsely on "m" + std::to_string(i)).
std::string method_name(int i) {
  std::string m = std::to_string(i);
  m.insert(m.begin(), 'm');
  return m;
}

Baseline baseline(std::vector<BaselineRow> rows) {
  Baseline b;
  b.study = "s.toml";
  b.starsim_version = "test";
  b.study_hash = "0123456789abcdef";
  b.replicates = 20;
  b.rows = std::move(rows);
  return b;
}

RegressSpec spec_for(const Baseline& b) {
  RegressSpec s;
  s.name = "s";
  s.file = "s.toml";
  s.study_hash = b.study_hash;
  return s;
}

}  // namespace

TEST_CASE("t and normal quantiles match the tables (A&S 26.7, 26.2)", "[regress]") {
  CHECK(student_t_quantile(0.975, 1) == Approx(12.706204736).epsilon(1e-9));
  CHECK(student_t_quantile(0.975, 5) == Approx(2.570581836).epsilon(1e-9));
  CHECK(student_t_quantile(0.995, 10) == Approx(3.169272673).epsilon(1e-9));
  CHECK(student_t_quantile(0.975, 30) == Approx(2.042272456).epsilon(1e-9));
  CHECK(student_t_quantile(0.025, 5) == Approx(-2.570581836).epsilon(1e-9));
  CHECK(normal_quantile(0.975) == Approx(1.959963985).epsilon(1e-9));
  CHECK(normal_quantile(1 - 1e-6) == Approx(4.753424309).epsilon(1e-8));
  CHECK(student_t_quantile(0.975, 1e9) == Approx(1.959963985).epsilon(1e-7));
  for (double nu : {1.5, 4.0, 17.3, 300.0})
    for (double p : {1e-7, 0.01, 0.3, 0.8, 0.999999})
      CHECK(student_t_cdf(student_t_quantile(p, nu), nu) == Approx(p).epsilon(1e-9));
}

TEST_CASE("a change within the Monte Carlo noise passes, a shift beyond the tolerance fails", "[regress]") {
  const Baseline b = baseline({row("std_dx", 0.040, 0.001, 20)});
  const RegressSpec s = spec_for(b);
  Baseline now = b;
  now.rows[0].mean = 0.042;  // z = 0.002 / (0.001 sqrt 2) = 1.41
  auto r = compare_baseline(s, b, now);
  REQUIRE(r.rows.size() == 1);
  CHECK(r.passed());
  CHECK(r.rows[0].z == Approx(1.41421356).epsilon(1e-6));
  // K = 1, alpha 0.01 two-sided, Welch nu = 38: t = 2.712.
  CHECK(r.rows[0].critical == Approx(student_t_quantile(1 - 0.005, 38)).epsilon(1e-9));
  CHECK(r.rows[0].tolerance == Approx(r.rows[0].critical * 0.001 * std::sqrt(2.0)));
  now.rows[0].mean = 0.045;  // z = 3.5
  r = compare_baseline(s, b, now);
  CHECK_FALSE(r.passed());
  CHECK(r.outside == 1);
  CHECK(r.rows[0].status == "outside");
  CHECK(regress_text(r).find("| std_dx | centre_x x none | 0.04 | 0.045 | +0.005 (+12.5%) |") != std::string::npos);
}

TEST_CASE("the critical value grows with the number of numbers compared (Bonferroni)", "[regress]") {
  std::vector<BaselineRow> rows;
  for (int i = 0; i < 100; ++i) rows.push_back(row("std_dx", 1.0, 0.01, 20, method_name(i)));
  const Baseline b = baseline(rows);
  const auto r = compare_baseline(spec_for(b), b, b);
  CHECK(r.passed());
  CHECK(r.rows[0].critical == Approx(student_t_quantile(1 - 0.01 / 200, 38)).epsilon(1e-9));
  CHECK(r.rows[0].critical > 4.0);
  // A shift that one comparison would flag (z = 3) passes among 100.
  Baseline now = b;
  now.rows[7].mean += 3 * 0.01 * std::sqrt(2.0);
  CHECK(compare_baseline(spec_for(b), b, now).passed());
}

TEST_CASE("sides 'worse' fails only increases, floors bound the tolerance when se is 0", "[regress]") {
  Baseline b = baseline({row("rms_error", 0.1, 0.0, 1)});
  b.replicates = 1;  // measured frames: no replicates
  RegressSpec s = spec_for(b);
  s.sides = Sides::Worse;
  s.tolerance_abs = 0.001;
  Baseline now = b;
  now.rows[0].mean = 0.05;  // better
  CHECK(compare_baseline(s, b, now).passed());
  now.rows[0].mean = 0.1009;  // within the floor
  CHECK(compare_baseline(s, b, now).passed());
  now.rows[0].mean = 0.102;
  const auto r = compare_baseline(s, b, now);
  CHECK_FALSE(r.passed());
  CHECK(std::isinf(r.rows[0].z));
  CHECK(r.rows[0].tolerance == 0.001);
}

TEST_CASE("NaN on both sides is equal, on one side or a missing number fails, new numbers are listed", "[regress]") {
  Baseline b = baseline({row("rms_error", kNaN, kNaN, 20), row("std_dx", 0.03, 0.001, 20, "sine")});
  Baseline now = b;
  CHECK(compare_baseline(spec_for(b), b, now).passed());
  now.rows[0].mean = 0.1;
  auto r = compare_baseline(spec_for(b), b, now);
  CHECK(r.rows[0].status == "nan");
  CHECK_FALSE(r.passed());
  now = b;
  now.rows.pop_back();
  now.rows.push_back(row("std_dx", 0.03, 0.001, 20, "fourier"));
  r = compare_baseline(spec_for(b), b, now);
  CHECK(r.rows[1].status == "missing");
  REQUIRE(r.new_numbers.size() == 1);
  CHECK(r.new_numbers[0] == "std_dx centre_x x fourier");
}

TEST_CASE("the baseline file round-trips every double exactly, nan included", "[regress]") {
  Baseline b = baseline({row("std_dx", 0.1 + 0.2, 1e-300, 20), row("rms_error", kNaN, kNaN, 1),
                         row("sigma_error", 123456789.123456789, 0.0, 7), row("s_curve", -5e-324, 1.0 / 3.0, 2)});
  b.rows[0].point = "psf.sigma_px=0.4;centroid.method=\"cog\"";
  const std::string text = baseline_toml(b);
  const Baseline c = parse_baseline(text, "b.toml");
  REQUIRE(c.rows.size() == b.rows.size());
  for (std::size_t i = 0; i < b.rows.size(); ++i) {
    CHECK(c.rows[i].point == b.rows[i].point);
    CHECK((c.rows[i].mean == b.rows[i].mean || (std::isnan(c.rows[i].mean) && std::isnan(b.rows[i].mean))));
    CHECK((c.rows[i].stderr_ == b.rows[i].stderr_ || (std::isnan(c.rows[i].stderr_) && std::isnan(b.rows[i].stderr_))));
    CHECK(c.rows[i].n == b.rows[i].n);
  }
  CHECK(baseline_toml(c) == text);
  CHECK(baseline_diff(b, c) == "");
  Baseline d = c;
  d.rows[2].mean = 2.0;
  const std::string diff = baseline_diff(b, d);
  CHECK(diff.find("1 of 4 numbers changed") != std::string::npos);
  CHECK(diff.find("~ sigma_error centre_x x none: 1.23457e+08 -> 2") != std::string::npos);
  CHECK_THROWS_WITH(parse_baseline(text + "extra = 1\n", "b.toml"), Catch::Contains("'baseline.extra'"));
}

TEST_CASE("a baseline of another form of the study is refused before anything runs", "[regress]") {
  const Baseline b = baseline({row("std_dx", 0.04, 0.001, 20)});
  RegressSpec s = spec_for(b);
  s.study_hash = "fedcba9876543210";
  CHECK_THROWS_WITH(check_baseline(s, b), Catch::Contains("study_hash") && Catch::Contains("--update"));
}

TEST_CASE("requirements: min, max and improvement over none, and * is every method but none", "[regress]") {
  const Baseline b = baseline({row("std_dx", 0.04, 0.001, 20), row("std_dx", 0.018, 0.001, 20, "polynomial"),
                               row("std_dx", 0.05, 0.001, 20, "sine"), row("rms_error", kNaN, kNaN, 20, "sine")});
  RegressSpec s = spec_for(b);
  Requirement imp;
  imp.text = "polynomial improves std(DX) by 50%";
  imp.metric = "std_dx";
  imp.method = "polynomial";
  imp.kind = Requirement::Kind::ImprovementMin;
  imp.limit = 50;  // 55%: holds
  Requirement hurt = imp;
  hurt.text = "no method hurts";
  hurt.method = "*";
  hurt.limit = 0;  // sine: -25%
  Requirement cap;
  cap.metric = "std_dx";
  cap.method = "none";
  cap.kind = Requirement::Kind::Max;
  cap.limit = 0.045;
  s.requirements = {imp, hurt, cap};
  const auto r = compare_baseline(s, b, b);
  REQUIRE(r.requirements.size() == 3);
  CHECK(r.requirements[0].ok());
  CHECK(r.requirements[0].worst == Approx(55.0));
  CHECK_FALSE(r.requirements[1].ok());
  CHECK(r.requirements[1].rows == 2);
  REQUIRE(r.requirements[1].failures.size() == 1);
  CHECK(r.requirements[1].failures[0] == "centre_x x sine: -25% < 0");
  CHECK(r.requirements[2].ok());
  CHECK_FALSE(r.passed());
  Requirement none = cap;
  none.metric = "rms_error";  // NaN only: matches no number
  none.where = "s.toml:9";
  s.requirements = {none};
  CHECK_THROWS_WITH(compare_baseline(s, b, b), Catch::StartsWith("s.toml:9:") && Catch::Contains("matches no number"));
}

TEST_CASE("the false-alarm rate of a study stays below alpha with estimated standard errors", "[regress]") {
  // 400 reruns of a study of K = 50 numbers, each the mean of n = 8 normal
  // replicates, against a baseline of the same kind: the fraction of reruns
  // failing anywhere is at most alpha = 0.05 (+ 2.5 binomial sigma).
  std::mt19937_64 rng(20261215);
  std::normal_distribution<double> normal;
  auto study = [&](std::vector<double> sd) {
    std::vector<BaselineRow> rows;
    for (std::size_t k = 0; k < sd.size(); ++k) {
      double s = 0, ss = 0;
      std::vector<double> x(8);
      for (auto& v : x) v = 1.0 + sd[k] * normal(rng), s += v;
      const double m = s / 8;
      for (double v : x) ss += (v - m) * (v - m);
      rows.push_back(row("std_dx", m, std::sqrt(ss / 7) / std::sqrt(8.0), 8, method_name(int(k))));
    }
    return baseline(rows);
  };
  std::vector<double> sd;
  for (int k = 0; k < 50; ++k) sd.push_back(0.01 * (1 + k % 5));
  int fails = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    const Baseline b = study(sd), now = study(sd);
    RegressSpec s = spec_for(b);
    s.alpha = 0.05;
    fails += !compare_baseline(s, b, now).passed();
  }
  const double rate = double(fails) / trials;
  CHECK(rate <= 0.05 + 2.5 * std::sqrt(0.05 * 0.95 / trials));
  // and the test is not blind: a shift of 8 sigma in one number is caught.
  int caught = 0;
  for (int t = 0; t < 100; ++t) {
    const Baseline b = study(sd);
    Baseline now = study(sd);
    now.rows[3].mean += 8 * sd[3] / std::sqrt(8.0) * std::sqrt(2.0);
    caught += !compare_baseline(spec_for(b), b, now).passed();
  }
  CHECK(caught >= 80);
}

TEST_CASE("a study file: [regress] options, a referenced sweep, and a hash that ignores requirements and --set",
          "[regress]") {
  const std::string inline_study = "[sweep]\nbase = \"base.toml\"\nreplicates = 3\n"
                                   "[regress]\nalpha = 0.05\nsides = \"worse\"\ncompare = [\"std_dx\"]\n";
  const auto a = load_regress(write_study("a.toml", inline_study));
  CHECK(a.name == "a");
  CHECK(a.alpha == 0.05);
  CHECK(a.sides == Sides::Worse);
  CHECK(a.compare == std::vector<std::string>{"std_dx"});
  CHECK(a.sweep.axes.empty());
  CHECK(a.sweep.replicates == 3);
  CHECK(fs::path(a.baseline_file).filename() == "a.baseline.toml");
  const auto a2 = load_regress(write_study("a.toml", inline_study + "[[regress.require]]\nmetric = \"std_dx\"\nmax = 1.0\n"),
                               {scene::parse_override("psf.sigma_px=0.5")});
  CHECK(a2.study_hash == a.study_hash);
  CHECK(a2.command_line_overrides == 1);
  CHECK(a2.requirements.size() == 1);
  const auto b = load_regress(write_study("b.toml", "[sweep]\nbase = \"base.toml\"\nreplicates = 4\n"));
  CHECK(b.study_hash != a.study_hash);
  const auto c = load_regress(write_study("c.toml", "[regress]\nstudy = \"a.toml\"\nreplicates = 5\nset = [\"psf.sigma_px=0.5\"]\n"));
  CHECK(c.sweep.replicates == 5);
  CHECK(c.sweep.overrides.size() == 1);
  CHECK(c.study_hash != a.study_hash);
  CHECK_THROWS_WITH(load_regress(write_study("d.toml", inline_study + "tolerance_ab = 0.1\n")),
                    Catch::Contains("'regress.tolerance_ab'") && Catch::Contains("did you mean 'tolerance_abs'"));
  CHECK_THROWS_WITH(load_regress(write_study("e.toml", inline_study + "[[regress.require]]\nmetric = \"std_dx\"\n")),
                    Catch::Contains("exactly one of min, max, improvement_min_pct"));
  const auto f = load_regress(write_study("f.toml", inline_study + "[[regress.require]]\nmetric = \"std_dx\"\nrun = \"nope\"\nmax = 1\n"));
  CHECK_THROWS_WITH(plan_regress(f), Catch::Contains("'regress.require[0].run'") && Catch::Contains("'nope'"));
}

TEST_CASE("a study runs its replicates and --update then regress passes with z = 0 everywhere", "[regress]") {
  const auto s = load_regress(write_study("g.toml", "[sweep]\nbase = \"base.toml\"\nreplicates = 3\n"));
  const auto plan = plan_regress(s);
  REQUIRE(plan.points.size() == 1);
  CHECK(plan.points[0].label == "base");
  const Baseline now = run_study(s, plan, "test");
  CHECK(now.rows.size() > 10);
  CHECK(now.rows[0].n == 3);
  const Baseline back = parse_baseline(baseline_toml(now), "g.baseline.toml");
  const auto r = compare_baseline(s, back, run_study(s, plan, "test"));
  CHECK(r.passed());
  for (const auto& c : r.rows) CHECK(c.diff == 0);
}

TEST_CASE("a regression study is a sweep too: `starsim sweep` reads it and leaves [regress] alone", "[regress]") {
  const std::string text = "[sweep]\nbase = \"base.toml\"\nreplicates = 2\n[regress]\nalpha = 0.05\n"
                           "[[regress.require]]\nmetric = \"std_dx\"\nmax = 1\n";
  const SweepSpec s = parse_sweep(text, "r.toml", study_dir());
  CHECK(s.axes.empty());
  CHECK(s.replicates == 2);
  CHECK_THROWS_WITH(parse_sweep(text + "[regres]\nx = 1\n", "r.toml", study_dir()),
                    Catch::Contains("r.toml:9: section [regres]: unknown section"));
}

TEST_CASE("every regression study shipped in scenarios/ loads, plans, and has a baseline of its current form",
          "[regress]") {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(STARSIM_SOURCE_DIR) / "scenarios")) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".toml" || name.ends_with(".baseline.toml")) continue;
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("\n[regress]") == std::string::npos) continue;
    INFO(e.path());
    const RegressSpec s = load_regress(e.path().string());
    CHECK_NOTHROW(plan_regress(s));
    const Baseline b = load_baseline(s.baseline_file);
    CHECK_NOTHROW(check_baseline(s, b));
    CHECK(b.rows.size() > 0);
    ++n;
  }
  CHECK(n >= 13);  // table1, 11 sweeps, the lab example
}

TEST_CASE("a number defined in only some replicates is not tested, one defined in all of them may not vanish",
          "[regress]") {
  Baseline b = baseline({row("std_dx", 0.1, 0.01, 5, "fourier2d"), row("std_dx", 0.03, 0.001, 20, "sine")});
  Baseline now = b;
  now.rows.clear();
  const auto r = compare_baseline(spec_for(b), b, now);
  CHECK(r.rows[0].status == "ok");
  CHECK(r.intermittent == std::vector<std::string>{"std_dx centre_x x fourier2d"});
  CHECK(r.rows[1].status == "missing");
  CHECK_FALSE(r.passed());
  // Defined in one replicate only: no standard error, not tested.
  Baseline one = baseline({row("std_dx", 0.1, kNaN, 1, "fourier2d")});
  Baseline moved = one;
  moved.rows[0].mean = 0.3;
  moved.rows[0].n = 3;
  moved.rows[0].stderr_ = 0.01;
  const auto q = compare_baseline(spec_for(one), one, moved);
  CHECK(q.passed());
  CHECK(q.intermittent.size() == 1);
}
