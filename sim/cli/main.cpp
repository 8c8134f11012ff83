// starsim command line: a thin layer over the drivers in sim/render and
// sim/experiments. Exit codes: 0 success, 2 bad input (one-line message on
// stderr, nothing written), 1 internal error.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "starsim/core/error.h"
#include "starsim/experiments/compensate.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/render/render_job.h"
#include "starsim/scene/scenario.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace {

std::vector<std::string> split_formats(const std::string& s) {
  std::vector<std::string> out;
  std::size_t b = 0;
  while (b <= s.size()) {
    const std::size_t e = s.find(',', b);
    const std::string f = s.substr(b, e == std::string::npos ? std::string::npos : e - b);
    if (!f.empty()) out.push_back(f);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

starsim::scene::Scenario load(const std::string& path) {
  return path.empty() ? starsim::scene::default_scenario() : starsim::scene::load_scenario(path);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"starsim: physics-based star image simulator for star-sensor engineering"};
  app.set_version_flag("--version", std::string("starsim ") + STARSIM_VERSION);
  app.require_subcommand(1);

  int threads = 0;
  app.add_option("--threads", threads, "worker threads (0 = all cores); results do not depend on it")
      ->check(CLI::Range(0, 1024));

  // render
  auto* render = app.add_subcommand("render", "render synthetic frames from a scenario");
  std::string scenario_path, out_dir, formats;
  std::optional<int> frames;
  std::optional<std::uint64_t> seed;
  render->add_option("scenario", scenario_path, "scenario TOML file (default: the embedded default scenario)");
  render->add_option("--out", out_dir, "output folder")->required();
  render->add_option("--frames", frames, "number of frames (overrides scene.frames)")->check(CLI::Range(1, 1000000));
  render->add_option("--seed", seed, "random seed (overrides scene.seed)");
  render->add_option("--format", formats, "comma-separated subset of exr,png,fits (default: all three)");
  render->add_option("--threads", threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));

  // microstep
  auto* micro = app.add_subcommand("microstep", "run turntable micro-step experiments and their report");
  std::string micro_scenario, micro_out;
  micro->add_option("scenario", micro_scenario,
                    "scenario TOML with a [microstep] section (default: the embedded seed reproduction)");
  micro->add_option("--out", micro_out, "output folder")->required();
  micro->add_option("--threads", threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));

  // compensate
  auto* comp = app.add_subcommand("compensate", "apply a fitted compensation model to a centroid table");
  std::string model_path, centroids_path, comp_out;
  comp->add_option("model", model_path, "model JSON written by `starsim microstep`")->required();
  comp->add_option("centroids", centroids_path, "CSV with x and y columns (0-based pixels)")->required();
  comp->add_option("--out", comp_out, "output CSV (default: standard output)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }

  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  std::size_t(threads));
  try {
    if (*render) {
      starsim::render::RenderOptions opt;
      opt.out_dir = out_dir;
      opt.frames = frames;
      opt.seed = seed;
      if (!formats.empty()) opt.formats = split_formats(formats);
      auto scn = load(scenario_path);
      const auto summary = starsim::render::run_render(scn, opt);
      std::cout << summary;
    }
    if (*micro) {
      const auto scn = micro_scenario.empty() ? starsim::experiments::default_microstep_scenario()
                                              : starsim::experiments::load_microstep_scenario(micro_scenario);
      std::cout << starsim::experiments::run_microstep(scn, micro_out);
    }
    if (*comp) std::cout << starsim::experiments::run_compensate(model_path, centroids_path, comp_out);
  } catch (const starsim::InputError& e) {
    std::cerr << "starsim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "starsim: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
