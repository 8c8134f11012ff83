#pragma once
// Regression baselines of compensation accuracy (`starsim regress`).
//
// A regression study is a sweep file (sweep.h; axes optional, replicates
// >= 2 for a statistical tolerance) with a [regress] section, or a [regress]
// section naming a sweep file. Its baseline, NAME.baseline.toml next to it, is
// the study's results (mean, standard error and n of every metric at every
// point x run x axis x method) with the starsim version and a hash of the
// study. `regress` reruns the study and compares; `regress --update` rewrites
// the baseline and prints the diff of every changed number. Two kinds of limit
// are kept apart:
//
// Statistical tolerance (the code changed beyond Monte Carlo noise?). For each
// of the K compared numbers, d = now - baseline, s = sqrt(se_b^2 + se_n^2),
// Welch's degrees of freedom nu = s^4 / (se_b^4/(n_b-1) + se_n^4/(n_n-1))
// (Welch 1947, Eq. 9), and the Bonferroni-corrected critical value
// t* = t_{1-alpha/(2K)}(nu) (sides "two") or t_{1-alpha/K}(nu) ("worse"), so
// the probability that a rerun with other seeds fails anywhere in the study is
// at most alpha. The tolerance is max(t* s, tolerance_abs, tolerance_rel
// |baseline|): the floors are numerical knobs (float noise between machines;
// the only limit when se = 0: noise-free or measured data).
//
// Requirements (does the model still meet its specification?): limits the
// user writes on the current numbers, independent of the baseline.
//
// [regress]
// | key           | default            | meaning                                                 |
// |---------------|--------------------|---------------------------------------------------------|
// | study         | this file's [sweep]| a sweep file to run instead, relative to this file      |
// | baseline      | NAME.baseline.toml | the baseline file, relative to this file                |
// | replicates    | the sweep's        | replicates per point (1..1000; 1: measured frames, floors only) |
// | unset, set    | []                 | overrides of the base scenario, after the sweep's own   |
// | compare       | std_dx, rms_error, sigma_error | metrics compared statistically              |
// | alpha         | 0.01               | false-alarm probability of the study (0 < alpha < 0.5)  |
// | sides         | "two"              | "two": any significant change fails; "worse": only an   |
// |               |                    | increase (every compared metric is an error: larger is worse) |
// | tolerance_abs | 1e-9               | tolerance floor, in the metric's unit (px)              |
// | tolerance_rel | 1e-6               | tolerance floor relative to |baseline|                  |
// [[regress.require]]
// | text          | generated          | what the requirement says, for tables and JUnit         |
// | metric        | (required)         | std_dx, rms_error, sigma_error, s_curve, ...            |
// | method        | "*"                | a method, "none" (uncorrected) or "*" (every method but none) |
// | run, axis, point | "*"             | a run name, "x"/"y", a point key ("base" without axes)  |
// | min / max     | -                  | the metric's mean must be >= min / <= max, or           |
// | improvement_min_pct | -            | 100 (1 - method / none) >= this at every matched row    |
// Exactly one of min, max, improvement_min_pct. Rows where the metric is
// undefined (NaN: e.g. the true error of a step-domain method) are skipped; a
// requirement matching no row is bad input.
//
// A field-grid study (fieldgrid.h): regress.study names a scenario with a
// [fieldgrid] section. Its numbers are grid means over all cells, one per
// policy x method x axis x metric (std_dx, rms_error, sigma_error), mean and
// standard error over the grid's replicates: point "grid", run = the policy
// (centre, point, field; each with the uncorrected numbers as method "none"),
// so requirements name a policy as `run`. It runs whole (not as shards).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/io/table.h"
#include "starsim/study/fieldgrid.h"
#include "starsim/study/sweep.h"

namespace starsim::study {

// Quantiles. normal_quantile: p in (0, 1). student_t_*: nu > 0 (infinite:
// the normal distribution); the cdf from the regularized incomplete beta
// function I_{nu/(nu+t^2)}(nu/2, 1/2) (Abramowitz & Stegun 26.7.1, 26.5.27).
double normal_quantile(double p);
double student_t_cdf(double t, double nu);
double student_t_quantile(double p, double nu);

enum class Sides { Two, Worse };

struct Requirement {
  std::string text;   // as written, or generated from the fields
  std::string where;  // FILE:LINE
  std::string metric, method = "*", run = "*", axis = "*", point = "*";
  std::map<std::string, std::string> at;  // "FILE:LINE: key 'regress.require[i].K'" of run, method, point
  enum class Kind { Min, Max, ImprovementMin } kind = Kind::Max;
  double limit = 0;
};

struct RegressSpec {
  std::string file;           // the study file
  std::string text;           // its text
  std::string name;           // its stem: "table1"
  std::string baseline_file;  // resolved path
  SweepSpec sweep;            // with every override (file and command line); empty for a field grid
  std::shared_ptr<const FieldGridScenario> fieldgrid;  // a field-grid study (every override applied), else null
  std::string study_hash;     // 16 hex digits: base text, axes, replicates, seeds, runs, the file's overrides
  std::size_t command_line_overrides = 0;
  std::vector<std::string> compare{"std_dx", "rms_error", "sigma_error"};
  double alpha = 0.01;
  Sides sides = Sides::Two;
  double tolerance_abs = 1e-9, tolerance_rel = 1e-6;
  std::vector<Requirement> requirements;
};
// InputError "FILE:LINE: key 'regress.x': reason".
RegressSpec load_regress(const std::string& path, const std::vector<scene::Override>& overrides = {});
// What the study's tasks and comparison depend on (shards must match it): its
// file's text and the sweep's fingerprint (sweep_run.h), 16 hex digits.
std::string regress_fingerprint(const RegressSpec& spec);

// One number of a study: mean, standard error and n over the replicates.
struct BaselineRow {
  std::string point, run, axis, method, metric, unit;  // point: the sweep point's key, "base" without axes
  double mean = 0, stderr_ = 0;
  std::int64_t n = 0;
  std::string where() const;  // "point run axis method" as tables show it
};
struct Baseline {
  std::string file;             // where it was read from (empty when computed)
  std::string study;            // the study file, relative to the baseline's folder
  std::string starsim_version;
  std::string study_hash;
  int replicates = 0;
  std::vector<BaselineRow> rows;  // study order
  const BaselineRow* find(const std::string& point, const std::string& run, const std::string& axis,
                          const std::string& method, const std::string& metric) const;
};

// Plans the study (plan_sweep) and checks that every requirement names a
// run, axis, method and point of it (InputError at the requirement's line).
// The study's sweep planned, its requirements checked against it (`load`: a
// partial plan as plan_sweep takes it, requirements then not checked).
SweepPlan plan_regress(const RegressSpec& spec, const std::function<bool(std::size_t point)>& load = {});
// Runs the planned study (TBB, progress as "tasks"), its results as a Baseline.
Baseline run_study(const RegressSpec& spec, const SweepPlan& plan, const std::string& starsim_version,
                   const Monitor& monitor = {});
Baseline baseline_from_results(const RegressSpec& spec, const SweepPlan& plan, const io::Table& results,
                               const std::string& starsim_version);
Baseline baseline_from_fieldgrid(const RegressSpec& spec, const FieldGridResults& results,
                                 const std::string& starsim_version);

// The baseline file: TOML, one inline table per number, exact round trip
// (shortest decimal that reads back to the same double; nan for NaN).
std::string baseline_toml(const Baseline& b);
Baseline parse_baseline(const std::string& text, const std::string& file);
Baseline load_baseline(const std::string& path);  // InputError naming the file (missing: run --update)

struct Comparison {
  BaselineRow base;
  double now = 0, now_se = 0;
  std::int64_t now_n = 0;
  double diff = 0, se = 0, nu = 0, critical = 0, tolerance = 0, z = 0;
  double detectable = 0;  // smallest shift found with 80% power by a rerun of the baseline's size
  bool tested = true;     // false: too few replicates define it (RegressReport::intermittent)
  std::string status;     // "ok", "outside", "missing" (no such number now, though defined in every
                          // replicate of the baseline), "nan" (defined on one side only)
  bool ok() const { return status == "ok"; }
};
struct RequirementCheck {
  Requirement req;
  std::size_t rows = 0;                // rows checked
  std::vector<std::string> failures;   // "where: value (limit)"
  double worst = 0;                    // the value closest to (or furthest beyond) the limit
  std::string worst_where;
  bool ok() const { return failures.empty(); }
};
struct RegressReport {
  std::string name, file;
  std::size_t compared = 0, outside = 0;
  std::vector<Comparison> rows;          // every compared number
  std::vector<std::string> new_numbers;  // in the study now, not in the baseline (not compared)
  // Numbers of a replicated study defined in only some replicates (a fit the
  // data support only sometimes): undefined now in every replicate while the
  // baseline had n < replicates, or n < 2 on one side (no standard error).
  // Not tested, listed.
  std::vector<std::string> intermittent;
  std::vector<RequirementCheck> requirements;
  std::vector<std::string> notes;        // version changed, command-line overrides
  bool statistics_ok() const { return outside == 0; }
  bool passed() const;
};
// InputError when the baseline was made from another form of the study (its
// hash differs: review, then --update).
void check_baseline(const RegressSpec& spec, const Baseline& baseline);
// check_baseline, then the comparison; InputError when a requirement matches
// no number.
RegressReport compare_baseline(const RegressSpec& spec, const Baseline& baseline, const Baseline& now);

// Terminal text: one line per study; for a failure, the table (metric, where,
// baseline, now, difference, tolerance, z) and the failed requirements.
std::string regress_text(const RegressReport& r);
// Per metric: numbers compared, median tolerance and smallest detectable shift.
std::string detectable_text(const RegressReport& r);
// --update: every changed, added or removed number ("" when none changed).
std::string baseline_diff(const Baseline& old_baseline, const Baseline& now);
// JUnit XML: a testsuite per study, a testcase for the statistical comparison
// and one per requirement; no timestamps (byte-identical reruns).
std::string junit_xml(const std::vector<RegressReport>& reports);

}  // namespace starsim::study
