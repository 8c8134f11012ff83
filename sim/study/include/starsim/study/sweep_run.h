#pragma once
// Running a sweep (sweep.h): every task (point x replicate) is one micro-step
// experiment (experiments::compute_microstep), run in parallel with TBB and
// committed as a checkpoint the moment it finishes; reduce() then collects
// the tasks into result tables and findings; the reporters (Markdown, CSV,
// JSON, SVG + PNG plots) read only those tables.
//
// Metrics of a task, per run x axis x method ("none" = uncorrected):
// | metric           | unit | meaning                                                  |
// |------------------|------|----------------------------------------------------------|
// | std_dx           | px   | std(DX), the seed's figure (before for "none", after for a method) |
// | rms_error        | px   | RMS of the position error x - truth (position-domain methods) |
// | sigma_error      | px   | its standard deviation (mean removed: the pixel-frequency part) |
// | s_curve          | px   | amplitude of the error's fundamental against UX (analysis::s_curve_amplitude) |
// | locked_fraction  | -    | "none" only: steps moving the centroid by < 20% of the mean step |
// | scatter          | px   | "none" only: frame-to-frame centroid scatter, sqrt(mean(n sigma_mean^2)) |
// | crb              | px   | "none" only: Cramer-Rao bound (analysis/crb.h), RMS over the run's positions; |
// |                  |      | Gaussian PSFs only (NaN otherwise); ignores ADC and saturation |
// | scatter_over_crb | -    | scatter / crb                                            |
//
// Checkpoints: the hidden sibling ".NAME.starsim-sweep" of the output folder
// holds sweep.json (a fingerprint of the sweep, base and overrides) and
// points/ID.json per finished task (written atomically). A killed or
// interrupted sweep leaves them; `--resume` runs only the missing tasks.
// Every task's table goes through its JSON text before reduce(), so a resumed
// sweep's folder is byte-identical to an uninterrupted one. The checkpoint
// folder is removed once the result folder is committed.
#include <functional>
#include <string>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/core/monitor.h"
#include "starsim/experiments/microstep_study.h"
#include "starsim/io/output_dir.h"
#include "starsim/study/sweep.h"
#include "starsim/io/table.h"

namespace starsim::study {

using io::Cell;
using io::Column;
using io::ColumnType;
using io::Table;

// The result of one task: its metric table and notes (fits that failed).
struct TaskResult {
  Table metrics;
  std::vector<std::string> notes;
};
// The metric columns of a task's table, in order (std_dx, rms_error, ...).
const std::vector<std::string>& task_metric_names();
nlohmann::json to_json(const TaskResult& r);
TaskResult task_from_json(const nlohmann::json& j, const std::string& what);

// Runs one task (pure: same plan and task, same result). A compensation fit
// the point's data cannot support is a note, and the task keeps its
// uncorrected metrics.
TaskResult run_task(const SweepPlan& plan, const SweepTask& task, const Monitor& monitor = {});
// The metric table of one experiment (run, axis, method, then the metrics),
// given the scenario it ran: what run_task records.
Table task_metrics(const experiments::MicrostepScenario& s, const experiments::MicrostepResults& r);

struct SweepResults {
  Table points;    // point, label, one column per axis, replicates, seeds
  Table raw;       // every task's metrics, with point and replicate
  Table results;   // point x run x axis x method x metric: mean, stderr, n
  Table findings;  // generated findings (kind, run, axis, metric, method, other, where, text)
  std::vector<std::string> notes;  // per-task notes, "point LABEL replicate r: ..."
};
// Tasks in plan order (plan.tasks).
SweepResults reduce_sweep(const SweepPlan& plan, const std::vector<TaskResult>& tasks);

// Summary for the terminal and summary.md.
std::string sweep_markdown(const SweepPlan& plan, const SweepResults& r);

// Writes results.csv/json, points.csv, raw.csv, findings.csv, summary.md,
// sweep.toml, base.toml and plots/*.svg + *.png into `out` (not committed).
void write_sweep_files(const SweepPlan& plan, const SweepResults& r, io::OutputDir& out);

// The sweep in the experiment form (core/experiment.h): one task per point x
// replicate, labelled by SweepTask::id; run = run_task; reduce = reduce_sweep.
class SweepExperiment {
 public:
  using TaskResult = study::TaskResult;
  using Results = SweepResults;
  explicit SweepExperiment(const SweepPlan& plan, Monitor monitor = {}) : plan_(plan), monitor_(std::move(monitor)) {}
  std::vector<std::string> plan() const;
  TaskResult run(std::size_t task) const { return run_task(plan_, plan_.tasks[task], monitor_); }
  SweepResults reduce(std::vector<TaskResult> tasks) const { return reduce_sweep(plan_, tasks); }

 private:
  const SweepPlan& plan_;
  Monitor monitor_;
};

// The tasks' monitor: warnings only, each distinct one passed to `monitor`
// once (many tasks of a sweep warn alike); thread-safe.
Monitor warnings_once(const Monitor& monitor);

// The rule for a study that fails (README "When a run fails"): a study that
// checkpoints (a sweep, a shard) keeps its finished tasks, whatever the
// failure (an error, a signal, a kill), and its error's last words say so;
// every other run leaves nothing. Runs f(); an InputError or OutputError
// escaping it is rethrown, same type, with ": " + hint() appended.
template <class F>
decltype(auto) keeping_finished_tasks(F&& f, const std::function<std::string()>& hint) {
  try {
    return f();
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) + ": " + hint());
  } catch (const OutputError& e) {
    throw OutputError(std::string(e.what()) + ": " + hint());
  }
}

// What a sweep's tasks depend on: the sweep file's text, the base scenario's
// and the overrides (16 hex digits). Checkpoints and shards must match it.
std::string sweep_fingerprint(const SweepSpec& spec);

struct SweepOptions {
  bool force = false;   // replace a folder that is not a starsim run; discard checkpoints
  bool resume = false;  // finish an interrupted sweep from its checkpoints
  bool plots = true;
  Monitor monitor;      // progress in tasks, warnings (once each), notes
};
struct SweepOutcome {
  std::string summary;  // Markdown
  std::size_t tasks_run = 0, tasks_resumed = 0;
};
SweepOutcome run_sweep(const SweepPlan& plan, const std::string& out_dir, const SweepOptions& options = {});

// The result folder from the tasks' results (plan order, each read back from
// its JSON text): reduce, write_sweep_files, commit. Returns the summary.
// What run_sweep does once its tasks are done, and what merge does.
std::string commit_sweep(const SweepPlan& plan, const std::vector<TaskResult>& tasks, io::OutputDir& out);

}  // namespace starsim::study
