// bench_sweep: a 1000-point micro-step sweep (issue 7, "Benchmark"). Not a
// test: it prints timings, the targets (PASS/MISS) and the ratios, and exits 0.
//
// Each point is one run of the paper scenario (centre_x: 95 positions x 15
// frames of a 32 x 32 window, thresholded centre of gravity, every
// compensation method), the points differing in read noise. Timed side by side
// in one run:
//   sweep    `starsim sweep` in process: plan (every point loaded and
//            validated), tasks in parallel with a checkpoint each, reduce,
//            tables, summary and plots, commit. Target: <= 30 s.
//   bare     the same 1000 experiments, compute_microstep on pre-loaded
//            scenarios in the same parallel loop, nothing else: the run itself.
//            Overhead per point = (sweep - bare) / points. Target: <= 2 ms.
//   inline   the same sweep on the base with its sensor's sections written
//            out (no `sensor` key): what naming the sensor costs (issue 24:
//            within 5% of the sweep before the change), by wall and CPU time.
//   process  the reference: the same points as `starsim microstep BASE --set ...`
//            (BASE: the paper scenario reduced to centre_x, written by the
//            benchmark), one process at a time with its full report (what a
//            shell loop does), timed on the first --reference points
//            (default 20) and scaled to 1000.
// Usage: bench_sweep [--points N] [--reference K] [--threads T]
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sys/resource.h>
#include <unistd.h>
#include <string>

#include "starsim/experiments/microstep_study.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/scenario.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

#include "bench_sweep_files.h"

namespace fs = std::filesystem;
using namespace starsim;

namespace {

double seconds_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double cpu_seconds() {  // every thread of the process
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// The sweep file's plan and run into DIR/NAME; wall and CPU seconds.
std::pair<double, double> timed_sweep(const fs::path& file, const fs::path& out) {
  const double c0 = cpu_seconds();
  const double wall = seconds_of([&] {
    const auto plan = study::plan_sweep(study::load_sweep(file.string()));
    (void)study::run_sweep(plan, out.string());
  });
  return {wall, cpu_seconds() - c0};
}

}  // namespace

int main(int argc, char** argv) {
  int points = 1000, reference = 20, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--points") points = std::atoi(argv[i + 1]);
    else if (a == "--reference") reference = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
  }
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const fs::path dir = fs::temp_directory_path() / ("starsim-bench-sweep-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const double lo = 10.0, hi = 60.0;  // read noise, e-
  bench::write_bench_sweep(dir, points, lo, hi);
  std::printf("bench_sweep: %d points x 1 run (95 positions x 15 frames of 32 x 32), %d threads\n", points,
              threads > 0 ? threads : tbb::info::default_concurrency());

  study::SweepPlan plan;
  const double t_plan = seconds_of([&] { plan = study::plan_sweep(study::load_sweep((dir / "sweep.toml").string())); });
  // Where planning goes: parsing the base TOML once per point, against the whole load.
  const double t_parse = seconds_of([&] {
    for (int i = 0; i < points; ++i) (void)scene::parse_toml(plan.spec.base_text, "base");
  });
  const double t_doc = seconds_of([&] {
    for (int i = 0; i < points; ++i)
      (void)scene::make_document(plan.spec.base_text, "base", {{"detector.read_noise_e", "20.0"}});
  });
  const double t_load = seconds_of([&] {
    for (int i = 0; i < points; ++i)
      (void)experiments::parse_microstep_scenario(plan.spec.base_text, "base", ".", {{"detector.read_noise_e", "20.0"}});
  });
  std::printf("  plan     %.3f ms per point (parallel): one point's TOML parse %.3f ms, + override and effective "
              "text %.3f ms, whole load %.3f ms\n",
              t_plan / points * 1e3, t_parse / points * 1e3, t_doc / points * 1e3, t_load / points * 1e3);
  study::SweepOutcome outcome;
  const double t_sweep = seconds_of([&] { outcome = study::run_sweep(plan, (dir / "out").string()); }) + t_plan;

  std::vector<double> std_dx(plan.points.size());
  const double t_bare = seconds_of([&] {
    tbb::parallel_for(std::size_t(0), plan.points.size(), std::size_t(1), [&](std::size_t i) {
      const auto r = experiments::compute_microstep(plan.points[i].scenario);
      std_dx[i] = r.result("centre_x", analysis::Axis::X, "none")->metrics.step.std_before;
    });
  });

  // What naming the sensor costs: the same sweep on the base written out, the
  // named one again right after it (alternating cancels drift of a shared machine).
  const auto inline_time = timed_sweep(dir / "sweep_inline.toml", dir / "out_inline");
  const auto named_time = timed_sweep(dir / "sweep.toml", dir / "out_named");

  // The reference: one `starsim microstep` process per point, one at a time.
  const int k = std::min(reference, points);
  const double t_proc = seconds_of([&] {
    for (int i = 0; i < k; ++i) {
      const std::string cmd = std::string("'") + STARSIM_CLI + "' microstep '" + (dir / "base.toml").string() +
                              "' -q --force --set 'detector.read_noise_e=" +
                              plan.spec.axes[0].values[std::size_t(i)] + "' --out '" + (dir / "proc").string() +
                              "' > /dev/null 2>&1";
      if (std::system(cmd.c_str()) != 0) std::printf("  reference process %d failed\n", i);
    }
  });
  const double t_proc_all = t_proc / k * points;

  const double overhead_ms = (t_sweep - t_bare) / points * 1e3;
  std::printf("  sweep    %8.2f s  (plan %.2f s; %.2f ms per point)          target <= 30 s  %s\n", t_sweep, t_plan,
              t_sweep / points * 1e3, t_sweep <= 30 ? "PASS" : "MISS");
  std::printf("  bare     %8.2f s  (the %d experiments alone, same parallel loop)\n", t_bare, points);
  std::printf("  overhead %8.3f ms per point beyond the run itself        target <= 2 ms  %s\n", overhead_ms,
              overhead_ms <= 2 ? "PASS" : "MISS");
  std::printf("  process  %8.2f s  for %d points (%.1f ms each; scaled to %d: %.1f s)\n", t_proc, k, t_proc / k * 1e3,
              points, t_proc_all);
  std::printf("  ratio    process / sweep = %.1fx\n", t_proc_all / t_sweep);
  const double r_wall = named_time.first / inline_time.first, r_cpu = named_time.second / inline_time.second;
  std::printf("  sensor   named %.2f s wall %.2f s CPU, inline %.2f s wall %.2f s CPU: named / inline = %.3f wall, "
              "%.3f CPU   target <= 1.05  %s\n",
              named_time.first, named_time.second, inline_time.first, inline_time.second, r_wall, r_cpu,
              r_cpu <= 1.05 ? "PASS" : "MISS");
  auto text_of = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  std::printf("  sanity   results.csv of the named and the inline sweep: %s\n",
              text_of(dir / "out_named/results.csv") == text_of(dir / "out_inline/results.csv") ? "identical"
                                                                                                 : "DIFFERENT");
  // Sanity: a sweep task's std(DX) is the bare experiment's, bit for bit.
  const auto t0 = study::run_task(plan, plan.tasks.front());
  const double sweep_first = t0.metrics.real(0, t0.metrics.column("std_dx"));
  std::printf("  sanity   std(DX) uncorrected: first point %.5f px (bare %.5f px, %s), last point %.5f px\n",
              sweep_first, std_dx.front(), sweep_first == std_dx.front() ? "identical" : "DIFFERENT", std_dx.back());
  fs::remove_all(dir);
  return 0;
}
