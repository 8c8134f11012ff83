// bench_calibrate: the seed's Table 1 calibration (issue 13, "Budget"):
// scenarios/calibrate/table1.toml, in process. Not a test: it prints the
// time, the target (PASS/MISS: at most 10 minutes on this 2-core machine)
// and the ratio to the reference, and exits 0.
//   calibrate  run_calibration: every evaluation (the 3 runs the 8 figures
//              need, the two methods, 4 replicates), the optimiser, the curvature.
//   reference  the same evaluations done the plain way: the whole embedded
//              paper scenario (every run and method) as `starsim microstep`
//              computes it, 4 replicates per evaluation; --sample of them timed
//              and scaled to the calibration's evaluation count.
// Usage: bench_calibrate [--sample N] [--threads T]
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "starsim/calibrate/calibrate.h"
#include "starsim/core/rng.h"
#include "starsim/experiments/microstep_study.h"

using namespace starsim;

namespace {
double seconds_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

int main(int argc, char** argv) {
  int threads = 0, sample = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--threads") threads = std::stoi(argv[i + 1]);
    if (std::string(argv[i]) == "--sample") sample = std::stoi(argv[i + 1]);
  }
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const auto spec = calibrate::load_calibration(std::string(STARSIM_SOURCE_DIR) + "/scenarios/calibrate/table1.toml");
  std::printf("bench_calibrate: %zu parameters, %zu targets, %d replicates, %s (%d) then %s (%d), %d threads\n",
              spec.parameters.size(), spec.targets.size(), spec.replicates, spec.optimizer.global.c_str(),
              spec.optimizer.global_evaluations, spec.optimizer.local.c_str(), spec.optimizer.local_evaluations,
              tbb::info::default_concurrency());
  calibrate::CalibrationResult res;
  const double t_cal = seconds_of([&] { res = calibrate::run_calibration(spec); });
  const double per_eval = t_cal / res.evaluations;

  // The reference: whole micro-step studies of the embedded scenario at the start values.
  const experiments::MicrostepScenario base = experiments::default_microstep_scenario();
  const double t_ref = seconds_of([&] {
    for (int k = 0; k < sample; ++k)
      tbb::parallel_for(0, spec.replicates, [&](int r) {
        experiments::MicrostepScenario s = base;
        s.base.seed = r == 0 ? base.base.seed : derive_seed(base.base.seed, "replicate=" + std::to_string(r));
        (void)experiments::compute_microstep(s);
      });
  });
  const double ref_eval = t_ref / sample;
  std::printf("\n| case | time | per evaluation | ratio | target |\n|---|---|---|---|---|\n");
  std::printf("| calibrate, %d evaluations (chi^2 %.3g) | %.1f s | %.1f ms | | <= 600 s: %s |\n", res.evaluations,
              res.best.objective, t_cal, 1e3 * per_eval, t_cal <= 600 ? "PASS" : "MISS");
  std::printf("| reference: whole micro-step studies, %d timed, scaled | %.1f s | %.1f ms | %.2f | |\n", sample,
              ref_eval * res.evaluations, 1e3 * ref_eval, ref_eval / per_eval);
  return 0;
}
