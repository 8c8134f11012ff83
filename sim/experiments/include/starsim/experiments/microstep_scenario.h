#pragma once
// MicrostepScenario: the seed's turntable micro-step experiment (Hu 2017
// section 3, docs/physics.md section 2.3) as plain structs, loaded from a scenario
// TOML file: the base scenario ([camera] [psf] [detector] ... parsed by
// scene::parse_scenario_tables) plus [microstep], [[microstep.run]],
// [centroid], [compensation] and [report]. Every key, its unit and default:
// README.md, section "Micro-step experiment". All errors are InputError
// "FILE:LINE: key 'a.b': reason".
//
// [microstep] (MicrostepParams)
// | key                    | unit   | default | meaning                                       |
// |------------------------|--------|---------|-----------------------------------------------|
// | step_arcsec            | arcsec | 1.0     | turntable step along the direction of motion  |
// | positions              | -      | 95      | positions per run (>= 3)  } give one;          |
// | travel_px              | px     | -       | travel on axis (positions } default positions |
// | frames_per_position    | -      | 15      | frames averaged per position                  |
// | turntable_error_arcsec | arcsec | 0.25    | 1-sigma position error per axis and position  |
// | window_px              | px     | 32      | side of the square frame window around a run  |
// | electrons / magnitude  | e- / mag | -     | star brightness (one of the three, required)  |
// | peak_full_scale        | -      | -       | or: brightness as the peak pixel's signal over |
// |                        |        |         | the ADC full scale (peak_full_scale_electrons) |
// | image                  | -      | "dn"    | "dn" full chain, "mean_dn" noise-free DN,      |
// |                        |        |         | "mean_electrons" noise-free electrons (no ADC)|
//
// [[microstep.run]] (RunSpec): name, tilt_deg or field_x_deg/field_y_deg, direction_deg, start_ux,
// start_uy, psf_sigma_px, role, frames_csv (see RunSpec below).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/analysis/compensation_methods.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/analysis/compensation.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"

namespace starsim::experiments {

// What the detector delivers for each frame.
enum class ImageKind { Dn, MeanDn, MeanElectrons };

struct MicrostepParams {
  double step_arcsec = 1.0;              // Hu 2017 section 3.1: mu = 1"
  int positions = 95;                    // ~3 px at 31.9"/px
  int frames_per_position = 15;          // Hu 2017: 15 centroids per position
  double turntable_error_arcsec = 0.25;  // Hu 2017: 0.251" / 0.248" per axis
  int window_px = 32;                    // square frame window (full-frame pixels)
  double electrons = 0.0;                // photo-electrons per exposure (ff = 1 grid)
  std::string brightness_key;            // the key that set it: "microstep.electrons" | ".magnitude" | ".peak_full_scale"
  ImageKind image = ImageKind::Dn;
};

enum class RunRole { Calibration, Evaluation };

// One turntable run. The star's field angles at position i are
//   (fx, fy) = start + i * step * (cos d, sin d) + turntable error,
// start = (field_x_deg, field_y_deg) when given (any field point, whatever the direction of
// motion), else tilt_deg * (cos d, sin d) (the seed's turntable tilt along the
// direction), nudged by less than a pixel when start_ux / start_uy ask for the
// sub-pixel start of the projected position.
struct RunSpec {
  std::string name;                    // unique, [A-Za-z0-9_-]
  double tilt_deg = 0.0;               // start field angle along the direction (seed: 0, 8)
  std::optional<std::array<double, 2>> field_deg;  // field_x_deg, field_y_deg: start field point; excludes tilt_deg
  double direction_deg = 0.0;          // 0 = +x, 90 = +y, 45 = diagonal
  std::optional<double> start_ux;      // sub-pixel x of the start, [0, 1)
  std::optional<double> start_uy;      // sub-pixel y of the start, [0, 1)
  std::optional<double> psf_sigma_px;  // Gaussian sigma override (wider PSF); base PSF must be Gaussian
  std::optional<double> step_arcsec;   // this run's turntable step along its direction (default microstep.step_arcsec)
  RunRole role = RunRole::Evaluation;
  std::string frames_csv;              // non-empty: measured frames on disk (absolute path)
  int index = 0;                       // position in the file: keys its random numbers
};

// The start field point (x, y) of a run, deg: (field_x_deg, field_y_deg), or tilt_deg along the direction.
std::array<double, 2> run_start_deg(const RunSpec& run);
// The run's turntable step along its direction, arcsec.
inline double run_step_arcsec(const MicrostepParams& m, const RunSpec& run) {
  return run.step_arcsec ? *run.step_arcsec : m.step_arcsec;
}

// [centroid]
// | key          | unit | default          | meaning                                      |
// |--------------|------|------------------|----------------------------------------------|
// | method       | -    | "threshold_cog"  | threshold_cog, cog, squared_cog, windowed_cog, gauss_fit |
// | threshold    | -    | "fixed" if threshold_dn is given, else "k_sigma" | "fixed", "k_sigma" or "none" |
// | threshold_dn | DN   | -                | fixed threshold M (Eq. 1-2 of Hu 2017)       |
// | k_sigma      | -    | 5                | threshold = background + k sigma, estimated per frame |
// | background_dn| DN   | bias + background + dark | B of cog / windowed_cog / gauss_fit start |
// | roi_half_px  | px   | 0                | 0: the whole frame; else a square ROI of side 2 h + 1 around the star |
// | sigma_px     | px   | 0                | windowed_cog / gauss_fit width (0 = estimated) |
// | sigma_mode   | -    | "free"           | gauss_fit: free, fixed, elliptical           |
// "none": no threshold (M = 0 for threshold_cog / squared_cog, every pixel for cog).
// Values are DN, or electrons when microstep.image = "mean_electrons".
enum class ThresholdRule { Fixed, KSigma, None };
struct CentroidSettings {
  std::string method = "threshold_cog";
  ThresholdRule threshold = ThresholdRule::KSigma;
  double threshold_dn = 0.0;     // Fixed
  double k_sigma = 5.0;          // KSigma
  int roi_half_px = 0;
  // Fully built estimator settings (noise model from the detector); for
  // KSigma the threshold is replaced frame by frame.
  analysis::CentroiderParams params;
};

// [compensation]
// | key          | default         | meaning                                        |
// |--------------|-----------------|------------------------------------------------|
// | order        | 7               | polynomial degree (Eq. 10 of Hu 2017)          |
// | harmonics    | 3               | Fourier K (step and position domain)           |
// | harmonics_u  | 3               | 2-D model: harmonics along the axis            |
// | harmonics_v  | 1               | 2-D model: harmonics across                    |
// | form         | "measured"      | integration of the step fit (falls back to "linear") |
// | reference_x  | first x calibration run | run whose fit is "the centre's formula" (x) |
// | reference_y  | first y calibration run | same for y                              |
// | methods      | all             | subset of polynomial, sine, fourier, integrated, position, fourier2d |
// |              |                 | ([] when `model` is given: only that model)    |
// | model        | -               | a model or correction set JSON (`starsim microstep` models/, or a |
// |              |                 | lab's own), relative to the scenario: evaluated on every run of its |
// |              |                 | axis as method "model", next to the fitted ones, never refitted |
struct CompensationSettings {
  int order = 7;
  int harmonics = 3;
  int harmonics_u = 3;
  int harmonics_v = 1;
  std::string form = "measured";
  std::string reference_x, reference_y;  // run names (empty: none on that axis)
  std::vector<std::string> methods = analysis::compensation_method_names();
  std::string model_file;               // `model` (absolute path); methods then ends with "model"
  analysis::ModelPtr model_x, model_y;  // loaded from it, per axis (either may be null)
  bool wants(const std::string& m) const;
};

// [report]
// | key             | default | meaning                                              |
// |-----------------|---------|------------------------------------------------------|
// | table1_centre   | ""      | run of the seed's 0 deg row (fitted and applied)     |
// | table1_edge     | ""      | run of the 8 deg row (centre's formula)              |
// | table1_diagonal | ""      | run of the 45 deg row (decomposed into x and y)      |
// | plots           | true    | write SVG plots                                      |
//
// [report.reference]: published figures printed beside the simulated Table 1
// rows (none: the rows stand alone). `name` is how the report calls them
// ("seed": "vs the seed's 0.0419"); centre, edge and diagonal (its x part)
// are tables of before, polynomial_after, sine_after (px, std of DX) and
// polynomial_improvement, sine_improvement (fractions), each optional;
// `note`, a paragraph printed after the comparison.
// scenarios/paper/hu2017.toml holds the seed's Table 1.
struct ReferenceRow {
  double before, poly_after, poly_improvement, sine_after, sine_improvement;  // NaN: not given
};
struct ReportSettings {
  std::string table1_centre, table1_edge, table1_diagonal;
  bool plots = true;
  std::string reference_name;                 // "" without a reference
  std::string reference_note;                 // a paragraph printed after the comparison
  std::optional<ReferenceRow> reference[3];   // centre, edge, diagonal
};

struct MicrostepScenario {
  scene::Scenario base;  // camera, psf, detector, photometry, seed, exposure
  MicrostepParams microstep;
  std::vector<RunSpec> runs;
  CentroidSettings centroid;
  CompensationSettings compensation;
  ReportSettings report;
  std::string base_dir = ".";  // folder of the scenario file (relative paths)

  const RunSpec& run(const std::string& name) const;  // InputError if unknown
  const RunSpec* find_run(const std::string& name) const;
};

// Parses and validates; InputError "FILE:LINE: key 'k': reason". `overrides`
// (--set, scene/overrides.h) are applied to the document first.
MicrostepScenario load_microstep_scenario(const std::string& path, const std::vector<scene::Override>& overrides = {});
MicrostepScenario parse_microstep_scenario(const std::string& text, const std::string& file_name,
                                           const std::string& base_dir = ".",
                                           const std::vector<scene::Override>& overrides = {});

// The sections above read from `root` (for drivers built on the micro-step
// runs, e.g. study/fieldgrid.h). runs_from_file = false: [[microstep.run]] is
// refused (the driver makes its runs) and [report] is not read. The caller
// reads its own sections, then calls root.check_unused().
MicrostepScenario parse_microstep_tables(const scene::ParamTable& root, const std::string& text,
                                         const std::string& file_name, const std::string& base_dir,
                                         bool runs_from_file);

// The embedded paper scenario (scenarios/paper/hu2017.toml, compiled in).
MicrostepScenario default_microstep_scenario(const std::vector<scene::Override>& overrides = {});
const std::string& default_microstep_scenario_text();

// Electrons per exposure that put 1x the full scale in the peak pixel of a
// star centred on a pixel's sensitive area at the FOV centre (noise-free, no
// background): min(full well, (saturation_dn - bias_dn) x gain) / p_max.
double peak_full_scale_electrons(const scene::Scenario& base);

// Axes a run moves along (each analysed on its own, Hu 2017 section 3.1):
// x when |cos d| > 1e-9, y when |sin d| > 1e-9 (a diagonal run has both).
struct RunAxes {
  bool x = false, y = false;
};
RunAxes run_axes(const RunSpec& r);

// The per-pixel noise in DN of a camera with these detector parameters
// (the centroiders' NoiseModel): gain 1/K e-, offset the bias, read noise in
// DN, ADC quantisation 1/12 DN^2, saturation at the detector's saturation_dn().
analysis::NoiseModel dn_noise_model(const detector::DetectorParams& d);

}  // namespace starsim::experiments
