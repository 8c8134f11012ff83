#pragma once
// Calibration (`starsim calibrate CAL.toml --out DIR`): the free parameters of
// a micro-step scenario fitted to measured figures (a table such as the
// seed's Table 1) or measured curves (DX against UX of measured frames).
//
// Objective: chi^2 = sum_t w_t ((m_t - y_t) / sigma_t)^2 + sum_p ((theta_p - mu_p) / s_p)^2,
// m_t the mean over `replicates` micro-step experiments whose seeds are the
// same at every theta (common random numbers: replicate 0 the base's
// scene.seed, r > 0 derive_seed(seed, "replicate=r"), as a sweep's), so the
// objective is a smooth function of theta. Minimised in normalised
// coordinates u = (theta - min) / (max - min) in [0, 1]^P by NLopt: a global
// derivative-free method, then a local one from its best point. At the best
// point the residuals' Jacobian (central differences in u) gives the
// Gauss-Newton covariance and the singular directions: a direction whose
// singular value is below 1 changes chi^2 by less than 1 across the whole
// bound range, so the targets do not determine it (degenerate).
//
// [calibrate]
// | key        | default   | meaning                                                  |
// |------------|-----------|----------------------------------------------------------|
// | base       | required  | micro-step scenario: a path relative to this file, or "builtin:hu2017" |
// | title      | file name | report title                                             |
// | replicates | 4         | 1..100 experiments per evaluation (common random numbers) |
// | set, unset | []        | fixed overrides of the base, as --set / --unset          |
// [calibrate.optimizer]
// | global             | "direct_l" | direct_l (GN_DIRECT_L, deterministic), crs2 (GN_CRS2_LM), isres, none |
// | global_evaluations | 60         | evaluations of the global phase                 |
// | local              | "bobyqa"   | bobyqa, neldermead, sbplx, cobyla, none         |
// | local_evaluations  | 60         | evaluations of the local phase (at most)        |
// | xtol_rel           | 1e-4       | local stop: relative change of u                |
// | seed               | 1          | the stochastic global methods' random numbers   |
// | curvature_step     | 0.02       | finite-difference step in u (fraction of each range) |
// | profile_points     | 9          | a slice per parameter: chi^2 at this many values across its range, |
// |                    |            | the others at the best point (0: none); its Delta chi^2 <= 1 interval |
// [[calibrate.parameter]]
// | key   | required | dotted scenario key (scene/overrides.h selectors allowed)   |
// | min, max | required | bounds (each loaded once to check the scenario accepts it) |
// | start | base value or mid-range | where the local phase starts when global = "none" |
// | prior | -        | [mean, sigma]: a Gaussian prior term                         |
// | label | the key  | name in tables and plots                                     |
// [[calibrate.target]] (a figure)
// | name   | required | label                                                       |
// | run    | required | the base's run                                              |
// | axis   | the run's axis | "x" or "y" (required for a diagonal run)              |
// | method | "none"   | "none" (uncorrected) or a compensation method              |
// | metric | "std_dx" | a sweep metric (std_dx, rms_error, sigma_error, s_curve, locked_fraction, scatter) |
// |        |          | or "improvement_pct": 100 (1 - after / before) of std_dx    |
// | value  | required | the measured figure                                        |
// | sigma  | -        | its 1-sigma uncertainty (same unit); or rel_sigma (fraction of value) |
// | weight | 1        | multiplies the term                                         |
// [[calibrate.target]] (a curve: the run's mean DX in `bins` bins of UX)
// | name, run, axis, weight | as above                                           |
// | frames_csv | the run's own | measured frames (frames_csv format) analysed with the base's centroider; |
// |            |          | the model simulates the run (its frames_csv removed)        |
// | bins   | 10       | 4..50 bins of UX in [0, 1)                                  |
// | sigma  | -        | per-bin uncertainty (px); default: the measured bin's standard error |
// A curve's residual per bin: (model - measured) / sqrt(sigma^2 + model_se^2), the
// model's replicate error included (its steps sample other UX in the bin); bins
// of fewer than 3 measured steps are left out.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/overrides.h"

namespace starsim::calibrate {

struct Parameter {
  std::string key, label, where;
  double min = 0, max = 1, start = 0.5;
  bool integer = false;                 // the base's value is an integer: rounded
  std::optional<double> prior_mean, prior_sigma;
};

struct Target {
  std::string name, where;
  std::string run, axis = "x", method = "none", metric = "std_dx";
  bool curve = false;
  double value = 0, sigma = 0, weight = 1;
  // Curve: the measured mean DX per bin and its 1-sigma (NaN: empty bin, left out).
  int bins = 10;
  std::string frames_csv;  // absolute
  std::vector<double> curve_value, curve_sigma, curve_count;
  std::size_t terms() const { return curve ? std::size_t(bins) : 1; }
};

struct OptimizerSettings {
  std::string global = "direct_l", local = "bobyqa";
  int global_evaluations = 60, local_evaluations = 60;
  double xtol_rel = 1e-4, curvature_step = 0.02;
  int profile_points = 9;
  std::uint64_t seed = 1;
};

struct CalibrationSpec {
  std::string file, text, dir, title;
  std::string base, base_file, base_text, base_dir;
  std::vector<scene::Override> overrides;  // unset, set, then the command line's
  int replicates = 4;
  OptimizerSettings optimizer;
  std::vector<Parameter> parameters;
  std::vector<Target> targets;
  std::vector<std::string> runs;  // simulated: the targets' runs and the references they need
};

// Parses CAL.toml, loads the base at the start and at every bound (InputError
// naming the parameter and the bound the scenario refuses), reads the curve
// targets' measured frames. InputError "FILE:LINE: key 'calibrate.x': reason".
CalibrationSpec load_calibration(const std::string& path, const std::vector<scene::Override>& overrides = {});
CalibrationSpec parse_calibration(const std::string& text, const std::string& file, const std::string& dir,
                                  const std::vector<scene::Override>& overrides = {});

// One evaluation of the model at theta.
struct Evaluation {
  std::vector<double> theta;
  std::vector<double> model, model_se;  // per term (a curve target: one per bin), mean and standard error
  std::vector<double> residual;         // sqrt(w) (m - y) / sigma per term, then one per prior
  double objective = 0;                 // sum of residual^2
  std::string failure;                  // non-empty: the scenario could not be measured here
};
// The model at theta (pure: same spec and theta, same numbers, any thread count).
// `heartbeat` gets the micro-step runs' progress (a front end checks Ctrl-C there).
Evaluation evaluate(const CalibrationSpec& spec, const std::vector<double>& theta, const Monitor& heartbeat = {});
// The scenario text with theta applied (the calibrated scenario file).
std::string scenario_text_at(const CalibrationSpec& spec, const std::vector<double>& theta);

struct ProgressRow {
  int evaluation = 0;
  std::string phase;  // "global", "local", "curvature"
  std::vector<double> theta;
  double objective = 0, best = 0;
};

struct ParameterReport {
  double best = 0, sigma = 0;  // Gauss-Newton 1-sigma (inf when degenerate)
  std::string status;          // "determined", "weak", "degenerate", "at bound"
  // The slice: (value, chi^2) across the range, the others at the best point,
  // and the interval around the best where chi^2 - best <= 1 (linear between
  // slice points; a bound where it is not crossed).
  std::vector<std::pair<double, double>> profile;
  double profile_lo = 0, profile_hi = 0;
};

struct CalibrationResult {
  Evaluation best;
  std::vector<ProgressRow> progress;
  std::vector<ParameterReport> parameters;
  std::vector<double> singular_values;             // of the Jacobian in u, descending
  std::vector<std::vector<double>> singular_vectors;  // unit vectors in u, one per singular value
  std::vector<std::vector<double>> correlation;    // P x P (NaN where undefined)
  int evaluations = 0;
};

// Runs the optimiser and the curvature analysis. Progress: the monitor's
// "evaluations" stage (total: the evaluation budget).
CalibrationResult run_calibration(const CalibrationSpec& spec, const Monitor& monitor = {});

struct CalibrateOptions {
  bool force = false;
  Monitor monitor;
};
// Calibrates and writes the result folder (report.md, parameters.csv,
// targets.csv, progress.csv, directions.csv, calibrate.json, calibrated.toml,
// calibration.toml, plots/); returns the report's summary for the terminal.
std::string run_calibrate(const CalibrationSpec& spec, const std::string& out_dir, const CalibrateOptions& options = {});

}  // namespace starsim::calibrate
