#pragma once
// Parallel loops that never return half done.
//
// tbb::parallel_for inside a task of an outer parallel loop shares the outer
// loop's cancellation: when any outer task throws, TBB cancels the group and
// the inner loop returns *normally* with some iterations never run. Code that
// then reads the results of those iterations (empty optionals, rows never
// rendered, a checkpoint of a half-computed task) crashes or writes garbage.
//
// starsim::parallel_for runs tbb::parallel_for and then throws Cancelled if
// the group it ran in was cancelled, so a caller only ever sees a complete
// loop or an exception. Cancelled never reaches a user: it unwinds a task of
// a group that TBB has already cancelled, and TBB rethrows the group's first
// exception (the real failure) to the outermost caller.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <concepts>
#include <stdexcept>
#include <string>

namespace starsim {

// Worker threads as a front end's option gives them (`--threads N`,
// pystarsim's threads=N): an integer in 0..1024, 0 = all cores. InputError
// "<label>: must be an integer in 0..1024 (0 = all cores)" otherwise.
int parse_thread_count(const std::string& text, const std::string& label);

// A parallel loop was cancelled because a sibling task failed.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled: another task of this parallel run failed") {}
};

// Throws Cancelled if the calling task's group is being cancelled.
inline void throw_if_cancelled() {
  if (tbb::is_current_task_group_canceling()) throw Cancelled();
}

// f(i) for i in [first, last), in parallel; complete or Cancelled.
template <std::integral Index, class F>
void parallel_for(Index first, Index last, F&& f) {
  tbb::parallel_for(first, last, Index(1), f);
  throw_if_cancelled();
}

// f(range) over the sub-ranges of `range` (tbb::blocked_range); complete or Cancelled.
template <class Range, class F>
  requires(!std::integral<Range>)
void parallel_for(const Range& range, F&& f) {
  tbb::parallel_for(range, f);
  throw_if_cancelled();
}

}  // namespace starsim
