#pragma once
// A sweep: a base micro-step scenario, axes of overrides on any of its keys
// (grid or zip), and replicates. Loaded from a sweep file; every point is
// validated by the normal scenario loader before anything runs.
//
// [sweep]
// | key        | default     | meaning                                                     |
// |------------|-------------|-------------------------------------------------------------|
// | base       | (required)  | base scenario: a path relative to the sweep file, or        |
// |            |             | "builtin:hu2017" (the embedded paper scenario)              |
// | title      | file name   | title of the summary and plots                              |
// | mode       | "grid"      | "grid": every combination (last axis fastest); "zip": the   |
// |            |             | i-th value of every axis together (axes of equal length)    |
// | replicates | 1           | 1..1000 seeds per point: mean and standard error            |
// | seeds      | "common"    | "common": replicate r has the same seed at every point       |
// |            |             | (common random numbers, differences between points are not  |
// |            |             | noise); "independent": the seed derives from the point's own |
// |            |             | key=value text (core/rng.h derive_seed)                      |
// | unset      | []          | keys of the base removed before the axes apply (e.g.         |
// |            |             | "microstep.electrons" to sweep microstep.peak_full_scale)    |
// | set        | []          | fixed overrides "KEY=VALUE" (as --set) applied after unset   |
// | runs       | every run   | subset of the base's [[microstep.run]] names to simulate     |
// | plot_runs  | reference_x | runs plotted (each must be in `runs`)                        |
// | metrics    | std_dx, sigma_error | metrics plotted (sweep_results.h)                    |
// [[sweep.axis]]
// | key        | (required)  | dotted scenario key, selectors allowed (scene/overrides.h)  |
// | values     | -           | list of TOML values (numbers, strings, booleans)            |
// | linspace   | -           | [start, stop, n]: n evenly spaced values                    |
// | logspace   | -           | [start, stop, n]: n values evenly spaced in log (start, stop > 0) |
// | integer    | false       | round linspace / logspace values to integers                |
// | label      | the key     | axis label of plots and tables                               |
// Exactly one of values / linspace / logspace. Without axes the sweep is one
// point, the base scenario, `replicates` times: its numbers with standard
// errors (the usual form of a regression study, regress.h). Seeds: replicate 0 under
// "common" is the base scene.seed itself, replicate r > 0 derive_seed(seed,
// "replicate=r"); under "independent" derive_seed(seed, KEY + ";replicate=r")
// with KEY the point's "key=value;key=value" text. Either way a point's
// numbers depend only on its own values, never on what else is swept.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/param_table.h"

namespace starsim::study {

enum class SweepMode { Grid, Zip };
enum class SeedPolicy { Common, Independent };

struct SweepAxis {
  std::string key;    // scenario key
  std::string label;  // for plots
  std::vector<std::string> values;  // TOML literals as --set takes them
  std::vector<double> numeric;      // the values as numbers (NaN for text, booleans)
  bool log = false;                 // from logspace: plotted on a log axis
  std::string where;                // "FILE:LINE" of the axis
  bool is_numeric() const;
  // Value i as labels, tables and plots show it: numbers to 4 significant
  // digits (1.057, not 1.05737126344), strings without quotes.
  std::string display(std::size_t i) const;
  // The key's last segment, for labels ("detector.fill_x" -> "fill_x").
  std::string name() const;
};

struct SweepSpec {
  std::string file;        // the sweep file (for messages)
  std::string dir;         // its folder (an axis over `sensor` resolves relative paths there)
  std::string text;        // its text
  std::string title;
  std::string base;        // as written: a path or "builtin:hu2017"
  std::string base_file;   // resolved path ("<builtin:hu2017>" for the embedded one)
  std::string base_text;   // the base scenario's text
  std::string base_sensor_text;  // the texts of the sensor it names and of those an axis over `sensor` names
  std::string base_dir;
  SweepMode mode = SweepMode::Grid;
  std::vector<SweepAxis> axes;
  int replicates = 1;
  SeedPolicy seeds = SeedPolicy::Common;
  std::vector<std::string> runs;       // empty: all
  std::vector<std::string> plot_runs;  // resolved at planning
  std::vector<std::string> metrics{"std_dx", "sigma_error"};
  std::vector<scene::Override> overrides;  // --set on the base scenario, before the axes
};

struct SweepPoint {
  std::size_t index = 0;              // plan order
  std::vector<std::size_t> value;     // index into each axis' values
  std::string key;                    // "k1=v1;k2=v2": seeds, checkpoint names
  std::string label;                  // "fill_x=0.75, placement=offset"
  experiments::MicrostepScenario scenario;  // loaded with the point's overrides (seed of replicate 0 set by the policy)
  bool loaded = true;                 // false: left out of a partial plan (its tasks cannot run)
};

struct SweepTask {
  std::size_t point = 0;
  int replicate = 0;
  std::uint64_t seed = 0;
  std::string id;  // file-name-safe, unique, from (key, replicate)
};

struct SweepPlan {
  SweepSpec spec;
  std::vector<SweepPoint> points;
  std::vector<SweepTask> tasks;  // point-major, replicate-minor
};

// Parses the sweep file; InputError "FILE:LINE: key 'sweep.x': reason".
SweepSpec load_sweep(const std::string& path, const std::vector<scene::Override>& overrides = {});
SweepSpec parse_sweep(const std::string& text, const std::string& file, const std::string& dir,
                      const std::vector<scene::Override>& overrides = {});
// The table's `unset` then `set` lists ("KEY" / "KEY=VALUE", as --unset /
// --set take them), in that order; InputError at the list's line.
std::vector<scene::Override> read_override_lists(const scene::ParamTable& t);

// The base scenario a table names with its `base` key ([sweep], [calibrate]):
// a path relative to `dir`, or "builtin:hu2017" (the embedded paper scenario).
// InputError at the key when it is missing, unknown or unreadable.
struct BaseScenario {
  std::string base;  // as written
  std::string file;  // resolved path ("<builtin:hu2017>" for the embedded one)
  std::string text;
  std::string dir;   // its folder (relative paths inside it)
  std::string sensor_text;  // the text of the sensor it names ("" for none), for fingerprints
};
BaseScenario load_base_scenario(const scene::ParamTable& t, const std::string& dir);

// The [sweep] section of a document whose other sections the caller reads
// (starsim regress: [regress]); the caller runs root.check_unused().
SweepSpec parse_sweep_section(const scene::ParamTable& root, const std::string& text, const std::string& file,
                              const std::string& dir, const std::vector<scene::Override>& overrides = {});

// Every point loaded and validated (InputError "FILE:LINE: axis 'KEY' value V: ..."
// naming the axis and value), every task seeded. Runs nothing.
// `load`, when given, picks the points to load (a shard loads only those its
// tasks need; point 0 always, for the plots): the others keep key, label and
// task ids but no scenario, and are not validated.
SweepPlan plan_sweep(const SweepSpec& spec, const std::function<bool(std::size_t point)>& load = {});

}  // namespace starsim::study
