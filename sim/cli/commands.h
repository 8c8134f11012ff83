#pragma once
// The commands of the starsim CLI that are more than one call into a driver:
// regress (regress_cmd.cpp) and the scale-out commands, shards, merge and
// Slurm scripts (scale_out.cpp). main.cpp parses the command line and calls them.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/scene/overrides.h"
#include "starsim/study/regress.h"
#include "starsim/study/shard.h"
#include "starsim/study/sweep.h"

namespace starsim::cli {

// The console as the commands see it.
struct Console {
  std::function<Monitor(const std::string& command)> monitor;  // progress, warnings, notes
  std::function<void()> finish;                                 // clears a progress line
  std::function<void(const std::string&)> out;                  // stdout unless -q
  bool verbose = false;
};
// The console on the process's stdout and stderr (terminal.cpp).
Console terminal_console(bool quiet, bool verbose);

// The command-line overrides as given, in order (unsets first, as main applies them).
struct OverrideArgs {
  std::vector<std::string> unsets, sets;
  std::vector<scene::Override> parsed() const;
  std::vector<std::string> origins() const;  // "--unset k", "--set k=v"
  std::vector<std::string> args() const;     // {"--unset", "k", "--set", "k=v"}
  bool empty() const { return unsets.empty() && sets.empty(); }
};

// ---------------------------------------------------------------- regress
// A regression suite loaded: every study, its plan and its baseline.
enum class BaselineUse { Compare, Update, None };
struct Suite {
  std::vector<study::RegressSpec> specs;
  std::vector<study::SweepPlan> plans;
  std::vector<std::optional<study::Baseline>> baselines;  // Update: absent when new; None: all absent
};
// The default files are scenarios/regress/*.toml (sorted); a baseline file
// stands for its study. Compare checks every baseline's hash (InputError).
std::vector<std::string> suite_files(std::vector<std::string> files);
// `shard`: plan only the points that shard needs (BaselineUse::None).
Suite load_suite(const std::vector<std::string>& files, const std::vector<scene::Override>& overrides, BaselineUse use,
                 const study::Shard* shard = nullptr);
// Compares (or, with update, rewrites) every study given its current numbers
// (`now(i)` computes study i's); prints as `starsim regress` does; 0 or 3.
int finish_suite(const Suite& suite, const std::function<study::Baseline(std::size_t)>& now, bool update,
                 const std::string& junit, Console& console);
int run_regress(const std::vector<std::string>& files, const OverrideArgs& ov, bool update, const std::string& junit,
                Console& console);

// ---------------------------------------------------------------- scale-out
struct ScaleOut {
  std::string shard;                // --shard K/N
  std::string slurm;                // --slurm WORK
  std::size_t shards = 0, throttle = 0;
  std::vector<std::string> sbatch;  // --sbatch options
  int threads = 0;
  bool force = false, resume = false;
  bool active() const { return !shard.empty() || !slurm.empty(); }
};
// InputError for options that do not go together (--shard with --slurm; the
// array options without --slurm; --slurm with --resume).
void check_scale_out_options(const ScaleOut& so);
// starsim sweep FILE --shard K/N --out DIR | --slurm WORK --out RESULT
int sweep_scale_out(const std::string& file, const OverrideArgs& ov, const std::string& out, const ScaleOut& so,
                    Console& console);
// starsim regress [STUDY...] --shard K/N --out DIR | --slurm WORK [--junit FILE] [--update]
int regress_scale_out(const std::vector<std::string>& files, const OverrideArgs& ov, const std::string& out,
                      bool update, const std::string& junit, const ScaleOut& so, Console& console);
// starsim merge DIR... [--out RESULT] [--force] [--junit FILE] [--update]
int merge(const std::vector<std::string>& dirs, const std::string& out, bool force, const std::string& junit,
          bool update, Console& console);

// "0.1.0 build 0123456789abcdef": the version and a hash of this executable,
// so shards and merge agree on the code, not only on the version number.
std::string build_version();

}  // namespace starsim::cli
