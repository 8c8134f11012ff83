// starsim command line: a thin layer over the drivers in sim/render and
// sim/experiments.
//
// Exit codes: 0 success; 3 a regression (starsim regress); 2 bad input or command line (one line
// "starsim: error: ..." on stderr, nothing written); 1 an output could not
// be written (disk full, file-size limit, permissions) or an internal error;
// 128 + N when stopped by signal N (SIGINT 130, SIGTERM 143, SIGHUP 129),
// after the run's partial output has been removed.
// stderr: warnings ("starsim: warning: ..."), progress with rate and ETA when
// it is a terminal, timings with -v; -q keeps only errors and warnings.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <algorithm>
#include <csignal>
#include <filesystem>
#include <functional>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "commands.h"
#include "starsim/core/error.h"
#include "starsim/core/parallel.h"
#include "starsim/attitude/attitude_mc.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/experiments/compensate.h"
#include "starsim/experiments/extract_run.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/render/render_job.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/scenario.h"
#include "starsim/core/memory_hook.h"
#include "starsim/starmap/starmap.h"
#include "starsim/study/fieldgrid.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace {

// What an interrupted run leaves, for the signal thread's line (set once,
// before any work starts).
std::atomic<const char*> g_interrupted_leaves = "the run's partial output was removed";

// SIGINT/SIGTERM/SIGHUP are blocked in every thread and taken by one thread
// with sigwait(): it removes the staging folders of the running outputs,
// prints one line and exits 128 + N. (No work in a signal handler.)
void start_signal_thread() {
  static sigset_t set;
  sigemptyset(&set);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&set, s);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before TBB starts its workers: they inherit it
  std::thread([] {
    int sig = 0;
    if (sigwait(&set, &sig) != 0) return;
    starsim::io::abandon_all_outputs();
    const char* name = sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
    // On a terminal, the progress line is cleared first; a log gets exactly one line.
    std::fprintf(stderr, "%sstarsim: interrupted by %s: %s\n", ::isatty(2) == 1 ? "\r\033[K" : "", name,
                 g_interrupted_leaves.load());
    std::_Exit(128 + sig);
  }).detach();
  // A file-size limit (ulimit -f) must make write() fail with EFBIG, which the
  // writers report, instead of killing the process with a half-written file.
  std::signal(SIGXFSZ, SIG_IGN);
}

// Progress on stderr when it is a terminal: "frames 12/200 (6%) 3.1/s ETA 1:02".
class Console {
 public:
  Console(bool quiet, bool verbose) : quiet_(quiet), verbose_(verbose), tty_(::isatty(2) == 1) {}

  starsim::Monitor monitor(const std::string& command) {
    starsim::Monitor m;
    m.on_warning = [this](const std::string& line) { print("starsim: warning: " + line); };
    if (verbose_) m.on_note = [this, command](const std::string& line) { print("starsim " + command + ": " + line); };
    if (tty_ && !quiet_)
      m.on_progress = [this, command](std::string_view stage, std::uint64_t done, std::uint64_t total) {
        progress(command, stage, done, total);
      };
    return m;
  }

  void print(const std::string& line) {
    std::lock_guard<std::mutex> g(mutex_);
    clear_line();
    std::cerr << line << "\n";
  }
  void finish() {
    std::lock_guard<std::mutex> g(mutex_);
    clear_line();
  }
  bool quiet() const { return quiet_; }
  bool verbose() const { return verbose_; }

 private:
  void clear_line() {
    if (shown_) std::cerr << "\r\033[K" << std::flush;
    shown_ = false;
  }
  void progress(const std::string& command, std::string_view stage, std::uint64_t done, std::uint64_t total) {
    using clock = std::chrono::steady_clock;
    std::lock_guard<std::mutex> g(mutex_);
    const auto now = clock::now();
    if (done == 0 || stage != stage_) {
      stage_ = stage;
      start_ = now;
    }
    if (done != total && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double t = std::chrono::duration<double>(now - start_).count();
    const std::string line = starsim::progress_line("starsim " + command, stage, done, total, t);
    std::cerr << "\r\033[K" << line << std::flush;
    shown_ = true;
  }

  bool quiet_, verbose_, tty_;
  std::mutex mutex_;
  bool shown_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point start_{}, last_{};
};

// Whether a render or starmap run writes EXR, so loads the image plugin
// (OpenImageIO): --format; else the scenario's [output] formats, peeked at
// here (any output.* override, or a file that does not parse, counts as yes:
// the real parse reports its errors).
bool writes_exr(const std::optional<std::string>& formats, const std::string& path, const std::string& embedded,
                const std::vector<std::string>& sets, const std::vector<std::string>& unsets) {
  if (formats) return formats->find("exr") != std::string::npos;
  for (const auto& k : sets)
    if (k.rfind("output.", 0) == 0) return true;
  for (const auto& k : unsets)
    if (k.rfind("output", 0) == 0) return true;
  try {
    const toml::table t = toml::parse(path.empty() ? embedded : starsim::scene::read_scenario_text(path));
    const toml::array* f = t["output"]["formats"].as_array();
    if (!f) return true;  // the default formats include exr
    for (const auto& e : *f)
      if (e.value_or(std::string()) == "exr") return true;
    return false;
  } catch (...) {
    return true;
  }
}

// One line: CLI11's messages can span lines.
std::string one_line(std::string s) {
  for (auto& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  start_signal_thread();

  CLI::App app{"starsim: physics-based star image simulator for star-sensor engineering"};
  app.set_version_flag("--version", std::string("starsim ") + STARSIM_VERSION);
  app.require_subcommand(1);

  int threads = 0;
  std::string threads_text;  // checked by starsim::parse_thread_count, as pystarsim's threads=
  bool quiet = false, verbose = false;
  auto common = [&](CLI::App* a) {
    a->add_option("--threads", threads_text, "worker threads 0..1024 (0 = all cores); results do not depend on it");
    a->add_flag("-q,--quiet", quiet, "only errors and warnings on stderr, nothing on stdout");
    a->add_flag("-v,--verbose", verbose, "timings on stderr");
  };
  common(&app);

  // render
  auto* render = app.add_subcommand("render", "render synthetic frames from a scenario");
  std::string scenario_path, out_dir;
  // The commands' options for scenario keys (--frames, --seed, --format,
  // --attitudes): declared once in scene::key_options(), each an override.
  std::map<std::string, std::optional<std::string>> key_values;  // "command --name" -> value
  auto key_option_flags = [&](CLI::App* a) {
    for (const auto& o : starsim::scene::key_options())
      if (a->get_name() == o.command)
        a->add_option(std::string("--") + o.name, key_values[a->get_name() + " --" + o.name],
                      std::string(o.help) + " (the same as --set " + o.key + (o.list ? "=[...]" : "=...") + ")");
  };
  bool force = false, print_default = false;
  std::vector<std::string> sets, unsets;
  auto set_option = [&](CLI::App* a) {
    a->add_option("--unset", unsets,
                  "remove a key the scenario file sets, before the --set overrides (e.g. --unset microstep.electrons "
                  "--set microstep.peak_full_scale=2); repeatable")
        ->take_all();
    a->add_option("--set", sets,
                  "override a scenario key, validated like the file: KEY=VALUE (a TOML value; a bare word is a "
                  "string), e.g. --set psf.sigma_px=1.2 --set 'microstep.run[name=edge_x].tilt_deg=7'; repeatable")
        ->take_all();
  };
  render->add_option("scenario", scenario_path, "scenario TOML file (default: the embedded default scenario)");
  render->add_option("--out", out_dir, "output folder (replaced as a whole by the new run)");
  key_option_flags(render);
  render->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  render->add_flag("--print-default", print_default, "print the embedded default scenario and exit");
  set_option(render);
  common(render);

  // microstep
  auto* micro = app.add_subcommand("microstep", "run turntable micro-step experiments and their report");
  std::string micro_scenario, micro_out;
  micro->add_option("scenario", micro_scenario,
                    "scenario TOML with a [microstep] section (default: the embedded seed reproduction)");
  micro->add_option("--out", micro_out, "output folder (replaced as a whole by the new run)");
  micro->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  micro->add_flag("--print-default", print_default, "print the embedded paper scenario and exit");
  std::string micro_frames;
  micro->add_option("--frames", micro_frames,
                    "also write every simulated run's frames (fits, png or exr) as frames_csv input: "
                    "frames/RUN/angles.csv and the images");
  set_option(micro);
  common(micro);

  // fieldgrid
  auto* grid = app.add_subcommand("fieldgrid", "micro-step runs over a grid of field points: compensation policies "
                                               "across the field of view, heat maps");
  std::string grid_scenario, grid_out;
  grid->add_option("scenario", grid_scenario,
                   "scenario TOML with a [fieldgrid] section (default: the embedded wide-field lens, "
                   "scenarios/fov/widefield.toml)");
  grid->add_option("--out", grid_out, "output folder (replaced as a whole by the new run)");
  grid->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  grid->add_flag("--print-default", print_default, "print the embedded wide-field scenario and exit");
  set_option(grid);
  common(grid);

  // starmap
  auto* smap = app.add_subcommand("starmap", "star maps of the real sky: a catalogue at an attitude, motion smear, "
                                             "FITS WCS, truth, quick-looks, ds9 regions");
  std::string smap_scenario, smap_out;
  bool smap_random = false;
  smap->add_option("scenario", smap_scenario,
                   "scenario TOML with [sky] and [attitude] sections (default: the embedded Orion map, "
                   "scenarios/starmap/orion.toml)");
  smap->add_option("--out", smap_out, "output folder (replaced as a whole by the new run)");
  key_option_flags(smap);
  smap->add_flag("--random", smap_random, "every frame at a random attitude, seeded (the same as --set attitude.random=true)");
  smap->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  smap->add_flag("--print-default", print_default, "print the embedded star-map scenario and exit");
  set_option(smap);
  common(smap);

  // attitude
  auto* att = app.add_subcommand("attitude", "attitude error before and after each compensation model: a Monte Carlo "
                                             "of star maps, extraction, identification, attitude");
  std::string att_scenario, att_out;
  att->add_option("scenario", att_scenario,
                  "scenario TOML with [sky], [montecarlo] and the micro-step calibration sections (default: the "
                  "embedded seed sensor, scenarios/attitude/seed_sensor_bsc.toml)");
  att->add_option("--out", att_out, "output folder (replaced as a whole by the new run)");
  key_option_flags(att);
  att->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  att->add_flag("--print-default", print_default, "print the embedded Monte Carlo scenario and exit");
  set_option(att);
  common(att);

  // calibrate
  auto* cal = app.add_subcommand("calibrate", "fit a micro-step scenario's unknown parameters to measured figures or "
                                               "curves (NLopt: a global method, then a local one)");
  std::string cal_file, cal_out;
  cal->add_option("calibration", cal_file, "calibration TOML with [calibrate], its parameters and targets "
                                           "(scenarios/calibrate/)")->required();
  cal->add_option("--out", cal_out, "output folder (replaced as a whole by the new run)");
  cal->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  set_option(cal);
  common(cal);

  // sweep
  auto* sweep = app.add_subcommand("sweep", "sweep error sources: one micro-step experiment per point, collected");
  std::string sweep_file, sweep_out;
  bool resume = false;
  sweep->add_option("sweep", sweep_file, "sweep TOML file with a [sweep] section (scenarios/sweeps/)")->required();
  sweep->add_option("--out", sweep_out, "output folder (replaced as a whole when the sweep finishes)");
  sweep->add_flag("--resume", resume, "finish an interrupted sweep from its checkpoints");
  sweep->add_flag("--force", force,
                  "replace a non-empty --out folder that is not a starsim run, and discard old checkpoints");
  starsim::cli::ScaleOut scale;
  auto scale_options = [&](CLI::App* a) {
    a->add_option("--shard", scale.shard,
                  "run only shard K of N (K/N, 1-based) of the tasks, committing each into --out DIR; "
                  "`starsim merge` then reduces the shards");
    a->add_option("--slurm", scale.slurm,
                  "write a Slurm job array (array.sbatch, merge.sbatch, submit.sh) into this folder on shared storage");
    a->add_option("--shards", scale.shards, "--slurm: array tasks (default: min(tasks, 100), below MaxArraySize)")
        ->check(CLI::Range(1, 1000000));
    a->add_option("--throttle", scale.throttle, "--slurm: at most this many array tasks at once (the % of --array)")
        ->check(CLI::Range(1, 1000000));
    a->add_option("--sbatch", scale.sbatch,
                  "--slurm: an sbatch option for both jobs, e.g. --sbatch=--partition=long --sbatch=--time=2:00:00; "
                  "repeatable");
  };
  scale_options(sweep);
  set_option(sweep);
  common(sweep);

  // regress
  auto* regress = app.add_subcommand(
      "regress", "rerun regression studies and compare with their baselines (exit 3 on a regression)");
  std::vector<std::string> regress_files;
  std::string junit;
  bool update = false;
  regress->add_option("baselines", regress_files,
                      "regression studies (STUDY.toml or STUDY.baseline.toml; default: scenarios/regress/*.toml)");
  regress->add_flag("--update", update, "rewrite the baselines from the current code and print every changed number");
  regress->add_option("--junit", junit, "also write the results as JUnit XML to this file");
  std::string regress_out;
  regress->add_option("--out", regress_out, "--shard: the shard's folder");
  regress->add_flag("--resume", resume, "--shard: finish the shard from its committed tasks");
  regress->add_flag("--force", force, "--shard, --slurm: discard shard folders of another job");
  scale_options(regress);
  set_option(regress);
  common(regress);

  // merge
  auto* merge = app.add_subcommand("merge", "reduce the shards of a sweep or regress job into the local run's result");
  std::vector<std::string> merge_dirs;
  std::string merge_out;
  merge->add_option("shards", merge_dirs, "shard folders, or folders holding them (a --slurm WORK folder)")->required();
  merge->add_option("--out", merge_out, "a sweep's result folder (replaced as a whole)");
  merge->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  merge->add_option("--junit", junit, "regress shards: also write the results as JUnit XML to this file");
  merge->add_flag("--update", update, "regress shards: rewrite the baselines and print every changed number");
  common(merge);

  // compensate
  auto* comp = app.add_subcommand("compensate", "apply a fitted compensation model to a centroid table");
  std::string model_path, centroids_path, comp_out;
  comp->add_option("model", model_path, "model JSON written by `starsim microstep`")->required();
  comp->add_option("centroids", centroids_path, "CSV with x and y columns (0-based pixels)")->required();
  comp->add_option("--out", comp_out, "output CSV (default: standard output)");
  common(comp);

  // extract
  auto* ext = app.add_subcommand("extract", "extract sources from frames (starsim's or a camera's): background mesh, "
                                            "deblending, centroids with uncertainties, compensation");
  starsim::experiments::ExtractOptions xo;
  std::optional<double> x_k, x_thr, x_fwhm, x_gain, x_sat, x_mincont;
  std::optional<int> x_box, x_fbox, x_minarea, x_maxarea, x_nthresh, x_margin;
  ext->add_option("frames", xo.frames, "frame files: .fits .fit .fts .fz .png .exr .tif .tiff")->required();
  ext->add_option("--out", xo.out_dir, "output folder (replaced as a whole by the new run)");
  ext->add_flag("--force", force, "replace a non-empty --out folder that is not a starsim run");
  ext->add_option("--centroider", xo.centroider_text,
                  "threshold_cog, cog, squared_cog, windowed_cog, gauss_fit (default), or a JSON file of the "
                  "centroider form (see starsim microstep's models)");
  ext->add_option("--model", xo.model_json,
                  "compensation model or correction set JSON (starsim microstep's models/): adds x_corrected, "
                  "y_corrected");
  ext->add_option("--k-sigma", x_k, "detection threshold in background rms (default 3)");
  ext->add_option("--threshold-dn", x_thr, "fixed detection threshold in DN above the local background instead");
  ext->add_option("--filter-fwhm", x_fwhm, "Gaussian detection filter FWHM in px, 0 = none (default 2)");
  ext->add_option("--box", x_box, "background mesh box in px (default 64)");
  ext->add_option("--filter-boxes", x_fbox, "median filter over the mesh in boxes, odd (default 3)");
  ext->add_option("--min-area", x_minarea, "smallest source in px (default 5)");
  ext->add_option("--max-area", x_maxarea, "largest blob in px, 0 = no limit (default 0)");
  ext->add_option("--deblend-nthresh", x_nthresh, "deblending levels, 1 = no deblending (default 32)");
  ext->add_option("--deblend-mincont", x_mincont, "deblending contrast (default 0.005)");
  ext->add_option("--roi-margin", x_margin, "centroid ROI: the source's box grown by this many px (default 2)");
  ext->add_option("--gain", x_gain, "conversion gain in e-/DN (default: the frame's GAIN)");
  ext->add_option("--saturation", x_sat, "saturation level in DN (default: the frame's SATURATE)");
  common(ext);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string msg = one_line(e.what());
    const std::string first = argc > 1 ? argv[1] : "";
    if (!first.empty() && first[0] != '-' && first != "render" && first != "microstep" && first != "sweep" &&
        first != "regress" && first != "merge" && first != "compensate" && first != "fieldgrid" &&
        first != "starmap" && first != "extract" && first != "attitude" && first != "calibrate")
      msg = "unknown command '" + first +
            "' (commands: render, microstep, fieldgrid, starmap, extract, attitude, calibrate, sweep, regress, merge, "
            "compensate)";  // e.g. "starsim rendr"
    std::cerr << "starsim: error: " << msg << " (starsim --help)\n";
    return 2;
  }

  starsim::io::set_recorded_command_line(starsim::io::result_changing_arguments(argc, argv));
  try {
    if (!threads_text.empty()) threads = starsim::parse_thread_count(threads_text, "--threads " + threads_text);
    if (*micro && !micro_frames.empty())
      starsim::experiments::check_frames_format(micro_frames, "--frames " + micro_frames);
  } catch (const starsim::InputError& e) {
    std::cerr << "starsim: error: " << one_line(e.what()) << "\n";
    return 2;
  }
  Console console(quiet, verbose);
  auto out = [&](const std::string& text) {
    if (!quiet) std::cout << text << std::flush;
  };
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  std::size_t(threads));
  starsim::cli::Console cli;
  cli.monitor = [&](const std::string& command) { return console.monitor(command); };
  cli.finish = [&] { console.finish(); };
  cli.out = out;
  cli.verbose = verbose;
  if (!scale.shard.empty()) g_interrupted_leaves = "the shard's committed tasks are kept (--resume finishes it)";
  else if (*sweep && scale.slurm.empty())
    g_interrupted_leaves = "the finished tasks are kept (the same command with --resume finishes the sweep)";
  scale.threads = threads;
  scale.force = force;
  scale.resume = resume;
  try {
    if (smap_random) sets.push_back("attitude.random=true");
    starsim::cli::OverrideArgs override_args{unsets, sets};
    std::vector<starsim::scene::Override> overrides = override_args.parsed();
    // The commands' own options for scenario keys, after --set (they win).
    for (const auto& o : starsim::scene::key_options()) {
      const auto& v = key_values[std::string(o.command) + " --" + o.name];
      if (v && app.got_subcommand(o.command))
        overrides.push_back(starsim::scene::key_option_override(o, *v, std::string("--") + o.name + " " + *v));
    }
    // Commands that write EXR frames load the image plugin before their first
    // memory check (its libraries count against RLIMIT_AS), not before: input
    // refused earlier never pays for the load. PNG and FITS need no plugin.
    if ((*render && !print_default &&
         writes_exr(key_values["render --format"], scenario_path, starsim::scene::default_scenario_text(), sets, unsets)) ||
        (*smap && !print_default &&
         writes_exr(key_values["starmap --format"], smap_scenario, starsim::starmap::default_starmap_scenario_text(), sets, unsets)) ||
        (*micro && micro_frames == "exr"))
      starsim::set_before_memory_check([] { starsim::io::preload_image_plugin(); });
    if (*render) {
      if (print_default) {
        std::cout << starsim::scene::default_scenario_text();
        return 0;
      }
      if (out_dir.empty()) throw starsim::InputError("render: --out FOLDER is required");
      starsim::render::RenderOptions opt;
      opt.out_dir = out_dir;
      opt.force = force;
      opt.monitor = console.monitor("render");
      const auto scn = scenario_path.empty() ? starsim::scene::default_scenario(overrides)
                                             : starsim::scene::load_scenario(scenario_path, overrides);
      const std::string summary = starsim::render::run_render(scn, opt);
      console.finish();
      out(summary);
    }
    if (*micro) {
      if (print_default) {
        std::cout << starsim::experiments::default_microstep_scenario_text();
        return 0;
      }
      if (micro_out.empty()) throw starsim::InputError("microstep: --out FOLDER is required");
      const auto scn = micro_scenario.empty() ? starsim::experiments::default_microstep_scenario(overrides)
                                              : starsim::experiments::load_microstep_scenario(micro_scenario, overrides);
      starsim::experiments::MicrostepOptions opt;
      opt.force = force;
      opt.monitor = console.monitor("microstep");
      opt.frames_format = micro_frames;
      const std::string report = starsim::experiments::run_microstep(scn, micro_out, opt);
      console.finish();
      out(report);
    }
    if (*grid) {
      if (print_default) {
        std::cout << starsim::study::default_fieldgrid_scenario_text();
        return 0;
      }
      if (grid_out.empty()) throw starsim::InputError("fieldgrid: --out FOLDER is required");
      const auto scn = grid_scenario.empty() ? starsim::study::default_fieldgrid_scenario(overrides)
                                             : starsim::study::load_fieldgrid_scenario(grid_scenario, overrides);
      starsim::study::FieldGridOptions opt;
      opt.force = force;
      opt.monitor = console.monitor("fieldgrid");
      const std::string summary = starsim::study::run_fieldgrid(scn, grid_out, opt);
      console.finish();
      out(summary);
    }
    if (*smap) {
      if (print_default) {
        std::cout << starsim::starmap::default_starmap_scenario_text();
        return 0;
      }
      if (smap_out.empty()) throw starsim::InputError("starmap: --out FOLDER is required");
      starsim::starmap::StarmapOptions opt;
      opt.out_dir = smap_out;
      opt.force = force;
      opt.monitor = console.monitor("starmap");
      const auto scn = smap_scenario.empty() ? starsim::starmap::default_starmap_scenario(overrides)
                                             : starsim::starmap::load_starmap_scenario(smap_scenario, overrides);
      const std::string summary = starsim::starmap::run_starmap(scn, opt);
      console.finish();
      out(summary);
    }
    if (*att) {
      if (print_default) {
        std::cout << starsim::attitude::default_attitude_mc_scenario_text();
        return 0;
      }
      if (att_out.empty()) throw starsim::InputError("attitude: --out FOLDER is required");
      starsim::attitude::AttitudeMcOptions opt;
      opt.out_dir = att_out;
      opt.force = force;
      opt.monitor = console.monitor("attitude");
      const auto scn = att_scenario.empty() ? starsim::attitude::default_attitude_mc_scenario(overrides)
                                            : starsim::attitude::load_attitude_mc_scenario(att_scenario, overrides);
      const std::string summary = starsim::attitude::run_attitude_mc(scn, opt);
      console.finish();
      out(summary);
    }
    if (*cal) {
      if (cal_out.empty()) throw starsim::InputError("calibrate: --out FOLDER is required");
      const auto spec = starsim::calibrate::load_calibration(cal_file, overrides);
      starsim::calibrate::CalibrateOptions opt;
      opt.force = force;
      opt.monitor = console.monitor("calibrate");
      const std::string report = starsim::calibrate::run_calibrate(spec, cal_out, opt);
      console.finish();
      out(report);
    }
    if (*sweep && scale.active()) return starsim::cli::sweep_scale_out(sweep_file, override_args, sweep_out, scale, cli);
    if (*sweep) {
      if (sweep_out.empty()) throw starsim::InputError("sweep: --out FOLDER is required");
      starsim::cli::check_scale_out_options(scale);
      const auto plan = starsim::study::plan_sweep(starsim::study::load_sweep(sweep_file, overrides));
      starsim::study::SweepOptions opt;
      opt.force = force;
      opt.resume = resume;
      opt.monitor = console.monitor("sweep");
      const auto outcome = starsim::study::run_sweep(plan, sweep_out, opt);
      console.finish();
      out(outcome.summary);
    }
    if (*regress && scale.active())
      return starsim::cli::regress_scale_out(regress_files, override_args, regress_out, update, junit, scale, cli);
    if (*regress) {
      if (!regress_out.empty() || resume || force || scale.shards || scale.throttle || !scale.sbatch.empty())
        throw starsim::InputError("regress: --out, --resume, --force, --shards, --throttle and --sbatch go with "
                                  "--shard K/N or --slurm WORK");
      return starsim::cli::run_regress(regress_files, override_args, update, junit, cli);
    }
    if (*merge) return starsim::cli::merge(merge_dirs, merge_out, force, junit, update, cli);
    if (*ext) {
      auto& xp = xo.params;
      if (!xo.centroider_text.empty()) xp.centroider = starsim::experiments::parse_centroider_option(xo.centroider_text);
      else xp.centroider = starsim::experiments::parse_centroider_option("gauss_fit");
      if (x_k && x_thr) throw starsim::InputError("extract: give --k-sigma or --threshold-dn, not both");
      if (x_k) xp.k_sigma = *x_k;
      if (x_thr) {
        xp.threshold_mode = starsim::analysis::ThresholdMode::Fixed;
        xp.threshold_dn = *x_thr;
      }
      if (x_fwhm) xp.filter_fwhm_px = *x_fwhm;
      if (x_box) xp.background.box_px = *x_box;
      if (x_fbox) xp.background.filter_boxes = *x_fbox;
      if (x_minarea) xp.min_area_px = *x_minarea;
      if (x_maxarea) xp.max_area_px = *x_maxarea;
      if (x_nthresh) xp.deblend.nthresh = *x_nthresh;
      if (x_mincont) xp.deblend.min_cont = *x_mincont;
      if (x_margin) xp.roi_margin_px = *x_margin;
      if (x_gain) xp.gain_e_per_dn = *x_gain, xo.gain_given = true;
      if (x_sat) xp.saturation_dn = *x_sat, xo.saturation_given = true;
      xo.force = force;
      xo.monitor = console.monitor("extract");
      const std::string summary = starsim::experiments::run_extract(xo);
      console.finish();
      out(summary);
    }
    if (*comp) {
      const std::string text = starsim::experiments::run_compensate(model_path, centroids_path, comp_out);
      if (comp_out.empty()) std::cout << text;  // the table itself: printed even with -q
      else out(text);
    }
  } catch (const starsim::InputError& e) {
    console.finish();
    std::cerr << "starsim: error: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const starsim::OutputError& e) {
    console.finish();
    std::cerr << "starsim: error: " << one_line(e.what()) << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    console.finish();
    std::cerr << "starsim: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    console.finish();
    std::cerr << "starsim: internal error: " << one_line(e.what()) << "\n";
    return 1;
  }
  return 0;
}
