#pragma once
// The field-grid study: micro-step runs along x and along y at every point of
// an N x M grid of field angles, and five compensation policies compared at
// every point in both metrics (the seed's std(DX) and the true position error).
// Hu 2017 measured two field points (0 and 8 deg) and applied the centre's
// formula at the edge; this maps the whole field of view.
//
// Scenario: a micro-step scenario (experiments/microstep_scenario.h) without
// [[microstep.run]], plus [fieldgrid] (FieldGridParams):
// | key             | unit | default              | meaning                                        |
// |-----------------|------|----------------------|------------------------------------------------|
// | nx, ny          | -    | 9, 9                 | grid cells along field x / y (odd, 1..41)      |
// | width_deg       | deg  | camera FOV x         | extent the cells tile along x; cell centres    |
// | height_deg      | deg  | camera FOV y         | -w/2 + (i + 1/2) w / nx (the centre included)  |
// | calibration_nx  | -    | 3                    | sparse calibration grid (odd, 1..nx): the dense |
// | calibration_ny  | -    | 3                    | points at i = k (nx - 1) / (cnx - 1), corners and centre |
// | field_degree    | -    | 2                    | degree D of the coefficients' polynomial in field position |
// | field_basis     | -    | "total"              | "total": p^i q^j, i + j <= D; "tensor": i, j <= D |
// | replicates      | -    | 4                    | Monte Carlo replicates: each a new sensor (fixed patterns), noise and turntable error |
// | start_ux        | px   | 0.1                  | sub-pixel x of every grid run's start          |
// | start_uy        | px   | 0.3                  | sub-pixel y of every grid run's start          |
// | cross_offsets   | px   | [0.125, 0.458, 0.792]| sub-pixel offsets across the motion of the 2-D model's calibration runs |
// | method          | -    | first position-domain method | method of the headline heat maps and findings |
// | metric          | -    | "rms" ("std_dx" for a step-domain method) | "rms", "sigma" or "std_dx"      |
// [compensation] methods: a subset of polynomial, sine, fourier (step domain),
// position and fourier2d (default: polynomial, sine, position, fourier2d);
// "integrated" and a user's model are not used by the field grid.
//
// Replicate r runs with scene seed S (r = 0) or derive_seed(S, "replicate=<r>") (as a
// sweep's replicates do), so the Monte Carlo covers the sensor's fixed patterns
// (PRNU, DSNU) as well as the noise and the turntable. Runs of replicate r (run
// index, and so every noise draw within the replicate, from the plan order): at every grid point an x run (direction 0) and a y run (90) starting
// at (start_ux, start_uy); at every calibration point, for fourier2d, one run
// per cross offset along each axis (x runs at start_uy = offset, y runs at
// start_ux = offset).
//
// Policies, fitted anew in each replicate:
// | policy | model at grid point p                                                        |
// |--------|------------------------------------------------------------------------------|
// | none   | no correction                                                                |
// | centre | fitted at the centre (0, 0) and applied everywhere (the seed's practice)     |
// | point  | fitted at p on p's own run (the upper bound; not usable in flight)           |
// | field  | coefficients a degree-D polynomial of field position, fitted jointly on the  |
// |        | calibration grid (analysis/compensation_field.h), evaluated at p             |
// fourier2d is the 2-D (UX, UY) model: centre (cross runs at the centre) and
// field (cross runs on the calibration grid); it has no point policy (cross runs
// at every grid point would multiply the grid's cost).
//
// Metrics per run (per axis): std_dx = std(DX) (Eq. 11 of Hu 2017); rms = RMS
// of the true position error; sigma = its standard deviation (mean removed).
// rms and sigma exist for position-domain methods only. Each cell holds, over
// the replicates, mean before and after, improvement = 1 - mean(after) /
// mean(before), the change mean(before - after) and its standard error
// sd / sqrt(R); a change within 2 standard errors is not significant
// (significance unknown when R = 1).
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "starsim/analysis/microstep_data.h"
#include "starsim/core/monitor.h"
#include "starsim/experiments/microstep_run.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/io/output_dir.h"
#include "starsim/scene/overrides.h"

namespace starsim::study {

struct FieldGridParams {
  int nx = 9, ny = 9;
  double width_deg = 0.0, height_deg = 0.0;  // resolved at load (camera FOV when not given)
  int calibration_nx = 3, calibration_ny = 3;
  int field_degree = 2;
  bool field_tensor = false;  // field_basis = "tensor"
  int replicates = 4;
  double start_ux = 0.1, start_uy = 0.3;
  std::vector<double> cross_offsets{0.125, 0.458, 0.792};
  std::string method;  // headline method (resolved at load)
  std::string metric;  // "rms" | "sigma" | "std_dx" (resolved at load)
};

struct FieldGridScenario {
  experiments::MicrostepScenario ms;  // runs empty: the study makes them
  FieldGridParams grid;
  std::vector<std::string> methods;   // the compensation methods compared

  double x_deg(int ix) const;  // cell centre, deg
  double y_deg(int iy) const;
  std::vector<int> calibration_x() const;  // dense indices of the calibration columns
  std::vector<int> calibration_y() const;
  bool is_calibration(int ix, int iy) const;
  int centre_x() const { return grid.nx / 2; }
  int centre_y() const { return grid.ny / 2; }
};

// InputError "FILE:LINE: key 'fieldgrid.k': reason" (the micro-step loader's rules otherwise).
FieldGridScenario load_fieldgrid_scenario(const std::string& path, const std::vector<scene::Override>& overrides = {});
FieldGridScenario parse_fieldgrid_scenario(const std::string& text, const std::string& file_name,
                                           const std::string& base_dir = ".",
                                           const std::vector<scene::Override>& overrides = {});
// The embedded default (scenarios/fieldgrid/hu2017.toml, compiled in): the seed sensor builtin:hu2017.
FieldGridScenario default_fieldgrid_scenario(const std::vector<scene::Override>& overrides = {});
const std::string& default_fieldgrid_scenario_text();

// One run of the plan.
struct GridRun {
  int replicate = 0;
  int ix = 0, iy = 0;
  analysis::Axis axis = analysis::Axis::X;
  int cross = -1;  // index into cross_offsets, -1 for the grid run
  experiments::RunSpec spec;
};
std::vector<GridRun> plan_fieldgrid_runs(const FieldGridScenario& s);

// The figures of one metric in one cell.
struct MetricCell {
  double before = 0, after = 0, improvement = 0;  // means over replicates; 1 - after / before
  double change = 0, change_se = 0;               // mean(before - after), its standard error (NaN for R = 1)
  int significant = -1;                           // 1: |change| > 2 SE, 0: within, -1: unknown (R = 1)
};

// The cell of one metric from its replicates (before[r], after[r], same length >= 1).
MetricCell cell_statistics(std::span<const double> before, std::span<const double> after);

enum class GridMetric { StdDx, Rms, Sigma };
const char* metric_name(GridMetric m);  // "std_dx", "rms", "sigma"

struct CellResult {
  int ix = 0, iy = 0;
  analysis::Axis axis = analysis::Axis::X;
  std::string policy, method;  // policy "none": method "-"
  MetricCell std_dx;
  std::optional<MetricCell> rms, sigma;  // position-domain methods (and none) only
  const MetricCell* metric(GridMetric m) const;
};

struct GridFinding {
  std::string kind, axis, text;  // kind: "contour", "fraction", "worst", "recovery", "note"
};

// Per policy x method x axis, over the whole grid (the headline metric).
struct PolicySummary {
  std::string policy, method;
  analysis::Axis axis = analysis::Axis::X;
  GridMetric metric = GridMetric::Rms;
  double mean_before = 0, mean_after = 0;  // means over cells
  double mean_improvement = 0;             // 1 - mean_after / mean_before
  double helps = 0, hurts = 0;        // fractions of the cells, significant changes (dead band 2% when R = 1)
  int worst_ix = 0, worst_iy = 0;     // the cell with the largest after / before
  double worst_ratio = 0;
};

// The grid mean (over all cells) of one policy x method x axis x metric in one replicate.
struct ReplicateMean {
  int replicate = 0;
  analysis::Axis axis = analysis::Axis::X;
  std::string policy, method;
  GridMetric metric = GridMetric::StdDx;
  double before = 0, after = 0;  // px
};

struct FieldGridResults {
  FieldGridScenario scenario;
  std::vector<CellResult> cells;  // iy, ix, axis, policy, method order
  std::vector<ReplicateMean> replicate_means;  // replicate, axis, combo, metric order (regression baselines)
  std::vector<PolicySummary> summary;
  std::vector<GridFinding> findings;
  // The goal figure, headline method and metric: the reduction of the grid
  // average (all cells, both axes) by the field policy over that by the point
  // policy, (mean before - mean after_field) / (mean before - mean after_point).
  double field_recovery = 0;
  const CellResult* cell(int ix, int iy, analysis::Axis a, const std::string& policy, const std::string& method) const;
};

// The study in the experiment form (core/experiment.h): one task per GridRun.
class FieldGridExperiment {
 public:
  using TaskResult = experiments::MeasuredRun;
  using Results = FieldGridResults;
  explicit FieldGridExperiment(FieldGridScenario s, Monitor monitor = {});
  std::vector<std::string> plan() const;
  experiments::MeasuredRun run(std::size_t task) const;
  // InputError naming the scenario key when a fit cannot be made.
  FieldGridResults reduce(std::vector<experiments::MeasuredRun> runs) const;
  std::uint64_t positions_to_simulate() const;

 private:
  FieldGridScenario s_;
  std::vector<experiments::MicrostepScenario> replicate_;  // s_.ms with each replicate's seed
  std::vector<GridRun> runs_;
  Monitor monitor_;
  std::shared_ptr<std::atomic<std::uint64_t>> done_;
};

FieldGridResults compute_fieldgrid(const FieldGridScenario& s, const Monitor& monitor = {});

// Files (io::OutputDir, all or nothing):
// | file                                   | content                                          |
// |----------------------------------------|--------------------------------------------------|
// | report.md                              | summary, findings, the headline maps' numbers     |
// | cells.csv                              | every cell x axis x policy x method x metric      |
// | summary.csv                            | PolicySummary rows                                |
// | findings.csv                           | kind, axis, text                                  |
// | maps/POLICY_METHOD_METRIC_AXIS.fits    | float planes before, after, improvement, significant (1/0, NaN unknown); field-angle axes |
// | plots/before_METRIC_AXIS.png/.svg      | the uncorrected error, every metric               |
// | plots/POLICY_METHOD_METRIC_AXIS.png/.svg | improvement: the headline method in every metric, the others in |
// |                                        | the headline metric; non-significant cells hatched, the contour |
// |                                        | of the cells it helps                             |
// | plots/POLICY_METHOD_METRIC_AXIS_after.png/.svg | the corrected error, headline method, every metric |
// | scenario.toml                          | the scenario text                                 |
std::string write_fieldgrid_files(const FieldGridResults& r, io::OutputDir& out);

struct FieldGridOptions {
  bool force = false;
  Monitor monitor;
};
// Locks out_dir, computes, writes, commits; returns the summary printed by `starsim fieldgrid`.
std::string run_fieldgrid(const FieldGridScenario& s, const std::string& out_dir, const FieldGridOptions& options = {});

std::string fieldgrid_markdown(const FieldGridResults& r);

}  // namespace starsim::study
