// The command registry (command.h) and the helpers commands share.
#include "command.h"

#include <algorithm>
#include <atomic>

#include "starsim/io/frames.h"
#include "starsim/scene/scenario.h"

namespace starsim::cli {

namespace {

std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}

std::atomic<const char*> g_interrupt_note = "the run's partial output was removed";

}  // namespace

Registrar::Registrar(Command c) {
  auto& r = registry();
  r.insert(std::upper_bound(r.begin(), r.end(), c, [](const Command& a, const Command& b) { return a.order < b.order; }),
           std::move(c));
}

const std::vector<Command>& commands() { return registry(); }

void set_interrupt_note(const char* note) { g_interrupt_note.store(note); }
const char* interrupt_note() { return g_interrupt_note.load(); }

void add_scale_options(CLI::App& a, ScaleOut& scale) {
  a.add_option("--shard", scale.shard,
               "run only shard K of N (K/N, 1-based) of the tasks, committing each into --out DIR; "
               "`starsim merge` then reduces the shards");
  a.add_option("--slurm", scale.slurm,
               "write a Slurm job array (array.sbatch, merge.sbatch, submit.sh) into this folder on shared storage");
  a.add_option("--shards", scale.shards, "--slurm: array tasks (default: min(tasks, 100), below MaxArraySize)")
      ->check(CLI::Range(1, 1000000));
  a.add_option("--throttle", scale.throttle, "--slurm: at most this many array tasks at once (the % of --array)")
      ->check(CLI::Range(1, 1000000));
  a.add_option("--sbatch", scale.sbatch,
               "--slurm: an sbatch option for both jobs, e.g. --sbatch=--partition=long --sbatch=--time=2:00:00; "
               "repeatable");
}

bool writes_exr(const std::optional<std::string>& formats, const std::string& path, const std::string& embedded,
                const OverrideArgs& ov) {
  auto plugin = [](const std::string& name) {
    const io::FrameWriter* w = io::find_frame_writer(name);
    return w && w->image_plugin;
  };
  if (formats) {  // "png,exr": any that loads the plugin (a name outside the table: the loader refuses it)
    for (std::size_t b = 0, e; b <= formats->size(); b = e + 1) {
      e = std::min(formats->find(',', b), formats->size());
      std::string f = formats->substr(b, e - b);
      f.erase(0, f.find_first_not_of(' '));
      f.erase(f.find_last_not_of(' ') + 1);
      if (plugin(f)) return true;
    }
    return false;
  }
  for (const auto& k : ov.sets)
    if (k.rfind("output.", 0) == 0) return true;
  for (const auto& k : ov.unsets)
    if (k.rfind("output", 0) == 0) return true;
  try {
    const toml::table t = toml::parse(path.empty() ? embedded : scene::read_scenario_text(path));
    const toml::array* f = t["output"]["formats"].as_array();
    if (!f) return true;  // the default formats include exr
    for (const auto& e : *f)
      if (plugin(e.value_or(std::string()))) return true;
    return false;
  } catch (...) {
    return true;
  }
}

}  // namespace starsim::cli
