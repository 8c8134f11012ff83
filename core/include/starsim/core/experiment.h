#pragma once
// The form every experiment takes (the render job, the micro-step experiment,
// a sweep, and later ones): independent tasks with stable labels, a pure
// deterministic run per task, and a reduce step over all task results in
// plan order. A type E is an experiment when it offers
//
//   using TaskResult = ...;  using Results = ...;
//   std::vector<std::string> plan() const;        // one stable label per task
//   TaskResult run(std::size_t task) const;       // pure: same E and task, same result; thread-safe
//   Results reduce(std::vector<TaskResult>) const; // plan order; fits, evaluation, findings
//
// run_tasks() runs the tasks in parallel (TBB; a run() that is itself
// parallel shares the same pool, so nothing is oversubscribed; a task that
// throws cancels the others and its exception reaches the caller, never a
// half-filled result list: parallel.h), skipping
// tasks whose results are already known (a resumed run), and hands every
// finished result to `commit` (from the worker thread) before storing it:
// that is where a driver writes a checkpoint, streams a frame to disk or
// reports progress. Because run() is pure and results are stored by task
// index, the results never depend on the thread count or the order of
// completion.
#include <concepts>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "starsim/core/parallel.h"

namespace starsim {

template <class E>
concept Experiment = requires(const E& e, std::size_t task, std::vector<typename E::TaskResult> results) {
  typename E::TaskResult;
  typename E::Results;
  { e.plan() } -> std::convertible_to<std::vector<std::string>>;
  { e.run(task) } -> std::same_as<typename E::TaskResult>;
  { e.reduce(std::move(results)) } -> std::same_as<typename E::Results>;
};

template <Experiment E>
using CommitFn = std::function<void(std::size_t task, typename E::TaskResult& result)>;

// Results of every task of `e` (plan order). `known[i]`, when set, is used
// instead of running task i (and not committed again). `commit` may replace
// the result it is given (e.g. by its checkpointed form).
template <Experiment E>
std::vector<typename E::TaskResult> run_tasks(const E& e,
                                              std::vector<std::optional<typename E::TaskResult>> known = {},
                                              const CommitFn<E>& commit = {}) {
  const std::size_t n = e.plan().size();
  known.resize(n);
  starsim::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    if (known[i]) return;
    typename E::TaskResult r = e.run(i);
    throw_if_cancelled();  // a run() cut short by a failing sibling is not committed
    if (commit) commit(i, r);
    known[i] = std::move(r);
  });
  std::vector<typename E::TaskResult> out;
  out.reserve(n);
  for (auto& r : known) {
    if (!r) throw Cancelled();  // unreachable after a complete loop; never read an empty result
    out.push_back(std::move(*r));
  }
  return out;
}

// run_tasks, then reduce.
template <Experiment E>
typename E::Results run_experiment(const E& e, const CommitFn<E>& commit = {}) {
  return e.reduce(run_tasks(e, {}, commit));
}

}  // namespace starsim
