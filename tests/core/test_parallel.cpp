// Fault injection in nested parallel runs: a task that throws inside a run
// of runs (a sweep of micro-step experiments, a field grid of runs) must
// reach the caller as that exception, at every thread count, with no task
// committed from a half-finished inner run and no empty result read.
#include <tbb/global_control.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "starsim/core/experiment.h"
#include "starsim/core/parallel.h"

namespace {

struct Injected : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The inner experiment: task i returns i * i + 1 after a little work, so
// that siblings are still running when the fault hits.
struct Inner {
  using TaskResult = long;
  using Results = std::vector<long>;
  std::size_t n = 64;
  std::size_t throw_at = ~std::size_t(0);  // index that throws, if any
  std::vector<std::string> plan() const { return std::vector<std::string>(n, "t"); }
  long run(std::size_t i) const {
    std::this_thread::sleep_for(std::chrono::microseconds(50));
    if (i == throw_at) throw Injected("inner task " + std::to_string(i) + " failed");
    return long(i * i + 1);
  }
  Results reduce(std::vector<long> r) const { return r; }
};

// The outer experiment: each task is a whole inner run, checked complete;
// one outer task (or one of its inner tasks) throws.
struct Outer {
  using TaskResult = long;
  using Results = std::vector<long>;
  std::size_t n = 16;
  std::size_t fail_outer = 5;   // this outer task fails...
  bool fail_inside = true;      // ...inside its inner run (else before it)
  std::vector<std::string> plan() const { return std::vector<std::string>(n, "T"); }
  long run(std::size_t k) const {
    if (k == fail_outer && !fail_inside) throw Injected("outer task failed");
    Inner inner;
    if (k == fail_outer) inner.throw_at = 17;
    // As a real study does: use the inner results as they come (a half-done
    // inner run would hand back never-computed values here).
    const std::vector<long> r = starsim::run_experiment(inner);
    long sum = 0;
    for (std::size_t i = 0; i < r.size(); ++i) sum += r[i];
    return sum;
  }
  Results reduce(std::vector<long> r) const { return r; }
};

}  // namespace

TEST_CASE("a task that throws inside a nested parallel run reaches the caller at every thread count, nothing half-done is committed",
          "[parallel]") {
  for (int threads : {1, 2, 3, 8}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    for (bool inside : {true, false}) {
      for (int rep = 0; rep < 20; ++rep) {
        Outer outer;
        outer.fail_inside = inside;
        outer.fail_outer = std::size_t(rep) % outer.n;
        std::atomic<int> committed{0};
        std::atomic<bool> bad_commit{false};
        const starsim::CommitFn<Outer> commit = [&](std::size_t, long& r) {
          // Every committed outer result is a complete inner run.
          long want = 0;
          for (long i = 0; i < 64; ++i) want += i * i + 1;
          if (r != want) bad_commit = true;
          ++committed;
        };
        INFO("threads " << threads << ", fault " << (inside ? "inside" : "before") << " the inner run, rep " << rep);
        try {
          starsim::run_tasks(outer, {}, commit);
          FAIL("no exception reached the caller");
        } catch (const Injected& e) {
          CHECK(std::string(e.what()).find("failed") != std::string::npos);
        }
        CHECK_FALSE(bad_commit);
        CHECK(committed < int(outer.n));
      }
    }
  }
}

TEST_CASE("starsim::parallel_for outside any task group runs every index and rethrows a body's exception", "[parallel]") {
  std::vector<int> hit(1000, 0);
  starsim::parallel_for(0, 1000, [&](int i) { hit[std::size_t(i)] = 1; });
  for (int h : hit) REQUIRE(h == 1);
  CHECK_THROWS_AS(starsim::parallel_for(0, 1000,
                                        [&](int i) {
                                          if (i == 500) throw Injected("x");
                                        }),
                  Injected);
}

TEST_CASE("a parallel loop nested in a cancelled task throws Cancelled instead of returning half done", "[parallel]") {
  std::atomic<int> inner_returned_incomplete{0};
  for (int rep = 0; rep < 20; ++rep) {
    try {
      starsim::parallel_for(0, 8, [&](int k) {
        if (k == 0) {
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
          throw Injected("first");
        }
        std::vector<char> done(2000, 0);
        starsim::parallel_for(0, 2000, [&](int i) {
          std::this_thread::sleep_for(std::chrono::microseconds(5));
          done[std::size_t(i)] = 1;
        });
        for (char d : done)
          if (!d) ++inner_returned_incomplete;  // only reached when the loop says it is complete
      });
    } catch (const Injected&) {
    }
  }
  CHECK(inner_returned_incomplete == 0);
}
