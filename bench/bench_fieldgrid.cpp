// bench_fieldgrid: the 9 x 9 field grid of the embedded wide-field scenario
// (issue 10, "Benchmark"). Not a test: it prints timings, the target
// (PASS/MISS) and the ratios, and exits 0.
//
// The grid: 4 replicates x (81 points x an x and a y run + the 2-D model's
// calibration runs, 3 cross offsets x 2 axes x 9 calibration points) = 864
// runs of 64 positions x 8 frames of a 16 x 16 window; policies none, centre,
// point and field for polynomial, sine, position and fourier2d, every cell in
// three metrics, FITS maps and PNG heat maps. Timed side by side in one run:
//   fieldgrid  `starsim fieldgrid` in process: runs, every policy, every file,
//              commit. Target: <= 10 s on this 2-core machine.
//   bare       the same 864 runs simulated and measured (simulate_run in the
//              same parallel loop), nothing else: the floor.
//   microstep  the reference: the same 864 runs as one plain `starsim
//              microstep` study (compute_microstep: the centre's formula fitted
//              on the centre runs and evaluated on every run, no files).
// Usage: bench_fieldgrid [--threads T]
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <unistd.h>

#include "starsim/experiments/microstep_study.h"
#include "starsim/study/fieldgrid.h"

namespace fs = std::filesystem;
using namespace starsim;

namespace {
double seconds_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

int main(int argc, char** argv) {
  int threads = 0;
  for (int i = 1; i + 1 < argc; i += 2)
    if (std::string(argv[i]) == "--threads") threads = std::stoi(argv[i + 1]);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const study::FieldGridScenario s = study::default_fieldgrid_scenario();
  const auto plan = study::plan_fieldgrid_runs(s);
  const fs::path out = fs::temp_directory_path() / ("bench_fieldgrid_" + std::to_string(::getpid()));
  std::printf("bench_fieldgrid: %d x %d grid, %d replicates, %zu runs of %d positions x %d frames, %d threads\n",
              s.grid.nx, s.grid.ny, s.grid.replicates, plan.size(), s.ms.microstep.positions,
              s.ms.microstep.frames_per_position, tbb::info::default_concurrency());

  // The reference: the same runs as one plain micro-step study.
  experiments::MicrostepScenario ms = s.ms;
  for (const auto& g : plan) {
    experiments::RunSpec r = g.spec;
    const bool centre = g.replicate == 0 && g.ix == s.centre_x() && g.iy == s.centre_y();
    r.role = centre ? experiments::RunRole::Calibration : experiments::RunRole::Evaluation;
    ms.runs.push_back(r);
    if (centre && g.cross < 0) (g.axis == analysis::Axis::X ? ms.compensation.reference_x : ms.compensation.reference_y) = r.name;
  }

  const double t_grid = seconds_of([&] { study::run_fieldgrid(s, out.string(), {true, {}}); });
  const double t_bare = seconds_of([&] {
    tbb::parallel_for(std::size_t(0), plan.size(), [&](std::size_t i) { experiments::simulate_run(s.ms, plan[i].spec); });
  });
  const double t_micro = seconds_of([&] { experiments::compute_microstep(ms); });
  fs::remove_all(out);

  std::printf("  fieldgrid  %7.2f s   (target <= 10 s: %s)\n", t_grid, t_grid <= 10.0 ? "PASS" : "MISS");
  std::printf("  bare       %7.2f s   runs simulated and measured only\n", t_bare);
  std::printf("  microstep  %7.2f s   reference: the same runs as one micro-step study\n", t_micro);
  std::printf("  ratio fieldgrid / microstep = %.3f, fieldgrid / bare = %.3f; policies, maps and files add %.2f s\n",
              t_grid / t_micro, t_grid / t_bare, t_grid - t_bare);
  return 0;
}
