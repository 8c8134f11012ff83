#pragma once
// The `starsim render` driver: renders every frame of a scenario and writes
// frames (EXR/PNG/FITS), the truth table (CSV, JSON) and the scenario into an
// output folder, atomically (nothing is left behind after an error).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/scene/scenario.h"

namespace starsim::render {

struct RenderOptions {
  std::string out_dir;
  std::optional<int> frames;             // overrides scene.frames
  std::optional<std::uint64_t> seed;     // overrides scene.seed
  std::vector<std::string> formats;      // empty: the scenario's [output] formats
};

// Runs the job; returns a short human-readable summary. InputError on bad input.
std::string run_render(const scene::Scenario& scenario, const RenderOptions& options);

}  // namespace starsim::render
