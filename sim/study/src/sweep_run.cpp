// The sweep runner (sweep_run.h): parallel tasks, checkpoints, resume.
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <set>

#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/core/limits.h"
#include "starsim/core/rng.h"
#include "starsim/study/sweep_run.h"

namespace starsim::study {

namespace fs = std::filesystem;

namespace {

std::string read_file(const fs::path& p) { return read_text_file(p, kMaxJsonBytes, "checkpoint"); }

}  // namespace

// Any change of these makes the finished points another sweep's.
std::string sweep_fingerprint(const SweepSpec& s) {
  std::string all = s.text + '\0' + s.base_text + '\0' + s.base_sensor_text;
  for (const auto& o : s.overrides) all += '\0' + o.origin();
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)derive_seed(0x5eed5eedULL, all));
  return b;
}

Monitor warnings_once(const Monitor& monitor) {
  struct Seen {
    std::mutex mu;
    std::set<std::string> lines;
  };
  auto seen = std::make_shared<Seen>();
  Monitor m;
  m.on_warning = [seen, monitor](const std::string& w) {
    {
      std::lock_guard<std::mutex> g(seen->mu);
      if (!seen->lines.insert(w).second) return;
    }
    monitor.warning(w);
  };
  return m;
}

std::vector<std::string> SweepExperiment::plan() const {
  std::vector<std::string> ids;
  for (const auto& t : plan_.tasks) ids.push_back(t.id);
  return ids;
}

static_assert(Experiment<SweepExperiment>);

SweepOutcome run_sweep(const SweepPlan& plan, const std::string& out_dir, const SweepOptions& options) {
  const Monitor& monitor = options.monitor;
  io::OutputDir out(out_dir, {options.force, "sweep"});  // locks out_dir (and thus the checkpoints) until the end
  const fs::path target = out.target();
  const fs::path ckpt = target.parent_path() / io::hidden_sibling_name(target, ".starsim-sweep");
  const fs::path points = ckpt / "points";
  const std::string fp = sweep_fingerprint(plan.spec);
  const nlohmann::json header{{"fingerprint", fp}, {"sweep", plan.spec.file}, {"tasks", plan.tasks.size()}};
  std::error_code ec;
  if (fs::exists(ckpt / "sweep.json", ec)) {
    std::string theirs;
    try {
      theirs = nlohmann::json::parse(read_file(ckpt / "sweep.json")).at("fingerprint").get<std::string>();
    } catch (const std::exception&) {
      theirs = "?";
    }
    std::size_t done = 0;
    for (const auto& e : fs::directory_iterator(points, ec)) done += e.path().extension() == ".json";
    if (options.force) {
      fs::remove_all(ckpt, ec);
    } else if (theirs != fp) {
      throw InputError(ckpt.string() + ": holds the checkpoints of a different sweep (the sweep file, base scenario "
                       "or --set changed): add --force to discard them");
    } else if (!options.resume) {
      throw InputError(ckpt.string() + ": holds " + std::to_string(done) + " of " + std::to_string(plan.tasks.size()) +
                       " finished tasks of an interrupted run of this sweep: add --resume to finish it, or --force to "
                       "start over");
    }
  } else if (fs::exists(ckpt, ec)) {
    fs::remove_all(ckpt, ec);  // a folder without its header: from a run killed while creating it
  }
  fs::create_directories(points, ec);
  if (ec) throw OutputError(points.string() + ": cannot create the checkpoint folder: " + ec.message());
  io::write_text_atomic(ckpt / "sweep.json", header.dump(1) + "\n");

  // Finished tasks: read back; a file that does not parse is run again.
  std::vector<std::optional<TaskResult>> known(plan.tasks.size());
  SweepOutcome outcome;
  for (std::size_t k = 0; k < plan.tasks.size(); ++k) {
    const fs::path f = points / (plan.tasks[k].id + ".json");
    if (!fs::is_regular_file(f, ec)) continue;
    try {
      known[k] = task_from_json(nlohmann::json::parse(read_file(f)), f.string());
      ++outcome.tasks_resumed;
    } catch (const std::exception&) {
    }
  }
  if (outcome.tasks_resumed) monitor.note("resumed " + std::to_string(outcome.tasks_resumed) + " finished tasks");

  const std::uint64_t total = plan.tasks.size();
  std::atomic<std::uint64_t> done{outcome.tasks_resumed};
  // The tasks' own progress (turntable positions) is a heartbeat of the
  // "tasks" count: a front end answers Ctrl-C within a position, not a task.
  Monitor task_monitor = warnings_once(monitor);
  task_monitor.on_progress = [&](std::string_view, std::uint64_t, std::uint64_t) {
    monitor.progress("tasks", done.load(), total);
  };
  const SweepExperiment experiment(plan, task_monitor);
  monitor.progress("tasks", done.load(), total);
  // Commit: the JSON text is the result (reduce reads it back), so a resumed
  // run and an uninterrupted one reduce the same bytes.
  const CommitFn<SweepExperiment> commit = [&](std::size_t k, TaskResult& r) {
    const std::string text = to_json(r).dump() + "\n";
    io::write_text_atomic(points / (plan.tasks[k].id + ".json"), text);
    r = task_from_json(nlohmann::json::parse(text), plan.tasks[k].id);
    monitor.progress("tasks", done.fetch_add(1) + 1, total);
  };
  const auto hint = [&] {
    std::size_t kept = 0;
    for (const auto& e : fs::directory_iterator(points, ec)) kept += e.path().extension() == ".json";
    return std::to_string(kept) + " of " + std::to_string(total) + " tasks are kept in " + ckpt.string() +
           " (the same command with --resume finishes the sweep)";
  };
  const std::vector<TaskResult> results =
      keeping_finished_tasks([&] { return run_tasks(experiment, std::move(known), commit); }, hint);
  outcome.tasks_run = plan.tasks.size() - outcome.tasks_resumed;

  outcome.summary = keeping_finished_tasks([&] { return commit_sweep(plan, results, out); }, hint);
  fs::remove_all(ckpt, ec);
  return outcome;
}

std::string commit_sweep(const SweepPlan& plan, const std::vector<TaskResult>& tasks, io::OutputDir& out) {
  const SweepResults reduced = reduce_sweep(plan, tasks);
  write_sweep_files(plan, reduced, out);
  out.commit();
  return sweep_markdown(plan, reduced);
}

}  // namespace starsim::study
