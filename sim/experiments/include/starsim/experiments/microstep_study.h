#pragma once
// The compensation study of a micro-step scenario: every run measured
// (microstep_run.h), the models fitted on the reference runs ("the centre's
// formula", Hu 2017 section 3) and on the calibration runs (our 2-D model),
// and every model applied to every run along its axis, with the seed's figure
// of merit and the true position error (compensation_metrics.h).
//
// Methods (CompensationSettings::methods), per axis:
// | name       | domain   | fitted on        | model                                           |
// |------------|----------|------------------|-------------------------------------------------|
// | polynomial | step     | reference run    | DX ~ P(UX), degree `order` (Eq. 10-11 of Hu 2017) |
// | sine       | step     | reference run    | A sin(2 pi UX + phi) + c (Wei et al. 2013)       |
// | fourier    | step     | reference run    | K = `harmonics` harmonics                        |
// | integrated | position | reference run    | the polynomial integrated (compensation_integrated.h), |
// |            |          |                  | constant from the run's truth; form `form`, falling   |
// |            |          |                  | back to "linear" on a staircase (noted)              |
// | position   | position | reference run    | x - true ~ Fourier K of UX, fitted directly      |
// | fourier2d  | position | all calibration runs along the axis | e(UX, UY), Ku x Kv harmonics (ours) |
// Position models are applied as x - e(UX, UY) to each centroid.
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "starsim/analysis/compensation.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/core/monitor.h"
#include "starsim/experiments/microstep_run.h"

namespace starsim::experiments {

// A measured run with its analysed axes.
struct StudyRun {
  MeasuredRun measured;
  std::optional<analysis::AxisSeries> x, y;  // present for the axes the run moves along
  const analysis::AxisSeries* axis(analysis::Axis a) const {
    const auto& s = a == analysis::Axis::X ? x : y;
    return s ? &*s : nullptr;
  }
};

// The models of one axis.
struct AxisModels {
  analysis::Axis axis = analysis::Axis::X;
  std::string reference;                          // run of the 1-D fits
  std::vector<std::string> calibration_runs;      // runs of the 2-D fit
  std::map<std::string, analysis::ModelPtr> models;  // method -> model
  std::vector<std::string> notes;                 // fallbacks, skipped methods
};

// One model on one run along one axis ("none": the uncorrected run).
struct MethodResult {
  std::string run;
  analysis::Axis axis = analysis::Axis::X;
  std::string method;  // "none" or a method name
  std::string domain;  // "-", "step" or "position"
  analysis::RunMetrics metrics;
  // Position error with its mean removed (the pixel-frequency part; the mean is
  // a constant offset a star tracker's focal-plane calibration absorbs), px.
  double err_std_before = std::numeric_limits<double>::quiet_NaN();
  double err_std_after = std::numeric_limits<double>::quiet_NaN();
  // Verdicts against "none" (verdict()): std(DX); RMS and sigma of the true
  // error (position-domain methods only, else "-"). Empty for "none".
  std::string verdict_step, verdict_rms = "-", verdict_sigma = "-";
};

// A finding of the study, computed from the numbers in reduce() (the report
// only prints it): kind ("locking", "metric_vs_truth", "best", "step_mismatch",
// "turntable_floor", "strip_offset"), the run and axis it is about, the sentence.
struct Finding {
  std::string kind, run, axis, text;
};

struct MicrostepResults {
  MicrostepScenario scenario;
  std::vector<StudyRun> runs;  // in scenario order
  std::optional<AxisModels> x_models, y_models;
  std::vector<MethodResult> results;
  std::vector<Finding> findings;
  double seconds_measure = 0, seconds_fit = 0;

  const StudyRun* find(const std::string& run) const;
  const MethodResult* result(const std::string& run, analysis::Axis a, const std::string& method) const;
  const AxisModels* models(analysis::Axis a) const {
    const auto& m = a == analysis::Axis::X ? x_models : y_models;
    return m ? &*m : nullptr;
  }
};

// The micro-step experiment in the experiment form (core/experiment.h): one
// task per run, labelled by its name (measure_run: simulated or from disk);
// reduce() analyses every run (Eq. 6-8), fits the models on the reference and
// calibration runs and evaluates every model on every run along its axis.
// Progress: the monitor's "positions" stage, ticked from run().
class MicrostepExperiment {
 public:
  using TaskResult = MeasuredRun;
  using Results = MicrostepResults;
  explicit MicrostepExperiment(MicrostepScenario s, Monitor monitor = {});
  const MicrostepScenario& scenario() const { return s_; }
  std::vector<std::string> plan() const;
  MeasuredRun run(std::size_t task) const;
  // InputError naming the scenario key on a fit the data cannot support
  // (too few positions for the order, ...).
  MicrostepResults reduce(std::vector<MeasuredRun> runs) const;
  std::uint64_t positions_to_simulate() const;  // the progress total

 private:
  MicrostepScenario s_;
  Monitor monitor_;
  std::shared_ptr<std::atomic<std::uint64_t>> done_ = std::make_shared<std::atomic<std::uint64_t>>(0);
};

// Warns about runs whose star image is cut by their window, then runs the
// experiment: every run in parallel, fit, evaluate. The monitor gets the
// warnings and progress in turntable positions; seconds_* are for the monitor
// only, never written.
MicrostepResults compute_microstep(const MicrostepScenario& s, const Monitor& monitor = {});

// "helps" when after / before < 0.98, "hurts" when > 1.02, else "no change";
// "-" when either is not finite (the 2% dead band keeps noise from a verdict).
std::string verdict(double before, double after);

// The findings of a reduced study (MicrostepResults::findings).
std::vector<Finding> microstep_findings(const MicrostepResults& r);

// Display name of a method ("polynomial (seed, order 7)", ...).
std::string method_label(const std::string& method, const CompensationSettings& c);

}  // namespace starsim::experiments
