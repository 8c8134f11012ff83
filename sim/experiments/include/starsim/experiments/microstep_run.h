#pragma once
// One micro-step run measured: per turntable position the mean centroid over
// its frames, the standard error of that mean, and the true position (the
// seed's section 3.1: "以各个测量位置横坐标的平均值作为实际测量位置点的x坐标值").
// The frames come from the simulator (simulate_run) or from files on disk
// (measure_run_from_disk: real lab data or frames written by write_run_frames);
// both go through the same FrameMeasurer, so the same frames give the same numbers.
//
// Geometry (microstep_scenario.h): commanded field angles
//   c_i = start + i * step * (cos d, sin d),  i = 0 .. positions-1,
// actual angles a_i = c_i + turntable error, the error drawn per axis as
// turntable_error_arcsec * N(0, 1) from CounterRng(seed, Stream::Turntable,
// run.index, i) (normal() twice: x then y). The true pixel position is
// Camera::project(a_i), so the plate scale is that of the field. The PSF is
// the scenario's PSF (scene::build_psf) at the run's nominal field point
// ((field_x_deg, field_y_deg), or tilt_deg * (cos d, sin d), the turntable tilt) for every position: over the
// ~0.03 deg travel and the sub-pixel start offsets the field PSF of
// docs/physics.md section 5 changes by under 0.002 px (at 8 deg), far below the
// noise, and one PSF per run keeps the pixel integration separable.
// Noise: frame f of position i of run r is detector frame index
//   r.index * positions * frames_per_position + i * frames_per_position + f,
// so every frame of every run has its own noise while fixed patterns (PRNU,
// DSNU) are the sensor's, shared by all runs.
//
// Frames on disk: a CSV with one row per frame and the columns
//   position   integer, the turntable position index (rows of one position are averaged)
//   frame      integer, frame index within the position (informative)
//   angle_x_deg, angle_y_deg   turntable field angles of that frame (deg): the
//              truth the errors are measured against (for a simulated run the
//              actual angles, for a lab run the commanded ones)
//   file       frame file (FITS, PNG, TIFF, EXR), relative to the CSV's folder
//   origin_x, origin_y   optional: full-frame position of the file's pixel (0, 0);
//              without them the file's own origin (FITS XORIGIN, EXR data window; 0 for PNG/TIFF)
// All frames of a run must have the same size.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "starsim/analysis/centroid.h"
#include "starsim/analysis/microstep_data.h"
#include "starsim/core/image.h"
#include "starsim/experiments/microstep_scenario.h"

namespace starsim::experiments {

// Turntable field angles of one position.
struct TurntablePosition {
  double commanded_x_deg = 0, commanded_y_deg = 0;
  double actual_x_deg = 0, actual_y_deg = 0;
};

struct FieldPoint {
  double x_deg = 0, y_deg = 0;
};
// Where the run's PSF is evaluated: its start field point (run_start_deg).
FieldPoint run_field_point(const RunSpec& run);
// The PSF every frame of the run is rendered with (the base PSF at the run's
// field point, its Gaussian sigma replaced by run.psf_sigma_px when given).
optics::PsfPtr run_psf_model(const MicrostepScenario& s, const RunSpec& run);

// Commanded and actual angles of every position of a run (the geometry above).
std::vector<TurntablePosition> trajectory(const MicrostepScenario& s, const RunSpec& run);

// Full-frame window of the run's frames: window_px square centred on the
// middle of the true trajectory, shifted inside the frame.
Window run_window(const MicrostepScenario& s, const std::vector<TurntablePosition>& traj);

struct PositionRecord {
  int position = 0;
  double angle_x_deg = 0, angle_y_deg = 0;  // truth angles (actual, or as given on disk)
  double true_x = 0, true_y = 0;            // Camera::project(angles), px
  double mean_x = 0, mean_y = 0;            // mean centroid of the good frames, px
  double stderr_x = 0, stderr_y = 0;        // sample std / sqrt(n) (0 if n = 1), px
  double flux = 0;                          // mean centroid flux (DN above threshold, ...)
  int frames_ok = 0, frames_failed = 0;
};

struct MeasuredRun {
  RunSpec spec;
  std::string source;  // "simulated" or the CSV path
  std::vector<PositionRecord> positions;
  double step_x_px = 0, step_y_px = 0;  // mean true step along x / y, px
  int saturated_frames = 0;             // frames with a saturated pixel in the ROI
  // The run along one axis for analysis::analyse (truth, std_error, across).
  analysis::AxisRun axis_run(analysis::Axis a) const;
};

// Measures frames: the scenario's centroider, threshold rule and ROI.
class FrameMeasurer {
 public:
  explicit FrameMeasurer(const MicrostepScenario& s);
  // Centroid of the star in `img` (a frame or window; full-frame coordinates).
  analysis::Centroid measure(const ImageF& img) const;

 private:
  CentroidSettings settings_;
  std::unique_ptr<analysis::Centroider> fixed_;  // null for ThresholdRule::KSigma
};

// Called once per measured turntable position (from any thread).
using PositionTick = std::function<void()>;

// Renders the run's frames in memory and measures them.
MeasuredRun simulate_run(const MicrostepScenario& s, const RunSpec& run, const PositionTick& tick = {});

// Fraction of the star's flux that its rendered window holds at the run's
// first position (the run window and render.max_radius_px both cut it).
double run_flux_kept(const MicrostepScenario& s, const RunSpec& run);

// The frames of one position as the simulator renders them (frames_per_position
// images on run_window), for writing to disk and for tests.
std::vector<ImageF> render_position(const MicrostepScenario& s, const RunSpec& run,
                                    const std::vector<TurntablePosition>& traj, int position);

// Writes the run's frames (format "fits", "png" or "exr") and "angles.csv"
// (the columns above, actual angles) into `folder`, atomically (io::OutputDir).
// Returns the CSV's path.
std::filesystem::path write_run_frames(const MicrostepScenario& s, const RunSpec& run,
                                       const std::filesystem::path& folder, const std::string& format);

// Measures frames listed in a CSV (format above). InputError naming the file
// and line on a missing column or file, an unreadable frame, frames of
// different sizes, or fewer than 3 positions.
MeasuredRun measure_run_from_disk(const MicrostepScenario& s, const RunSpec& run,
                                  const std::filesystem::path& csv);

// run.frames_csv empty: simulate_run, else measure_run_from_disk.
MeasuredRun measure_run(const MicrostepScenario& s, const RunSpec& run, const PositionTick& tick = {});

}  // namespace starsim::experiments
