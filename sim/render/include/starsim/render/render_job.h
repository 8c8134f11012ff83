#pragma once
// The `starsim render` driver: renders every frame of a scenario and writes
// frames (EXR/PNG/FITS), the truth table (CSV, JSON) and the scenario into an
// output folder, atomically (nothing is left behind after an error).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/io/truth.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

namespace starsim::render {

struct RenderOptions {
  std::string out_dir;
  // Frames, seed and formats are the scenario's (scene.frames, scene.seed,
  // output.formats): a front end's --frames/--seed/--format are overrides of
  // those keys, so the recorded scenario reproduces the run.
  bool force = false;                    // replace a non-empty folder that is not a starsim run
  Monitor monitor;                       // warnings (stars not fully rendered) and progress per frame
};

// The render job in the experiment form (core/experiment.h): one task per
// frame, labelled "frame_NNNN"; run(f) is the noisy DN frame f (pure: the
// counter-based RNG is keyed by frame); reduce() gives the truth rows of every
// frame. run_render streams each frame to its files as it is committed.
class RenderExperiment {
 public:
  using TaskResult = ImageF;
  using Results = std::vector<io::TruthRow>;
  RenderExperiment(const Scene& scene, int frames, std::uint64_t seed);
  std::vector<std::string> plan() const;
  ImageF run(std::size_t frame) const;
  std::vector<io::TruthRow> reduce(std::vector<ImageF> frames) const;
  // PRNU / DSNU of the seed on the full frame, computed once for runs of
  // several frames; nullptr for one frame (then computed on the fly, band by band).
  const detector::FixedPattern* patterns() const { return patterns_ ? &*patterns_ : nullptr; }

 private:
  const Scene& scene_;
  int frames_;
  std::uint64_t seed_;
  std::optional<detector::FixedPattern> patterns_;
};

// "frame_0003" + suffix (".fits", "_quicklook.png", ...): the frame files of every driver.
std::string frame_file_name(int frame, const char* suffix);

// Runs the job; returns a short human-readable summary. InputError on bad
// input, OutputError when a file cannot be written (io/output_dir.h). The
// output folder is replaced as a whole (io::OutputDir); files hold no clock
// time, so the same inputs give byte-identical folders.
std::string run_render(const scene::Scenario& scenario, const RenderOptions& options);

}  // namespace starsim::render
