#pragma once
// MicrostepScenario: the seed's turntable micro-step experiment (Hu 2017
// section 3, physics.md section 2) as plain structs, loaded from a scenario
// TOML file: the base scenario ([camera] [psf] [detector] ... parsed by
// scene::parse_scenario_tables) plus [microstep], [[microstep.run]],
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
struct CompensationSettings {
  int order = 7;
  int harmonics = 3;
  int harmonics_u = 3;
  int harmonics_v = 1;
  std::string form = "measured";
  std::string reference_x, reference_y;  // run names (empty: none on that axis)
  std::vector<std::string> methods{"polynomial", "sine", "fourier", "integrated", "position", "fourier2d"};
  bool wants(const std::string& m) const;
};

// [report]
// | key             | default | meaning                                              |
// |-----------------|---------|------------------------------------------------------|
// | table1_centre   | ""      | run of the seed's 0 deg row (fitted and applied)     |
// | table1_edge     | ""      | run of the 8 deg row (centre's formula)              |
// | table1_diagonal | ""      | run of the 45 deg row (decomposed into x and y)      |
// | plots           | true    | write SVG plots                                      |
struct ReportSettings {
  std::string table1_centre, table1_edge, table1_diagonal;
  bool plots = true;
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

// Parses and validates; InputError "FILE:LINE: key 'k': reason".
MicrostepScenario load_microstep_scenario(const std::string& path);
MicrostepScenario parse_microstep_scenario(const std::string& text, const std::string& file_name,
                                           const std::string& base_dir = ".");

// The embedded paper scenario (scenarios/paper/hu2017.toml, compiled in).
MicrostepScenario default_microstep_scenario();
const std::string& default_microstep_scenario_text();

// Axes a run moves along (each analysed on its own, Hu 2017 section 3.1):
// x when |cos d| > 1e-9, y when |sin d| > 1e-9 (a diagonal run has both).
struct RunAxes {
  bool x = false, y = false;
};
RunAxes run_axes(const RunSpec& r);

}  // namespace starsim::experiments
