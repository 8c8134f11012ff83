#pragma once
// The `starsim render` driver: renders every frame of a scenario and writes
// frames (EXR/PNG/FITS), the truth table (CSV, JSON) and the scenario into an
// output folder, atomically (nothing is left behind after an error).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/scene/scenario.h"

namespace starsim::render {

struct RenderOptions {
  std::string out_dir;
  std::optional<int> frames;             // overrides scene.frames
  std::optional<std::uint64_t> seed;     // overrides scene.seed
  std::vector<std::string> formats;      // empty: the scenario's [output] formats
  bool force = false;                    // replace a non-empty folder that is not a starsim run
  Monitor monitor;                       // warnings (stars not fully rendered) and progress per frame
};

// Runs the job; returns a short human-readable summary. InputError on bad
// input, OutputError when a file cannot be written (io/output_dir.h). The
// output folder is replaced as a whole (io::OutputDir); files hold no clock
// time, so the same inputs give byte-identical folders.
std::string run_render(const scene::Scenario& scenario, const RenderOptions& options);

}  // namespace starsim::render
