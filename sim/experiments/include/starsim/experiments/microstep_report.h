#pragma once
// The micro-step report: the seed's Table 1 reproduced beside the seed's
// figures, the true position error of every method, the transfer study of the
// centre's formula, SVG plots like the seed's Fig. 4, 6 and 8, and the fitted
// models as JSON for `starsim compensate`. `starsim microstep` prints the
// Markdown this returns.
//
// Files written into out_dir (atomically: io::OutputDir, all or nothing):
// | file                          | content                                              |
// |-------------------------------|------------------------------------------------------|
// | report.md                     | the Markdown printed on the terminal                 |
// | report.json                   | everything below in one document                     |
// | table1.csv                    | Table 1, simulated and seed                          |
// | metrics.csv                   | every run x axis x method: both metrics              |
// | transfer.csv                  | evaluation runs: helps / hurts per metric            |
// | findings.csv                  | the findings (MicrostepResults::findings)            |
// | runs/RUN.csv                  | per position: angles, truth, mean centroid, std error, UX, dx, DX |
// | models/AXIS_METHOD.json       | each fitted model (analysis::to_json, with provenance) |
// | models/correction_METHOD.json | x and y position models as a correction set (compensate) |
// | plots/RUN_AXIS_*.svg          | DX vs UX with fits, residuals, position error vs UX, |
// |                               | DX and UX against the step index (PNG too for the    |
// |                               | Table 1 runs)                                        |
// | plots/table1_centre_edge.*    | 0 and 8 deg runs before / after (Figs. 6 and 8)      |
// | scenario.toml                 | the scenario text                                    |
#include <string>

#include <nlohmann/json.hpp>

#include "starsim/analysis/compensation_json.h"
#include "starsim/core/monitor.h"
#include "starsim/io/output_dir.h"
#include "starsim/experiments/microstep_study.h"

namespace starsim::experiments {

// Provenance stored in every model file: centroider settings and the scenario.
analysis::Provenance model_provenance(const MicrostepScenario& s);

// Writes every output file into `out` (not committed) and returns the Markdown report.
std::string write_microstep_files(const MicrostepResults& r, io::OutputDir& out);
// The same into a folder (io::OutputDir: replaced as a whole on success).
std::string write_microstep_report(const MicrostepResults& r, const std::string& out_dir, bool force = false);

struct MicrostepOptions {
  bool force = false;  // replace a non-empty folder that is not a starsim run
  Monitor monitor;     // warnings, progress per turntable position, timings (note)
  // Non-empty ("fits", "png", "exr"): also write every simulated run's frames
  // as frames_csv input, frames/RUN/angles.csv + images (write_run_frames).
  std::string frames_format;
};
// InputError "<label>: 'v' is not one of exr, png, fits" unless `v` is a
// frames format (MicrostepOptions::frames_format; every front end checks it here).
void check_frames_format(const std::string& v, const std::string& label);

// Locks out_dir, runs compute_microstep, writes the files, commits; returns
// microstep_summary() (what `starsim microstep` prints).
std::string run_microstep(const MicrostepScenario& s, const std::string& out_dir, const MicrostepOptions& options = {});

// The Markdown report alone (no files).
std::string microstep_markdown(const MicrostepResults& r);
// The part of it that fits on one screen: the header, Table 1 beside the
// seed's figures and the first key findings, pointing to report.md.
std::string microstep_summary(const MicrostepResults& r);

}  // namespace starsim::experiments
