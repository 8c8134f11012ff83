#pragma once
// `starsim attitude`: the attitude error of a star sensor before and after
// each compensation model, over a Monte Carlo of random attitudes of star
// maps (issue 12, "The figure that matters").
//
// Per run: the compensation models are fitted on the scenario's micro-step
// runs (experiments/microstep_study.h: the seed's turntable experiment on
// the same camera, PSF and detector). Per attitude (uniform on SO(3), seeded
// per frame): a star map (starmap.h) is rendered; its sources are found by
// extract (analysis/extract.h); each unsaturated source away from the edges
// is centroided in a window of microstep.window_px around its peak exactly
// as the calibration runs were (FrameMeasurer: the scenario's [centroid]);
// the stars are identified lost-in-space (analysis/star_id.h) against the
// catalogue's positions; then, with the same matches, the attitude (SVD,
// weighted by each centroid's reported sigma, analysis/attitude_solve.h) from
// the raw centroids ("none") and from the centroids each model corrects.
// Errors are rotation vectors in the camera frame: x, y cross-boresight, z
// roll, arcsec. The attitude is also solved from the stars brighter than each
// of mag_limits (a shallower sensor's view of the same frames).
//
// [montecarlo]
//   key               unit    default                       meaning
//   attitudes         1       1000                          frames, one random attitude each
//   models            -       polynomial, sine, fourier,    compensation models (microstep_study.h);
//                             position, fourier2d           step-domain ones are applied integrated
//   mag_limits        mag     [sky.mag_limit]               subsets of stars for the error-vs-limit table
//   k_sigma           1       5                             extraction threshold
//   min_area_px       px      3                             extraction minimum area
//   tolerance_arcsec  arcsec  10                            identification pair tolerance
//   field_model       -       false                         also the field-dependent position model
//                                                           (compensation_field.h), fitted jointly on every
//                                                           micro-step run of an axis at its start field point and
//                                                           evaluated at each star's field angles ("field")
//   field_degree      1       2                             its degree in field position
// The micro-step sections ([microstep], [[microstep.run]], [centroid],
// [compensation]) are those of `starsim microstep`; [sky] that of
// `starsim starmap` ([attitude] is not read: the attitudes are drawn).
//
// Outputs: attitudes.csv (per frame and model), summary.csv (per model and
// axis: bias, noise, RMS, the covariance's and Liebe 2002's predictions),
// by_stars.csv, by_mag_limit.csv, report.md, plots/ (SVG and PNG),
// models/ (the fitted correction sets), scenario.toml, starsim-run.json.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/overrides.h"
#include "starsim/starmap/starmap.h"

namespace starsim::attitude {

struct MonteCarloParams {
  int attitudes = 1000;
  std::vector<std::string> models = {"polynomial", "sine", "fourier", "position", "fourier2d"};
  std::vector<double> mag_limits;  // empty: {sky.mag_limit}
  double k_sigma = 5.0;
  int min_area_px = 3;
  double tolerance_arcsec = 10.0;
  bool field_model = false;
  int field_degree = 2;
};

struct AttitudeMcScenario {
  experiments::MicrostepScenario calibration;  // base (the sensor), micro-step runs, centroid, compensation
  starmap::StarmapScenario map;                // the same base, [sky]
  MonteCarloParams mc;
  std::string text;                            // the effective scenario (scenario.toml)
};

AttitudeMcScenario parse_attitude_mc_scenario(const std::string& text, const std::string& file_name,
                                              const std::string& base_dir = ".",
                                              const std::vector<scene::Override>& overrides = {});
AttitudeMcScenario load_attitude_mc_scenario(const std::string& path,
                                             const std::vector<scene::Override>& overrides = {});
// The embedded default (scenarios/attitude/seed_sensor_bsc.toml).
AttitudeMcScenario default_attitude_mc_scenario(const std::vector<scene::Override>& overrides = {});
const std::string& default_attitude_mc_scenario_text();

struct AttitudeMcOptions {
  std::string out_dir;
  // Attitudes and seed are the scenario's (montecarlo.attitudes, scene.seed):
  // --attitudes/--seed are overrides of those keys.
  bool force = false;
  Monitor monitor;
};

// Runs and commits the folder; returns the summary table as text. InputError
// on bad input (nothing written), OutputError when a file cannot be written.
std::string run_attitude_mc(const AttitudeMcScenario& s, const AttitudeMcOptions& opt);

}  // namespace starsim::attitude
