// The commands that run one scenario through one driver: render, microstep,
// fieldgrid, starmap, attitude, calibrate (command.h).
#include <memory>

#include "command.h"
#include "starsim/attitude/attitude_mc.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/core/memory_hook.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/io/frames.h"
#include "starsim/render/render_job.h"
#include "starsim/scene/scenario.h"
#include "starsim/starmap/starmap.h"
#include "starsim/study/fieldgrid.h"

namespace starsim::cli {

namespace {

// Commands that write EXR frames load the image plugin before their first
// memory check (its libraries count against RLIMIT_AS), not before: input
// refused earlier never pays for the load. PNG and FITS need no plugin.
void preload_image_plugin_if(bool exr) {
  if (exr) set_before_memory_check([] { io::preload_image_plugin(); });
}

std::optional<std::string> key_value(const Common& c, const char* name) {
  const auto i = c.key_values.find(name);
  return i == c.key_values.end() ? std::nullopt : std::optional<std::string>(i->second);
}

// The command's result on stdout (unless -q), after its progress line.
int done(Common& c, const std::string& text) {
  c.console->finish();
  c.console->out(text);
  return 0;
}

constexpr unsigned kScenarioRun = Command::kOut | Command::kForce | Command::kPrintDefault | Command::kOverrides;

const Registrar render{{.name = "render",
                        .help = "render synthetic frames from a scenario",
                        .order = 10,
                        .takes = kScenarioRun,
                        .out_required = true,
                        .print_default_help = "print the embedded default scenario and exit",
                        .default_text = &scene::default_scenario_text,
                        .declare = [](CLI::App& a) {
                          auto path = std::make_shared<std::string>();
                          a.add_option("scenario", *path,
                                       "scenario TOML file (default: the embedded default scenario)");
                          return [path](Common& c) {
                            preload_image_plugin_if(writes_exr(key_value(c, "format"), *path,
                                                               scene::default_scenario_text(), c.override_args));
                            render::RenderOptions opt;
                            opt.out_dir = c.out;
                            opt.force = c.force;
                            opt.monitor = c.console->monitor("render");
                            const auto scn = path->empty() ? scene::default_scenario(c.overrides)
                                                           : scene::load_scenario(*path, c.overrides);
                            return done(c, render::run_render(scn, opt));
                          };
                        }}};

const Registrar microstep{
    {.name = "microstep",
     .help = "run turntable micro-step experiments and their report",
     .order = 20,
     .takes = kScenarioRun,
     .out_required = true,
     .print_default_help = "print the embedded paper scenario and exit",
     .default_text = &experiments::default_microstep_scenario_text,
     .declare = [](CLI::App& a) {
       auto path = std::make_shared<std::string>();
       auto frames = std::make_shared<std::string>();
       a.add_option("scenario", *path,
                    "scenario TOML with a [microstep] section (default: the embedded seed reproduction)");
       a.add_option("--frames", *frames,
                    "also write every simulated run's frames (" + io::frame_writer_names() +
                        ") as frames_csv input: frames/RUN/angles.csv and the images");
       return [path, frames](Common& c) {
         if (!frames->empty()) experiments::check_frames_format(*frames, "--frames " + *frames);
         preload_image_plugin_if(!frames->empty() && io::frame_writer(*frames, "--frames").image_plugin);
         const auto scn = path->empty() ? experiments::default_microstep_scenario(c.overrides)
                                        : experiments::load_microstep_scenario(*path, c.overrides);
         experiments::MicrostepOptions opt;
         opt.force = c.force;
         opt.monitor = c.console->monitor("microstep");
         opt.frames_format = *frames;
         return done(c, experiments::run_microstep(scn, c.out, opt));
       };
     }}};

const Registrar fieldgrid{
    {.name = "fieldgrid",
     .help = "micro-step runs over a grid of field points: compensation policies across the field of view, heat maps",
     .order = 30,
     .takes = kScenarioRun,
     .out_required = true,
     .print_default_help = "print the embedded field grid of the seed sensor and exit",
     .default_text = &study::default_fieldgrid_scenario_text,
     .declare = [](CLI::App& a) {
       auto path = std::make_shared<std::string>();
       a.add_option("scenario", *path,
                    "scenario TOML with a [fieldgrid] section (default: the embedded grid of the seed sensor "
                    "builtin:hu2017, scenarios/fieldgrid/hu2017.toml)");
       return [path](Common& c) {
         const auto scn = path->empty() ? study::default_fieldgrid_scenario(c.overrides)
                                        : study::load_fieldgrid_scenario(*path, c.overrides);
         study::FieldGridOptions opt;
         opt.force = c.force;
         opt.monitor = c.console->monitor("fieldgrid");
         return done(c, study::run_fieldgrid(scn, c.out, opt));
       };
     }}};

const Registrar starmap{
    {.name = "starmap",
     .help = "star maps of the real sky: a catalogue at an attitude, motion smear, FITS WCS, truth, quick-looks, ds9 "
             "regions",
     .order = 40,
     .takes = kScenarioRun,
     .out_required = true,
     .print_default_help = "print the embedded star-map scenario and exit",
     .default_text = &starmap::default_starmap_scenario_text,
     .declare = [](CLI::App& a) {
       auto path = std::make_shared<std::string>();
       auto random = std::make_shared<bool>(false);
       a.add_option("scenario", *path,
                    "scenario TOML with [sky] and [attitude] sections (default: the embedded Orion map, "
                    "scenarios/starmap/orion.toml)");
       a.add_flag("--random", *random,
                  "every frame at a random attitude, seeded (the same as --set attitude.random=true)");
       return [path, random](Common& c) {
         if (*random) {
           c.override_args.sets.push_back("attitude.random=true");
           c.overrides.push_back(scene::parse_override("attitude.random=true"));
         }
         preload_image_plugin_if(writes_exr(key_value(c, "format"), *path, starmap::default_starmap_scenario_text(),
                                            c.override_args));
         starmap::StarmapOptions opt;
         opt.out_dir = c.out;
         opt.force = c.force;
         opt.monitor = c.console->monitor("starmap");
         const auto scn = path->empty() ? starmap::default_starmap_scenario(c.overrides)
                                        : starmap::load_starmap_scenario(*path, c.overrides);
         return done(c, starmap::run_starmap(scn, opt));
       };
     }}};

const Registrar attitude{
    {.name = "attitude",
     .help = "attitude error before and after each compensation model: a Monte Carlo of star maps, extraction, "
             "identification, attitude",
     .order = 50,
     .takes = kScenarioRun,
     .out_required = true,
     .print_default_help = "print the embedded Monte Carlo scenario and exit",
     .default_text = &attitude::default_attitude_mc_scenario_text,
     .declare = [](CLI::App& a) {
       auto path = std::make_shared<std::string>();
       a.add_option("scenario", *path,
                    "scenario TOML with [sky], [montecarlo] and the micro-step calibration sections (default: the "
                    "embedded Monte Carlo of the seed sensor builtin:hu2017, scenarios/attitude/seed_sensor_bsc.toml)");
       return [path](Common& c) {
         attitude::AttitudeMcOptions opt;
         opt.out_dir = c.out;
         opt.force = c.force;
         opt.monitor = c.console->monitor("attitude");
         const auto scn = path->empty() ? attitude::default_attitude_mc_scenario(c.overrides)
                                        : attitude::load_attitude_mc_scenario(*path, c.overrides);
         return done(c, attitude::run_attitude_mc(scn, opt));
       };
     }}};

const Registrar calibrate{
    {.name = "calibrate",
     .help = "fit a micro-step scenario's unknown parameters to measured figures or curves (NLopt: a global method, "
             "then a local one)",
     .order = 60,
     .takes = Command::kOut | Command::kForce | Command::kOverrides,
     .out_required = true,
     .declare = [](CLI::App& a) {
       auto file = std::make_shared<std::string>();
       a.add_option("calibration", *file,
                    "calibration TOML with [calibrate], its parameters and targets (scenarios/calibrate/)")
           ->required();
       return [file](Common& c) {
         const auto spec = calibrate::load_calibration(*file, c.overrides);
         calibrate::CalibrateOptions opt;
         opt.force = c.force;
         opt.monitor = c.console->monitor("calibrate");
         return done(c, calibrate::run_calibrate(spec, c.out, opt));
       };
     }}};

}  // namespace

}  // namespace starsim::cli
